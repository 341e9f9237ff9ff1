"""``formulation: variable_structure``: m arms holding one object that slides on a rigid
surface, its motion on the surface and the normal force by variable-structure control
(002, Theorem 1-2, eq. 22-37).

In the generalized coordinates r = [r_f; r_p] = [Phi; motion coordinates] (002 eq. 12) the
switching functions are ``s_f = K1 int(f_n - f_nd)`` and ``s_p = e_p' + Lambda e_p`` (eq. 22),
and the control in the object twist nu (Theorem 2, eq. 34-35) is

    T = D nu_eq' + C(nu) nu_eq + G + J_phi' f_n - J_r' (R s + (epsilon + delta_T) sat(s / Delta))
    nu_eq = J_r^-1 r_eq',  nu_eq' = J_r^-1 (r_eq'' - J_r' nu_eq)
    r_eq' = [-K1 int(e_f); r_pd' - Lambda e_p],  r_eq'' = [-K1 e_f; r_pd'' - Lambda e_p']

with D, C, G the closed chain's model (the object the controller's estimate), f_n the measured
normal force, sat() in place of sgn() (002 sec. 4), delta_T the modelling-error bounds (eq. 25,
constants per channel), and the torques by the minimum weighted-energy distribution (eq. 37).
C(nu) x = 1/2 (dE/dtheta') J_theta x (:func:`mac.model.chain_coriolis`), the factorization with C(nu) nu = E - G (E - G is
quadratic in the rates); 002's Christoffel C differs from it by terms that vanish on the
sliding surface.  The force integral is the controller's persistent state, summed over
``controller.period`` per tick (rectangle rule, this tick's error included).
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ...describe import System
from ...model import Model, chain_coriolis, chain_gravity, chain_inertia_times, solve
from ..base import DirectLaw
from ..constrained import (check_tick, numeric_chain, conditioning, generalized_torque, output_doc, output_z, paper_order, sat,
                          start_inertia, surface_errors)

__all__ = ["build"]


@numeric_chain
def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> DirectLaw:
    """The law of 002 Theorem 2 in the measured joint state (see the module)."""
    opts = system.controller.options
    sliding = dict(opts.sliding)
    exprs = sliding.pop("bounds_state", None)  # delta_T(state) per output (keys.state_bounds), or None
    nc = system.object.constraint.k  # the constraints: r = [Phi_1..Phi_nc; r_p] (002 eq. 10-12)
    g = {key: paper_order(v, nc) for key, v in sliding.items()}
    surf = surface_errors(system, model)
    cc, cm, k = model.closed_chain, surf.cm, surf.k
    H = start_inertia(system, model, cm)
    lam_p, K1 = ca.DM(g["lambda"][nc:]), ca.DM(g["lambda"][:nc])
    integ = ca.SX.sym("int_ef", nc)
    sigma = integ + opts.period * surf.e_f                       # int(f_n - f_nd) dt, per constraint
    s = ca.vertcat(K1 * sigma, surf.ed_p + lam_p * surf.e_p)     # (002, eq. 22)
    rd_eq = ca.vertcat(-K1 * sigma, surf.rd_pd - lam_p * surf.e_p)  # (eq. 25)
    rdd_eq = ca.vertcat(-K1 * surf.e_f, surf.rdd_pd - lam_p * surf.ed_p)
    # (two solves with J_r, mac.model.solve: symbolic, or the one recorded inverse of J_r within
    # numeric_solves)
    if cm.t is None:
        nu_eq = solve(cm.J_r, rd_eq)                          # (eq. 35)
        nud_eq = solve(cm.J_r, rdd_eq - cm.J_r_dot_times(nu_eq))
    else:
        # a moving surface Phi(p, t): r' = J_r nu + r_t, r'' = J_r nu' + J_r' nu + r_t' (eq. 35
        # with the surface's own motion taken out)
        nu_eq = solve(cm.J_r, rd_eq - cm.r_t)
        nud_eq = solve(cm.J_r, rdd_eq - cm.J_r_dot_times(nu_eq) - cm.r_t_dot)
    if exprs is None:
        delta_T = ca.SX(ca.DM(g["bounds"]))
        gain = ca.DM(g["epsilon"] + g["bounds"])
    else:
        delta_T = state_bound(system, cc, (*exprs[-nc:], *exprs[:-nc]), g["bounds"], rd_eq, rdd_eq)
        gain = ca.DM(g["epsilon"]) + delta_T
    reach = ca.DM(g["R"]) * s + gain * sat(s / ca.DM(g["boundary"]))
    T = (chain_inertia_times(cc, nud_eq) + chain_coriolis(cc, nu_eq) + chain_gravity(cc)
         + ca.mtimes(cm.J_phi.T, surf.f_n) - ca.mtimes(cm.J_r.T, reach))  # (eq. 34)
    tau = generalized_torque(system, model, surf, T)             # (eq. 37)
    law = DirectLaw(
        x=surf.x, ref=surf.ref, meas=surf.meas, state=integ, u=tau, state_next=sigma,
        z=output_z(surf), relative_degree=(2,) * (k - nc) + (0,) * nc, state0=np.zeros(nc),
        state_doc=("the force error's integral int(f_n - f_nd) dt (N s)" if nc == 1 else
                   f"the force errors' integrals int(f_ni - f_ndi) dt, i = 1..{nc} (N s)"),
        meas_doc=("f_n, the measured normal force the object exerts on the surface (N, along +grad Phi)"
                  if nc == 1 else f"f_n1 ... f_n{nc}, the measured normal forces the object exerts on "
                  "its constraints (N, each along +grad Phi_i)"),
        output_doc=output_doc(system), cond=conditioning(system, model, surf), t=cm.t,
        diagnostics={"s": s, "e": ca.vertcat(surf.e_p, surf.e_f), "r": surf.r, "T": T, "delta_T": delta_T})
    # the start's inputs (simulate.object_pose closed: an inverse-kinematics solve), once for
    # the tick check's state bound and the reaching bound below
    start = (_start_inputs(system, model) if H is not None and (exprs is not None or warn is not None)
             else None)
    if H is not None:
        # (002 eq. 16-17 at the tick: the force error times 1 - K1 m_n per tick, m_n the
        # chain's mass along the normal, the Schur complement of H's motion block; with k
        # constraints the matrix I - K1 M_n, M_n = ((H^-1)_ff)^-1, its largest |eigenvalue|;
        # a state bound delta_T(x) at its start value)
        M_n = np.linalg.inv(np.linalg.inv(H)[:nc, :nc])
        factor = np.linalg.eigvals(np.eye(nc) - np.diag(g["lambda"][:nc]) @ M_n)
        factor = float(factor[np.argmax(np.abs(factor))].real) if nc > 1 else float(factor[0].real)
        bounds0 = g["bounds"] if exprs is None else start_value(system, model, law, "delta_T", start)
        check_tick(system, H, (g["R"] + (g["epsilon"] + bounds0) / g["boundary"])[nc:],
                   factor, "controller.sliding.R", "controller.sliding.lambda", warn)
    if H is not None and warn is not None:
        # (002 eq. 26-28) the reaching time at the start: finite only with epsilon > 0 in every
        # channel (mac's switching gain is epsilon + bounds: epsilon is the margin over delta_T)
        from .reaching import channel_names, error_lines, start_bound

        bound = start_bound(system, model, law, cm, start)
        zero = [n for n, e in zip(channel_names(system), g["epsilon"]) if e <= 0]
        if bound is not None and zero:
            warn(f"controller.sliding.epsilon: 0 at {', '.join(zero)}: the switching gain epsilon + bounds "
                 "does not exceed the bound delta_T there, and 002 eq. 26 gives no finite reaching time "
                 f"(R alone: |s| decays as exp(-{0.5 * bound.c3:.3g} t) at least)")
        if bound is not None and len(bound.uncovered()):
            warn("controller.sliding.bounds: " + error_lines(bound)[0].strip())
    return law


def state_bound(system: System, cc, exprs, numbers, rd_eq, rdd_eq) -> ca.SX:
    """delta_T of 002 eq. 25 per channel (paper order, N and N m): `numbers` where `exprs` is
    "", else the expression of ``controller.sliding.bounds`` (:func:`.keys.state_bounds`) in the
    measured pose (object.constraint's names) and v_eq = |r_eq'|_1, a_eq = |r_eq''|_1, clipped
    below at 0 (a bound)."""
    from ...describe.expressions import parse_expression
    from ...model import _pose_values, sympy_to_casadi
    from .keys import bound_names

    c = system.object.constraint
    vals = dict(_pose_values(c, cc.R_o, cc.p_o))
    vals["v_eq"] = ca.sum1(ca.fabs(rd_eq))
    vals["a_eq"] = ca.sum1(ca.fabs(rdd_eq))
    names = bound_names(system.task.orientation)
    out = [ca.fmax(0, sympy_to_casadi(parse_expression(e, names), vals)) if e else ca.SX(float(v))
           for e, v in zip(exprs, numbers)]
    return ca.vertcat(*out)


def _start_inputs(system: System, model: Model) -> tuple | None:
    from .reaching import start_inputs

    sim = system.simulation
    return None if sim is None or sim.object_pose is None else start_inputs(system, model)


def start_value(system: System, model: Model, law: DirectLaw, name: str, start: tuple | None = None) -> np.ndarray:
    """A diagnostic of `law` at the start (`start`: :func:`.reaching.start_inputs`, computed
    if None)."""
    from .reaching import start_inputs

    F = ca.Function("d0", law.inputs(), [law.diagnostics[name]])
    return np.array(F(*(start_inputs(system, model) if start is None else start)[:4], *law.start_time())).ravel()
