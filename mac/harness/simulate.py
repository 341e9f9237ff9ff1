"""Closed-loop simulation: the scenarios of the ``simulate:`` block (their start and
reference), the default run, and what ``mac simulate`` reports.  The loop itself -- the
compiled C controller on a Pinocchio plant, RK4 with a zero-order hold or the controller at
every stage -- is :mod:`mac.harness.loop`, re-exported here."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..describe import Simulation, System
from ..laws import actuation, law_of
from .lawharness import harness_of
from ..model import build_model, closure, euler_zyx, moment_layout, output_layout
from .loop import Reference, SimResult, _peak, leader_rows, output_names, simulate, tick_schedule, wrap_angles
from .plants import (ClosedChainPlant, FlexibleClosedChainPlant, FlexiblePlant, MotorPlant, Plant,
                     make_plant, nominal_params)
from .plots import plot as _plot

__all__ = ["RK4_SPRING_LIMIT", "PlannedEndError", "check_planned_end", "planned_reference", "reference_summary", "scenario_reference", "check_contact_stiffness", "tick_schedule", "ClosedChainPlant", "DefaultChoice", "FlexibleClosedChainPlant", "FlexiblePlant", "leader_rows",
           "MotorPlant", "Plant", "SimResult", "choose_default", "conditioning",
           "default_simulation", "make_plant", "nominal_params", "output_names", "plot", "report", "simulate",
           "status_summary", "with_stiffness", "wrap_angles"]


def scenario_reference(system: System, q0: np.ndarray, order: int = 2) -> Reference:
    """The reference of the ``simulate:`` block: y(q0) + offset, then the rest-to-rest move;
    the quintic of :class:`mac.design.QuinticMove` for relative degree `order` <= 2 (001 eq.
    36-38), :class:`mac.design.RestToRest` of that order above (y_d^(order) continuous).
    With ``simulate.plan``: :func:`planned_reference`; with ``simulate.reference``: the file's
    (:class:`mac.planning.TabulatedReference`)."""
    # mac.design loads python-control and matplotlib (~0.6 s): only when a run's reference is built
    from ..design import QuinticMove, RestToRest

    sim = system.simulation
    law = law_of(system)
    k = law.internal_outputs(system)
    if sim is not None and sim.reference is not None:
        from ..planning import TabulatedReference  # (as mac.design: loaded when a run's reference is built)

        times, data = sim.reference
        if k:  # commanded internal wrenches held at their command, at rest
            held = np.zeros((data.shape[0], data.shape[1], k))
            held[:, 0, :] = law.internal_command(system)
            data = np.concatenate([data, held], axis=2)
        return TabulatedReference(times, data, order=order)
    y0 = harness_of(law).start_output(system, np.asarray(q0, dtype=float))
    lf = law.reference_rows(system)
    if lf is not None:  # the leader's outputs drive the references
        y0 = y0[lf[0]]
    if sim is not None and sim.offset is not None:
        y0 = y0 + sim.offset
    move = sim.move if sim is not None and sim.move is not None else np.zeros_like(y0)
    if sim is not None and sim.plan is not None:
        return planned_reference(system, y0, move, order)
    if k:  # commanded internal wrenches (a flexible chain's): held at their command
        y0, move = np.r_[y0, law.internal_command(system)], np.r_[move, np.zeros(k)]
    t0, tf = sim.move_time if sim is not None else (0.0, 1.0)
    if order <= 2:
        return QuinticMove(y0, y0 + move, t0, tf)
    return RestToRest(y0, y0 + move, t0, tf, order=order)


def planned_reference(system: System, y0: np.ndarray, move: np.ndarray, order: int = 2):
    """The move of ``simulate.plan`` (:class:`mac.planning.PlannedMove`): from `y0` (the
    reference's start, offset included) through the via points to y0 + `move`, the orientation
    along the shortest rotation when asked (001, eq. 38), lasting move_time or, with limits, the
    smallest duration meeting them (:func:`mac.planning.minimum_duration`)."""
    from ..planning import PlannedMove, angle_groups, minimum_duration  # (as mac.design above)

    sim, law = system.simulation, law_of(system)
    plan = sim.plan
    angles = output_layout(system)[0]
    lf = law.reference_rows(system)
    angles = angles[lf[0]] if lf is not None else angles[:y0.size]
    rot, yaws = angle_groups(angles, system.task.orientation)
    pts = np.vstack([y0, y0 + plan.via, y0 + move]) if plan.via.size else np.vstack([y0, y0 + move])
    k = law.internal_outputs(system)
    if k:  # commanded internal wrenches (a flexible chain's): held at their command
        pts = np.hstack([pts, np.tile(law.internal_command(system), (pts.shape[0], 1))])
    shortest = plan.orientation == "shortest"
    t0, tf = sim.move_time
    T = tf - t0
    if plan.limits is not None:
        t0 = plan.start
        lim = {n: (np.r_[v, np.full(k, np.inf)] if k else v) for n, v in plan.limits.items()}
        T = minimum_duration(PlannedMove(pts, t0, 1.0, order, rot, yaws, shortest, plan.fractions), **lim)
        if not T > 0:  # nothing moves: any duration is the same hold
            T = 1.0
    return PlannedMove(pts, t0, T, order, rot, yaws, shortest, plan.fractions)


class PlannedEndError(ValueError):
    """A run shorter than the move ``simulate.plan.limits`` plans (:func:`check_planned_end`):
    bad input at `key` (``simulate.duration``), `why` the one-line reason."""

    def __init__(self, key: str, why: str):
        super().__init__(f"{key}: {why}")
        self.key, self.why = key, why


def check_planned_end(system: System, reference, fail: Callable[[str, str], Exception] = PlannedEndError) -> None:
    """Refuse (``fail("simulate.duration", why)``) a run that ends before the move of
    ``simulate.plan.limits`` does.  Its end is computed (``plan.start`` + the smallest duration
    within the limits, :func:`planned_reference`), not written in the file, so a shorter run
    would cut the move the limits were chosen for without a word; ``simulate.move_time`` past
    the duration stays the file's own choice (mac never refused it: a run may stop mid-move).
    A plan that moves nothing (its points all equal) holds for any duration.

    Parameters
    ----------
    system : System
    reference : Reference
        The run's reference (:func:`scenario_reference`); only a
        :class:`mac.planning.PlannedMove` is checked.
    fail : callable (key, why) -> Exception
    """
    sim = system.simulation
    if sim is None or sim.plan is None or sim.plan.limits is None or not hasattr(reference, "t1"):
        return
    if not np.ptp(np.asarray(reference.points, dtype=float), axis=0).max() > 0:
        return
    # (a few ulps over: the end's own round-off, 1e-9 s)
    if reference.t1 - sim.duration > 1e-9 * max(1.0, sim.duration):
        # shown rounded up to 1 us (its round-off first dropped), so that the duration it names passes
        end = f"{math.ceil(round(reference.t1 * 1e6, 3)) / 1e6:.6f}".rstrip("0").rstrip(".")
        raise fail("simulate.duration", f"expected a run that lasts the planned move, at least {end} s (it "
                   f"starts at simulate.plan.start = {reference.t0:g} s and lasts {reference.T:.6g} s, the "
                   f"smallest duration within simulate.plan.limits); got {sim.duration:.10g} s")


def reference_summary(system: System, q0: np.ndarray, order: int = 2) -> str | None:
    """One line on a planned or tabulated reference for ``mac simulate`` (None for the plain
    move): the move's times (with limits: the duration they give), via points and orientation
    path; the file, its rows and columns."""
    sim = system.simulation
    if sim is None or (sim.plan is None and sim.reference is None):
        return None
    if sim.reference is not None:
        t, d = sim.reference
        given = ("positions; mac's spline differentiated", "positions and rates", "positions, rates and accelerations")
        return (f"  reference: {sim.reference_file}, {len(t)} rows over {t[0]:g}-{t[-1]:g} s "
                f"({given[d.shape[1] - 1]})")
    ref = scenario_reference(system, q0, order)
    plan = sim.plan
    how = (f"the smallest duration within simulate.plan.limits ({', '.join(plan.limits)}): {ref.T:.4g} s"
           if plan.limits is not None else "simulate.move_time")
    path = "the shortest rotation (001, eq. 38)" if plan.orientation == "shortest" else "each angle on its own"
    return (f"  reference: planned move {ref.t0:g}-{ref.t1:.4g} s ({how}), {len(plan.via)} via point"
            f"{'' if len(plan.via) == 1 else 's'}, orientation along {path}")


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
    sim = system.simulation
    if sim is None:
        sim = default_simulation(system, build_model(system))
        system = dataclasses.replace(system, simulation=sim)
    law = law_of(system)
    law.check_simulation(system, sim, lambda key, why: ValueError(f"{key}: {why}"))
    q0, qd0 = harness_of(law).start_joints(system, sim), sim.qd0
    p = perturbation if perturbation is not None else sim.perturbation
    order = max(getattr(controller, "relative_degree", None) or (2,))
    run = simulate
    if fast:
        # the compiled loop's module loads mac.emit and mac.design (python-control, matplotlib)
        from .fastsim import simulate_fast as run
    extra = {} if sim.torque_scale == 1.0 else {"torque_scale": sim.torque_scale}
    params = with_stiffness(system, params, sim.plant_stiffness)
    if params is not None:
        extra["params"] = params
    if sim.measurement is not None and not fast:  # (the compiled loop hands it to this loop)
        extra["measurement"] = sim.measurement
    ref = scenario_reference(system, q0, order)
    check_planned_end(system, ref)
    r = run(controller, system, ref, q0, qd0,
            duration=sim.duration, dt=sim.dt, rate=sim.rate, perturbation=p, x0=x0, **extra)
    r.window = sim.window
    return r


def with_stiffness(system: System, params, error: float):
    """`params` (:func:`simulate`'s, or None) with every elastic joint's spring times 1 + `error`
    (``simulate.plant.joint_stiffness``): of the stiffness `params` gives, else of the arm's
    ``joint_stiffness``; `params` itself when `error` is 0."""
    if not error:
        return params
    out = {k: dict(v) for k, v in (params or {}).items()}
    for a in system.arms:
        base = out.setdefault(a.name, {})
        k = base.get("joint_stiffness", np.broadcast_to(np.asarray(a.joint_stiffness, dtype=float), (a.nq,)))
        base["joint_stiffness"] = np.asarray(k, dtype=float) * (1 + error)
    return out


#: RK4's stability limit on the imaginary axis, omega dt < 2.83: a contact spring k on a mass m
#: integrated with step dt diverges once k dt^2 / m > 8.
RK4_SPRING_LIMIT = 8.0


def check_contact_stiffness(system: System, sim: "Simulation", fail: Callable[[str, str], Exception]) -> None:
    """Refuse (``fail(key, why)`` at ``environment[i].stiffness``) a contact the plant's RK4
    step cannot integrate: k dt^2 / m above :data:`RK4_SPRING_LIMIT` with m the whole arm's
    mass (the most the contact can move; the tip's effective mass is less, so this is the
    mildest test).  ``mac simulate`` and ``mac report`` refuse it alike."""
    masses = {a.name: sum(float(j.mass) for j in a.joints) for a in system.arms}
    for i, e in enumerate(system.environment):
        m = masses.get(e.arm, 0.0)
        if m > 0 and e.stiffness * sim.dt ** 2 / m > RK4_SPRING_LIMIT:
            raise fail(f"environment[{i}].stiffness", "expected a contact the simulation's "
                       f"RK4 step can integrate, k <= {RK4_SPRING_LIMIT:g} m / dt^2 = "
                       f"{RK4_SPRING_LIMIT * m / sim.dt ** 2:.3g} N/m (m = {m:.3g} kg, the mass of "
                       f"arm '{e.arm}'; dt = simulate.dt = {sim.dt:g} s); got {e.stiffness:g} N/m "
                       "(or a smaller simulate.dt)")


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
    law = law_of(system)
    why = law.default_run_refusal(system)
    if why is not None:
        raise NoDefaultError(why)
    move = _default_move(system)
    nq = system.nq
    closed = law.holds_object
    tried = 0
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
        follower = ", ".join(a.name for a in system.arms if a.name != o.leader)
        line = (f"  {follower} following {o.leader}: max relative position error "
                f"{1e3 * r.max_relative_error():.3g} mm, max relative velocity error "
                f"{1e3 * r.max_relative_velocity_error():.3g} mm/s")
        ang = r.angle_rows()
        if ang:
            k = r.e.shape[1]  # every follower's angle columns of e_rel, k apart
            worst = max(np.max(np.linalg.norm(r.rel[:, ang[0] + j], axis=1)) for j in range(0, r.rel.shape[1], k))
            line += f", max relative angle error {1e3 * worst:.3g} mrad"
        lines.append(line + (" (no coordinator)" if o.coordinator is None else ""))
    if r.max_force_error() is not None:
        what = ("f_n, the object's push on the surface" if r.normal_force is not None
                else "the force rows: n k d, spring force in contact" + (
                    "; k d, the normal force, on a curved surface"
                    if any(c.expression is not None for c in system.environment) else ""))
        if system.task.weights:  # 000 eq. 21's mixed rows: neither N nor m
            what += "; a row of task.weights is W_p p + W_F F, in its own unit, not N"
        lines.append(f"  max force error {r.max_force_error():.3g} N, final force error "
                     f"{np.abs(r.force_errors()[-1]).max():.3g} N ({what})")
        if r.phi is not None:
            lines.append(f"  the object on the surface: max |Phi| {np.abs(r.phi).max():.2g}")
        if r.wrench is not None:
            # each force output's arm: the size of its sensor's force (along the plane's normal:
            # the contact is frictionless on the law's planes)
            fn = [np.linalg.norm(r.wrench[:, 6 * j:6 * j + 3], axis=1)
                  for j, sn in enumerate(system.sensors) if system.task.force_axis(sn.arm)]
            # (an arm read through its joint torques: its true contact force, contact_wrench)
            jt = [c.arm for c in system.environment if c.joint_torques]
            fn = np.array(fn + [np.linalg.norm(r.contact_wrench[:, 6 * j:6 * j + 3], axis=1)
                                for j, arm in enumerate(jt) if system.task.force_axis(arm)])
            lines.append(f"  contact force {fn.min():.3g} to {fn.max():.3g} N, in contact "
                         f"{100 * np.mean(fn > 0):.3g} % of the samples")
    mrows = moment_layout(system)
    if mrows.size and r.rel is None:
        lines.append(f"  max moment error {np.abs(r.e[:, mrows]).max():.3g} N m, final moment error "
                     f"{np.abs(r.e[-1, mrows]).max():.3g} N m (the face's moment rows e . m)")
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
    lh = harness_of(system)
    lines += lh.report_lines(system, r)
    text, _ = status_summary(r.status, lh.law.status_words)
    lines.append(f"  status: {text}")
    return lines


# ----------------------------------------------------------------------------- plot

def plot(result: SimResult, path=None, title: str = "", **kw):
    """The figure of one run, one layout per law family: :func:`mac.harness.plots.plot` (see
    there; this name is kept for ``mac simulate --plot`` and ``mac report``).  An object on a
    surface: :func:`mac.laws.variable_structure.harness.figure` gives the fuller figure from the system."""
    return _plot(result, path, title, **kw)
