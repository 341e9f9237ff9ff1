"""``formulation: flexible_passivity``: elastic-joint arms tracking their tips' poses by 004's
passivity-based law (Proposition 1, eq. 27-33; the derivation is docs/laws/flexible_passivity.md).

The model is the flexible-joint one of :mod:`mac.laws.flexible_joint` (004 eq. 1):
``M(q) qdd + C qd + g = K (theta - q)``, ``Jr theta_dd + K (theta - q) = u``, x = [q, qd,
theta, theta_d].  With the task reference x_d and its four derivatives (a row of ``ref`` per
output: y_d, y_d', ..., y_d''''),

    e = x - x_d (angles wrapped),  xdot_r = xdot_d - Lambda e,  s_o = xdot - xdot_r
    qdot_r = J^-1 xdot_r,  qdd_r = J^-1 (xdd_r - Jdot qdot_r),  xdd_r = xdd_d - Lambda e'
    tau_d = M qdd_r + C(q, qd) qdot_r + g - J' K_o s_o
    thetadot_r = qdot_r + K^-1 tau_d',  thetadd_r = qdd_r + K^-1 tau_d''
    s_m = theta_d - thetadot_r,  z = q - theta + K^-1 tau_d
    u = Jr thetadd_r + K (theta - q) - K_m s_m + K z   (= Jr thetadd_r + tau_d - K_m s_m)

C is the Christoffel factorization (Mdot - 2C skew), C(q, qd) v = (c(qd + v) - c(qd - v)) / 4
with c(w) = C(q, w) w the Newton-Euler recursion's velocity terms (the polarization of a
quadratic form: 1 / 4 of two recursions, no dM/dq); here one recursion at (qd + v, 4 qdd_r,
4 g) less one at (qd - v, 0, 0).  tau_d' and tau_d'' are directional derivatives
(``ca.jtimes``) along the jet (q, qd, qdd, q''') and the reference's (x_d, ..., x_d''''), the
jet from the state by the link equation and its derivative
(:func:`mac.laws.flexible_joint.law.flexible_jet`); tau_d'' needs no u (theta_dd does not enter
q''').  The law has no persistent state the runtime needs (one constant entry, where the direct
runtime wants at least one) and reads no sensor.

With an ``object`` (the held-object variant, :class:`~mac.laws.flexible_passivity.FlexiblePassivityChain`)
:func:`build_chain` builds 004's load-position and internal force law of the closed chain (eq.
27-33 on the load's pose, eq. 39-44; the section "holding an object" below).
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ...describe import DescribeError, System
from ...model import Model, output_layout, rnea
from ..base import DirectLaw
from ..constrained import rcond
from ..jets import (flexible_constants, flexible_jet, inverse_dynamics, jet_derivative, output_jet, spd_solve,
                    state_names)

__all__ = ["build", "build_chain", "christoffel_torque", "internal_force"]

#: the highest reference derivative the law reads (x_d''''): relative degree 4 per output
ORDER = 4


def christoffel_torque(system: System, model: Model, q: ca.SX, qd: ca.SX, v: ca.SX, a: ca.SX) -> ca.SX:
    """M(q) a + C(q, qd) v + g(q) with Christoffel's C, stacked over the arms: two Newton-Euler
    recursions, (rnea(q, qd + v, 4 a, 4 g) - rnea(q, qd - v, 0, 0)) / 4."""
    out = []
    g = np.asarray(system.gravity, dtype=float)
    for arm in system.arms:
        sl = model.arm_slice(arm.name)
        z = ca.SX.zeros(arm.nq)
        hi = rnea(arm, q[sl], qd[sl] + v[sl], 4 * a[sl], 4 * g)
        lo = rnea(arm, q[sl], qd[sl] - v[sl], z, np.zeros(3))
        out.append((hi - lo) / 4)
    return ca.vertcat(*out)


def _wrap(e: ca.SX, angles: np.ndarray) -> ca.SX:
    """Angle rows wrapped to (-pi, pi] (atan2(sin, cos): its derivative is 1)."""
    rows = [ca.atan2(ca.sin(e[i]), ca.cos(e[i])) if angles[i] else e[i] for i in range(int(e.numel()))]
    return ca.vertcat(*rows)


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> DirectLaw:
    """004 Proposition 1 for free elastic-joint arms (see the module)."""
    where = system.path or "<memory>"
    K, Jr = flexible_constants(system)
    s, n, ny = model.sym, model.nq, model.ny
    if ny != n:
        raise DescribeError(where, "task.orientation", f"the passivity law needs as many outputs as joints "
                            f"(J square: {ny} outputs, {n} joints)")
    g = system.controller.options.passivity
    lam, ko, km = (ca.DM(np.asarray(g[k], dtype=float)) for k in ("lambda", "k_o", "k_m"))
    Kd = ca.DM(K)
    q, qd = s.q, s.qd
    th, thd = ca.SX.sym("theta", n), ca.SX.sym("theta_d", n)
    a, j3 = ca.SX.sym("qdd", n), ca.SX.sym("q3", n)
    X = [ca.SX.sym(f"yd{k}", ny) for k in range(ORDER + 1)]   # x_d, x_d', ..., x_d''''
    ref = ca.vec(ca.horzcat(*X).T)                           # row i = y_i, y_i', ..., y_i''''
    angles = output_layout(system)[0]
    J = s.Jy
    e = _wrap(s.y - X[0], angles)
    ed = s.ydot - X[1]
    xr1 = X[1] - lam * e                                     # (004 eq. 28)
    xr2 = X[2] - lam * ed
    s_o = s.ydot - xr1
    qr1 = ca.solve(J, xr1)
    vsym = ca.SX.sym("v", n)
    Jdot_qr1 = ca.substitute(ca.jtimes(ca.mtimes(J, vsym), q, qd), vsym, qr1)
    qr2 = ca.solve(J, xr2 - Jdot_qr1)
    tau_d = christoffel_torque(system, model, q, qd, qr1, qr2) - ca.mtimes(J.T, ko * s_o)
    # tau_d' and tau_d'' along the jet (q, qd, qdd, q''') and the reference's
    jet0, rate0 = [q, qd, *X[:3]], [qd, a, *X[1:4]]
    tau1 = jet_derivative(tau_d, jet0, rate0)
    tau2 = jet_derivative(tau1, [q, qd, a, *X[:4]], [qd, a, j3, *X[1:5]])
    qdd, q3 = flexible_jet(system, model, K, th, thd, inverse_dynamics(system, model, q, qd, a), a)
    sub = lambda ex: ca.substitute(ca.substitute(ex, j3, q3), a, qdd)
    tau1, tau2 = sub(tau1), sub(tau2)
    thd_r = qr1 + tau1 / Kd
    thdd_r = qr2 + tau2 / Kd
    s_m = thd - thd_r
    z = q - th + tau_d / Kd                                  # = int (s_q - s_m) dt
    u = ca.DM(Jr) * thdd_r + Kd * (th - q) - km * s_m + Kd * z
    s_q = qd - qr1
    V = 0.5 * ca.dot(s_q, ca.mtimes(s.M, s_q)) + 0.5 * ca.dot(s_m, ca.DM(Jr) * s_m) + 0.5 * ca.dot(z, Kd * z)
    ys = output_jet(model, ORDER, [q, qd, a, j3])
    T = ca.vec(ca.horzcat(ys[0], ys[1], sub(ys[2]), sub(ys[3])).T)   # z = [y, y', y'', y'''] per output
    x = ca.vertcat(q, qd, th, thd)
    state = ca.SX.sym("unused", 1)
    return DirectLaw(
        x=x, ref=ref, meas=ca.SX.sym("meas", 0), state=state, u=u, state_next=state, z=T,
        relative_degree=(ORDER,) * ny, state0=np.zeros(1),
        state_doc="none used (one constant entry)", meas_doc="none",
        output_doc="the tips' poses" + (" (x, y, z, then ZYX angles)" if system.task.orientation == "zyx" else ""),
        cond=rcond(J), state_names=state_names(n, ("q", "qd", "theta", "theta_d")),
        x_doc="x = [q, qd, theta, theta_d] (link angles, rad; rates, rad/s; motor angles / G, rad; their rates, rad/s)",
        diagnostics={"V": V, "e": e, "s_o": s_o, "s_m": s_m, "z": z, "tau_d": tau_d,
                     "thetadot_r": thd_r, "qdot_r": qr1})


# ----------------------------------------------------------------------------- holding an object
# ``formulation: flexible_passivity`` with an ``object``: two elastic-joint arms rigidly holding
# one load in the plane, by 004's load-position law (Proposition 1, eq. 27-33, on the load's
# pose) and its internal force law (the Theorem, eq. 39-44), no wrist force sensor: the internal
# force is the model's, from the spring torques (004 sec. 3.3).  The derivation, and what of eq.
# 29-33 and 39-44 was reconstructed (the OCR lost them), is docs/laws/flexible_passivity.md.
#
# The model (004 eq. 2-3, 25-26): per arm ``M_i qdd_i + C_i qd_i + g_i + (P J_i)' lambda_i =
# K_i (theta_i - q_i)``, ``Jr theta_dd + K (theta - q) = u``; the load ``Mo a + bo = G lambda``;
# rigid grasps ``P J_i qd_i = PX_i nu`` (nu = the load's twist, = x' in the plane), so qd = V nu
# with V = J^-1 G' (``J_theta``).  On the chain, ``D* x'' + C* x' + G* = V' K (theta - q)`` with
# D* = V' M V + Mo (004 eq. 22).  With x the load pose, x_d its reference (four derivatives),
# f_d arm 0's desired internal wrench (object axes, two derivatives), xi the integral state:
#
#     e = x - x_d,  xdot_r = xdot_d - Lambda e,  s_o = x' - xdot_r                (004 eq. 27-28)
#     Psi(w, a) = M (V a + dd0) + C qd + g + J' G^+ (Mo a + bo), at qd = V w     (eq. 47's A1 a + A2 w + A3)
#     tau_d = (Psi(nu + xdot_r, 4 xdd_r) - Psi(nu - xdot_r, 0)) / 4 + Psi(0, 0)
#             - J' G^+ K_o s_o + J' Lambda_f phi                                 (eq. 39-40)
#     phi = f_d + K_f xi,  xi' = e_f = f_d - F_I(q, qd, theta)                  (eq. 44)
#     qdot_r = V xdot_r,  thetadot_r = qdot_r + K^-1 tau_d',  thetadd_r = qdot_r' + K^-1 tau_d''
#     s_m = theta_d - thetadot_r,  z = q - theta + K^-1 tau_d
#     u = Jr thetadd_r + K (theta - q) - K_m s_m + K z                          (eq. 29, 42-43)
#
# Lambda_f phi = [R phi; -PX_1^-T PX_0' R phi] is the pair of internal wrenches whose arm 0 part
# is phi (G Lambda_f = 0), so V' J' Lambda_f phi = 0 and the load's equation is 004's.  The
# polarization of the velocity terms (as :func:`.law.christoffel_torque`) gives V' Psi's bilinear
# part as the Christoffel C*(nu) xdot_r of D* (D*' - 2 C* skew: Lemma 1).  tau_d' and tau_d''
# are directional derivatives along the chain's jet (qdd from the constrained dynamics, q'''
# its derivative along theta_d: no u), the references' and phi' = f_d' + K_f e_f,
# phi'' = f_d'' + K_f e_f'.  xi advances by ``controller.period`` per tick (rectangle rule).


def _grasp_inverse(cc) -> ca.SX:
    """(G G')^-1, G' = [PX_0; PX_1] (k x k, a small SPD system solved by LDL')."""
    return spd_solve(ca.mtimes(cc.G, cc.G.T), ca.SX.eye(int(cc.G.shape[0])))


def _internal_pair(cc, phi: ca.SX) -> list[ca.SX]:
    """[lambda_int_0; lambda_int_1] (world axes, kept rows) whose arm 0 part is R phi (phi in
    object axes) and which the load does not feel: PX_0' l0 + PX_1' l1 = 0."""
    k = len(cc.rows)
    R = ca.diagcat(cc.R_o, cc.R_o)[cc.rows, cc.rows]
    l0 = ca.mtimes(R, phi)
    l1 = -ca.solve(cc.PX[1].T, ca.mtimes(cc.PX[0].T, l0))
    assert int(l0.numel()) == k
    return [l0, l1]


def internal_force(cc, model: Model, spring: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The model's arm 0 internal wrench (object axes, k,) and the links' accelerations (nq,)
    at the spring torques `spring` (004 eq. 53-54, no force sensor): the load's acceleration
    a = D*^-1 (V' spring - E), qdd_i = V_i a + dd0_i, the contact wrenches lambda_i = (P J_i)^-T
    (spring_i - M_i qdd_i - C_i qd_i - g_i) and their part in G's null space,
    (I - G^+ G) lambda."""
    k = len(cc.rows)
    acc = spd_solve(cc.D, ca.mtimes(cc.B, spring) - cc.E)
    lam, qdds, start = [], [], 0
    for i in range(2):
        n = int(cc.P_J[i].shape[1])
        qdd_i = ca.mtimes(cc.J_theta[i], acc) + cc.dd0[i]
        lam.append(ca.solve(cc.P_J[i].T, spring[start:start + n] - ca.mtimes(cc.M_arm[i], qdd_i) - cc.nle_arm[i]))
        qdds.append(qdd_i)
        start += n
    lam = ca.vertcat(*lam)
    lam_int = lam - ca.mtimes(cc.G.T, ca.mtimes(_grasp_inverse(cc), ca.mtimes(cc.G, lam)))
    R = ca.diagcat(cc.R_o, cc.R_o)[cc.rows, cc.rows]
    return ca.mtimes(R.T, lam_int[:k]), ca.vertcat(*qdds)


def _psi(cc, qd: ca.SX, a: ca.SX) -> ca.SX:
    """Psi(qd, a): the joint torques that move the chain at the rates qd (on the grasps) with
    the load's acceleration a and no internal force, M (V a + dd0) + C qd + g + J' G^+ (Mo a +
    bo) (004 eq. 47: A1 a + A2 x' + A3), as an expression of the model's qd."""
    mu = ca.mtimes(_grasp_inverse(cc), ca.mtimes(cc.Mo, a) + cc.bo)
    out = []
    for i in range(2):
        qdd_i = ca.mtimes(cc.J_theta[i], a) + cc.dd0[i]
        out.append(ca.mtimes(cc.M_arm[i], qdd_i) + cc.nle_arm[i] + ca.mtimes(cc.P_J[i].T, ca.mtimes(cc.PX[i], mu)))
    return ca.vertcat(*out)


def build_chain(system: System, model: Model, warn: Callable[[str], None] | None = None) -> DirectLaw:
    """004's load-position and internal force law for two flexible arms holding one object
    (the section's comment above)."""
    where = system.path or "<memory>"
    cc, s = model.closed_chain, model.sym
    if cc is None or system.task.orientation != "planar" or len(system.arms) != 2 or cc.redundant:
        raise DescribeError(where, "object", "expected two flexible arms in the plane holding one object, "
                            "each of 3 joints (the chain variant of flexible_passivity)")
    K, Jr = flexible_constants(system)
    k, n = len(cc.rows), model.nq
    opts = system.controller.options
    g = opts.passivity
    lam, ko, km, kf = (ca.DM(np.asarray(g[key], dtype=float)) for key in ("lambda", "k_o", "k_m", "k_f"))
    Kd = ca.DM(K)
    q, qd = s.q, s.qd
    th, thd = ca.SX.sym("theta", n), ca.SX.sym("theta_d", n)
    a, j3 = ca.SX.sym("qdd", n), ca.SX.sym("q3", n)
    X = [ca.SX.sym(f"yd{i}", k) for i in range(ORDER + 1)]      # x_d, ..., x_d''''
    Fd = [ca.SX.sym(f"fd{i}", k) for i in range(ORDER + 1)]     # f_d, f_d', f_d'' (the rest unread)
    ref = ca.vec(ca.horzcat(*[ca.vertcat(X[i], Fd[i]) for i in range(ORDER + 1)]).T)
    xi = ca.SX.sym("xi", k)
    phi_s, phi1_s, phi2_s = ca.SX.sym("phi", k), ca.SX.sym("phi1", k), ca.SX.sym("phi2", k)
    # the load's errors (004 eq. 27-28); yaw wrapped (atan2: its derivative is 1)
    e = cc.y - X[0]
    e = ca.vertcat(e[0], e[1], ca.atan2(ca.sin(e[2]), ca.cos(e[2])))
    nu = cc.nu_
    xr1 = X[1] - lam * e
    xr2 = X[2] - lam * (nu - X[1])
    s_o = nu - xr1
    # tau_d (eq. 39-40): the polarized Psi, the load's damping through G^+, the internal pair
    V = ca.vertcat(*cc.J_theta)
    Gp = ca.mtimes(cc.G.T, _grasp_inverse(cc))                  # G^+ = G' (G G')^-1
    JT = ca.diagcat(cc.P_J[0].T, cc.P_J[1].T)
    a_load = ca.SX.sym("a_load", k)
    psi = _psi(cc, qd, a_load)
    at = lambda w, acc: ca.substitute([psi], [a_load, qd], [acc, ca.mtimes(V, w)])[0]
    zero = ca.SX.zeros(k)
    tau_d = ((at(nu + xr1, 4 * xr2) - at(nu - xr1, zero)) / 4 + at(zero, zero)
             - ca.mtimes(JT, ca.mtimes(Gp, ko * s_o)) + ca.mtimes(JT, ca.vertcat(*_internal_pair(cc, phi_s))))
    # the chain's jet from the state: qdd from the constrained dynamics, q''' along theta_d
    spring = Kd * (th - q)
    F_I, qdd = internal_force(cc, model, spring)
    q3 = ca.substitute(jet_derivative(qdd, [q, qd, th], [qd, a, thd]), a, qdd)
    F_I1 = ca.substitute(jet_derivative(F_I, [q, qd, th], [qd, a, thd]), a, qdd)
    e_f, e_f1 = Fd[0] - F_I, Fd[1] - F_I1
    phi, phi1, phi2 = Fd[0] + kf * xi, Fd[1] + kf * e_f, Fd[2] + kf * e_f1   # (eq. 44)
    tau1 = jet_derivative(tau_d, [q, qd, *X[:3], phi_s], [qd, a, *X[1:4], phi1_s])
    tau2 = jet_derivative(tau1, [q, qd, a, *X[:4], phi_s, phi1_s], [qd, a, j3, *X[1:5], phi1_s, phi2_s])
    qr1 = ca.mtimes(V, xr1)
    qr2 = jet_derivative(qr1, [q, qd, X[0], X[1]], [qd, a, X[1], X[2]])
    syms, vals = [a, j3, phi_s, phi1_s, phi2_s], [qdd, q3, phi, phi1, phi2]
    sub = lambda ex: ca.substitute([ex], syms, vals)[0]
    tau_d, tau1, tau2, qr2 = sub(tau_d), sub(tau1), sub(tau2), sub(qr2)
    thd_r = qr1 + tau1 / Kd
    thdd_r = qr2 + tau2 / Kd
    s_m = thd - thd_r
    z = q - th + tau_d / Kd                                     # = int (s_q - s_m) dt
    u = ca.DM(Jr) * thdd_r + Kd * (th - q) - km * s_m + Kd * z
    Vl = 0.5 * ca.dot(s_o, ca.mtimes(cc.D, s_o)) + 0.5 * ca.dot(s_m, ca.DM(Jr) * s_m) + 0.5 * ca.dot(z, Kd * z)
    # z = [y, y', y'', y'''] per pose row, [f, f'] per internal force row (the model's)
    y1 = jet_derivative(cc.y, [q], [qd])
    y2 = jet_derivative(y1, [q, qd], [qd, a])
    y3 = jet_derivative(y2, [q, qd, a], [qd, a, j3])
    T = ca.vertcat(ca.vec(ca.horzcat(cc.y, y1, sub(y2), sub(y3)).T), ca.vec(ca.horzcat(F_I, F_I1).T))
    # the systems solved in closed form: each arm's P J_i, the balancing grasp PX_1', G G', D*
    cond = rcond(cc.P_J[0])
    for M in (cc.P_J[1], cc.PX[1].T, ca.mtimes(cc.G, cc.G.T), cc.D):
        cond = ca.fmin(cond, rcond(M))
    x = ca.vertcat(q, qd, th, thd)
    return DirectLaw(
        x=x, ref=ref, meas=ca.SX.sym("meas", 0), state=xi, u=u, state_next=xi + float(opts.period) * e_f,
        z=T, relative_degree=(ORDER,) * k + (2,) * k, state0=np.zeros(k),
        state_doc="xi, the integral of the internal force error e_f = f_d - F_I (arm 0, object axes: "
                  "N, N, N m times s), by controller.period per tick",
        meas_doc="none",
        output_doc="the object pose (x, y, yaw: m, rad), then arm 0's internal contact wrench in "
                   "object axes (N, N, N m; the model's, from the spring torques)",
        cond=cond, state_names=state_names(n, ("q", "qd", "theta", "theta_d")),
        x_doc="x = [q, qd, theta, theta_d] (link angles, rad; rates, rad/s; motor angles / G, rad; "
              "their rates, rad/s) of every arm",
        diagnostics={"V": Vl, "e": e, "s_o": s_o, "s_m": s_m, "z": z, "tau_d": tau_d, "e_f": e_f,
                     "F_I": F_I, "thetadot_r": thd_r, "qdot_r": qr1})
