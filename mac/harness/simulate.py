"""Closed-loop simulation: the compiled C controller on a Pinocchio plant.

The plant (:mod:`mac.harness.plants`, chosen by :func:`mac.laws.actuation`) is every arm's
own Pinocchio model (optionally with its masses and inertias scaled by ``1 + p``, the
"actual" parameter set of seed 001's simulations) driven by Pinocchio's articulated-body
forward dynamics (``aba``), with DC motors (voltage input) or elastic joints and separate
rotors (flexible joints) beside the links where the system has them, integrated with a
fixed-step RK4 on the plant's full state.  The controller reads the measured state
``x`` (``controller.state_names``) and the reference rows ``y_d, y_d', ..., y_d^(r_max)`` and
is called either at a fixed rate with a zero-order hold on its input u (the 1 kHz loop of a
real controller), or at every RK4 stage (``rate=None``: continuous-time control, so that
only the integrator's error remains).  Errors are measured with Pinocchio's kinematics,
independently of the controller.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from ..describe import System
from ..laws import law_of
from .lawharness import harness_of
from ..model import force_layout, output_layout
from .plants import (ClosedChainPlant, FlexibleClosedChainPlant, FlexiblePlant, MotorPlant, Plant,
                     make_plant, nominal_params)

if TYPE_CHECKING:
    from ..describe import Simulation

__all__ = ["tick_schedule", "ClosedChainPlant", "DefaultChoice", "FlexibleClosedChainPlant", "FlexiblePlant", "leader_rows",
           "MotorPlant", "Plant", "SimResult", "choose_default", "conditioning",
           "default_simulation", "make_plant", "nominal_params", "output_names", "plot", "report", "simulate",
           "status_summary", "wrap_angles"]

#: t -> (y_d, y_d', ..., y_d^(k)), each (ny,), k >= the controller's largest relative degree
Reference = Callable[[float], Sequence[np.ndarray]]


def wrap_angles(d: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Wrap the entries of `d` flagged in `mask` into [-pi, pi)."""
    d = np.array(d, dtype=float)
    d[..., mask] = (d[..., mask] + np.pi) % (2 * np.pi) - np.pi
    return d


@dataclass
class SimResult:
    """Time histories of a closed-loop run (rows = samples at the control/integration grid).

    Attributes
    ----------
    t : (K,)
    q, qd : (K, nq)
        The links' joint angles and rates.
    tau : (K, nq)
        The torques acting on the links' joints: the controller's u for torque-driven arms,
        the motors' G kt i - G^2 B qd (voltage input), the springs' K (theta - q) (flexible
        joints).
    e, ed : (K, ny)
        Output error y - y_d (angles wrapped) and its rate Jy qd - y_d'.
    status : (K,) int
        Controller status bits at each sample.
    drift : (K,)
        Closed chain: largest grasp position mismatch of any arm, m (0 for free arms).
    internal : (K, k m)
        Closed chain: internal part of the contact wrenches (world axes at the tips), per
        arm [f (N); m (N m)] (planar: [fx, fy, mz]).
    position_rows : (frames, 3|2) int
        Indices of every output frame's position in y.
    y, yd : (K, ny)
        Measured output and the reference y_d (m, rad).
    angles : (ny,) bool
        True for the angle outputs (rad), False for positions (m).
    names : tuple of str
        Output names (``x``, ``yaw``, ``left x``, ``object yaw``...), see :func:`output_names`.
    joint_names : tuple of str
        Joint names for the torque columns.
    revolute : (nq,) bool
        True where tau is a torque (N m), False for a prismatic joint's force (N).
    actuation : str
        ``torque``, ``voltage`` or ``flexible`` (:func:`mac.laws.actuation`).
    x : (K, nx)
        The measured state the controller read (``state_names``).
    u : (K, nu)
        The controller's input: joint torques (N m, N), armature voltages (V) or link-side
        motor torques (flexible joints, N m).
    state_names : tuple of str
        The plant's names of the entries of x.
    current : (K, nq) or None
        Voltage input: the armature currents i, A (with L = 0 the algebraic (u - ke G qd) / R).
    theta, theta_d : (K, nq) or None
        Flexible joints: the motor angles / G (link side, rad) and their rates.
    box : (K, 6) or None
        A squeezed box's centre of mass (m) and rotation vector (rad), world (:class:`BoxPlant`).
    force_rows : (nf,) int or None
        Indices of the force outputs in y (``task.force``).
    rel, rel_rate : (K, k) or None
        Leader/follower: the relative error e_rel = y_follower - y_leader - d (angles wrapped)
        and its rate (001, eq. 28); e, ed, y and yd are the leader's.  A follower's force
        output's row is its force error y_c - d_c (N) and its rate; ``force_rows`` index it.
    rel_positions : (1, 3|2) int or None
        The position rows of ``rel`` (without a force axis).
    wrench : (K, nmeas) or None
        Arms touching planes: the true wrench at every sensor (what it reads without noise or
        bias), per sensor [f, m] at its origin, world axes (N, N m).  The force rows of y are
        n_c k d with the plant's k: the spring force in contact, k times the (negative) height
        above the surface off it -- what the force channel tracks.
    normal_force, phi : (K, 1) or None
        An object on a surface (:class:`~mac.harness.plants.SurfacePlant`): the plant's f_n (N,
        the object's push along +grad Phi) and Phi (the drift off the surface).
    r, r_dot : (K, k) or None
        The same: the plant object's r = [Phi; r_p] (002 eq. 12) and its rate.
    state : (K, ns) or None
        A direct law's persistent state after each recorded tick (``Controller.state``: 002's
        force integral, 003's parameter estimates).
    window : (float, float) or None
        [t0, t1] (s): the ``max_*`` errors are taken over the samples with t0 <= t <= t1
        (``simulate.window``: 001's errors along the trajectory, after the arm has converged
        from its initial offset); None: every sample.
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
    y: np.ndarray | None = None
    yd: np.ndarray | None = None
    angles: np.ndarray | None = None
    names: tuple[str, ...] = ()
    joint_names: tuple[str, ...] = ()
    revolute: np.ndarray | None = None
    actuation: str = "torque"
    x: np.ndarray | None = None
    u: np.ndarray | None = None
    state_names: tuple[str, ...] = ()
    current: np.ndarray | None = None
    theta: np.ndarray | None = None
    theta_d: np.ndarray | None = None
    wrench: np.ndarray | None = None
    force_rows: np.ndarray | None = None
    box: np.ndarray | None = None
    rel: np.ndarray | None = None
    rel_rate: np.ndarray | None = None
    rel_positions: np.ndarray | None = None
    window: tuple[float, float] | None = None
    normal_force: np.ndarray | None = None
    phi: np.ndarray | None = None
    state: np.ndarray | None = None
    r: np.ndarray | None = None
    r_dot: np.ndarray | None = None

    def _in_window(self, x: np.ndarray) -> np.ndarray:
        """The rows of `x` (K, ...) sampled inside :attr:`window` (all rows without one)."""
        if self.window is None:
            return x
        t0, t1 = self.window
        return x[(self.t >= t0 - 1e-12) & (self.t <= t1 + 1e-12)]

    def force_errors(self) -> np.ndarray | None:
        """(K, nf): every force output's error, N (the follower's in ``rel`` for
        leader_follower); None without force outputs."""
        if self.force_rows is None or not len(self.force_rows):
            return None
        return (self.e if self.rel is None else self.rel)[:, self.force_rows]

    def max_relative_error(self) -> float | None:
        """Leader/follower: the largest Euclidean position part of e_rel = y_b - y_a - d over
        the run (or in the :attr:`window`), m (None for the other laws)."""
        return None if self.rel is None else self._max_norm(self._in_window(self.rel), self.rel_positions)

    def max_relative_velocity_error(self) -> float | None:
        """Leader/follower: the largest Euclidean linear-velocity part of e_rel', m/s."""
        return (None if self.rel_rate is None
                else self._max_norm(self._in_window(self.rel_rate), self.rel_positions))

    def max_force_error(self) -> float | None:
        """Largest |error| of any force output after the first sample (or in the
        :attr:`window`), N (None without)."""
        f = self.force_errors()
        if f is None:
            return None
        return float(np.abs(f[1:] if self.window is None else self._in_window(f)).max())

    def peak_current(self) -> tuple[float, int, int] | None:
        """(max |i| in A, sample, joint) over the run; None without motor currents."""
        return None if self.current is None else _peak(self.current)

    def peak_deflection(self) -> tuple[float, int, int] | None:
        """(max |theta - q| (rad or m), sample, joint) over the run; None without springs."""
        return None if self.theta is None else _peak(self.theta - self.q)

    def max_position_error(self) -> float:
        """Largest Euclidean position error of any arm's tip over the run (or its
        :attr:`window`), m."""
        return self._max_norm(self._in_window(self.e))

    def max_velocity_error(self) -> float:
        """Largest Euclidean linear velocity error of any arm's tip over the run (or its
        :attr:`window`), m/s."""
        return self._max_norm(self._in_window(self.ed))

    def final_position_error(self) -> float:
        """Euclidean position error at the last sample, largest over the frames, m."""
        return self._max_norm(self.e[-1:])

    def angle_rows(self) -> list[np.ndarray]:
        """Per output frame, the indices of its angles in y (empty with ``orientation: none``)."""
        if self.angles is None:
            return []
        per = self.e.shape[1] // len(self.position_rows)
        out = [np.array([j for j in range(i * per, (i + 1) * per) if self.angles[j]], dtype=int)
               for i in range(len(self.position_rows))]
        return [r for r in out if r.size]

    def max_orientation_error(self) -> float | None:
        """Largest Euclidean norm of any frame's angle error (ZYX or yaw) over the run, rad
        (None without angle outputs)."""
        rows, e = self.angle_rows(), self._in_window(self.e)
        return float(max(np.max(np.linalg.norm(e[:, r], axis=1)) for r in rows)) if rows else None

    def max_orientation_rate_error(self) -> float | None:
        """Largest Euclidean norm of any frame's angle-rate error over the run, rad/s."""
        rows, ed = self.angle_rows(), self._in_window(self.ed)
        return float(max(np.max(np.linalg.norm(ed[:, r], axis=1)) for r in rows)) if rows else None

    def _max_norm(self, x: np.ndarray, rows=None) -> float:
        rows = self.position_rows if rows is None else rows
        return float(max(np.max(np.linalg.norm(x[:, r], axis=1)) for r in rows))


def _peak(a: np.ndarray) -> tuple[float, int, int]:
    i, k = np.unravel_index(np.argmax(np.abs(a)), a.shape)
    return float(abs(a[i, k])), int(i), int(k)


def simulate(controller, system: System, reference: Reference, q0: Sequence[float],
             qd0: Sequence[float] | None = None, *, duration: float = 2.0, dt: float = 1e-3,
             rate: float | None = 1000.0, perturbation: float = 0.0,
             x0: Sequence[float] | None = None, params=None, environment=None,
             sensor_noise=0.0, sensor_bias=None, seed: int = 0, box=None,
             torque_scale: float = 1.0) -> SimResult:
    """Run `controller` (a :class:`mac.Controller`) on the Pinocchio plant of `system`.

    The plant is :func:`mac.harness.plants.make_plant`'s (rigid torque-driven arms, DC
    motors with voltage input, flexible joints; free arms or a closed chain).  The
    controller is called as ``controller.step_x(t, x, ref)`` with the plant's measured state
    x and ``ref`` (ny, r_max + 1), row i = y_i, y_i', ..., y_i^(r_max), r_max the largest of
    ``controller.relative_degree``.

    Parameters
    ----------
    reference : callable
        t -> (y_d, y_d', ..., y_d^(k)), each (ny,), k >= r_max (a :class:`mac.design.QuinticMove`
        gives k = 2, a :class:`mac.design.RestToRest` of order r gives k = r); the derivatives
        beyond r_max are not read.
    q0, qd0 : (nq,)
        Initial joint state of the links (rad, rad/s or m, m/s).  The motors' states start
        where the plant's ``initial_state`` puts them: the current that holds the arm
        (G kt i0 = C qd0 + g(q0) + G^2 B qd0, so qdd(0) = 0; g(q0) with qd0 = 0), the motor
        angles at the springs' holding deflection (theta0 = q0 + K^-1 (C qd0 + g(q0)),
        theta_d0 = qd0; a closed chain: the springs carry the torques that hold it at rest
        with arm 0's commanded internal wrench, from the controller's model, so a perturbed
        plant does not start exactly at rest).
    duration, dt : float
        Simulated time and RK4 step, s.
    rate : float or None
        Control rate (Hz) with zero-order hold; None evaluates the controller at every RK4
        stage.  With a rate, dt must divide the control period.
    perturbation : float
        Plant masses and inertias scaled by 1 + perturbation (the motor constants and
        springs are exact).
    x0 : (nx,) or None
        The full initial measured state in the controller's order (``[q, qd, i]``,
        ``[q, qd, theta, theta_d]``); overrides q0, qd0 and the defaults above.
    params : mapping or None
        The plant's actual link parameters, ``{arm: {"mass": (n,), "com": (n, 3),
        "inertia": (n, 3, 3)}, "object": {"mass", "com" (3,), "inertia" (3, 3)}}``, absolute
        values in the links' frames of the plant's Pinocchio model, any key absent = the
        model's value (:func:`mac.harness.plants.nominal_params` gives the nominal ones);
        applied after `perturbation`.
    environment, sensor_noise, sensor_bias, seed
        Arms touching planes (:class:`mac.harness.plants.ContactPlant`): the plant's actual
        contact per arm ``{arm: {"stiffness", "damping", "point", "normal"}}`` (absent: the
        file's), the standard deviation of the sensors' white noise (N, N m), their constant
        bias (nmeas,) and the noise's seed.  The controller reads the sensors as
        ``step_x(t, x, ref, meas)``.
    box : mapping or None
        The environment's planes are the faces of a free box the arms squeeze
        (:class:`mac.harness.plants.BoxPlant`: mass, inertia, pose, tangential stiffness);
        ``SimResult.box`` records its pose.
    torque_scale : float
        The plant's actuators deliver torque_scale x u (torque-driven free arms,
        :class:`mac.harness.plants.Plant`); ``SimResult.tau`` is the delivered torque.
    """
    law = law_of(system)
    act = law.actuation
    closed = law.holds_object
    # an object on a surface (002, 003): y = [r_p..., f_n], meas = [f_n] read at the state under
    # the torque that acts (the last tick's: the reading just before the new torque acts)
    constrained = law.on_surface
    contact = {"environment": environment, "sensor_noise": sensor_noise, "sensor_bias": sensor_bias,
               "seed": seed, "box": box}
    plant = make_plant(system, perturbation, params, contact if environment or np.any(sensor_noise)
                       or sensor_bias is not None or box is not None else None, torque_scale=torque_scale)
    nmeas = int(getattr(controller, "nmeas", 0) or 0)
    if nmeas != law.plant_sensors(plant):
        raise ValueError(f"the controller reads {nmeas} sensor values, the plant of {system.name} has "
                         f"{getattr(plant, 'nmeas', 0)}: the controller was compiled for another system")
    rmax = max(getattr(controller, "relative_degree", None) or (2,))
    nx = getattr(controller, "nx", plant.nx)
    if nx != plant.nx:
        raise ValueError(f"the controller measures {nx} states ({getattr(controller, 'state_names', '?')}), "
                         f"the {act} plant of {system.name} has {plant.nx} ({plant.state_names}): "
                         "the controller was compiled for another system")
    sub, steps = tick_schedule(rate, dt, duration, getattr(controller, "hold_compensation", False))
    mask, positions = output_layout(system)
    lf = leader_rows(system)
    frows = force_layout(system)
    if constrained:  # the motion coordinates (an angle where it is one of the pose's), then f_n
        coords = system.object.constraint.coordinates
        k = len(coords) + 1
        mask = np.array([c.strip() in ("yaw", "pitch", "roll") for c in coords] + [False])
        positions, frows = np.flatnonzero(~mask[:-1])[None, :], np.array([k - 1])
    if lf is not None:  # the references and errors are the leader's; e_rel the follower's
        follower_positions = np.asarray(positions[1 - int(lf[0][0] > 0)]) % len(lf[0])
        mask, positions, frows = mask[lf[0]], np.asarray(positions[int(lf[0][0] > 0)])[None, :], \
            (None if frows is None else np.asarray(frows) % len(lf[0]))
        # a follower's force row: its force error against the constant target (loop 2)
        solo = np.zeros(len(lf[0]), bool) if frows is None else np.isin(np.arange(len(lf[0])), frows)
    q0 = np.array(q0, dtype=float)
    s = plant.initial_state(q0, np.zeros(len(q0)) if qd0 is None else np.array(qd0, dtype=float), x0)
    controller.reset()

    def refs(t):
        rows = reference(t)
        if len(rows) < rmax + 1:
            raise ValueError(f"reference: the controller's relative degrees {controller.relative_degree} "
                             f"need y_d and {rmax} derivatives; the reference gives {len(rows)} rows "
                             "(use mac.design.RestToRest(..., order=r))")
        return rows

    u_acting = None  # an object on a surface: the torque acting when its force sensor reads

    def control(t, s_):
        nonlocal u_acting
        rows = refs(t)
        ref = np.array([np.asarray(r, dtype=float) for r in rows[:rmax + 1]]).T   # (ny, rmax + 1)
        if constrained:
            if u_acting is None:
                # the first reading: the plant's force under the torque of a tick that reads
                # f_nd(0) (the arms already holding the object), the law's state kept
                st = controller.state
                u_acting = controller.step_x(t, plant.state(s_), ref, ref[-1, :1])
                controller.state = st
            u_acting = controller.step_x(t, plant.state(s_), ref, [plant.normal_force_state(s_, u_acting)])
            return u_acting
        if nmeas:
            return controller.step_x(t, plant.state(s_), ref, plant.sensor(s_))
        return controller.step_x(t, plant.state(s_), ref)

    keys = ("t", "q", "qd", "tau", "e", "ed", "status", "drift", "internal", "y", "yd", "x", "u")
    rows = {k: [] for k in keys}
    extra: dict[str, list] = {}

    def record(t, s_, u_):
        r = refs(t)
        yd, ydd = r[0], r[1]
        if constrained:
            ex = plant.extras(s_, u_)
            y, ydot = np.r_[ex["r"][1:], ex["normal_force"]], np.r_[ex["r_dot"][1:], 0.0]
        else:
            y, ydot = plant.measure_state(s_)
        if lf is not None:
            la, fo = lf
            d = system.controller.options.offset
            extra.setdefault("rel", []).append(wrap_angles(y[fo] - np.where(solo, 0, y[la]) - d, mask))
            extra.setdefault("rel_rate", []).append(ydot[fo] - np.where(solo, 0, ydot[la]))
            y, ydot = y[la], ydot[la]
        th, thd = plant.links(s_)
        rows["t"].append(t)
        rows["q"].append(th.copy())
        rows["qd"].append(thd.copy())
        rows["tau"].append(np.array(plant.joint_torque(s_, u_), dtype=float))
        rows["u"].append(np.array(u_, dtype=float))
        rows["x"].append(plant.state(s_))
        rows["e"].append(wrap_angles(y - yd, mask))
        rows["y"].append(y.copy())
        rows["yd"].append(np.array(yd, dtype=float))
        rows["ed"].append(ydot - ydd)
        rows["status"].append(controller.last_status)
        rows["drift"].append(plant.drift_state(s_) if closed else 0.0)
        rows["internal"].append(plant.internal_state(s_, u_) if closed else np.zeros(0))
        for k, v in plant.extras(s_, u_).items():
            extra.setdefault(k, []).append(v)
        if getattr(controller, "ns", 0):  # a direct law's persistent state (003's estimates)
            extra.setdefault("state", []).append(controller.state)
        if nmeas and not constrained:  # (an object on a surface records its normal_force)
            extra.setdefault("wrench", []).append(plant.wrench_state(s_))

    u = None  # one controller call per tick (a law with state must not see t = 0 twice)
    for k in range(steps):
        t = k * dt
        if rate is not None and k % sub == 0:
            u = control(t, s)
        if k % sub == 0:
            record(t, s, u if rate is not None else control(t, s))
        if rate is None:
            f = lambda tt, s_: plant.derivative(s_, control(tt, s_))
        else:
            f = lambda tt, s_: plant.derivative(s_, u)
        # classical RK4 on the full state; the derivative is in the tangent space and the
        # plant's advance moves the configuration (a Lie-group step for the object's free flyer)
        adv = plant.advance
        k1 = f(t, s)
        k2 = f(t + 0.5 * dt, adv(s, 0.5 * dt * k1))
        k3 = f(t + 0.5 * dt, adv(s, 0.5 * dt * k2))
        k4 = f(t + dt, adv(s, dt * k3))
        s = adv(s, dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    record(steps * dt, s, control(steps * dt, s) if rate is None else u)
    joints = [(a, jt) for a in system.arms for jt in a.joints]
    jnames = tuple(jt.name if len(system.arms) == 1 else f"{a.name} {jt.name}" for a, jt in joints)
    names = output_names(system)
    return SimResult(**{k: np.array(v) for k, v in rows.items()}, position_rows=positions,
                     angles=mask, names=tuple(names if lf is None else np.array(names)[lf[0]]), joint_names=jnames,
                     revolute=np.array([jt.kind == "revolute" for _, jt in joints]),
                     actuation=act, state_names=tuple(plant.state_names), force_rows=frows,
                     **({} if lf is None else {"rel_positions": follower_positions[None, :]}),
                     **{k: np.array(v) for k, v in extra.items()})


def leader_rows(system: System) -> tuple[np.ndarray, np.ndarray] | None:
    """Leader/follower: the indices of the leader's and of the follower's outputs in the
    plant's stacked y (both arms' tips in file order); None for the other laws
    (:meth:`mac.laws.protocol.Law.reference_rows`)."""
    return law_of(system).reference_rows(system)


def tick_schedule(rate: float | None, dt: float, duration: float,
                  hold_compensation: bool = False) -> tuple[int, int]:
    """RK4 steps per control tick and the number of steps of a run.

    Raises
    ------
    ValueError
        dt does not divide the control period 1/rate, or a controller that extrapolates every
        call by half a tick (``controller.hold_compensation``) would run with rate=None."""
    if rate is None and hold_compensation:
        raise ValueError("the controller extrapolates every call by half a tick (controller."
                         "hold_compensation): it needs a control rate, not rate=None (a call per RK4 stage)")
    sub = 1
    if rate is not None:
        sub = int(round(1.0 / (rate * dt)))
        if sub < 1 or abs(sub * dt * rate - 1.0) > 1e-9:
            raise ValueError(f"dt = {dt} s must divide the control period 1/{rate} s")
    return sub, int(round(duration / dt))


def scenario_reference(system: System, q0: np.ndarray, order: int = 2) -> Reference:
    """The reference of the ``simulate:`` block: y(q0) + offset, then the rest-to-rest move;
    the quintic of :class:`mac.design.QuinticMove` for relative degree `order` <= 2 (001 eq.
    36-38), :class:`mac.design.RestToRest` of that order above (y_d^(order) continuous)."""
    from ..design import QuinticMove, RestToRest

    sim = system.simulation
    law = law_of(system)
    y0 = harness_of(law).start_output(system, np.asarray(q0, dtype=float))
    lf = law.reference_rows(system)
    if lf is not None:  # the leader's outputs drive the references
        y0 = y0[lf[0]]
    if sim is not None and sim.offset is not None:
        y0 = y0 + sim.offset
    move = sim.move if sim is not None and sim.move is not None else np.zeros_like(y0)
    k = law.internal_outputs(system)
    if k:  # commanded internal wrenches (a flexible chain's): held at their command
        y0, move = np.r_[y0, law.internal_command(system)], np.r_[move, np.zeros(k)]
    t0, tf = sim.move_time if sim is not None else (0.0, 1.0)
    if order <= 2:
        return QuinticMove(y0, y0 + move, t0, tf)
    return RestToRest(y0, y0 + move, t0, tf, order=order)


def run_scenario(controller, system: System, perturbation: float | None = None, *,
                 x0: Sequence[float] | None = None, fast: bool = False, params=None) -> SimResult:
    """Run the ``simulate:`` block of `system`; without one, :func:`default_simulation`'s
    (a conditioned start and a small move, 2 s at 1 kHz; raises :class:`NoDefaultError`
    when there is none).  The motors' states start at :func:`simulate`'s defaults unless
    `x0` (the full measured state) is given; the reference has as many derivatives as the
    controller's largest relative degree (:func:`scenario_reference`).  The block's
    ``torque_scale`` goes to the plant and its ``window`` to the result (the interval of the
    ``max_*`` errors).  ``fast``: the
    compiled loop (:func:`mac.harness.fastsim.simulate_fast`, which runs this module's loop
    for what it does not cover); ``params``: the plant's link parameters (:func:`simulate`'s)."""
    import dataclasses

    sim = system.simulation
    if sim is None:
        from ..model import build_model

        sim = default_simulation(system, build_model(system))
        system = dataclasses.replace(system, simulation=sim)
    law = law_of(system)
    law.check_simulation(system, sim, lambda key, why: ValueError(f"{key}: {why}"))
    q0, qd0 = harness_of(law).start_joints(system, sim), sim.qd0
    p = perturbation if perturbation is not None else sim.perturbation
    order = max(getattr(controller, "relative_degree", None) or (2,))
    run = simulate
    if fast:
        from .fastsim import simulate_fast as run
    extra = {} if sim.torque_scale == 1.0 else {"torque_scale": sim.torque_scale}
    if params is not None:
        extra["params"] = params
    r = run(controller, system, scenario_reference(system, q0, order), q0, qd0,
            duration=sim.duration, dt=sim.dt, rate=sim.rate, perturbation=p, x0=x0, **extra)
    r.window = sim.window
    return r


# ----------------------------------------------------------------------------- defaults

#: sigma_min / sigma_max of the output Jacobian that a default start must exceed (the
#: controller damps below its own estimate's threshold, 1e-6 by default: far below this)
DEFAULT_CONDITIONING = 1e-2
#: integration step and control period of the default run of the voltage and flexible laws, s
FAST_DT = 1e-4
#: the default move, in the output's own coordinates: +5 cm along x and +0.1 rad of yaw
DEFAULT_MOVE_M, DEFAULT_MOVE_RAD = 0.05, 0.1


class NoDefaultError(ValueError):
    """No non-singular default start was found (the caller should ask for a simulate: block)."""


@dataclass(frozen=True)
class DefaultChoice:
    """What :func:`choose_default` picked, with the reasons to print.

    Attributes
    ----------
    simulation : Simulation
        The run: q0, the move (output coordinates), 2 s at 1 kHz.
    conditioning : float
        sigma_min / sigma_max of the output Jacobian at q0 (closed chain: the smallest over
        arm 0's output map and every arm's tip Jacobian).
    how : str
        Which candidate it was ("mid-range of the joint limits", ...).
    tried : int
        Candidates looked at, this one included.
    """
    simulation: "Simulation"
    conditioning: float
    how: str
    tried: int

    def describe(self, system: System) -> str:
        """One line: the start, its conditioning and the move."""
        sim = self.simulation
        vec = lambda v: "[" + ", ".join(f"{x:.3g}" for x in np.asarray(v, dtype=float)) + "]"
        start = f"start q0 = {vec(sim.q0)} rad ({self.how}; sigma_min/sigma_max of dy/dq {self.conditioning:.3g})"
        if sim.object_pose is not None:
            start = (f"object pose {vec(sim.object_pose)} (m, rad), "
                     + start.replace("q0 =", "q0 (closure IK) ="))
        parts = [f"+{100 * DEFAULT_MOVE_M:g} cm x"]
        if any(n.endswith("yaw") for n in output_names(system)):
            parts.append(f"+{DEFAULT_MOVE_RAD:g} rad yaw")
        t0, tf = sim.move_time
        mode = "continuous" if sim.rate is None else f"{sim.rate:g} Hz"
        every = " (every arm's tip)" if len(system.arms) > 1 and sim.object_pose is None else ""
        return (f"no simulate: block: {start}; quintic move {', '.join(parts)}{every} over "
                f"{tf - t0:g} s, {sim.duration:g} s at {mode}")


def output_names(system: System) -> list[str]:
    """Names of the outputs y in order (:meth:`mac.laws.protocol.Law.output_names`): x, y, z,
    yaw, pitch, roll (``zyx``), x, y, z (``none``), x, y, yaw (``planar``), prefixed by the arm
    name with several arms in task space and by ``object`` for a closed chain."""
    return law_of(system).output_names(system)


def conditioning(system: System, model, q: np.ndarray) -> float:
    """sigma_min / sigma_max of the output Jacobian ``model.output_jacobian(q)`` (numpy SVD).

    For a closed chain, whose output map reads the object through arm 0, the smallest of that
    ratio over arm 0's columns and of every other arm's tip Jacobian (the blocks the
    controller factors), so that no arm of the chain is near a singularity.

    Parameters
    ----------
    system : System
    model : mac.model.Model
    q : (nq,) rad (m)

    Returns
    -------
    float
        In [0, 1]; 0 at a singularity or where the output map is not finite.
    """
    return law_of(system).conditioning(system, model, q)


def _limits(joints) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits (rad or m), (-pi, pi) where the data has none."""
    lo = np.array([jt.qlim[0] if jt.qlim else -np.pi for jt in joints], dtype=float)
    hi = np.array([jt.qlim[1] if jt.qlim else np.pi for jt in joints], dtype=float)
    return lo, hi


def _candidates(joints, draws: int, seed: int = 0):
    """Deterministic candidate joint states: mid-range of the limits, mid-range with
    alternating offsets, then seeded uniform draws within the limits (each 5 % inside them,
    wide limits such as +-2 pi narrowed to one turn about the middle)."""
    lo, hi = _limits(joints)
    mid = 0.5 * (lo + hi)
    lo, hi = np.maximum(lo, mid - np.pi), np.minimum(hi, mid + np.pi)
    m = 0.05 * (hi - lo)
    lo, hi = lo + m, hi - m
    yield "mid-range of the joint limits", mid
    alt = (-1.0) ** np.arange(len(mid))
    for d in (0.5, 1.0):
        for sgn, word in ((1, "+-"), (-1, "-+")):
            yield f"mid-range with {word}{d:g} rad offsets", np.clip(mid + sgn * d * alt, lo, hi)
    rng = np.random.default_rng(seed)
    for k in range(draws):
        yield f"uniform draw {k + 1} within the limits (seed {seed})", rng.uniform(lo, hi)


def _within(joints, q: np.ndarray) -> bool:
    lo, hi = _limits(joints)
    lim = np.array([jt.qlim is not None for jt in joints])
    return bool(np.all(~lim | ((q >= lo) & (q <= hi))))


def _default_move(system: System) -> np.ndarray:
    """+5 cm along x and +0.1 rad of yaw for every output frame (output coordinates)."""
    names = output_names(system)
    move = np.zeros(len(names))
    for i, n in enumerate(names):
        if n.split()[-1] == "x":
            move[i] = DEFAULT_MOVE_M
        elif n.split()[-1] == "yaw":
            move[i] = DEFAULT_MOVE_RAD
    return move


def _track(system: System, model, q: np.ndarray, y0: np.ndarray, move: np.ndarray,
           threshold: float) -> bool:
    """Whether the move y0 -> y0 + move stays reachable and conditioned: Newton's method on
    y(q) = y0 + s move from the previous solution, s = 1/4 ... 1, each solution conditioned
    above `threshold` and within the joint limits (task space)."""
    mask, _ = output_layout(system)
    joints = [jt for a in system.arms for jt in a.joints]
    for s in (0.25, 0.5, 0.75, 1.0):
        target = y0 + s * move
        for _ in range(30):
            err = wrap_angles(target - model.output(q), mask)
            if np.abs(err).max() < 1e-10:
                break
            step = np.linalg.lstsq(model.output_jacobian(q), err, rcond=None)[0]
            q = q + min(1.0, 0.5 / max(np.abs(step).max(), 1e-300)) * step
        else:
            return False
        if conditioning(system, model, q) < threshold or not _within(joints, q):
            return False
    return True


def choose_default(system: System, model, *, threshold: float = DEFAULT_CONDITIONING,
                   draws: int = 200, seed: int = 0) -> DefaultChoice:
    """The run of ``mac simulate`` for a file without a ``simulate:`` block.

    A start at the mid-range of the joint limits is often a singular one (UR arms, Kinova:
    q = 0 is stretched out, and "0.0000 mm" there only says that nothing moved).  The
    candidates of :func:`_candidates` are tried in order and the first is taken whose output
    Jacobian has sigma_min / sigma_max above `threshold` at the start and along the default
    move (+5 cm x, +0.1 rad yaw of every output frame, a quintic over 0-1 s), within the joint
    limits.  The run: 2 s, dt = 1 ms, 1 kHz, exact plant (voltage-driven and flexible
    arms: dt = 0.1 ms at 10 kHz, :data:`FAST_DT`).

    A closed chain: arm 0's candidates give the object pose (its tip times the inverse
    grasp); the other arms close the chain by :func:`mac.closure` (guesses: arm 0's
    candidate, the mid-range of the limits, closure's default), and the move is checked by
    closure at its middle and end.

    Parameters
    ----------
    system : System
    model : mac.model.Model
        ``mac.build_model(system)``.
    threshold : float
        Smallest accepted sigma_min / sigma_max.
    draws : int
        Random candidates after the fixed ones (a closed chain: a quarter as many).
    seed : int

    Returns
    -------
    DefaultChoice

    Raises
    ------
    NoDefaultError
        When no candidate passes, and for an object on a surface (its start must lie on the
        surface: simulate.object_pose).
    """
    from ..describe import Simulation

    law = law_of(system)
    why = law.default_run_refusal(system)
    if why is not None:
        raise NoDefaultError(why)
    move = _default_move(system)
    nq = system.nq
    closed = law.holds_object
    tried = 0
    from ..laws import actuation

    # the laws of relative degree 3 and 4 cancel the motors' electrical or elastic dynamics in
    # continuous time: a 1 ms hold costs them millimetres (first order in the period), so
    # their default run holds the input for 0.1 ms, as a current loop's rate (docs/laws/motor_voltage.md)
    fast = {} if actuation(system) == "torque" else {"dt": FAST_DT, "rate": 1.0 / FAST_DT}
    if not closed:
        joints = [jt for a in system.arms for jt in a.joints]
        for how, q in _candidates(joints, draws, seed):
            tried += 1
            c = conditioning(system, model, q)
            if c > threshold and _track(system, model, q, model.output(q), move, threshold):
                sim = Simulation(q0=np.asarray(q, dtype=float), qd0=np.zeros(nq), move=move,
                                 move_time=(0.0, 1.0), **fast)
                return DefaultChoice(sim, c, how, tried)
    else:
        from ..model import closure, euler_zyx

        a0 = system.arms[0]
        s0 = model.arm_slice(a0.name)
        inv_grasp = np.linalg.inv(system.object.grasps[a0.name])
        joints = [jt for a in system.arms for jt in a.joints]
        mids = 0.5 * np.add(*_limits(joints))
        for how, th in _candidates(a0.joints, max(draws // 4, 1), seed):
            tried += 1
            q = mids.copy()
            q[s0] = th
            T = model.tip_pose(q, a0.name) @ inv_grasp
            e = euler_zyx(T[:3, :3])
            y0 = np.r_[T[:2, 3], e[0]] if system.task.orientation == "planar" else np.r_[T[:3, 3], e]
            guesses = [np.tile(th, len(system.arms)) if all(a.nq == a0.nq for a in system.arms) else q,
                       q, None]
            for guess in guesses:
                try:
                    qc = closure(system, y0, guess, model=model)
                    if not (_within(joints, qc) and conditioning(system, model, qc) > threshold):
                        continue
                    ok, qs = True, qc
                    for s in (0.5, 1.0):
                        qs = closure(system, y0 + s * move, qs, model=model)
                        ok = ok and _within(joints, qs) and conditioning(system, model, qs) > threshold
                except ValueError:
                    continue
                if ok:
                    sim = Simulation(q0=qc, qd0=np.zeros(nq), move=move, move_time=(0.0, 1.0),
                                     object_pose=y0, **fast)
                    return DefaultChoice(sim, conditioning(system, model, qc),
                                         how + " for arm 0", tried)
    raise NoDefaultError(
        f"no simulate: block, and none of {tried} candidate joint states (mid-range of the "
        f"limits, offsets, seeded draws) has sigma_min/sigma_max of dy/dq above {threshold:g} "
        "along the default move (+5 cm x, +0.1 rad yaw)" + (" with the chain closed" if closed else "")
        + "; add a simulate: block with q0" + (" and object_pose" if closed else ""))


def default_simulation(system: System, model) -> "Simulation":
    """The :class:`mac.describe.Simulation` of :func:`choose_default` (see there)."""
    return choose_default(system, model).simulation


# ----------------------------------------------------------------------------- reports

#: status bits of <name>.h, with the words the report uses
STATUS_BITS = {1: "SINGULAR", 2: "NONFINITE_INPUT", 4: "SATURATED", 8: "BAD_ARGUMENT",
               16: "HELD", 32: "NONFINITE_INTERNAL", 64: "NO_CONTACT"}
#: the bits that mean the exact linearizing law was not applied (a failed run by default)
DEGRADED = 1 | 2 | 8 | 16 | 32


def status_summary(status: np.ndarray, law: str = "the exact linearizing law") -> tuple[str, bool]:
    """The controller's status bits over a run in words.

    Parameters
    ----------
    status : (K,) int
        Status of every control tick (:attr:`SimResult.status`).
    law : str
        What a run without a status bit applied on every tick, for the text.

    Returns
    -------
    text : str
        e.g. "the controller damped 12 of 2001 ticks near a singularity (SINGULAR); held the
        torque on 0 ticks (HELD)".
    degraded : bool
        True when a tick was damped, held, non-finite or a bad argument (bits 1, 2, 8, 16, 32).
    """
    status = np.asarray(status, dtype=int)
    n = len(status)
    count = {b: int(np.count_nonzero(status & b)) for b in STATUS_BITS}
    if not status.any():
        return f"0 on all {n} ticks ({law}: no damping, no hold, no clipping)", False
    parts = [f"the controller damped {count[1]} of {n} ticks near a singularity (SINGULAR)",
             f"held the torque on {count[16]} ticks (HELD)"]
    if count[2]:
        parts.append(f"read a non-finite input on {count[2]} ticks (NONFINITE_INPUT)")
    if count[32]:
        parts.append(f"computed a non-finite value inside on {count[32]} ticks (NONFINITE_INTERNAL)")
    if count[8]:
        parts.append(f"got a null pointer on {count[8]} ticks (BAD_ARGUMENT)")
    parts.append(f"clipped a torque to its limit on {count[4]} ticks (SATURATED)")
    if count[64]:
        parts.append(f"read no contact on a force output's sensor on {count[64]} ticks (NO_CONTACT: "
                     "approach, the exact law on the distance)")
    first = status.nonzero()[0][0]
    text = "; ".join(parts) + f"; first at tick {first}"
    return text, bool(np.any(status & DEGRADED))


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.3g}" for x in np.asarray(v, dtype=float)) + "]"


def report(result: SimResult, system: System) -> list[str]:
    """What ``mac simulate`` prints after a run: errors with units and three significant
    digits, the largest torque (voltage input: also the largest voltage and the peak current;
    flexible joints: the largest motor torque and the peak spring deflection), the closed chain's drift and internal wrench per arm, and
    the status bits in words (:func:`status_summary`).

    Returns
    -------
    list of str
        Lines, without trailing newlines.
    """
    r = result
    lines = [f"  {'leader: ' if r.rel is not None else ''}max position error {1e3 * r.max_position_error():.3g} mm, "
             f"max velocity error {1e3 * r.max_velocity_error():.3g} mm/s, "
             f"final position error {1e3 * r.final_position_error():.3g} mm"
             + (f" (max over {r.window[0]:g}-{r.window[1]:g} s, simulate.window)" if r.window else "")]
    if r.max_orientation_error() is not None:
        what = "yaw" if system.task.orientation == "planar" else "ZYX angle"
        lines.append(f"  max {what} error {1e3 * r.max_orientation_error():.3g} mrad, "
                     f"max {what} rate error {1e3 * r.max_orientation_rate_error():.3g} mrad/s")
    if r.rel is not None:
        o = system.controller.options
        follower = next(a.name for a in system.arms if a.name != o.leader)
        line = (f"  {follower} following {o.leader}: max relative position error "
                f"{1e3 * r.max_relative_error():.3g} mm, max relative velocity error "
                f"{1e3 * r.max_relative_velocity_error():.3g} mm/s")
        ang = r.angle_rows()
        if ang:
            line += f", max relative angle error {1e3 * np.max(np.linalg.norm(r.rel[:, ang[0]], axis=1)):.3g} mrad"
        lines.append(line + (" (no coordinator)" if o.coordinator is None else ""))
    if r.max_force_error() is not None:
        what = ("f_n, the object's push on the surface" if r.normal_force is not None
                else "the force rows: n k d, spring force in contact")
        lines.append(f"  max force error {r.max_force_error():.3g} N, final force error "
                     f"{np.abs(r.force_errors()[-1]).max():.3g} N ({what})")
        if r.phi is not None:
            lines.append(f"  the object on the surface: max |Phi| {np.abs(r.phi).max():.2g}")
        if r.wrench is not None:
            # each force output's arm: the size of its sensor's force (along the plane's normal:
            # the contact is frictionless on the law's planes)
            fn = np.array([np.linalg.norm(r.wrench[:, 6 * j:6 * j + 3], axis=1)
                           for j, sn in enumerate(system.sensors) if system.task.force_axis(sn.arm)])
            lines.append(f"  contact force {fn.min():.3g} to {fn.max():.3g} N, in contact "
                         f"{100 * np.mean(fn > 0):.3g} % of the samples")
    rev = r.revolute if r.revolute is not None else np.ones(r.tau.shape[1], bool)
    jname = lambda k: r.joint_names[k] if r.joint_names else f"joint {k + 1}"
    unit = lambda k: "N m" if rev[k] else "N"
    v, i, k = _peak(r.tau)
    if r.actuation == "torque" or r.u is None:
        lines.append(f"  max |tau| {v:.3g} {unit(k)} ({jname(k)}, t = {r.t[i]:.3g} s)")
    elif r.actuation == "voltage":
        vu, iu, ku = _peak(r.u)
        lines.append(f"  max |u| {vu:.3g} V ({jname(ku)}, t = {r.t[iu]:.3g} s), armature voltage")
        if r.current is not None:
            vi, ii, ki = r.peak_current()
            lines.append(f"  peak |i| {vi:.3g} A ({jname(ki)}, t = {r.t[ii]:.3g} s)")
        lines.append(f"  max |tau| {v:.3g} {unit(k)} ({jname(k)}, t = {r.t[i]:.3g} s), the motors' "
                     "G kt i - G^2 B qd on the links")
    else:
        vu, iu, ku = _peak(r.u)
        lines.append(f"  max |u| {vu:.3g} {unit(ku)} ({jname(ku)}, t = {r.t[iu]:.3g} s), link-side motor torque")
        if r.theta is not None:
            vd, id_, kd = r.peak_deflection()
            d = f"{1e3 * vd:.3g} {'mrad' if rev[kd] else 'mm'}"
            lines.append(f"  peak spring deflection |theta - q| {d} ({jname(kd)}, t = {r.t[id_]:.3g} s)")
        lines.append(f"  max |tau| {v:.3g} {unit(k)} ({jname(k)}, t = {r.t[i]:.3g} s), the springs' "
                     "K (theta - q) on the links")
    lines += harness_of(system).report_lines(system, r)
    text, _ = status_summary(r.status, "the sliding-mode law" if r.normal_force is not None else
                             "the exact linearizing law")
    lines.append(f"  status: {text}")
    return lines


# ----------------------------------------------------------------------------- plot

def plot(result: SimResult, path=None, title: str = "", **kw):
    """The figure of one run, one layout per law family: :func:`mac.harness.plots.plot` (see
    there; this name is kept for ``mac simulate --plot`` and ``mac report``).  An object on a
    surface: :func:`mac.harness.surface.figure` gives the fuller figure from the system."""
    from .plots import plot as _plot  # lazily: matplotlib costs ~0.3 s of import time

    return _plot(result, path, title, **kw)
