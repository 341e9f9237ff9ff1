"""The closed loop itself: the compiled C controller on a Pinocchio plant, one run.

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

The scenarios, defaults and reports around the loop are :mod:`mac.harness.simulate` (which
re-exports this module's names); the compiled loop :mod:`mac.harness.fastsim` builds on this
one.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..describe import Measurement, System
from ..laws import law_of
from ..model import force_layout, output_layout
from .plants import make_plant

__all__ = ["DIVERGED_FLOOR", "Reference", "SimResult", "leader_rows", "output_names", "reading_model",
           "reading_noise", "reading_words", "readings", "sensor_reading_noise", "sensor_readings", "sensor_sd",
           "simulate", "surface_layout", "tick_schedule", "wrap_angles"]

#: t -> (y_d, y_d', ..., y_d^(k)), each (ny,), k >= the controller's largest relative degree
Reference = Callable[[float], Sequence[np.ndarray]]


def wrap_angles(d: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Wrap the entries of `d` flagged in `mask` into [-pi, pi)."""
    d = np.array(d, dtype=float)
    d[..., mask] = (d[..., mask] + np.pi) % (2 * np.pi) - np.pi
    return d


#: m: how far beyond the move itself a position error must grow for :meth:`SimResult.diverged`
#: to call the run diverged.  A wrong model holding still keeps an offset of millimetres (001's
#: Table 1: 4.65 mm at a 30 % error without LQ), which is inaccuracy, reported as such; two
#: centimetres past the start's error plus the reference's travel is a loop that failed.
DIVERGED_FLOOR = 0.02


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
    contact_wrench : (K, 6 a) or None
        The a arms whose controller reads joint torques (``environment[].force_from:
        joint_torques``; their ``wrench`` columns are tau_s = J' F): each one's true contact wrench
        F at its tip origin, world axes, [f, m] (N, N m), environment order.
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
    contact_wrench: np.ndarray | None = None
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

    def final_relative_error(self) -> float | None:
        """Leader/follower: the Euclidean position part of e_rel at the last sample, m (None for
        the other laws): what a wrong model leaves once the start's offset has decayed."""
        return None if self.rel is None else self._max_norm(self.rel[-1:], self.rel_positions)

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

    def diverged(self, floor: float = DIVERGED_FLOOR) -> str | None:
        """Why the run diverged, in words, or None.

        A run diverged when the plant's states (q, qd) or the output error left the finite
        numbers, or when an output frame's position error grew beyond the move itself: its
        error at the start plus the farthest its reference went from where it started (and
        `floor`, m: :data:`DIVERGED_FLOOR`, so that the offset a wrong model keeps while holding
        still is not called a divergence).  A controller that did worse than not moving at all
        has failed, whatever its status bits say.
        """
        for what, x in (("the plant's states", np.c_[self.q, self.qd]), ("the output error", self.e)):
            bad = ~np.all(np.isfinite(x), axis=1)
            if bad.any():
                return f"{what} left the finite numbers at t = {self.t[int(np.argmax(bad))]:.4g} s"
        if self.yd is None:
            return None
        for rows in self.position_rows:
            e = np.linalg.norm(self.e[:, rows], axis=1)
            move = float(np.linalg.norm(self.yd[:, rows] - self.yd[0, rows], axis=1).max())
            limit = e[0] + move + floor
            if e.max() > limit:
                k = int(np.argmax(e > limit))
                return (f"the position error reached {1e3 * e[k]:.3g} mm at t = {self.t[k]:.4g} s, beyond "
                        f"the move itself ({1e3 * e[0]:.3g} mm at the start + {1e3 * move:.3g} mm of the "
                        f"reference's travel + {1e3 * floor:.3g} mm)")
        return None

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
             torque_scale: float = 1.0, measurement: "Measurement | None" = None) -> SimResult:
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
    measurement : mac.describe.Measurement or None
        What the controller reads at each tick instead of the plant's exact state
        (:func:`readings`: noise, encoder quantization, a delay of whole ticks); needs a
        `rate`.  The result records the plant's true state.
    """
    law = law_of(system)
    act = law.actuation
    closed = law.holds_object
    # an object on a surface (002, 003): y = [r_p..., f_n], meas = [f_n] read at the state under
    # the torque that acts (the last tick's: the reading just before the new torque acts)
    constrained = law.on_surface
    nc = system.object.constraint.k if constrained else 0  # the constraints: k normal forces
    # a moving surface Phi(p, t): the plant is told the time before each evaluation
    at = (lambda t_: setattr(plant, "time", float(t_))) if constrained and system.object.constraint.timed \
        else (lambda t_: None)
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
    if constrained:
        mask, positions, frows = surface_layout(system)
    if lf is not None:  # the references and errors are the leader's; e_rel the followers'
        lay = follower_layout(system, positions, frows)
        follower_positions = lay.rel_positions
        mask, positions, frows = mask[lay.la], lay.leader_positions, lay.rel_frows
        # a follower's force row: its force error against the constant target (loop 2)
        solo, rel_mask = lay.solo, np.tile(mask, len(lay.fo) // len(lay.la))
    if measurement is not None and rate is None:
        raise ValueError("simulate.measurement: expected a sampled controller (a rate): the readings are "
                         "taken once per tick")
    read = readings(measurement, plant.state_names, _revolute(system, plant.nq)) if measurement else None
    sense = (sensor_readings(measurement, moments=not constrained, torques=int(getattr(plant, "ntorque", 0)))
             if measurement else (lambda m: m))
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
        at(t)
        rows = refs(t)
        ref = np.array([np.asarray(r, dtype=float) for r in rows[:rmax + 1]]).T   # (ny, rmax + 1)
        x = plant.state(s_) if read is None else read(plant.state(s_))  # one reading per tick
        if constrained:
            if u_acting is None:
                # the first reading: the plant's force under the torque of a tick that reads
                # f_nd(0) (the arms already holding the object), the law's state kept
                st = controller.state
                u_acting = controller.step_x(t, x, ref, ref[-nc:, 0])
                controller.state = st
            u_acting = controller.step_x(t, x, ref, sense(np.atleast_1d(plant.normal_forces_state(s_, u_acting))))
            return u_acting
        if nmeas:
            return controller.step_x(t, x, ref, sense(plant.sensor(s_)))
        return controller.step_x(t, x, ref)

    keys = ("t", "q", "qd", "tau", "e", "ed", "status", "drift", "internal", "y", "yd", "x", "u")
    rows = {k: [] for k in keys}
    extra: dict[str, list] = {}

    def record(t, s_, u_):
        at(t)
        r = refs(t)
        yd, ydd = r[0], r[1]
        if constrained:
            ex = plant.extras(s_, u_)
            y, ydot = np.r_[ex["r"][nc:], ex["normal_force"]], np.r_[ex["r_dot"][nc:], np.zeros(nc)]
        else:
            y, ydot = plant.measure_state(s_)
        if lf is not None:
            la, fo, lr = lay.la, lay.fo, lay.la_rep
            d = system.controller.options.offset
            extra.setdefault("rel", []).append(wrap_angles(y[fo] - np.where(solo, 0, y[lr]) - d, rel_mask))
            extra.setdefault("rel_rate", []).append(ydot[fo] - np.where(solo, 0, ydot[lr]))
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
            f = lambda tt, s_: (at(tt), plant.derivative(s_, u))[1]
        # classical RK4 on the full state; the derivative is in the tangent space and the
        # plant's advance moves the configuration (a Lie-group step for the object's free flyer)
        adv = plant.advance
        k1 = f(t, s)
        k2 = f(t + 0.5 * dt, adv(s, 0.5 * dt * k1))
        k3 = f(t + 0.5 * dt, adv(s, 0.5 * dt * k2))
        k4 = f(t + dt, adv(s, dt * k3))
        s = adv(s, dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        if not np.all(np.isfinite(s)):
            # the plant diverged: the run ends with one row of NaN at the time it left the
            # finite numbers (SimResult.diverged says so) instead of measuring a NaN state
            for key, v in (*rows.items(), *extra.items()):
                v.append((k + 1) * dt if key == "t" else v[-1] if key == "status"
                         else np.full(np.shape(v[-1]), np.nan))
            break
    else:
        record(steps * dt, s, control(steps * dt, s) if rate is None else u)
    joints = [(a, jt) for a in system.arms for jt in a.joints]
    jnames = tuple(jt.name if len(system.arms) == 1 else f"{a.name} {jt.name}" for a, jt in joints)
    names = output_names(system)
    return SimResult(**{k: np.array(v) for k, v in rows.items()}, position_rows=positions,
                     angles=mask, names=tuple(names if lf is None else np.array(names)[lf[0]]), joint_names=jnames,
                     revolute=np.array([jt.kind == "revolute" for _, jt in joints]),
                     actuation=act, state_names=tuple(plant.state_names), force_rows=frows,
                     **({} if lf is None else {"rel_positions": follower_positions}),
                     **{k: np.array(v) for k, v in extra.items()})


def surface_layout(system: System) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An object on a surface: the outputs' angle mask, position rows (1, p) and force row of
    y = [r_p..., f_n] -- the motion coordinates (an angle where it is one of the pose's), then
    f_n (the compiled loop's too)."""
    c = system.object.constraint
    coords, nc = c.coordinates, c.k
    mask = np.array([e.strip() in ("yaw", "pitch", "roll") for e in coords] + [False] * nc)
    return mask, np.flatnonzero(~mask[:-nc])[None, :], len(coords) + np.arange(nc)


def _revolute(system: System, nq: int) -> np.ndarray:
    """(nq,) bool: the revolute joints, in the plant's order (every arm's joints in file order)."""
    out = np.array([jt.kind == "revolute" for a in system.arms for jt in a.joints], dtype=bool)
    if out.size != nq:
        raise ValueError(f"simulate.measurement: {out.size} joints described, the plant has {nq}")
    return out


def readings(measurement: "Measurement", names: Sequence[str], revolute: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """What a drive reads of the state x, tick by tick (``simulate.measurement``).

    Each call takes the tick's exact state x (the plant's order, `names`: ``q[j]``, ``qd[j]``,
    ``i[j]``, ``theta[j]``, ``theta_d[j]``) and returns the reading the controller uses: x plus
    white noise of the group's standard deviation (``measurement.noise``, from its own seeded
    generator), then every revolute joint's position and its motor's rounded to the nearest
    multiple of 2 pi / ``encoder`` (the quantizer is the reading's last stage), then delayed
    by ``delay`` calls (the first calls, with fewer readings behind them, return the first).

    Parameters
    ----------
    measurement : mac.describe.Measurement
    names : sequence of str, (nx,)
    revolute : (nq,) bool
        Which joints are revolute (prismatic positions are not quantized).
    """
    import collections

    sd, quantized, step = reading_model(measurement, names, revolute)
    rng = np.random.default_rng(measurement.seed)
    past: collections.deque = collections.deque(maxlen=measurement.delay + 1)

    def read(x: np.ndarray) -> np.ndarray:
        y = np.array(x, dtype=float)
        if sd.any():
            y = y + sd * rng.standard_normal(y.size)
        if step:
            y[quantized] = np.round(y[quantized] / step) * step
        past.append(y)
        return past[0]

    return read


def reading_model(measurement: "Measurement", names: Sequence[str],
                  revolute: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`readings`' numbers, the one place the reading model is read from the options
    (the compiled loop, :class:`mac.harness.fastsim.CompiledLoop`, takes them too): per entry
    of x (`names`) the noise's standard deviation (nx,), whether it is quantized (nx,) bool
    (the revolute joints' q and theta), and the quantizer's step 2 pi / encoder (0: none)."""
    group = [n.split("[")[0] for n in names]
    joint = np.array([int(n[n.index("[") + 1:-1]) for n in names])
    sd = np.array([float(measurement.noise.get(g, 0.0)) for g in group])
    quantized = np.array([g in ("q", "theta") for g in group]) & revolute[joint]
    step = 2 * np.pi / measurement.encoder if measurement.encoder else 0.0
    return sd, quantized, step


def reading_noise(measurement: "Measurement", sd: np.ndarray, ticks: int) -> np.ndarray | None:
    """The noise :func:`readings` adds, drawn ahead for `ticks` readings (ticks, nx): the same
    generator, seed and order of draws (one standard normal per entry of x, tick after tick),
    so the same numbers; None without noise (then :func:`readings` draws none)."""
    if not sd.any():
        return None
    rng = np.random.default_rng(measurement.seed)
    return np.ascontiguousarray(sd * rng.standard_normal((ticks, sd.size)))


def sensor_readings(measurement: "Measurement", moments: bool = True,
                    torques: int = 0) -> Callable[[np.ndarray], np.ndarray]:
    """What a drive reads of the sensor values, tick by tick (``simulate.measurement``): the
    values plus white noise, ``measurement.noise["wrench"]`` (N) on forces and ``["moment"]``
    (N m) on moments (`moments`: the values are sensors' [fx, fy, fz, mx, my, mz] each; else
    forces alone, an object's f_n), from a generator of its own (the state's noise is the
    same with or without it), delayed by ``delay`` calls as the state is (:func:`readings`).
    The last `torques` values are joint torques (``environment[].force_from: joint_torques``),
    with ``["joint_torque"]`` (N m)."""
    import collections

    noisy = any(measurement.noise.get(k, 0.0) for k in ("wrench", "moment", "joint_torque"))
    rng = np.random.default_rng(_sensor_seed(measurement))
    past: collections.deque = collections.deque(maxlen=measurement.delay + 1)

    def read(m: np.ndarray) -> np.ndarray:
        y = np.array(m, dtype=float)
        if noisy:
            y = y + sensor_sd(measurement, y.size, moments, torques) * rng.standard_normal(y.size)
        past.append(y)
        return past[0]

    return read


def _sensor_seed(measurement: "Measurement") -> list:
    """The sensor values' generator's seed (its own: the state's noise the same with or without it)."""
    return [measurement.seed, 1]


def sensor_sd(measurement: "Measurement", n: int, moments: bool = True, torques: int = 0) -> np.ndarray:
    """:func:`sensor_readings`' noise per value (n,): ``noise["wrench"]`` on forces and
    ``["moment"]`` on moments (`moments`: the values are sensors' [f, m] each; else forces alone),
    ``["joint_torque"]`` on the last `torques` values (joint torques)."""
    f, m_, t = (float(measurement.noise.get(k, 0.0)) for k in ("wrench", "moment", "joint_torque"))
    head = np.tile([f, f, f, m_, m_, m_], (n - torques) // 6) if moments else np.full(n - torques, f)
    return np.concatenate([head, np.full(torques, t)])


def sensor_reading_noise(measurement: "Measurement", n: int, moments: bool, ticks: int,
                         torques: int = 0) -> np.ndarray | None:
    """The noise :func:`sensor_readings` adds to `n` values (the last `torques` joint torques),
    drawn ahead for `ticks` readings (ticks, n): its generator and order, so the same numbers;
    None without (none drawn)."""
    sd = sensor_sd(measurement, n, moments, torques)
    if not sd.any():
        return None
    rng = np.random.default_rng(_sensor_seed(measurement))
    return np.ascontiguousarray(sd * rng.standard_normal((ticks, n)))


def reading_words(measurement: "Measurement | None") -> str:
    """``, readings with noise q 1e-05 rad, qd 0.001 rad/s, encoders of 524288 counts/rev, 1 tick
    late`` for the run's header ('' without ``simulate.measurement``)."""
    if measurement is None:
        return ""
    units = {"q": "rad", "qd": "rad/s", "i": "A", "theta": "rad", "theta_d": "rad/s", "wrench": "N", "moment": "N m"}
    parts = []
    if measurement.noise:
        parts.append("noise " + ", ".join(f"{n} {v:g} {units[n]}" for n, v in measurement.noise.items()))
    if measurement.encoder:
        parts.append(f"encoders of {measurement.encoder} counts/rev")
    if measurement.delay:
        parts.append(f"{measurement.delay} tick{'s' if measurement.delay > 1 else ''} late")
    return ", readings with " + ", ".join(parts)


@dataclass(frozen=True)
class FollowerLayout:
    """Leader/follower: where e_rel = y_follower - y_leader - d (001, eq. 28) of every follower
    comes from in the plant's stacked y, and what indexes it.

    Attributes
    ----------
    la : (k,) int
        The leader's rows (its error e, the references).
    fo : (nf k,) int
        The followers' rows, each follower's k in file order: e_rel's columns.
    la_rep : (nf k,) int
        The leader's row each column of e_rel is relative to (la tiled).
    rel_positions : (nf, 3|2) int
        The position columns of e_rel, one row per follower.
    solo : (nf k,) bool
        The followers' force outputs: their error is against the constant target (loop 2).
    rel_frows : (nf_force,) int or None
        Those columns' indices in e_rel (``SimResult.force_rows``).
    leader_positions : (1, 3|2) int
        The leader's position rows, as every law's ``position_rows``.
    """
    la: np.ndarray
    fo: np.ndarray
    la_rep: np.ndarray
    rel_positions: np.ndarray
    solo: np.ndarray
    rel_frows: np.ndarray | None
    leader_positions: np.ndarray


def follower_layout(system: System, positions, frows) -> FollowerLayout | None:
    """:class:`FollowerLayout` of `system` from :func:`output_layout`'s `positions` (per arm,
    rows of the stacked y) and :func:`force_layout`'s `frows`; None for the other laws."""
    lf = leader_rows(system)
    if lf is None:
        return None
    la, fo = (np.asarray(x) for x in lf)
    k = len(la)
    nf = len(fo) // k
    rel_positions = np.array([np.asarray(positions[int(fo[j * k]) // k]) % k + j * k for j in range(nf)])
    solo = np.zeros(len(fo), bool) if frows is None else np.isin(fo, frows)
    return FollowerLayout(la, fo, np.tile(la, nf), rel_positions, solo,
                          None if frows is None else np.flatnonzero(solo),
                          np.asarray(positions[int(la[0]) // k])[None, :])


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


def output_names(system: System) -> list[str]:
    """Names of the outputs y in order (:meth:`mac.laws.protocol.Law.output_names`): x, y, z,
    yaw, pitch, roll (``zyx``), x, y, z (``none``), x, y, yaw (``planar``), prefixed by the arm
    name with several arms in task space and by ``object`` for a closed chain."""
    return law_of(system).output_names(system)
