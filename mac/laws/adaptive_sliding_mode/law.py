"""``formulation: adaptive_sliding_mode``: m arms holding one object that slides on a rigid
surface, by the adaptive sliding mode of Su and Stepanenko (seed 003, eq. 35-43).

On the surface the twist is nu = L r_p' with L = J_r^-1 [0; I] (003 eq. 29-30 for the
coordinates r = [Phi; r_p] of :mod:`mac.model`).  With the tracking error e = r_p - r_pd, the
auxiliary trajectory r_r' = r_pd' - Lambda e (eq. 35-36) and the sliding surface
s = r_p' - r_r' = e' + Lambda e (eq. 38), the regressor of the closed chain
Y1 = Y(theta, theta', nu_r', nu_r) (:func:`mac.regressor.closed_chain_regressor`; nu_r = L r_r',
nu_r' = J_r^-1 ([0; r_r''] - J_r' nu_r), eq. 37) gives the law

    T = Y1 phi + K - K_d L s + J_phi' (f_nd - K_lambda (f_n - f_nd))        (eq. 39, 42)
    K_d = J_r' diag(R) J_r,  so  K_d L s = J_r' [0; R_p s]
    phi_i = -beta_i sat(sigma_i / epsilon),  sigma = Y1' L s               (eq. 40, remark 4)
    beta_i' = gamma |sigma_i|, beta_i in [0, bounds |alpha_i(0)|]          (eq. 41, projected)

(K: the joints' armature share, known; J_phi' f the surface force in the twist's coordinates,
003's T' S_o' T^-T J_c' lambda with lambda = -f_n).  ``adaptation.force_integral`` K_I adds
-K_I int(f_n - f_nd) to the force control (mac's addition; 0 is 003's law, whose force error
is only bounded, eq. 53); the integral is the last entry of the state.  The estimates beta_i of |alpha_i| (every
link's and the object's 10 inertial parameters) are the persistent state: they start at the
model's |alpha_i| (the object's the controller's estimate), advance by controller.period per
tick, and reset restores them.  The torques are the closed chain's: the minimum
weighted-energy distribution, or the commanded internal wrench (003 eq. 54-55).
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ...describe import System
from ...model import Model, inverse, solve
from ...regressor import closed_chain_parameters, closed_chain_split
from ..base import DirectLaw
from ..constrained import (check_tick, numeric_chain, conditioning, generalized_torque, output_doc, output_z, paper_order, sat,
                          start_inertia, surface_errors)

__all__ = ["build"]


@numeric_chain
def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> DirectLaw:
    """The law of 003 eq. 38-42 in the measured joint state (see the module)."""
    opts = system.controller.options
    ad = opts.adaptation
    g = {key: paper_order(v) for key, v in opts.sliding.items()}
    surf = surface_errors(system, model)
    cc, cm, k = model.closed_chain, surf.cm, surf.k
    lam, K_lam = ca.DM(g["lambda"][1:]), float(g["lambda"][0])
    H = start_inertia(system, model, cm)
    if H is not None:
        # K_d's share of the sliding motion (the adaptive term's linear zone depends on the
        # state), and the force loop e(k+1) = -K_lambda e(k) - K_I T int(e): its roots
        K_IT = float(ad["force_integral"]) * opts.period
        # without the integral (003's law) its root z = 1 is the unused sum's, not the loop's
        z = np.roots([1.0, K_lam + K_IT - 1.0, -K_lam]) if K_IT > 0 else np.array([-K_lam])
        check_tick(system, H, g["R"][1:], float(np.abs(z).max()), "controller.sliding.R",
                   "controller.sliding.lambda", warn)
    s1 = surf.ed_p + lam * surf.e_p                                     # (003, eq. 38)
    rr_d = surf.rd_pd - lam * surf.e_p                                  # (eq. 36)
    rr_dd = surf.rdd_pd - lam * surf.ed_p
    J_inv = inverse(cm.J_r)  # one factorization for L and nu_r'
    L = J_inv[:, 1:]                                                    # (eq. 29-30)
    nu_r = ca.mtimes(L, rr_d)
    nud_r = ca.mtimes(J_inv, ca.vertcat(0, rr_dd) - cm.J_r_dot_times(nu_r))
    th, thd = cc.theta, cc.theta_d
    split = closed_chain_split(system, model)
    Y1, known = split(th, thd, nud_r, nu_r)                            # (eq. 37)
    Ls = ca.mtimes(L, s1)
    sigma = ca.mtimes(Y1.T, Ls)
    alpha0 = np.abs(closed_chain_parameters(system))
    if H is not None and warn is not None:
        _warn_linear_zone(system, model, cm, split, H, g["R"][1:], alpha0, warn)
    beta = ca.SX.sym("beta", len(alpha0))
    phi = -beta * sat(sigma / float(ad["boundary"]))                    # (eq. 40, sat for sgn)
    # (eq. 42), with mac's optional integral term (adaptation.force_integral; 0: 003's)
    integ = ca.SX.sym("int_ef", 1)
    int_next = integ + opts.period * surf.e_f
    f_c = surf.f_nd - K_lam * surf.e_f - float(ad["force_integral"]) * int_next
    # K_d of eq. 39 acts on the twist L s; mac's K_d = J_r' diag(R) J_r (positive definite, R
    # given per output) makes K_d L s = J_r' [0; R_p s] (J_r L = [0; I], eq. 29-30): one gain
    # per motion coordinate, the sliding motion check_tick closes, and f_n's entry of R unused
    Kds = ca.mtimes(cm.J_r.T, ca.vertcat(0, ca.DM(g["R"][1:]) * s1))
    T0 = ca.mtimes(Y1, phi) + known - Kds                               # (eq. 39) less the force term
    # the force term J_phi' c moves nothing on the surface (L' J_phi' = 0, Property 3.2); c is
    # chosen so that the model's contact force under T equals f_c: the normal share of the
    # switching term Y1 phi, which 003 leaves in its force error (eq. 50), is cancelled
    Dinv_J = solve(cc.D, cm.J_phi.T)
    f_model = (ca.mtimes(Dinv_J.T, T0 - cc.E) + cm.r_drift[0]) / ca.mtimes(cm.J_phi, Dinv_J)
    T = T0 + cm.J_phi.T * (f_c - f_model)
    tau = generalized_torque(system, model, surf, T)
    # (eq. 41), forward Euler over the period, projected onto [0, bounds |alpha(0)|]
    beta_next = ca.fmin(ca.DM(float(ad["bounds"]) * alpha0),
                        ca.fmax(0, beta + opts.period * float(ad["gamma"]) * ca.fabs(sigma)))
    return DirectLaw(
        x=surf.x, ref=surf.ref, meas=surf.meas, state=ca.vertcat(beta, integ), u=tau,
        state_next=ca.vertcat(beta_next, int_next),
        z=output_z(surf), relative_degree=(2,) * (k - 1) + (0,), state0=np.r_[alpha0, 0.0],
        state_doc=f"the estimates beta of |alpha|, the {len(alpha0)} inertial parameters (kg, kg m, "
                  "kg m^2): 10 per link, arms in file order, then the object's; then the force error's "
                  "integral (N s)",
        meas_doc="f_n, the measured normal force the object exerts on the surface (N, along +grad Phi)",
        output_doc=output_doc(system), cond=conditioning(system, model, surf, [cc.D]),
        diagnostics={"s": s1, "e": ca.vertcat(surf.e_p, surf.e_f), "r": surf.r, "T": T, "sigma": sigma})


def _warn_linear_zone(system: System, model: Model, cm, split, H: np.ndarray, R_p: np.ndarray,
                      alpha0: np.ndarray, warn: Callable[[str], None]) -> None:
    """Warn where the adaptive term's gain in its boundary layer's linear zone is more than the
    tick closes at the start pose.

    At rest (nu_r' = 0, nu_r = L r_r'), Y1 is the gravity regressor Y_G and phi = -beta sigma /
    epsilon in the linear zone, so the sliding motion in r_p is H_pp s' = -(diag(R_p) +
    L' Y_G diag(beta / epsilon) Y_G' L) s; sampled at controller.period it is closed while
    dt H_pp^-1 G has eigenvalues below 2 (:func:`check_tick`'s argument).  beta grows within
    [alpha(0), bounds alpha(0)] (eq. 41): the warning takes the bound's end.  Only a warning:
    outside the linear zone sat() bounds the term, so the loop may still hold (the planar
    example does), but in space f_n then oscillates at the tick (issue 27).

    Parameters
    ----------
    H : (k, k)      the chain's inertia in r = [Phi; r_p] at the start (kg, kg m^2)
    R_p : (k - 1,)  K_d's gains per motion coordinate
    alpha0 : (P,)   the estimates' start |alpha(0)|
    """
    from ...model import closure

    o = system.controller.options
    ad, sim = o.adaptation, system.simulation
    q0 = closure(system, sim.object_pose, sim.q0, model=model)
    zero = np.zeros(len(q0))
    k = int(cm.J_r.shape[0])
    Y_G = np.array(split(q0, zero, np.zeros(k), np.zeros(k))[0])
    J_r = np.array(ca.Function("jr", [model.closed_chain.theta], [cm.J_r])(q0))
    L = np.linalg.inv(J_r)[:, 1:]
    YL = Y_G.T @ L

    def per_tick(beta):
        G = np.diag(R_p) + YL.T @ np.diag(beta / float(ad["boundary"])) @ YL
        return float(np.linalg.eigvals(o.period * np.linalg.solve(H[1:, 1:], G)).real.max())

    start, edge = per_tick(alpha0), per_tick(float(ad["bounds"]) * alpha0)
    if edge >= 2:
        warn(f"controller.adaptation.boundary: in its linear zone the adaptive term (beta |Y1|^2 / "
             f"boundary, with K_d) moves {start:.3g} of s per tick at simulate.object_pose with the "
             f"estimates at their start, {edge:.3g} at the projection's bound: the sampled sliding motion "
             "is unstable from 2 while sigma stays in the boundary layer (f_n may oscillate at the tick); "
             "a thicker boundary closes it")
