"""002 Theorem 1's reaching time (eq. 26-28), evaluated at compile time from the file's gains.

With V = 1/2 s' H s (eq. 29) and k'_r I <= H <= k''_r I (eq. 19), the law gives (eq. 32)
V' <= -lambda_min(R) |s|^2 - epsilon |s| <= -c3 V - c4 sqrt(V), so that

    sqrt(V(t)) <= (sqrt(V0) + c4 / c3) exp(-c3 t / 2) - c4 / c3                (eq. 33)
    t_r <= t_max = 2 / c3 ln(1 + c3 / c4 sqrt(V0))                              (eq. 26)
    c3 = 2 lambda_min(R) / k''_r,  c4 = epsilon sqrt(2 / k''_r),  V0 = 1/2 s0' H0 s0   (eq. 27)

mac's reaching law is ``R s + (epsilon + bounds) sat(s / boundary)`` per channel: the
channel's switching gain is epsilon + delta_T, so epsilon is the margin above the modelling
error's bound delta_T (eq. 25) and eq. 32 holds wherever the errors stay within ``bounds``.
With per-channel gains mac uses lambda_min(R) = min R_i and epsilon = min epsilon_i
(sum eps_i |s_i| >= eps_min |s|_1 >= eps_min |s|).  Where 002 is silent:

- k'_r, k''_r are the least and largest eigenvalue of H = J_r^-T D J_r^-1 (eq. 18) at
  ``simulate.object_pose``: the start's, not the workspace's extremes of eq. 19-20.
- The envelope (eq. 28) is read as |s| <= sqrt(2 / k'_r) sqrt(V)_bound, which is what eq. 30
  (1/2 k'_r |s|^2 <= V) and eq. 33 give; the scan prints k''_r and the root over the bracket.
- With the boundary layer sat(s / Delta) in place of sgn (002 sec. 4) the argument holds while
  the channels are outside the layer: t_max bounds the time to reach it, not s = 0.
- s0 is the law's s at the start: the arms at ``simulate.qd0``, the reference at t = 0, the
  force reading its reference (the first tick's s_f = 0) and the integral 0.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ReachingBound", "reaching_bound", "reaching_lines", "start_bound", "start_error"]


@dataclass(frozen=True)
class ReachingBound:
    """The numbers of 002 eq. 26-28.

    Attributes
    ----------
    t_max : float            the reaching-time bound (s); inf where epsilon = 0 (no finite time)
    c3 : float               2 lambda_min(R) / k''_r (1/s)
    c4 : float               epsilon sqrt(2 / k''_r) (sqrt(V) / s)
    V0 : float               1/2 s0' H0 s0
    k_lo, k_hi : float       k'_r, k''_r: H's least and largest eigenvalue
    s0 : ndarray (k,)        the start's switching functions, paper order (s_f, s_p...)
    boundary : ndarray (k,) or None   the boundary layer's Delta per channel, the same order
    error : ndarray (k,) or None      the plant object's modelling error at the start, per
        channel (N, N m; :func:`start_error`), None without ``simulate.plant.object``
    bounds : ndarray (k,) or None     ``controller.sliding.bounds``, delta_T of eq. 25
    names : tuple of str              the channels' names, paper order (f_n, then r_p)
    """
    t_max: float
    c3: float
    c4: float
    V0: float
    k_lo: float
    k_hi: float
    s0: np.ndarray
    boundary: np.ndarray | None = None
    error: np.ndarray | None = None
    bounds: np.ndarray | None = None
    names: tuple = ()

    def uncovered(self) -> np.ndarray:
        """The channels (paper order) whose start error exceeds its bound delta_T (eq. 32
        needs |Delta T_i| <= delta_T_i); empty without a plant object."""
        if self.error is None or self.bounds is None:
            return np.zeros(0, dtype=int)
        return np.flatnonzero(np.abs(self.error) > self.bounds)

    def envelope(self, t) -> np.ndarray:
        """The bound on |s(t)| (2-norm) of eq. 28 (eq. 30 and 33), 0 from t_max on."""
        t = np.asarray(t, dtype=float)
        root = math.sqrt(self.V0)
        if self.c3 > 0:
            a = self.c4 / self.c3
            v = (root + a) * np.exp(-0.5 * self.c3 * t) - a
        else:  # R = 0: sqrt(V)' <= -c4 / 2
            v = root - 0.5 * self.c4 * t
        return np.where(t >= self.t_max, 0.0, math.sqrt(2.0 / self.k_lo) * np.maximum(v, 0.0))


def reaching_bound(R, epsilon, H, s0, boundary=None) -> ReachingBound:
    """002 eq. 26-27 from the reaching law's gains and the start.

    Parameters
    ----------
    R, epsilon : (k,) or float
        The reaching law's gains (R in N s/m, N m s/rad; epsilon in N, N m), per channel.
    H : (k, k)
        The chain's inertia in r (eq. 18) at the start, symmetric positive definite.
    s0 : (k,)
        The switching functions at the start, in H's order.
    boundary : (k,), optional
        The boundary layer's Delta per channel (kept for the report).
    """
    H = np.asarray(H, dtype=float)
    s0 = np.asarray(s0, dtype=float)
    lam = np.linalg.eigvalsh(0.5 * (H + H.T))
    k_lo, k_hi = float(lam[0]), float(lam[-1])
    r_min = float(np.min(R))
    e_min = float(np.min(epsilon))
    c3 = 2.0 * r_min / k_hi
    c4 = e_min * math.sqrt(2.0 / k_hi)
    V0 = 0.5 * float(s0 @ H @ s0)
    root = math.sqrt(V0)
    if root == 0.0:
        t_max = 0.0
    elif c4 <= 0.0:
        t_max = math.inf  # exponential decay only (or none): no finite reaching time
    elif c3 > 0.0:
        t_max = 2.0 / c3 * math.log1p(c3 / c4 * root)
    else:
        t_max = 2.0 * root / c4  # the limit c3 -> 0
    return ReachingBound(t_max=t_max, c3=c3, c4=c4, V0=V0, k_lo=k_lo, k_hi=k_hi, s0=s0,
                         boundary=None if boundary is None else np.asarray(boundary, dtype=float))


def start_bound(system, model, law, cm=None, start=None) -> "ReachingBound | None":
    """:func:`reaching_bound` of a built ``variable_structure`` law (its ``s`` diagnostic) at
    ``simulate.object_pose``, the arms at rest and the reference at t = 0; None without a
    start pose (`cm`: the law's :class:`mac.model.ConstrainedModel`, derived if None; `start`:
    :func:`start_inputs`, solved if None)."""
    import casadi as ca

    from ...model import constrained_model
    from ..constrained import paper_order, start_inertia

    sim = system.simulation
    if sim is None or sim.object_pose is None:
        return None
    H = start_inertia(system, model, constrained_model(system, model) if cm is None else cm)
    x0, ref, meas, state, q0, rows = start_inputs(system, model) if start is None else start
    F = ca.Function("s0", law.inputs(), [law.diagnostics["s"], law.diagnostics["delta_T"]])
    s0, bounds0 = (np.array(v).ravel() for v in F(x0, ref, meas, state, *law.start_time()))
    g = system.controller.options.sliding
    nc = system.object.constraint.k
    b = reaching_bound(paper_order(g["R"], nc), paper_order(g["epsilon"], nc), H, s0, paper_order(g["boundary"], nc))
    error = start_error(system, model, cm, q0, rows)
    return dataclasses.replace(b, error=error, bounds=bounds0, names=channel_names(system))


def channel_names(system) -> tuple[str, ...]:
    """The channels in the paper's order: f_n (f_n1 ... f_nk with k constraints), then r_p."""
    c = system.object.constraint
    forces = ("f_n",) if c.k == 1 else tuple(f"f_n{i + 1}" for i in range(c.k))
    return (*forces, *c.coordinates)


def start_inputs(system, model):
    """The law's inputs at the start: (x0, ref0, meas0, state0, q0, reference rows at t = 0):
    ``simulate.object_pose`` closed, the arms at rest, the reference at t = 0, the force
    reading its reference and the integral 0."""
    from ...model import closure

    sim = system.simulation
    q0 = closure(system, sim.object_pose, sim.q0, model=model)
    rows = start_reference(system)
    ref = np.array([np.asarray(r, float) for r in rows[:3]]).T.ravel()
    nc = system.object.constraint.k
    f_nd = np.asarray(rows[0], float)[-nc:]
    return np.r_[q0, np.zeros_like(q0)], ref, f_nd, np.zeros(nc), q0, rows


def start_reference(system) -> list[np.ndarray]:
    """The reference at t = 0 (y, y', y''), each (k,) in the run's order [r_p, f_n], as
    ``simulate`` builds it (mac.harness.simulate.scenario_reference), here below the harness:
    every move of ``simulate`` (the quintic, a planned move) starts at rest at the start pose
    plus ``offset`` (move_time and plan start at t >= 0); a reference file gives its first
    row (its rates where the file has them, else at rest)."""
    from ...model import surface_coordinates

    sim = system.simulation
    if sim.reference is not None:
        times, data = sim.reference
        return [data[0, j] if j < data.shape[1] else np.zeros(data.shape[2]) for j in range(3)]
    nc = system.object.constraint.k
    y0 = np.r_[surface_coordinates(system, sim.object_pose)[nc:], np.zeros(nc)]  # f_n: its offset is the force's start
    if sim.offset is not None:
        y0 = y0 + sim.offset
    return [y0, np.zeros_like(y0), np.zeros_like(y0)]


def start_error(system, model, cm, q0, rows) -> "np.ndarray | None":
    """The modelling error of eq. 32 at the start that ``simulate.plant.object`` makes, in r
    (paper order, N and N m): Delta T_r = J_r^-T (Delta D nu_eq' + Delta G), the chain at
    rest (C(0) = 0, J_r' = 0) so nu_eq' = J_r^-1 [-K1 e_f; r_pd'' - Lambda e_p'] with e_f = 0 and
    e_p' = -r_pd'.  Only the object's error: the links' ``simulate.perturbation`` is not
    counted.  None without a plant object."""
    import casadi as ca

    from ...model import build_model, chain_gravity, constrained_model
    from ..constrained import paper_order

    sim = system.simulation
    if sim is None or sim.plant_object is None:
        return None
    mass, inertia = sim.plant_object
    obj = dataclasses.replace(system.object, **({} if mass is None else {"mass": float(mass)}),
                              **({} if inertia is None else {"inertia": np.asarray(inertia, dtype=float)}))
    true = build_model(dataclasses.replace(system, object=obj)).closed_chain
    cc = model.closed_chain
    cm = constrained_model(system, model) if cm is None else cm
    f = ca.Function("dT", [cc.theta], [cc.D, chain_gravity(cc), cm.J_r])
    ft = ca.Function("dTt", [true.theta], [true.D, chain_gravity(true)])
    D, G, J = (np.array(v) for v in f(q0))
    Dt, Gt = (np.array(v) for v in ft(q0))
    nc = system.object.constraint.k
    lam = paper_order(system.controller.options.sliding["lambda"], nc)
    y, yd, ydd = (np.asarray(r, float) for r in rows[:3])
    rdd_eq = np.r_[np.zeros(nc), ydd[:-nc] + lam[nc:] * yd[:-nc]]
    if cm.t is not None:  # a moving surface: its own acceleration r_t' at rest, t = 0, taken out
        rtd = ca.Function("rtd", [cc.theta, cc.theta_d, cm.t], [cm.r_t_dot])(q0, np.zeros_like(q0), 0.0)
        rdd_eq = rdd_eq - np.asarray(rtd, float).ravel()
    nud_eq = np.linalg.solve(J, rdd_eq)
    dT = np.linalg.solve(J.T, (Dt - D) @ nud_eq + (Gt - G).ravel())
    # round-off: each of G, Gt, D nu_eq' is a sum of terms rounded to eps relative (a ~10-term
    # sum: < 8 eps of its scale), through J_r^-T (2-norm condition kappa): errors below this are 0
    scale = (np.abs(G) + np.abs(Gt)).max() + (np.abs(D) + np.abs(Dt)).max() * np.abs(nud_eq).max()
    tol = 8 * np.finfo(float).eps * np.linalg.cond(J) * scale
    return np.where(np.abs(dT) > tol, dT, 0.0)


def reaching_lines(bound: ReachingBound) -> list[str]:
    """The report's line of :class:`ReachingBound` (``mac simulate``, the compile's warning)."""
    head = "  reaching (002 eq. 26-28): "
    size = f"|s0| {np.linalg.norm(bound.s0):.3g}, V0 {bound.V0:.3g}"
    if bound.boundary is not None and np.all(np.abs(bound.s0) <= bound.boundary):
        return [head + f"s starts inside its boundary layer ({size})"] + error_lines(bound)
    if math.isinf(bound.t_max):
        return [head + f"no finite-time bound (epsilon 0 in a channel; {size})"] + error_lines(bound)
    lines = [head + f"s reaches its boundary layer by t_max = {bound.t_max:.3g} s where the modelling errors "
            f"stay within controller.sliding.bounds ({size}, c3 {bound.c3:.3g} 1/s, c4 {bound.c4:.3g}; "
            f"H's eigenvalues at the start {bound.k_lo:.3g}-{bound.k_hi:.3g})"]
    return lines + error_lines(bound)


def error_lines(bound: ReachingBound) -> list[str]:
    """The report's line on eq. 32's premise |Delta T| <= delta_T at the start (a plant object)."""
    if bound.error is None:
        return []
    bad = bound.uncovered()
    names = bound.names or tuple(str(i) for i in range(len(bound.error)))
    err = ", ".join(f"{n} {v:.3g}" for n, v in zip(names, bound.error))
    if not len(bad):
        return [f"  the plant object's modelling error at the start ({err}) is within controller.sliding.bounds"]
    return [f"  the plant object's modelling error at the start ({err}) exceeds controller.sliding.bounds "
            f"(delta_T of 002 eq. 25) at {', '.join(names[i] for i in bad)}: eq. 32 does not hold there, "
            "the reaching time is not guaranteed"]
