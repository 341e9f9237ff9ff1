"""``formulation: closed_chain`` with ``joint_stiffness``: two flexible-joint arms rigidly
holding one object (004), link-side motor torques in, no force sensors.

Every arm i has the springs of :mod:`mac.laws.flexible_joint` between its motors and links;
the links, the grasps and the object form the closed chain of :mod:`mac.laws.closed_chain`,
driven by the spring torques s = K (theta - q):

    M_i qdd_i + nle_i + (P J_i)' lambda_i = s_i,   Jr theta_dd + s = u        (004, eq. 1-3)
    Mo nu' + bo = G lambda,   (P J_i) qdd_i = PX_i nu' + acc0_i

(lambda_i: the wrench arm i exerts on the object at its tip, world axes).  The spring torques
are state, so the contact wrenches are too: their internal part -- (I - G^+ G) lambda, what
squeezes the object without moving it -- is a function of x = [q, qd, theta, theta_d] and is
regulated from the state, with no wrist sensor (the point of 004).  The outputs are

    y = [object pose (k); f = arm 0's internal contact wrench in object axes (k)],

relative degree 4 for the pose and 2 for f (mixed: z = [y, y', y'', y'''] per pose output,
[f, f'] per force output), 2k = the number of joints.  With p = [nu'; f] the rigid chain's
inverse dynamics s = Phi(q, qd, p) (000, eq. 12 with the internal wrench f, arm 1's internal
wrench the balancing -PX_1'^-1 PX_0' R f) is affine in p with an invertible map H, so the state
gives the jet

    p = H^-1 (s - Phi(q, qd, 0)),   p' = H^-1 (K (theta_d - qd) - D1),

(H^-1 applied by the object's D^-1 and the grasp's (P J_i)^-T, D1 the directional derivative of
Phi along (qd, qdd) at fixed p), the generalized input is w = p'' = [nu'''; f''], and

    u = Jr (qdd + K^-1 d^2/dt^2 Phi) + K (theta - q),

d^2 Phi / dt^2 the second directional derivative along the jet (q, qd, p, p', w).  The engine
linearizes the raw system -- the constrained dynamics solved as one KKT system in MX, the
internal wrench projected with G^+ -- and checks T, A and b at sample states.
Two arms only: with more, arm 0's internal wrench does not fix the others'.
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ...describe import DescribeError, System
from ...model import Model, closure
from ..base import ControlLaw
from ..closed_chain.law import grasp_inverse
from ..constrained import rcond
from ..jets import engine_checked, flexible_constants, jet_derivative, spd_solve, state_names

__all__ = ["build", "holding_torques", "internal_rotation"]


def internal_rotation(cc, k: int) -> ca.SX:
    """R_k: object axes -> world axes on the kept rows of a wrench [f; m] (k x k)."""
    rows = cc.rows
    R6 = ca.diagcat(cc.R_o, cc.R_o)
    return R6[rows, rows]


def _phi(cc, model: Model, system: System, q, qd, a, f):
    """Phi(q, qd, p): the spring torques that give the object the acceleration a and arm 0 the
    internal wrench f (object axes), and qdd; Phi is affine in p = [a; f]."""
    k = len(cc.rows)
    Rk = internal_rotation(cc, k)
    lam_int0 = ca.mtimes(Rk, f)
    # the balancing internal wrench of arm 1: PX_0' l0 + PX_1' l1 = 0 (G lambda_int = 0)
    lam_int1 = -ca.solve(cc.PX[1].T, ca.mtimes(cc.PX[0].T, lam_int0))
    mu = ca.mtimes(grasp_inverse(cc), ca.mtimes(cc.Mo, a) + cc.bo)  # (G G')^-1 (Mo a + bo)
    taus, qdds = [], []
    for i, lam_int in enumerate((lam_int0, lam_int1)):
        qdd_i = ca.mtimes(cc.J_theta[i], a) + ca.solve(cc.P_J[i], cc.acc0[i])
        lam = ca.mtimes(cc.PX[i], mu) + lam_int  # G^+ (Mo a + bo) + lambda_int (000, eq. 12)
        taus.append(ca.mtimes(cc.M_arm[i], qdd_i) + cc.nle_arm[i] + ca.mtimes(cc.P_J[i].T, lam))
        qdds.append(qdd_i)
    return ca.vertcat(*taus), ca.vertcat(*qdds)


def holding_torques(system: System, model: Model, q, internal=None) -> np.ndarray:
    """The spring torques s (nq,) that hold the closed chain at rest in the closed
    configuration `q` with arm 0's internal contact wrench `internal` (k,, object axes; default
    0): Phi(q, 0, [0; f]).  A start at rest for the flexible chain is theta0 = q + K^-1 s."""
    cc, sym = model.closed_chain, model.sym
    k = len(cc.rows)
    f = ca.SX.sym("f", k)
    Phi, _ = _phi(cc, model, system, sym.q, sym.qd, ca.SX.zeros(k), f)
    fn = ca.Function("hold", [sym.q, sym.qd, f], [Phi])
    fi = np.zeros(k) if internal is None else np.asarray(internal, dtype=float)
    return np.array(fn(np.asarray(q, float), np.zeros(model.nq), fi).full()).ravel()


def _h_inverse(cc, model: Model, v):
    """H^-1 v = [a; f] with H the linear part of Phi: a = D^-1 B v (the object's acceleration
    from the generalized force), f = R_k' [(I - G^+ G) lambda]_0, lambda_i = (P J_i)^-T (v_i -
    M_i J_theta_i a) the contact wrenches."""
    k = len(cc.rows)
    a = spd_solve(cc.D, ca.mtimes(cc.B, v))
    lam = []
    start = 0
    for i in range(2):
        n = int(cc.P_J[i].shape[1])
        vi = v[start:start + n]
        start += n
        lam.append(ca.solve(cc.P_J[i].T, vi - ca.mtimes(cc.M_arm[i], ca.mtimes(cc.J_theta[i], a))))
    lam = ca.vertcat(*lam)
    Gl = ca.mtimes(cc.G.T, ca.mtimes(grasp_inverse(cc), ca.mtimes(cc.G, lam)))
    f = ca.mtimes(internal_rotation(cc, k).T, (lam - Gl)[:k])
    return ca.vertcat(a, f)


def _samples(system: System, model: Model, K: np.ndarray, n: int = 8, seed: int = 3) -> list[np.ndarray]:
    """Closed-chain states for the engine's checks: object poses near the simulate block's (or
    the closure of q = 0), joint rates consistent with a random object twist, spring
    deflections up to 0.02 rad, motor rates up to 1 rad/s."""
    rng = np.random.default_rng(seed)
    cc = model.closed_chain
    k = len(cc.rows)
    sim = system.simulation
    y0 = np.asarray(sim.object_pose, float) if sim is not None and sim.object_pose is not None else None
    q_guess = np.asarray(sim.q0, float) if sim is not None else np.zeros(model.nq)
    if y0 is None:
        y0 = np.array(ca.Function("y", [model.sym.q], [cc.y])(q_guess).full()).ravel()
    Jth = ca.Function("Jth", [model.sym.q], [ca.vertcat(*cc.J_theta)])
    out = []
    for _ in range(n):
        y = y0 + rng.uniform(-0.05, 0.05, k)
        q = closure(system, y, q_guess, model=model)
        qd = np.array(Jth(q).full()) @ rng.uniform(-0.5, 0.5, k)
        nq = model.nq
        out.append(np.concatenate([q, qd, q + rng.uniform(-0.02, 0.02, nq), rng.uniform(-1, 1, nq)]))
    return out


def _raw(system: System, model: Model, K: np.ndarray, Jr: np.ndarray):
    """The raw system for the engine (MX): the constrained links solved as one KKT system in
    (qdd, nu', lambda) -- not by the elimination of the closed form -- and the outputs [object
    pose; R_k' ((I - G^+ G) lambda)_0]."""
    cc, s = model.closed_chain, model.sym
    k, nq = len(cc.rows), model.nq
    parts = [cc.y, cc.R_o, cc.Mo, cc.bo, cc.G] + list(cc.P_J) + list(cc.PX) + list(cc.acc0) \
        + list(cc.M_arm) + list(cc.nle_arm)
    F = ca.Function("cc", [s.q, s.qd], parts)
    xs = ca.MX.sym("x", 4 * nq)
    q, qd, th, thd = xs[:nq], xs[nq:2 * nq], xs[2 * nq:3 * nq], xs[3 * nq:]
    vals = F(q, qd)
    y, R_o, Mo, bo, G = vals[:5]
    PJ, PX, acc0, Marm, nle = (vals[5 + 2 * j:7 + 2 * j] for j in range(5))
    spring = K * (th - q)
    n0 = int(cc.P_J[0].shape[1])
    n1 = nq - n0
    Z = ca.MX.zeros
    # unknowns [qdd_0; qdd_1; a; lambda_0; lambda_1]:
    #   M_i qdd_i + (P J_i)' lambda_i = s_i - nle_i,  Mo a - G lambda = -bo,  P J_i qdd_i - PX_i a = acc0_i
    KKT = ca.blockcat([[Marm[0], Z(n0, n1), Z(n0, k), PJ[0].T, Z(n0, k)],
                       [Z(n1, n0), Marm[1], Z(n1, k), Z(n1, k), PJ[1].T],
                       [Z(k, n0), Z(k, n1), Mo, -PX[0].T, -PX[1].T],
                       [PJ[0], Z(k, n1), -PX[0], Z(k, k), Z(k, k)],
                       [Z(k, n0), PJ[1], -PX[1], Z(k, k), Z(k, k)]])
    rhs = ca.vertcat(spring[:n0] - nle[0], spring[n0:] - nle[1], -bo, acc0[0], acc0[1])
    sol = ca.solve(KKT, rhs)
    qdd, lam = sol[:nq], sol[nq + k:]
    lam_int = lam - ca.mtimes(G.T, ca.solve(ca.mtimes(G, G.T), ca.mtimes(G, lam)))
    R6 = ca.diagcat(R_o, R_o)
    Rk = R6[cc.rows, cc.rows]
    h = ca.vertcat(y, ca.mtimes(Rk.T, lam_int[:k]))
    f = ca.vertcat(qd, qdd, thd, -spring / Jr)
    g = ca.vertcat(ca.MX.zeros(3 * nq, nq), ca.MX(ca.DM(np.diag(1 / Jr))))
    return xs, f, g, h


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """The flexible two-arm closed-chain law of :mod:`mac.laws.flexible_closed_chain`."""
    where = system.path or "<memory>"
    if len(system.arms) != 2:
        raise DescribeError(where, "arms", f"the flexible closed chain regulates arm 0's internal wrench, which "
                            f"fixes the others' for two arms only; this file has {len(system.arms)}")
    K, Jr = flexible_constants(system)
    cc, s = model.closed_chain, model.sym
    k, n = len(cc.rows), model.nq
    q, qd = s.q, s.qd
    th, thd = ca.SX.sym("theta", n), ca.SX.sym("theta_d", n)
    a, f = ca.SX.sym("a", k), ca.SX.sym("f", k)
    ad, fd = ca.SX.sym("a_d", k), ca.SX.sym("f_d", k)
    wa, wf = ca.SX.sym("w_a", k), ca.SX.sym("w_f", k)
    w = ca.vertcat(wa, wf)
    p, pd = ca.vertcat(a, f), ca.vertcat(ad, fd)
    Phi, qdd = _phi(cc, model, system, q, qd, a, f)
    Phi0 = ca.substitute(Phi, p, ca.SX.zeros(2 * k))
    spring = K * (th - q)
    p_val = _h_inverse(cc, model, spring - Phi0)
    D1 = jet_derivative(Phi, [q, qd], [qd, qdd])  # at fixed p
    pd_val = _h_inverse(cc, model, K * (thd - qd) - ca.substitute(D1, p, p_val))
    # the object pose's jet along the joints: d/dt (q, qd, a, a') = (qd, qdd, a', w_a)
    D = lambda e: jet_derivative(e, [q, qd, a, ad], [qd, qdd, ad, wa])
    y1 = D(cc.y)
    y2 = D(y1)
    y3 = D(y2)
    y4 = D(y3)
    sub = lambda e: ca.substitute(ca.substitute(e, pd, pd_val), p, p_val)
    zpose = ca.horzcat(cc.y, y1, sub(y2), sub(ca.substitute(y3, wa, ca.SX.zeros(k))))
    T = ca.vertcat(ca.vec(zpose.T), ca.vec(ca.horzcat(p_val[k:], pd_val[k:]).T))
    A_pose = ca.jacobian(y4, wa)
    A = ca.diagcat(sub(A_pose), ca.SX.eye(k))
    b = ca.vertcat(sub(ca.substitute(y4, wa, ca.SX.zeros(k))), ca.SX.zeros(k))
    # u = Jr (qdd + K^-1 Phi'') + K (theta - q), Phi'' along (q, qd, p, p', w)
    Phi1 = jet_derivative(Phi, [q, qd, p], [qd, qdd, pd])
    Phi2 = jet_derivative(Phi1, [q, qd, p, pd], [qd, qdd, pd, w])
    U = Jr * (qdd + Phi2 / K) + spring
    aux, aux_val = ca.vertcat(p, pd), ca.vertcat(p_val, pd_val)
    xs, f_raw, g_raw, h = _raw(system, model, K, Jr)
    lin = engine_checked(model, ca.vertcat(q, qd, th, thd), T, A, b, U, w, aux, aux_val, xs, f_raw, g_raw,
                         _samples(system, model, K), warn, h=h)
    # the systems Phi and H^-1 solve in closed form: each arm's Jacobian P J_i (and P J_i'),
    # the balancing grasp PX_1', the grasp's G G' and the chain's inertia D; near an arm's
    # singularity the torque grows as 1 / sigma_min(P J_i), so the tick is flagged there
    mats = [*cc.P_J, cc.PX[1].T, ca.mtimes(cc.G, cc.G.T), cc.D]
    cond = rcond(mats[0])
    for M in mats[1:]:
        cond = ca.fmin(cond, rcond(M))
    names = state_names(n, ("q", "qd", "theta", "theta_d"))
    angles = np.r_[[0, 0, 1] if k == 3 else [0, 0, 0, 1, 1, 1], np.zeros(k)].astype(int)
    return ControlLaw(q, qd, lin.A, lin.b, lin.T, lin, U=U, w=w, aux=aux, aux_val=aux_val, solve_cond=cond,
                      xe=ca.vertcat(th, thd), state_names=names, angles=angles,
                      input_doc="link-side motor torques u (N m), every arm's joints in file order",
                      state_doc="x = [q, qd, theta, theta_d] (link angles, rad; rates, rad/s; motor "
                                "angles / G, rad; their rates, rad/s) of every arm",
                      output_doc="the object pose (x, y, yaw: m, rad; or x, y, z, yaw, pitch, roll), then "
                                 "arm 0's internal contact wrench in object axes (N, N m)")
