"""The inertial-parameter regressor: the dynamics are linear in the bodies' inertial parameters.

Su & Stepanenko's adaptive sliding-mode law (seed 003) estimates the parameters alpha of the
arms and the held object from a regressor Y with (003, eq. 20-21 and Property 2.3)

    D_o(X_o) v' + B_o(X_o, X_o') v + G_o(X_o) = Y(X_o, X_o', v, v') alpha,

the reference trajectory's v, v' in place of the measured rates for the law (003, eq. 34, 37).

Parameters
----------
Every body has the 10 standard parameters in Pinocchio's order
(``pinocchio.Inertia.toDynamicParameters``):

    [m, m c_x, m c_y, m c_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]

(kg, kg m, kg m^2): mass, first moment and the rotational inertia about the body frame's
origin, body-frame axes.  A link's body frame is its joint frame (:class:`mac.describe.Joint`:
for a URDF arm, Pinocchio's joint frame; for a DH arm, the frame mac hands to Pinocchio in
:func:`mac.harness.reference.add_chain`); the object's is the object frame.  A joint's armature
(reflected rotor inertia) is a known constant, not a parameter: the regressor leaves it out,
and :func:`closed_chain_known` returns its share of the closed chain's dynamics.

Single arm
----------
:func:`arm_dynamics` is :func:`mac.model.rnea` with the parameters taken from a vector;
:func:`arm_regressor` is its Jacobian in them, exact because rnea is linear in them:
``rnea(q, qd, qdd) = arm_regressor(q, qd, qdd) @ body_parameters(arm) + armature * qdd``.

Closed chain
------------
m arms rigidly holding one object, in the object coordinates of
:class:`mac.model.ClosedChainModel` (generalized velocity nu = the object twist, k = 6, or 3
in the plane).  With theta_i'' = J_theta_i nu' + dd0_i in the closed chain,

    F(a; alpha) = sum_i J_theta_i' rnea_i(theta_i, theta_i', J_theta_i a + dd0_i; alpha_i)
                  + Mo(alpha_o) a + bo(alpha_o) = D(alpha) a + E(alpha),

the closed chain's generalized inertia D and bias E of :func:`mac.model.closed_chain_model`
(003, eq. 24: D_o, B_o X_o' + G_o).  G = E at zero joint rates.  The velocity term is split as

    C(nu) v := 1/2 (dE / d theta') J_theta v,

so that C(nu) nu = E - G: E - G is a quadratic form Q(theta', theta') in the joint rates
(homogeneous of degree 2), dE/dtheta' w = 2 Q(theta', w), and J_theta nu = theta' in the
closed chain.  This is *not* the Christoffel factorization (for which D' - 2 C would be skew,
003 Property 2.3, 2)): it is the symmetric polarization of the quadratic form, which is linear
in the parameters as well and needs no derivative of D.  The law's skew-symmetry argument
needs the Christoffel C; this one serves the regressor identity Y alpha = D a + C v + G.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .describe import Arm, Joint, System
from .model import Model, chain_coriolis, chain_gravity, rnea

__all__ = ["link_parameters", "body_parameters", "object_parameters", "closed_chain_parameters",
           "arm_dynamics", "arm_regressor", "closed_chain_dynamics", "closed_chain_regressor",
           "closed_chain_known", "closed_chain_split"]

#: parameters per body
NP = 10


def _standard(mass: float, com: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """[m, m c, Io (xx, xy, yy, xz, yz, zz)] of a body of `mass` (kg), centre of mass `com`
    (m) and rotational inertia `inertia` (kg m^2) about it, all in one frame."""
    c = np.asarray(com, dtype=float)
    Io = np.asarray(inertia, dtype=float) + mass * (c @ c * np.eye(3) - np.outer(c, c))  # parallel axes
    return np.array([mass, *(mass * c), Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]])


def link_parameters(joint: Joint) -> np.ndarray:
    """The 10 standard parameters of the body a joint carries, in its joint frame.

    Parameters
    ----------
    joint : Joint

    Returns
    -------
    ndarray (10,)
        [m, m c_x, m c_y, m c_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] (kg, kg m, kg m^2), the
        inertia about the joint-frame origin (Pinocchio's ``toDynamicParameters`` order).
    """
    return _standard(joint.mass, joint.com, joint.inertia)


def body_parameters(arm: Arm) -> np.ndarray:
    """The links' parameters of `arm`, root to tip.

    Returns
    -------
    ndarray (10 n,)
        :func:`link_parameters` of every joint, stacked (003, eq. 20: alpha_i).
    """
    return np.concatenate([link_parameters(j) for j in arm.joints]) if arm.joints else np.zeros(0)


def object_parameters(system: System) -> np.ndarray:
    """The held object's 10 standard parameters in the object frame.

    Returns
    -------
    ndarray (10,)
        [m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] (kg, kg m, kg m^2), the inertia about the
        object frame's origin, object-frame axes.
    """
    obj = system.object
    if obj is None:
        raise ValueError("object_parameters: the system holds no object")
    return _standard(obj.mass, obj.com, obj.inertia)


def closed_chain_parameters(system: System) -> np.ndarray:
    """The stacked nominal alpha of a closed chain: every arm's links in file order, then the
    object (003, eq. 37: alpha_o).

    Returns
    -------
    ndarray (10 N_links + 10,)
    """
    return np.concatenate([body_parameters(a) for a in system.arms] + [object_parameters(system)])


# ----------------------------------------------------------------------------- single arm

def arm_dynamics(arm: Arm, q, qd, qdd, gravity, params):
    """Inverse dynamics of `arm` with its links' parameters taken from `params`.

    Parameters
    ----------
    arm : Arm
    q, qd, qdd : SX or array (n,)
        Joint coordinates (rad, m), rates and accelerations.
    gravity : array (3,)
        World gravity, m/s^2.
    params : SX or array (10 n,)
        Links' parameters (:func:`body_parameters` order).

    Returns
    -------
    SX (n, 1)
        M(q; p) qdd + C(q, qd; p) qd + G(q; p), N m / N, the (known) armature included.
    """
    if not isinstance(params, (ca.SX, ca.MX, ca.DM)):
        params = ca.DM(np.asarray(params, dtype=float).reshape(-1))
    if params.numel() != NP * arm.nq:
        raise ValueError(f"arm_dynamics: expected {NP * arm.nq} parameters for arm '{arm.name}'")
    return rnea(arm, q, qd, qdd, gravity, params=params)


def _linear_jacobian(expr: ca.SX, p: ca.SX, what: str) -> ca.SX:
    """d expr / d p of an expression linear in p (checked: the result must not contain p)."""
    Y = ca.jacobian(expr, p)
    if ca.depends_on(Y, p):  # pragma: no cover - a bug in the parametrization
        raise AssertionError(f"{what}: the dynamics are not linear in the parameters")
    return Y


def arm_regressor(arm: Arm, q, qd, qdd, gravity) -> ca.SX:
    """The joint-torque regressor of `arm` (003, eq. 20: Y_i).

    Parameters
    ----------
    arm : Arm
    q, qd, qdd : SX or array (n,)
    gravity : array (3,)

    Returns
    -------
    SX (n, 10 n)
        Y with rnea(q, qd, qdd) = Y @ body_parameters(arm) + armature * qdd; column block i
        belongs to link i (upper block triangular: a joint carries only the links beyond it).
    """
    p = ca.SX.sym("p", NP * arm.nq)
    return _linear_jacobian(arm_dynamics(arm, q, qd, qdd, gravity, p), p, f"arm_regressor({arm.name})")


# ----------------------------------------------------------------------------- closed chain

def _object_dynamics(R_o, w, a6, gravity, po):
    """Newton-Euler of the object at its origin, world axes, linear in its parameters.

    Parameters
    ----------
    R_o : SX (3, 3)
        Object rotation.
    w : SX (3,)
        Object angular velocity, rad/s, world axes.
    a6 : SX (6,)
        [classical acceleration of the origin (m/s^2); angular acceleration (rad/s^2)].
    gravity : array (3,)
    po : SX (10,)
        Object parameters (:func:`object_parameters`), object frame.

    Returns
    -------
    SX (6,)
        [force; moment about the origin] = Mo6 a6 + bo6: with h = R m c, Io = R I R'
        (world axes), [m a - h x alpha + w x (w x h) - m g; h x a + Io alpha + w x Io w - h x g].
    """
    g = ca.DM(np.asarray(gravity, dtype=float))
    m = po[0]
    h = ca.mtimes(R_o, po[1:4])
    Ib = ca.vertcat(ca.horzcat(po[4], po[5], po[7]), ca.horzcat(po[5], po[6], po[8]),
                    ca.horzcat(po[7], po[8], po[9]))
    Io = ca.mtimes([R_o, Ib, R_o.T])
    lin, ang = a6[:3], a6[3:]
    f = m * lin - ca.cross(h, ang) + ca.cross(w, ca.cross(w, h)) - m * g
    n = ca.cross(h, lin) + ca.mtimes(Io, ang) + ca.cross(w, ca.mtimes(Io, w)) - ca.cross(h, g)
    return ca.vertcat(f, n)


def _closed_chain_symbols(system: System, model: Model):
    """(theta, theta_d, a, v, alpha, W): W = D(alpha) a + C(alpha; nu) v + G(alpha), SX (k,)."""
    cc = model.closed_chain
    if cc is None:
        raise ValueError("closed_chain_regressor: the system holds no object (not a closed chain)")
    if cc.redundant:
        big = [a.name for a in system.arms if a.nq > len(cc.rows)]
        raise NotImplementedError(
            f"closed_chain_regressor: arm(s) {', '.join(big)} have more joints than the object's "
            f"{len(cc.rows)} coordinates (a redundant chain): the object twist does not fix their "
            "joint rates, so there is no regressor in object coordinates alone")
    if cc.dd0 is None:  # pragma: no cover - a ClosedChainModel built without the hook
        raise ValueError("closed_chain_regressor: the closed-chain model lacks dd0")
    k = len(cc.rows)
    P = ca.DM(np.eye(6)[cc.rows])
    theta, theta_d = cc.theta, cc.theta_d
    a = ca.SX.sym("a", k)
    v = ca.SX.sym("v", k)
    n_links = sum(arm.nq for arm in system.arms)
    alpha = ca.SX.sym("alpha", NP * n_links + NP)
    zero_g = np.zeros(3)
    Da, E, start = ca.SX.zeros(k), ca.SX.zeros(k), 0
    for arm, Jth, dd0 in zip(system.arms, cc.J_theta, cc.dd0):
        s = model.arm_slice(arm.name)
        p_i = alpha[NP * start:NP * (start + arm.nq)]
        start += arm.nq
        zero = ca.DM.zeros(arm.nq)
        # theta_i'' = J_theta_i nu' + dd0_i (003, eq. 21-22); M_i x = rnea_i(theta_i, 0, x) at g = 0
        Da += ca.mtimes(Jth.T, rnea(arm, theta[s], zero, ca.mtimes(Jth, a), zero_g, params=p_i))
        E += ca.mtimes(Jth.T, rnea(arm, theta[s], theta_d[s], dd0, system.gravity, params=p_i))
    # the object: its twist read through arm 0, as in closed_chain_model
    am0 = model.arms[0]
    s0 = model.arm_slice(am0.arm.name)
    w = ca.substitute([am0.twist[3:]], [am0.q, am0.qd], [theta[s0], theta_d[s0]])[0]
    po = alpha[NP * n_links:]
    Da += ca.mtimes(P, _object_dynamics(cc.R_o, ca.DM.zeros(3), ca.mtimes(P.T, a), np.zeros(3), po))
    E += ca.mtimes(P, _object_dynamics(cc.R_o, w, ca.DM.zeros(6), system.gravity, po))  # (003, eq. 24)
    # C(nu) v with C(nu) nu = E - G, the factorization of mac.model.chain_coriolis
    return theta, theta_d, a, v, alpha, Da + chain_coriolis(cc, v, E) + chain_gravity(cc, E)


def closed_chain_dynamics(system: System, model: Model) -> ca.Function:
    """The closed chain's dynamics with the parameters as an input.

    Returns
    -------
    casadi.Function
        ``W(theta, theta_d, a, v, alpha) -> (k,)`` = D(alpha) a + C(alpha; nu) v + G(alpha)
        (N, N m): theta, theta_d (nq,) joint angles and rates of the closed chain, a, v (k,) a
        generalized acceleration and velocity (m/s^2, rad/s^2; m/s, rad/s), alpha
        (10 N_links + 10,) as :func:`closed_chain_parameters`; the armature included (see
        :func:`closed_chain_known`).
    """
    theta, theta_d, a, v, alpha, W = _closed_chain_symbols(system, model)
    return ca.Function("closed_chain_dynamics", [theta, theta_d, a, v, alpha], [W],
                       ["theta", "theta_d", "a", "v", "alpha"], ["W"])


def closed_chain_regressor(system: System, model: Model) -> ca.Function:
    """The closed chain's regressor in object coordinates (003, eq. 37: Y_1).

    Parameters
    ----------
    system : System
        With an ``object`` block (a closed chain).
    model : Model
        Its model (``model.closed_chain`` a :class:`mac.model.ClosedChainModel`).

    Returns
    -------
    casadi.Function
        ``Y(theta, theta_d, a, v) -> (k, 10 N_links + 10)`` with
        Y @ alpha = D(alpha) a + C(alpha; nu) v + G(alpha) - known (known =
        :func:`closed_chain_known`, 0 without armature), alpha the stacked parameters of
        :func:`closed_chain_parameters` (arms in file order, then the object).  theta,
        theta_d (nq,) must close the chain (theta_d = J_theta nu); with v = nu, Y @ alpha =
        D a + E.  C(nu) v = 1/2 (dE/dtheta_d) J_theta v (module docstring: not Christoffel).

    Raises
    ------
    NotImplementedError
        A redundant chain (an arm with more joints than the k object coordinates).
    """
    theta, theta_d, a, v, alpha, W = _closed_chain_symbols(system, model)
    Y = _linear_jacobian(W, alpha, "closed_chain_regressor")
    return ca.Function("closed_chain_regressor", [theta, theta_d, a, v], [Y],
                       ["theta", "theta_d", "a", "v"], ["Y"])


def closed_chain_split(system: System, model: Model) -> ca.Function:
    """``(theta, theta_d, a, v) -> (Y, K)``: :func:`closed_chain_regressor` and
    :func:`closed_chain_known` from one build of the dynamics (what a law needs of both)."""
    theta, theta_d, a, v, alpha, W = _closed_chain_symbols(system, model)
    Y = _linear_jacobian(W, alpha, "closed_chain_regressor")
    K = ca.substitute(W, alpha, ca.DM.zeros(alpha.shape))
    return ca.Function("closed_chain_split", [theta, theta_d, a, v], [Y, K],
                       ["theta", "theta_d", "a", "v"], ["Y", "K"])


def closed_chain_known(system: System, model: Model) -> ca.Function:
    """The parameter-free part of the closed chain's dynamics: the joints' armature.

    Returns
    -------
    casadi.Function
        ``K(theta, theta_d, a, v) -> (k,)`` = D a + C v + G at alpha = 0, so that
        D a + C v + G = Y alpha + K (N, N m); zero for arms without armature.
    """
    theta, theta_d, a, v, alpha, W = _closed_chain_symbols(system, model)
    K = ca.substitute(W, alpha, ca.DM.zeros(alpha.shape))
    return ca.Function("closed_chain_known", [theta, theta_d, a, v], [K],
                       ["theta", "theta_d", "a", "v"], ["K"])
