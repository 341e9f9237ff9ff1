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
from .reference import PinocchioSystem, add_chain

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

    def initial(self, q0: np.ndarray, qd0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Plant configuration and velocity from the arms' joint state."""
        return np.array(q0, dtype=float), np.array(qd0, dtype=float)

    def integrate(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return x + dx

    def joints(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the controller reads: joint angles and rates of every arm."""
        return x, v

    def measure(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task output y and its rate, from Pinocchio's kinematics."""
        Jy, _ = self.output_jacobian_and_drift(x, v)
        return self.output(x), Jy @ v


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
    drift : (K,)
        Closed chain: largest grasp position mismatch of any arm, m (0 for free arms).
    internal : (K, k m)
        Closed chain: internal part of the contact wrenches (world axes at the tips).
    """
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    e: np.ndarray
    ed: np.ndarray
    status: np.ndarray
    drift: np.ndarray
    internal: np.ndarray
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
    closed = system.controller.formulation == "closed_chain"
    plant = (ClosedChainPlant if closed else Plant)(system, perturbation)
    mask, positions = output_layout(system)
    q, qd = plant.initial(np.array(q0, dtype=float),
                          np.zeros(len(q0)) if qd0 is None else np.array(qd0, dtype=float))
    controller.reset()
    sub = 1
    if rate is not None:
        sub = int(round(1.0 / (rate * dt)))
        if sub < 1 or abs(sub * dt * rate - 1.0) > 1e-9:
            raise ValueError(f"dt = {dt} s must divide the control period 1/{rate} s")
    steps = int(round(duration / dt))

    def torque(t, q_, qd_):
        yd, ydd, yddd = reference(t)
        return controller.step(t, *plant.joints(q_, qd_), yd, ydd, yddd)

    rows = {k: [] for k in ("t", "q", "qd", "tau", "e", "ed", "status", "drift", "internal")}

    def record(t, q_, qd_, tau_):
        yd, ydd, _ = reference(t)
        y, ydot = plant.measure(q_, qd_)
        th, thd = plant.joints(q_, qd_)
        rows["t"].append(t)
        rows["q"].append(th.copy())
        rows["qd"].append(thd.copy())
        rows["tau"].append(tau_.copy())
        rows["e"].append(wrap_angles(y - yd, mask))
        rows["ed"].append(ydot - ydd)
        rows["status"].append(controller.last_status)
        rows["drift"].append(plant.drift(q_) if closed else 0.0)
        rows["internal"].append(plant.internal_wrench(q_, qd_, tau_) if closed else np.zeros(0))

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
        # classical RK4 on (q, qd); configurations move by the plant's integrate (a Lie-group
        # step for the object's free flyer)
        ig = plant.integrate
        a1 = f(t, q, qd)
        q2, v2 = ig(q, 0.5 * dt * qd), qd + 0.5 * dt * a1
        a2 = f(t + 0.5 * dt, q2, v2)
        q3, v3 = ig(q, 0.5 * dt * v2), qd + 0.5 * dt * a2
        a3 = f(t + 0.5 * dt, q3, v3)
        q4, v4 = ig(q, dt * v3), qd + dt * a3
        a4 = f(t + dt, q4, v4)
        q = ig(q, dt / 6 * (qd + 2 * v2 + 2 * v3 + v4))
        qd = qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    record(steps * dt, q, qd, torque(steps * dt, q, qd) if rate is None else tau)
    return SimResult(**{k: np.array(v) for k, v in rows.items()}, position_rows=positions)


def scenario_reference(system: System, q0: np.ndarray) -> Reference:
    """The reference of the ``simulate:`` block: y(q0) + offset, then the quintic move."""
    from ..design import QuinticMove

    sim = system.simulation
    if system.controller.formulation == "closed_chain":
        y0 = np.asarray(sim.object_pose, dtype=float)
    else:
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
    if system.controller.formulation == "closed_chain":
        from ..model import closure
        if sim is None or sim.object_pose is None:
            raise ValueError("a closed-chain simulation needs simulate.object_pose")
        q0 = closure(system, sim.object_pose, sim.q0)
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


class ClosedChainPlant:
    """All arms and the object as one Pinocchio model, closed by rigid 6-D constraints.

    The object is a free-floating body; every grasp is a ``RigidConstraintModel`` (CONTACT_6D)
    between the arm's last joint (at its tip frame) and the object (at the grasp), solved by
    ``constraintDynamics`` with Baumgarte stabilization.  The plant is independent of the
    controller's closed-chain model: it knows nothing of J_theta, D or E.

    Parameters
    ----------
    system : System
    perturbation : float
        Masses and inertias of the arms and the object scaled by 1 + perturbation.
    baumgarte : (float, float)
        Position and velocity gains of the constraint stabilization.
    """

    def __init__(self, system: System, perturbation: float = 0.0,
                 baumgarte: tuple[float, float] = (400.0, 40.0)) -> None:
        self.system = system
        scale = 1.0 + perturbation
        model = pin.Model()
        self.tips = [(add_chain(model, a, f"{a.name}_", scale), pin.SE3(a.tip)) for a in system.arms]
        self.nth = sum(a.nq for a in system.arms)
        o = system.object
        self.obj = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object")
        model.appendBodyToJoint(self.obj, pin.Inertia(o.mass * scale, np.asarray(o.com, float),
                                                      np.asarray(o.inertia, float) * scale), pin.SE3.Identity())
        model.armature = np.concatenate([[jt.armature for a in system.arms for jt in a.joints], np.zeros(6)])
        model.gravity = pin.Motion(np.asarray(system.gravity, dtype=float), np.zeros(3))
        self.model, self.data = model, model.createData()
        self.cmodels = pin.StdVec_RigidConstraintModel()
        for (j, tip), a in zip(self.tips, system.arms):
            cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, j, tip, self.obj,
                                          pin.SE3(o.grasps[a.name]), pin.ReferenceFrame.LOCAL)
            cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(*baumgarte))
            self.cmodels.append(cm)
        self.cdatas = pin.StdVec_RigidConstraintData()
        for cm in self.cmodels:
            self.cdatas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.cmodels, self.cdatas)
        self.prox = pin.ProximalSettings(1e-12, 1e-12, 20)
        self.planar = system.task.orientation == "planar"

    def initial(self, theta: np.ndarray, theta_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closed configuration from the arms' angles: the object pose follows from arm 0."""
        a0 = self.system.arms[0]
        x = np.concatenate([theta, np.zeros(7)])
        pin.framesForwardKinematics(self.model, self.data, x)
        j, tip = self.tips[0]
        T_o = self.data.oMi[j] * tip * pin.SE3(self.system.object.grasps[a0.name]).inverse()
        x[self.nth:] = pin.SE3ToXYZQUAT(T_o)
        v = np.concatenate([theta_d, np.zeros(6)])
        if np.any(theta_d):
            raise ValueError("the closed-chain plant starts at rest (qd0 = 0)")
        return x, v

    def integrate(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return pin.integrate(self.model, x, dx)

    def acceleration(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        full = np.concatenate([tau, np.zeros(6)])
        return pin.constraintDynamics(self.model, self.data, x, v, full, self.cmodels, self.cdatas,
                                      self.prox).copy()

    def joints(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return x[:self.nth], v[:self.nth]

    def object_pose(self, x: np.ndarray) -> pin.SE3:
        return pin.XYZQUATToSE3(x[self.nth:])

    def measure(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Object pose output and its rate from the free flyer (not through the arms)."""
        from ..model import euler_zyx
        from .reference import euler_zyx_rate_matrix

        T = self.object_pose(x)
        R = T.rotation
        e = euler_zyx(R)
        w = R @ v[self.nth + 3:]
        vo = R @ v[self.nth:self.nth + 3]  # free-flyer velocity is local: origin velocity in world
        if self.planar:
            return np.array([T.translation[0], T.translation[1], e[0]]), np.array([vo[0], vo[1], w[2]])
        return np.concatenate([T.translation, e]), np.concatenate([vo, np.linalg.solve(euler_zyx_rate_matrix(e), w)])

    def drift(self, x: np.ndarray) -> float:
        """Largest distance between an arm's tip and its grasp point on the object, m."""
        pin.framesForwardKinematics(self.model, self.data, x)
        T_o = self.object_pose(x)
        out = 0.0
        for (j, tip), a in zip(self.tips, self.system.arms):
            d = (self.data.oMi[j] * tip).translation - (T_o * pin.SE3(self.system.object.grasps[a.name])).translation
            out = max(out, float(np.linalg.norm(d)))
        return out

    def contact_wrenches(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Wrench each arm exerts on the object at its tip, world axes [f; m], stacked (6 m)."""
        self.acceleration(x, v, tau)
        out = []
        for i, (j, tip) in enumerate(self.tips):
            lam = self.data.lambda_c[6 * i:6 * i + 6]  # on the arm (joint 1 side), local tip axes
            R = (self.data.oMi[j] * tip).rotation
            out.append(-np.concatenate([R @ lam[:3], R @ lam[3:]]))
        return np.concatenate(out)

    def internal_wrench(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Internal part of the contact wrenches: (I - G^+ G) lambda with the grasp matrix G
        of the tips (the same projection the controller commands), kept rows only."""
        lam = self.contact_wrenches(x, v, tau)
        pin.framesForwardKinematics(self.model, self.data, x)
        p_o = self.object_pose(x).translation
        rows = [0, 1, 5] if self.planar else list(range(6))
        cols = []
        for (j, tip) in self.tips:
            r = (self.data.oMi[j] * tip).translation - p_o
            Xt = np.eye(6)
            Xt[3:, :3] = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
            cols.append(Xt[np.ix_(rows, rows)])
        G = np.hstack(cols)
        lr = np.concatenate([lam[6 * i:6 * i + 6][rows] for i in range(len(self.tips))])
        return lr - G.T @ np.linalg.solve(G @ G.T, G @ lr)
