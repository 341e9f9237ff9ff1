"""Closed-loop simulation: the compiled C controller on a Pinocchio plant.

The plant is every arm's own Pinocchio model (optionally with its masses and inertias
scaled by ``1 + p``, the "actual" parameter set of seed 001's simulations) driven by
Pinocchio's articulated-body forward dynamics (``aba``) and integrated with a fixed-step RK4
in the arms' joint angles.  The controller is called either at a fixed rate with a
zero-order hold on the torque (the 1 kHz loop of a real controller), or at every RK4 stage
(``rate=None``: continuous-time control, so that only the integrator's error remains).
Errors are measured with Pinocchio's kinematics, independently of the controller.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import pinocchio as pin

from ..describe import System
from ..model import output_layout
from .reference import PinocchioSystem

__all__ = ["Plant", "SimResult", "simulate", "wrap_angles"]

Reference = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


def wrap_angles(d: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Wrap the entries of `d` flagged in `mask` into [-pi, pi)."""
    d = np.array(d, dtype=float)
    d[..., mask] = (d[..., mask] + np.pi) % (2 * np.pi) - np.pi
    return d


class Plant(PinocchioSystem):
    """The arms of `system` in Pinocchio, masses and inertias scaled by ``1 + perturbation``.

    Parameters
    ----------
    system : System
    perturbation : float
        Relative error of the actual dynamic parameters w.r.t. the controller's model.
    """

    def __init__(self, system: System, perturbation: float = 0.0) -> None:
        super().__init__(system)
        self.perturbation = perturbation
        if perturbation:
            s = 1.0 + perturbation
            for a in self.arms:
                for j in range(1, a.model.njoints):
                    I = a.model.inertias[j]
                    a.model.inertias[j] = pin.Inertia(I.mass * s, I.lever, I.inertia * s)
                a.data = a.model.createData()

    def acceleration(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics qdd = ABA(q, qd, tau), stacked over the arms."""
        out = np.empty_like(q)
        for a, s in zip(self.arms, self.slices):
            out[s] = pin.aba(a.model, a.data, a.pin_q(q[s]), qd[s], tau[s])
        return out


@dataclass
class SimResult:
    """Time histories of a closed-loop run (rows = samples at the control/integration grid).

    Attributes
    ----------
    t : (K,)
    q, qd, tau : (K, nq)
    e, ed : (K, ny)
        Output error y - y_d (angles wrapped) and its rate Jy qd - y_d'.
    status : (K,) int
        Controller status bits at each sample.
    """
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    e: np.ndarray
    ed: np.ndarray
    status: np.ndarray
    position_rows: np.ndarray  # (arms, 3|2): indices of each tip position in y

    def max_position_error(self) -> float:
        """Largest Euclidean position error of any arm's tip over the run, m."""
        return self._max_norm(self.e)

    def max_velocity_error(self) -> float:
        """Largest Euclidean linear velocity error of any arm's tip over the run, m/s."""
        return self._max_norm(self.ed)

    def _max_norm(self, x: np.ndarray) -> float:
        return float(max(np.max(np.linalg.norm(x[:, r], axis=1)) for r in self.position_rows))


def simulate(controller, system: System, reference: Reference, q0: Sequence[float],
             qd0: Sequence[float] | None = None, *, duration: float = 2.0, dt: float = 1e-3,
             rate: float | None = 1000.0, perturbation: float = 0.0) -> SimResult:
    """Run `controller` (a :class:`mac.Controller`) on the Pinocchio plant of `system`.

    Parameters
    ----------
    reference : callable
        t -> (y_d, y_d', y_d''), each (ny,).
    q0, qd0 : (nq,)
        Initial state (rad, rad/s or m, m/s).
    duration, dt : float
        Simulated time and RK4 step, s.
    rate : float or None
        Control rate (Hz) with zero-order hold; None evaluates the controller at every RK4
        stage.  With a rate, dt must divide the control period.
    perturbation : float
        Plant masses and inertias scaled by 1 + perturbation.
    """
    plant = Plant(system, perturbation)
    ref = PinocchioSystem(system)
    mask, positions = output_layout(system)
    q = np.array(q0, dtype=float)
    qd = np.zeros_like(q) if qd0 is None else np.array(qd0, dtype=float)
    controller.reset()
    sub = 1
    if rate is not None:
        sub = int(round(1.0 / (rate * dt)))
        if sub < 1 or abs(sub * dt * rate - 1.0) > 1e-9:
            raise ValueError(f"dt = {dt} s must divide the control period 1/{rate} s")
    steps = int(round(duration / dt))

    def torque(t, q_, qd_):
        yd, ydd, yddd = reference(t)
        return controller.step(t, q_, qd_, yd, ydd, yddd)

    rows = {k: [] for k in ("t", "q", "qd", "tau", "e", "ed", "status")}

    def record(t, q_, qd_, tau_):
        yd, ydd, _ = reference(t)
        Jy, _ = ref.output_jacobian_and_drift(q_, qd_)
        rows["t"].append(t)
        rows["q"].append(q_.copy())
        rows["qd"].append(qd_.copy())
        rows["tau"].append(tau_.copy())
        rows["e"].append(wrap_angles(ref.output(q_) - yd, mask))
        rows["ed"].append(Jy @ qd_ - ydd)
        rows["status"].append(controller.last_status)

    tau = torque(0.0, q, qd)
    for k in range(steps):
        t = k * dt
        if rate is not None and k % sub == 0:
            tau = torque(t, q, qd)
        if k % sub == 0:
            record(t, q, qd, tau if rate is not None else torque(t, q, qd))
        if rate is None:
            f = lambda tt, x, v: plant.acceleration(x, v, torque(tt, x, v))
        else:
            f = lambda tt, x, v: plant.acceleration(x, v, tau)
        # classical RK4 on (q, qd)
        a1 = f(t, q, qd)
        q2, v2 = q + 0.5 * dt * qd, qd + 0.5 * dt * a1
        a2 = f(t + 0.5 * dt, q2, v2)
        q3, v3 = q + 0.5 * dt * v2, qd + 0.5 * dt * a2
        a3 = f(t + 0.5 * dt, q3, v3)
        q4, v4 = q + dt * v3, qd + dt * a3
        a4 = f(t + dt, q4, v4)
        q = q + dt / 6 * (qd + 2 * v2 + 2 * v3 + v4)
        qd = qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    record(steps * dt, q, qd, torque(steps * dt, q, qd) if rate is None else tau)
    return SimResult(**{k: np.array(v) for k, v in rows.items()}, position_rows=positions)


def scenario_reference(system: System, q0: np.ndarray) -> Reference:
    """The reference of the ``simulate:`` block: y(q0) + offset, then the quintic move."""
    from ..design import QuinticMove

    sim = system.simulation
    y0 = PinocchioSystem(system).output(q0)
    if sim is not None and sim.offset is not None:
        y0 = y0 + sim.offset
    move = sim.move if sim is not None and sim.move is not None else np.zeros_like(y0)
    t0, tf = sim.move_time if sim is not None else (0.0, 1.0)
    return QuinticMove(y0, y0 + move, t0, tf)


def run_scenario(controller, system: System, perturbation: float | None = None) -> SimResult:
    """Run the ``simulate:`` block of `system` (defaults: q0 = 0, hold, 2 s at 1 kHz)."""
    sim = system.simulation
    nq = sum(a.nq for a in system.arms)
    q0 = sim.q0 if sim else np.zeros(nq)
    qd0 = sim.qd0 if sim else np.zeros(nq)
    p = perturbation if perturbation is not None else (sim.perturbation if sim else 0.0)
    return simulate(controller, system, scenario_reference(system, q0), q0, qd0,
                    duration=sim.duration if sim else 2.0, dt=sim.dt if sim else 1e-3,
                    rate=sim.rate if sim else 1000.0, perturbation=p)


def plot(result: SimResult, path, title: str = "") -> None:
    """Position and velocity errors versus time (mm, mm/s), one line per task output."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for j in range(result.e.shape[1]):
        unit = 1e3
        ax[0].plot(result.t, unit * result.e[:, j], label=f"y{j}")
        ax[1].plot(result.t, unit * result.ed[:, j], label=f"y{j}")
    ax[0].set_ylabel("error (mm, mrad)")
    ax[1].set_ylabel("rate error (mm/s, mrad/s)")
    ax[1].set_xlabel("time (s)")
    ax[0].legend(ncol=6, fontsize=8)
    ax[0].set_title(title)
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
