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
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ...describe import DescribeError, System
from ...model import Model, output_layout, rnea
from ..base import DirectLaw
from ..constrained import rcond
from ..jets import flexible_constants, flexible_jet, inverse_dynamics, jet_derivative, output_jet, state_names

__all__ = ["build", "christoffel_torque"]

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
