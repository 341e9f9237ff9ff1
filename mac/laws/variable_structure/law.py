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
from ...model import Model, chain_coriolis, chain_gravity
from ..base import DirectLaw
from ..constrained import (check_tick, conditioning, generalized_torque, output_doc, output_z, paper_order, sat,
                          start_inertia, surface_errors)

__all__ = ["build"]


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> DirectLaw:
    """The law of 002 Theorem 2 in the measured joint state (see the module)."""
    opts = system.controller.options
    g = {key: paper_order(v) for key, v in opts.sliding.items()}
    surf = surface_errors(system, model)
    cc, cm, k = model.closed_chain, surf.cm, surf.k
    H = start_inertia(system, model, cm)
    if H is not None:
        # (002 eq. 16-17 at the tick: the force error times 1 - K1 m_n per tick, m_n the
        # chain's mass along the normal, the Schur complement of H's motion block)
        m_n = 1.0 / np.linalg.inv(H)[0, 0]
        check_tick(system, H, (g["R"] + (g["epsilon"] + g["bounds"]) / g["boundary"])[1:],
                   1.0 - float(g["lambda"][0]) * m_n, "controller.sliding.R", "controller.sliding.lambda", warn)
    lam_p, K1 = ca.DM(g["lambda"][1:]), float(g["lambda"][0])
    integ = ca.SX.sym("int_ef", 1)
    sigma = integ + opts.period * surf.e_f                       # int(f_n - f_nd) dt
    s = ca.vertcat(K1 * sigma, surf.ed_p + lam_p * surf.e_p)     # (002, eq. 22)
    rd_eq = ca.vertcat(-K1 * sigma, surf.rd_pd - lam_p * surf.e_p)  # (eq. 25)
    rdd_eq = ca.vertcat(-K1 * surf.e_f, surf.rdd_pd - lam_p * surf.ed_p)
    # (two solves with J_r: cheaper in the generated step than forming J_r^-1 for a 6-D chain)
    nu_eq = ca.solve(cm.J_r, rd_eq)                              # (eq. 35)
    nud_eq = ca.solve(cm.J_r, rdd_eq - ca.mtimes(cm.J_r_dot, nu_eq))
    reach = ca.DM(g["R"]) * s + ca.DM(g["epsilon"] + g["bounds"]) * sat(s / ca.DM(g["boundary"]))
    T = (ca.mtimes(cc.D, nud_eq) + chain_coriolis(cc, nu_eq) + chain_gravity(cc)
         + cm.J_phi.T * surf.f_n - ca.mtimes(cm.J_r.T, reach))  # (eq. 34)
    tau = generalized_torque(system, model, surf, T)             # (eq. 37)
    law = DirectLaw(
        x=surf.x, ref=surf.ref, meas=surf.meas, state=integ, u=tau, state_next=sigma,
        z=output_z(surf), relative_degree=(2,) * (k - 1) + (0,), state0=np.zeros(1),
        state_doc="the force error's integral int(f_n - f_nd) dt (N s)",
        meas_doc="f_n, the measured normal force the object exerts on the surface (N, along +grad Phi)",
        output_doc=output_doc(system), cond=conditioning(system, model, surf),
        diagnostics={"s": s, "e": ca.vertcat(surf.e_p, surf.e_f), "r": surf.r, "T": T})
    if H is not None and warn is not None:
        # (002 eq. 26-28) the reaching time at the start: finite only with epsilon > 0 in every
        # channel (mac's switching gain is epsilon + bounds: epsilon is the margin over delta_T)
        from .reaching import error_lines, reaching_lines, start_bound

        bound = start_bound(system, model, law, cm)
        if bound is not None and np.isinf(bound.t_max):
            warn("controller.sliding.epsilon: " + reaching_lines(bound)[0].strip()
                 + ": the switching gain epsilon + bounds does not exceed the bound delta_T in every channel")
        if bound is not None and len(bound.uncovered()):
            warn("controller.sliding.bounds: " + error_lines(bound)[0].strip())
    return law
