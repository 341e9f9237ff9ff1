"""``formulation: closed_chain``: m arms rigidly holding one object, the object pose the
output (000, eq. 3-12; 001, eq. 32-34; 002, eq. 7-8 and 36-37).

Generalized velocities are the object twist nu; the engine linearizes the object-pose output
(A = Gamma(y), the Euler-rate map) and the closed forms below are checked against it; the
generalized force is distributed over the joints by the minimum weighted-energy law or with
a commanded internal wrench.
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ...describe import System
from ...linearize import AffineSystem, LinearizationError, linearize
from ...model import (ClosedChainModel, Model, euler_rate_map, euler_rates_from_omega, output_kinematics, zyx_sin_cos,
                     product, rnea, solve)
from ..base import Blocks, ControlLaw, sample_states

__all__ = ["build", "closed_chain_torque", "closed_chain_torque_from_blocks", "grasp_gram", "grasp_inverse",
           "internal_wrench_command", "load_distribution", "minimum_energy_torque", "object_output"]


def _object_samples(system: System, n: int = 16, seed: int = 0) -> list[np.ndarray]:
    """Random object states (pose, twist) off the ZYX singularity, for the engine's checks."""
    rng = np.random.default_rng(seed)
    k = 3 if system.task.orientation == "planar" else 6
    out = []
    for _ in range(n):
        y = rng.uniform(-1, 1, k)
        if k == 6:
            y[4] = rng.uniform(-1.2, 1.2)
        out.append(np.concatenate([y, rng.uniform(-1, 1, k)]))
    return out


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """Linearize the object-pose output and express the feedback in the joints' (q, qd)."""
    s = model.sym
    # closed chain: outputs = object pose y, state = (y, nu) with y' = Gamma(y) nu, nu' = w
    cc = model.closed_chain
    k = int(cc.y.numel())
    ys, ns = ca.SX.sym("y", k), ca.SX.sym("nu", k)
    if k == 6:
        ydot = ca.vertcat(ns[:3], euler_rates_from_omega(ys[3:], ns[3:]))
    else:
        ydot = ns
    aff = AffineSystem(x=ca.vertcat(ys, ns), f=ca.vertcat(ydot, ca.SX.zeros(k)),
                       g=ca.vertcat(ca.SX.zeros(k, k), ca.SX.eye(k)), h=ys)
    lin = linearize(aff, _object_samples(system), warn=warn)
    at_joints = ca.Function("at", [aff.x], [lin.A, lin.b, lin.T])(ca.vertcat(cc.y, cc.nu_))
    # the same A, b, T straight from the object rotation (no sin(atan2(...))), and A^-1
    T, A, b, A_inv, A_cond = _checked_object_output(system, model, at_joints)
    w = ca.SX.sym("w", k)
    if system.controller.options.internal_wrench == "free":
        # tau is affine in w; emitted as u(q, qd, w), cheaper than forming N (nu x k) and d
        tau = closed_chain_torque(cc, system, w)
        return ControlLaw(s.q, s.qd, A, b, T, lin, U=tau, w=w, A_inv=A_inv, A_cond=A_cond)
    if cc.redundant or cc.hinge_axes is not None:
        return _redundant(system, model, lin, T, A, b, A_inv, A_cond, w)
    # the internal-wrench law: each arm's joint accelerations by the runtime's LU, the grasp's
    # pseudo-inverse in closed form
    K, P, c = list(cc.P_J), list(cc.PX), list(cc.acc0)
    m, n = len(K), model.nq
    blocks = Blocks(K, P, c, x=ca.SX.sym("x", m * k), K_sym=ca.SX.sym("K", m * k * k),
                    P_sym=ca.SX.sym("P", m * k * k))
    lam = ca.vertcat(*internal_wrench_command(cc, system))
    # aux = [cos q; sin q; internal wrench commands (m k); (G G')^-1; Mo; bo], for u
    aux_val = ca.vertcat(ca.cos(s.q), ca.sin(s.q), lam, ca.vec(grasp_inverse(cc)), ca.vec(cc.Mo), cc.bo)
    aux = ca.SX.sym("aux", aux_val.numel())
    o = 2 * n + m * k
    tau = closed_chain_torque_from_blocks(
        system, s.q, s.qd, w, blocks.x, blocks.K_sym, blocks.P_sym, aux[2 * n:o],
        ca.reshape(aux[o:o + k * k], k, k), ca.reshape(aux[o + k * k:o + 2 * k * k], k, k),
        aux[o + 2 * k * k:], cs=aux[:2 * n])
    return ControlLaw(s.q, s.qd, A, b, T, lin, U=tau, w=w, aux=aux, aux_val=aux_val, blocks=blocks,
                      A_inv=A_inv, A_cond=A_cond)


def self_motion_damping(system: System, model: Model) -> list:
    """Per arm, the joint-acceleration term H_i its null space takes: -null_damping theta_i'
    for an arm with more joints than the object's k coordinates (000, eq. 12, as a redundant
    single arm's), None for the others."""
    k = len(model.closed_chain.rows)
    c = float(system.controller.options.null_damping)
    return [-c * model.sym.qd[model.arm_slice(a.name)] if a.nq > k else None for a in system.arms]


def _redundant(system: System, model: Model, lin, T, A, b, A_inv, A_cond, w) -> ControlLaw:
    """The internal-wrench law of a redundant chain (issue 14): every arm i with n_i > k
    joints takes the joint accelerations

        theta_i'' = J_i^+ (PX_i w + acc0_i) + (I - J_i^+ J_i) H_i,   H_i = -null_damping theta_i'

    (J_i = P J_i, k x n_i of full row rank; 000, eq. 12 per arm), computed as
    theta_i'' = J_i' x_i + H_i with x_i from the square block ``(J_i J_i') x_i = PX_i w +
    acc0_i - J_i H_i`` that the runtime's LU solves like a non-redundant arm's ``J_i x_i =
    ...``.  Then tau_i = M_i theta_i'' + nle_i + J_i' lambda_i with the same contact wrenches
    lambda = G^+ (Mo w + bo) + lambda_cmd as a non-redundant chain.  With these torques
    (theta'', nu' = w, lambda) solves the arms' and the object's equations of motion and the
    closure's second derivative, so the object follows w exactly and each arm's self-motion
    obeys d/dt (N_i theta_i') = N_i' theta_i' - null_damping N_i theta_i' (N_i = I - J_i^+ J_i).

    Hinge grasps (``object.grasps.<arm>.joint``, the arm's last joint passive) take this path
    too: their contact wrench loses the moment about the axis, lambda_i = Q_i PX_i mu with
    (sum PX_i' Q_i PX_i) mu = Mo w + bo (:func:`hinge_projectors`), so the hinge needs no
    torque, and u writes 0 for it.
    """
    cc, s = model.closed_chain, model.sym
    k, m, n = len(cc.rows), len(system.arms), model.nq
    H = self_motion_damping(system, model)
    K, P, c = [], list(cc.PX), []
    for J, a0, h in zip(cc.P_J, cc.acc0, H):
        if h is None:
            K.append(J)
            c.append(a0)
        else:
            K.append(ca.mtimes(J, J.T))
            c.append(a0 - ca.mtimes(J, h))
    # J_i J_i' is symmetric positive definite (J_i of full row rank): LDL' in the runtime
    blocks = Blocks(K, P, c, x=ca.SX.sym("x", m * k), K_sym=ca.SX.sym("K", m * k * k),
                    P_sym=ca.SX.sym("P", m * k * k), spd=tuple(h is not None for h in H))
    lam = ca.vertcat(*internal_wrench_command(cc, system))
    # aux = [cos q; sin q; internal wrench commands (m k); (G_S G_S')^-1; Mo; bo; J_i of every
    # redundant arm (k x n_i, column-major); the world axis of every hinge grasp (3)]
    Js = [ca.vec(J) for J, h in zip(cc.P_J, H) if h is not None]
    axes = [u for u in (cc.hinge_axes or []) if u is not None]
    aux_val = ca.vertcat(ca.cos(s.q), ca.sin(s.q), lam, ca.vec(grasp_inverse(cc, hinges=True)), ca.vec(cc.Mo),
                         cc.bo, *Js, *axes)
    aux = ca.SX.sym("aux", aux_val.numel())
    o = 2 * n + m * k
    o2 = o + 2 * k * k + k
    J_red, off = [], o2
    for a, h in zip(system.arms, H):
        if h is None:
            J_red.append(None)
        else:
            J_red.append(ca.reshape(aux[off:off + k * a.nq], k, a.nq))
            off += k * a.nq
    hinge = None
    if cc.hinge_axes is not None:
        hinge = []
        for u in cc.hinge_axes:
            hinge.append(None if u is None else aux[off:off + 3])
            off += 0 if u is None else 3
    tau = closed_chain_torque_from_blocks(
        system, s.q, s.qd, w, blocks.x, blocks.K_sym, blocks.P_sym, aux[2 * n:o],
        ca.reshape(aux[o:o + k * k], k, k), ca.reshape(aux[o + k * k:o + 2 * k * k], k, k),
        aux[o + 2 * k * k:o2], cs=aux[:2 * n], J_red=J_red, H=H, hinge=hinge)
    return ControlLaw(s.q, s.qd, A, b, T, lin, U=tau, w=w, aux=aux, aux_val=aux_val, blocks=blocks,
                      A_inv=A_inv, A_cond=A_cond)


def _checked_object_output(system: System, model: Model, derived) -> tuple[ca.SX, ...]:
    """:func:`mac.model.object_output`, checked against the engine's T, A, b (carried to the
    joint state) at sample joint states, and A^-1 against A."""
    T, A, b, A_inv, cond = object_output(model.closed_chain, system.task.orientation)
    s = model.sym
    fn = ca.Function("check", [s.q, s.qd], [derived[2], derived[0], derived[1], T, A, b, ca.mtimes(A_inv, A)])
    for x in sample_states(system, 8):
        n = model.nq
        v = [np.array(e.full()) for e in fn(x[:n], x[n:])]
        for name, d, c in zip("TAb", v[:3], v[3:6]):
            if np.all(np.isfinite(d)) and not np.allclose(c, d, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(d).max())):
                raise LinearizationError(f"the object's closed form of {name} differs from the engine's")
        if np.all(np.isfinite(v[6])) and not np.allclose(v[6], np.eye(len(v[6])), atol=1e-9):
            raise LinearizationError("the closed form of A^-1 is not the inverse of A")
    return T, A, b, A_inv, cond


def load_distribution(cc: ClosedChainModel, system: System) -> tuple[ca.SX, ca.SX]:
    """W^-1 B' (nu, k) and B W^-1 B' (k, k) of the minimum weighted-energy distribution (002,
    eq. 36-37), W = ``controller.load_weights``; built once per chain model (the law's solve and
    its conditioning estimate use the same matrix, :func:`mac.model.numeric_solves`)."""
    if "load" not in cc.shared:
        opts = system.controller.options
        W = np.ones(cc.B.shape[1]) if opts.load_weights is None else np.asarray(opts.load_weights, dtype=float)
        Winv = ca.DM(np.diag(1.0 / W))  # no weights given: W = I, the minimum-norm distribution
        BW = ca.mtimes(Winv, cc.B.T)
        cc.shared["load"] = (BW, product(cc.B, BW))
    return cc.shared["load"]


def minimum_energy_torque(cc: ClosedChainModel, system: System, F: ca.SX) -> ca.SX:
    """The joint torques of least weighted energy whose generalized force is F:
    ``tau = W^-1 B' (B W^-1 B')^-1 F`` (002, eq. 36-37), W = ``controller.load_weights``."""
    BW, BWB = load_distribution(cc, system)
    return ca.mtimes(BW, solve(BWB, F))


def closed_chain_torque(cc: ClosedChainModel, system: System, w: ca.SX, object_wrench: ca.SX | None = None) -> ca.SX:
    """Joint torques (nu,) that give the object the generalized acceleration w = nu'.

    The generalized force F = D w + E is distributed over the joints (000, eq. 12):

    * ``internal_wrench: free``: the minimum weighted-energy distribution
      ``tau = W^-1 B' (B W^-1 B')^-1 F`` (002, eq. 36-37);
    * otherwise the null-space term of the same law is chosen so that the contact wrenches'
      internal part (the null space of the grasp matrix G, taken with its Moore-Penrose
      inverse) equals the commanded internal wrench.  The torques are then
      ``tau_i = M_i theta_i'' + nle_i + (P J_i)' lambda_i`` with
      ``lambda = G^+ (Mo w + bo) + lambda_cmd``; their image B tau is still F, and W drops out.

    `object_wrench` (k,), generalized force coordinates: a further wrench the arms must
    supply to the object besides Mo w + bo (the reaction of a surface it presses on: J_phi'
    f_n, 002 eq. 11); then B tau = F + object_wrench.
    """
    opts = system.controller.options
    internal = opts.internal_wrench
    if internal == "free":
        F = ca.mtimes(cc.D, w) + cc.E
        return minimum_energy_torque(cc, system, F if object_wrench is None else F + object_wrench)
    k = len(cc.rows)
    bo = cc.bo if object_wrench is None else cc.bo + object_wrench
    if cc.hinge_axes is None:
        Gp = ca.mtimes(cc.G.T, solve(grasp_gram(cc), ca.mtimes(cc.Mo, w) + bo))
    else:
        # hinge grasps transmit no moment about their axes: lambda_i = Q_i PX_i mu with
        # (sum PX_i' Q_i PX_i) mu = Mo w + bo, the minimum-norm wrenches in that subspace
        Qs = hinge_projectors(cc)
        GQ = sum((ca.mtimes([X.T, Q, X]) for X, Q in zip(cc.PX, Qs)), ca.SX.zeros(k, k))
        mu = solve(GQ, ca.mtimes(cc.Mo, w) + bo)
        Gp = ca.vertcat(*[ca.mtimes([Q, X, mu]) for X, Q in zip(cc.PX, Qs)])
    taus = []
    for i, lam_cmd in enumerate(internal_wrench_command(cc, system)):
        lam = Gp[i * k:(i + 1) * k] + lam_cmd
        # one right-hand side: (P J_i) theta_i'' = PX_i w + acc0_i (no J_theta columns needed)
        a = system.arms[i]
        if a.nq > k:
            # redundant arm: the minimum-norm solution plus the damped self-motion (000, eq. 12)
            J = cc.P_J[i]
            h = -float(system.controller.options.null_damping) * cc.theta_d[_arm_slice(system, i)]
            r = ca.mtimes(cc.PX[i], w) + cc.acc0[i] - ca.mtimes(J, h)
            tdd = ca.mtimes(J.T, ca.solve(ca.mtimes(J, J.T), r)) + h
        else:
            tdd = solve(cc.P_J[i], ca.mtimes(cc.PX[i], w) + cc.acc0[i])
        taus.append(ca.mtimes(cc.M_arm[i], tdd) + cc.nle_arm[i] + ca.mtimes(cc.P_J[i].T, lam))
    return ca.vertcat(*taus)


def grasp_gram(cc: ClosedChainModel) -> ca.SX:
    """G G' (k, k) of the grasp matrix, built once per chain model (as :func:`load_distribution`)."""
    if "grasp" not in cc.shared:
        cc.shared["grasp"] = ca.mtimes(cc.G, cc.G.T)
    return cc.shared["grasp"]


def _arm_slice(system: System, i: int) -> slice:
    start = sum(a.nq for a in system.arms[:i])
    return slice(start, start + system.arms[i].nq)


def internal_wrench_command(cc: ClosedChainModel, system: System) -> list:
    """Each arm's commanded internal contact wrench, world axes, in-plane rows (k,) SX:
    ``controller.internal_wrench`` is given in object axes (zero when absent)."""
    internal = system.controller.options.internal_wrench
    P = ca.DM(np.eye(6)[cc.rows])
    out = []
    for a in system.arms:
        f = np.asarray(internal.get(a.name, np.zeros(6)), dtype=float) if internal else np.zeros(6)
        out.append(ca.mtimes(P, ca.vertcat(ca.mtimes(cc.R_o, ca.DM(f[:3])), ca.mtimes(cc.R_o, ca.DM(f[3:])))))
    return out


def object_output(cc: ClosedChainModel, orientation: str) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """The object-coordinate linearization in closed form, in the joint state, and A^-1.

    The outputs y (object pose) have y' = A nu with A = blockdiag(I, E(e)^-1) (ZYX) or I
    (planar), so with nu' = w: y'' = A w + b, b = [0; -E^-1 E' e'].  Built from R_o by
    :func:`output_kinematics` (no trigonometric call of the angles), and A^-1 =
    blockdiag(I, E(e)) needs no factorization at run time.

    Returns
    -------
    T, A, b, A_inv : SX (2k,), (k, k), (k,), (k, k)
    cond : SX (1,)
        Conditioning estimate of A: cos b (|det E| of E's unit columns; 1 in the plane),
        which goes to 0 at the pitch +-90 deg singularity while A^-1 stays finite.
    """
    k = len(cc.rows)
    if orientation == "planar":
        A = ca.DM.eye(k)
        b = ca.DM.zeros(k)
        A_inv = A
        cond = ca.DM(1.0)
    else:
        _, A, b, _ = output_kinematics(cc.R_o, cc.y[:3], ca.DM.eye(6), ca.DM.zeros(6), cc.nu_, orientation)
        A_inv = ca.diagcat(ca.DM.eye(3), euler_rate_map(cc.R_o))
        cond = zyx_sin_cos(cc.R_o)[3]
    T = ca.vec(ca.horzcat(cc.y, ca.mtimes(A, cc.nu_)).T)
    return T, ca.SX(A), ca.SX(b), ca.SX(A_inv), ca.SX(cond)


def hinge_projectors(cc: ClosedChainModel) -> list:
    """Per arm, Q_i (k, k) onto the wrenches its grasp transmits: I for a rigid grasp,
    blockdiag(I, I - u u') for a hinge of world axis u (no moment about it)."""
    k = len(cc.rows)
    out = []
    for u in (cc.hinge_axes or [None] * len(cc.PX)):
        if u is None:
            out.append(ca.SX.eye(k))
        else:
            out.append(ca.diagcat(ca.SX.eye(3), ca.SX.eye(3) - ca.mtimes(u, u.T)))
    return out


def grasp_inverse(cc: ClosedChainModel, hinges: bool = False) -> ca.SX:
    """(G G')^-1, SX (k, k), in closed form, so that G^+ = G' (G G')^-1 needs no solve.

    G' stacks PX_i = [I -S(r_i); 0 I] (in-plane rows), so G G' = sum PX_i' PX_i has the
    translational block m I (m arms); the rest follows by its Schur complement
    Sc = C - B' B / m, which is positive definite (the grasp's parallel-axis sum), inverted
    by cofactors (3 x 3, or 1 x 1 in the plane).  With `hinges` (and hinge grasps in `cc`)
    it is (sum PX_i' Q_i PX_i)^-1 with :func:`hinge_projectors`' Q_i, whose rotational
    blocks I - u u' leave the translational block m I.
    """
    if hinges and cc.hinge_axes is not None:
        k = len(cc.rows)
        GG = sum((ca.mtimes([X.T, Q, X]) for X, Q in zip(cc.PX, hinge_projectors(cc))), ca.SX.zeros(k, k))
    else:
        GG = sum((ca.mtimes(X.T, X) for X in cc.PX[1:]), ca.mtimes(cc.PX[0].T, cc.PX[0]))
    m = float(len(cc.PX))
    kt = 2 if len(cc.rows) == 3 else 3
    top = GG[:kt, :kt]
    if not (top.is_constant() and np.allclose(np.array(ca.DM(top)), m * np.eye(kt))):
        raise ValueError("the translational block of G G' is not m I")  # PX_i would not be [I -S; 0 I]
    B, C = GG[:kt, kt:], GG[kt:, kt:]
    Sc = C - ca.mtimes(B.T, B) / m
    if Sc.shape[0] == 1:
        Si = 1 / Sc
    else:
        cof = ca.SX(3, 3)
        for i in range(3):
            for j in range(3):
                r, c = [a for a in range(3) if a != i], [a for a in range(3) if a != j]
                cof[j, i] = (-1) ** (i + j) * (Sc[r[0], c[0]] * Sc[r[1], c[1]] - Sc[r[0], c[1]] * Sc[r[1], c[0]])
        Si = cof / (Sc[0, 0] * cof[0, 0] + Sc[0, 1] * cof[1, 0] + Sc[0, 2] * cof[2, 0])
    BSi = ca.mtimes(B, Si)
    return ca.vertcat(ca.horzcat(ca.DM.eye(kt) / m + ca.mtimes(BSi, B.T) / m ** 2, -BSi / m),
                      ca.horzcat(-BSi.T / m, Si))


def closed_chain_torque_from_blocks(system: System, q, qd, w, x, K, P, lam_cmd, Ginv, Mo, bo,
                                    cs=None, J_red=None, H=None, hinge=None) -> ca.SX:
    """tau_i = M_i theta_i'' + nle_i + (P J_i)' (PX_i mu + lam_cmd_i) with theta_i'' = x_i the
    solutions of ``(P J_i) theta_i'' = PX_i w + acc0_i`` (ClosedChainModel.P_J, PX, acc0) and mu = (G G')^-1 (Mo w + bo) (000, eq. 12):
    one Newton-Euler pass per arm with qdd = x_i, no M_i formed.

    Parameters
    ----------
    system : System
    q, qd : SX (nq,)
    w : SX (k,)
        Object acceleration.
    x : SX (m k,)
        Solutions of the m block systems, stacked.
    K, P : SX (m k k,)
        The block matrices, each column-major, stacked.
    lam_cmd : SX (m k,)
        Commanded internal contact wrenches (:func:`internal_wrench_command`), stacked.
    Ginv, Mo, bo : SX (k, k), (k, k), (k,)
        :func:`grasp_inverse` and the object's inertia and bias.
    cs : SX (2 nq,) or None
        [cos q; sin q] if known.
    J_red, H : lists of SX (k, n_i) and (n_i,), or None per arm, or None
        A redundant chain (:func:`_redundant`): for an arm with J_red[i], x_i solves
        ``(J_i J_i') x_i = ...`` and theta_i'' = J_i' x_i + H_i, the contact wrench acting
        through J_i too.
    hinge : list of SX (3,) or None per arm, or None
        The world axis of each hinge grasp: its contact wrench loses the moment about the
        axis (Q_i PX_i mu) and its passive joint (the arm's last) gets torque 0.
    """
    m = len(system.arms)
    k = int(x.numel()) // m
    nq = int(q.numel())
    mu = ca.mtimes(Ginv, ca.mtimes(Mo, w) + bo)
    taus, start = [], 0
    for i, a in enumerate(system.arms):
        idx = list(range(start, start + a.nq))
        start += a.nq
        Ki = ca.reshape(K[i * k * k:(i + 1) * k * k], k, k)
        Pi = ca.reshape(P[i * k * k:(i + 1) * k * k], k, k)
        cs_i = None if cs is None else ca.vertcat(cs[idx], cs[[nq + j for j in idx]])
        lam = ca.mtimes(Pi, mu) + lam_cmd[i * k:(i + 1) * k]
        u = None if hinge is None else hinge[i]
        if u is not None:
            # Q_i PX_i mu: no moment about the hinge axis (the command has none, describe checks)
            pm = ca.mtimes(Pi, mu)
            lam = pm - ca.vertcat(ca.SX.zeros(3), u * ca.dot(u, pm[3:])) + lam_cmd[i * k:(i + 1) * k]
        if J_red is not None and J_red[i] is not None:
            Ji = J_red[i]
            qdd = ca.mtimes(Ji.T, x[i * k:(i + 1) * k]) + H[i]
            t = rnea(a, q[idx], qd[idx], qdd, system.gravity, cs=cs_i) + ca.mtimes(Ji.T, lam)
            if u is not None:
                t = ca.vertcat(t[:a.nq - 1], 0)  # the passive hinge: zero torque by construction
            taus.append(t)
            continue
        t = rnea(a, q[idx], qd[idx], x[i * k:(i + 1) * k], system.gravity, cs=cs_i) + ca.mtimes(Ki.T, lam)
        if u is not None:
            t = ca.vertcat(t[:a.nq - 1], 0)
        taus.append(t)
    return ca.vertcat(*taus)
