"""Stage 2, model: CasADi SX expressions of the arms' kinematics and rigid-body dynamics.

Per arm, from the plain chain of :mod:`mac.describe`:

* tip pose in the world (a symbolic forward-kinematics product),
* the task output y (position + ZYX Euler angles, position only, or planar x, y, yaw),
* the geometric Jacobian (world-aligned, linear rows first, as Pinocchio's
  ``LOCAL_WORLD_ALIGNED``) and the output Jacobian dy/dq, and their drifts dJ/dt qd, in
  closed form from one outward recursion (:func:`tip_kinematics`, :func:`output_kinematics`:
  less than half the instructions of differentiating y(q) twice),
* M(q) by the composite-rigid-body algorithm and C(q, qd) qd + G(q) by a recursive
  Newton-Euler pass (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 5-6).

Both recursions run in the joint frames with constant placements folded in, so every
multiplication by an exact zero of a DH or URDF placement vanishes from the graph; this
keeps the expressions small (a Lagrangian derivation of the PUMA 560 grows by orders of
magnitude).  The stacked system of several independent arms is block diagonal.

Spatial vectors are kept as pairs of 3-vectors (angular, linear); a spatial inertia as
(m, h = m c, Io = inertia about the frame origin), which composes without divisions.
"""
from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Callable, Iterator, Sequence

import casadi as ca
import numpy as np
import sympy as sp

from .describe import OBJECT_ENTRIES, POLE_ENTRIES, Arm, Joint, System, object_entries, payload_entries
from .describe.data import FRICTION_SMOOTHING
from .laws import internal_outputs
from .schema import FORCE_AXES

__all__ = ["ArmModel", "ClosedChainModel", "ConstrainedModel", "Model", "build_model", "chain_coriolis",
           "chain_inertia_times",
           "chain_gravity", "closed_chain_model",
           "closure", "constrained_model", "inverse", "numeric_solves", "object_symbols", "product", "Product", "solve", "Solve",
           "pose_transform", "self_motion", "sympy_to_casadi", "surface_function",
           "euler_rate_map", "output_kinematics", "euler_zyx", "force_layout", "joint_bounds", "moment_layout",
           "output_layout", "pose_output"]


# ----------------------------------------------------------------------------- solves

@dataclass
class Solve:
    """A system a law solves, left to the run time (:func:`numeric_solves`).

    Attributes
    ----------
    A : SX (n, n)    the matrix, in the law's inputs
    inv : SX (n, n)  its symbolic inverse, dense; every use of the solve goes through it
    """
    A: ca.SX
    inv: ca.SX


@dataclass
class Product:
    """A matrix product a law forms, left to the run time (:func:`numeric_solves`): the
    generated code multiplies in a loop (``casadi_mtimes``) instead of k n m unrolled
    instructions.

    Attributes
    ----------
    L, R : SX (n, k), (k, m)  the factors, in the law's inputs (``L`` may be a recorded inverse)
    X : SX (n, m)             L R, dense; every use of the product goes through it
    """
    L: ca.SX
    R: ca.SX
    X: ca.SX


_SOLVES: ContextVar[list[Solve | Product] | None] = ContextVar("mac_solves", default=None)


@contextmanager
def numeric_solves() -> Iterator[list[Solve | Product]]:
    """Within it :func:`solve` and :func:`inverse` form each matrix's inverse once (one per
    matrix object) and multiply by it, and list the matrices and the products (:func:`product`)
    in the order made: the list it yields.  An emitter
    then cuts the law's expression graph at the inverses and solves the listed systems
    numerically at run time (:meth:`mac.laws.base.DirectLaw.law_function`; issue 28), in
    place of thousands of instructions of symbolic elimination.  Outside it both are
    ``ca.solve``, as they always were."""
    token = _SOLVES.set([])
    try:
        yield _SOLVES.get()
    finally:
        _SOLVES.reset(token)


def inverse(A: ca.SX) -> ca.SX:
    """A^-1 (SX (n, n)); recorded within :func:`numeric_solves`."""
    rec = _SOLVES.get()
    n = int(A.shape[0])
    if rec is None:
        return ca.solve(A, ca.SX.eye(n))
    for r in rec:
        if isinstance(r, Solve) and r.A.shape == A.shape and ca.is_equal(r.A, A, 0):
            return r.inv
    rec.append(Solve(A, ca.densify(ca.solve(A, ca.SX.eye(n)))))
    return rec[-1].inv


def solve(A: ca.SX, B: ca.SX) -> ca.SX:
    """A^-1 B: ``ca.solve``, or within :func:`numeric_solves` the recorded inverse times B."""
    if _SOLVES.get() is None:
        return ca.solve(A, B)
    return product(inverse(A), B)


def product(L: ca.SX, R: ca.SX) -> ca.SX:
    """L R (SX (n, k) times (k, m)); recorded within :func:`numeric_solves` (:class:`Product`)."""
    rec = _SOLVES.get()
    if rec is None:
        return ca.mtimes(L, R)
    rec.append(Product(L, R, ca.densify(ca.mtimes(L, R))))
    return rec[-1].X


# ----------------------------------------------------------------------------- spatial algebra

def _skew(v):
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]),
                      ca.horzcat(-v[1], v[0], 0))


def _axis_rotation(axis: np.ndarray, c, s):
    """Rodrigues' formula R = c I + s K + (1 - c) a a' for a constant unit axis a, SX (3, 3).

    Written entry by entry so that the constants fold: the entries of a coordinate axis
    are c, +-s, 0 and 1, where I + s K + (1 - c) K^2 left 1 - (1 - c) for c (two operations
    per joint in every generated function, and a rounding)."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]], dtype=float)
    aa = np.outer(axis, axis)
    R = ca.SX.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            if i == j:
                # c + (1 - c) a_i^2: c on a perpendicular axis, 1 on the axis itself
                R[i, j] = c if aa[i, i] == 0 else 1 if aa[i, i] == 1 else aa[i, i] + (1 - aa[i, i]) * c
            else:
                R[i, j] = s * K[i, j] + (0 if aa[i, j] == 0 else (1 - c) * aa[i, j])
    return R


def _joint_transform(joint: Joint, q, cs=None):
    """(E, r): the joint frame in its parent frame at coordinate q (E rotation, r origin);
    `cs` = (cos q, sin q) when they are already known (shared between generated functions)."""
    P = joint.placement
    PR, Pp = ca.DM(P[:3, :3]), ca.DM(P[:3, 3])
    if joint.kind == "revolute":
        c, s = cs if cs is not None else (ca.cos(q), ca.sin(q))
        return ca.mtimes(PR, _axis_rotation(joint.axis, c, s)), Pp
    return PR, Pp + ca.mtimes(PR, ca.DM(joint.axis)) * q


def _motion_to_child(E, r, w, v):
    """Spatial motion (w, v) in the parent frame -> child frame (E, r)."""
    return ca.mtimes(E.T, w), ca.mtimes(E.T, v - ca.cross(r, w))


def _force_to_parent(E, r, n, f):
    """Spatial force (n, f) in the child frame -> parent frame."""
    fp = ca.mtimes(E, f)
    return ca.mtimes(E, n) + ca.cross(r, fp), fp


def _inertia_apply(m, h, Io, w, v):
    """Spatial inertia (m, h, Io) times motion (w, v) -> force (n, f)."""
    return ca.mtimes(Io, w) + ca.cross(h, v), m * v - ca.cross(h, w)


def _inertia_to_parent(E, r, m, h, Io):
    """Spatial inertia (m, h, Io) of a child frame expressed in its parent frame."""
    Eh = ca.mtimes(E, h)
    rr = ca.mtimes(r.T, r)
    Io_p = (ca.mtimes([E, Io, E.T]) + m * (rr * ca.DM.eye(3) - ca.mtimes(r, r.T))
            + 2 * ca.mtimes(r.T, Eh) * ca.DM.eye(3) - ca.mtimes(Eh, r.T) - ca.mtimes(r, Eh.T))
    return m, Eh + m * r, Io_p


def _body_inertia(joint: Joint):
    c = np.asarray(joint.com, dtype=float)
    Io = joint.inertia + joint.mass * (c @ c * np.eye(3) - np.outer(c, c))
    return joint.mass, ca.DM(joint.mass * c), ca.DM(Io)


def payload_symbols(arm: Arm) -> ca.SX | None:
    """The SX (10,) of `arm`'s runtime payload (``arm.runtime_payload``: codegen.runtime_parameters
    lists ``arms.<arm>.payload``; entries :data:`mac.describe.PAYLOAD_ENTRIES`), None when its
    payload is a constant.  Created on the first call and kept on the Arm, so that every
    expression the stages build of this arm (the model, the law's input map) has the same ones."""
    if not arm.runtime_payload:
        return None
    p = getattr(arm, "_payload_sx", None)
    if p is None:
        p = ca.SX.sym(f"{arm.name}_payload", 10)
        object.__setattr__(arm, "_payload_sx", p)  # a cache on the frozen Arm, not a field of it
    return p


def object_symbols(system: System) -> tuple[ca.SX | None, ca.SX | None]:
    """The SX of the held object's runtime mass (1,) and inertia (6,: xx, xy, xz, yy, yz, zz
    about the centre of mass, object-frame axes) when ``codegen.runtime_parameters`` lists
    ``object.mass`` / ``object.inertia``, else None; kept on the object like
    :func:`payload_symbols`, so the closed-chain model and the parameter vector share them."""
    obj, listed = system.object, system.codegen.runtime_parameters
    if obj is None:
        return None, None
    want = tuple(k in listed for k in OBJECT_ENTRIES)
    kept = getattr(obj, "_runtime_sx", None)
    if kept is None or kept[0] != want:
        kept = (want, tuple(ca.SX.sym(k.replace(".", "_"), len(n)) if on else None
                            for (k, n), on in zip(OBJECT_ENTRIES.items(), want)))
        object.__setattr__(obj, "_runtime_sx", kept)  # a cache on the frozen object, not a field of it
    return kept[1]


def _symmetric(e) -> ca.SX:
    """The symmetric 3 x 3 of the six entries xx, xy, xz, yy, yz, zz."""
    return ca.vertcat(ca.horzcat(e[0], e[1], e[2]), ca.horzcat(e[1], e[3], e[4]), ca.horzcat(e[2], e[4], e[5]))


def _tip_inertia(arm: Arm, p: ca.SX):
    """Spatial inertia (m, h, Io) of a payload p (10,) (mass, com, inertia xx, xy, xz, yy, yz,
    zz in the tip frame) in the last joint's frame: m, m c, I_c + m (|c|^2 1 - c c') with c
    the centre of mass there (the parallel-axis theorem, as mac.describe.fold_inertia)."""
    R, t = ca.DM(arm.tip[:3, :3]), ca.DM(arm.tip[:3, 3])
    m = p[0]
    c = ca.mtimes(R, p[1:4]) + t
    Ic = _symmetric(p[4:10])
    Io = ca.mtimes([R, Ic, R.T]) + m * (ca.dot(c, c) * ca.DM.eye(3) - ca.mtimes(c, c.T))
    return m, m * c, Io


def _link_inertia(arm: Arm, i: int):
    """Spatial inertia (m, h, Io) of body i; the last body's with a runtime payload is the bare
    link's (the file's payload taken off its folded body) plus the payload's symbols (spatial
    inertias about one origin add)."""
    m, h, Io = _body_inertia(arm.joints[i])
    p = payload_symbols(arm)
    if p is None or i != arm.nq - 1:
        return m, h, Io
    if arm.payload is not None:
        values = payload_entries(arm)[0]
        mp, hp, Iop = (ca.DM(ca.evalf(ca.substitute(e, p, ca.DM(values)))) for e in _tip_inertia(arm, p))
        m, h, Io = float(m - mp), h - hp, Io - Iop
    mp, hp, Iop = _tip_inertia(arm, p)
    return m + mp, h + hp, Io + Iop


def _param_inertia(p):
    """Spatial inertia (m, h = m c, Io) from the 10 standard parameters `p` of one body, in
    Pinocchio's order [m, m c_x, m c_y, m c_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] (Io about the
    joint-frame origin, joint-frame axes); SX or numbers (see :mod:`mac.regressor`)."""
    Io = ca.vertcat(ca.horzcat(p[4], p[5], p[7]), ca.horzcat(p[5], p[6], p[8]),
                    ca.horzcat(p[7], p[8], p[9]))
    return p[0], ca.vertcat(p[1], p[2], p[3]), Io


def _subspace(joint: Joint):
    a = ca.DM(joint.axis)
    z = ca.DM.zeros(3)
    return (a, z) if joint.kind == "revolute" else (z, a)


def joint_friction(arm: Arm, i: int, qd_i):
    """Joint i's friction torque b qd + fc tanh(qd / eps) (``arms[].friction``; N m, N), eps
    = FRICTION_SMOOTHING: the plants' smoothed Coulomb friction, so the law cancels it exactly."""
    b, fc = (float(f[i]) for f in arm.friction)
    return b * qd_i + fc * ca.tanh(qd_i / FRICTION_SMOOTHING)


def rnea(arm: Arm, q, qd, qdd, gravity: np.ndarray, cs=None, params=None):
    """Recursive Newton-Euler: tau = M(q) qdd + C(q, qd) qd + G(q) (SX, shape (n, 1)),
    the armature and the joints' friction (``arms[].friction``, :func:`joint_friction`) included.  `cs` (2n,) = [cos q; sin q] if known.  `params` (10 n,), SX or
    numbers, replaces the links' inertial parameters (Pinocchio's order per link, see
    :func:`_param_inertia`; the armature stays the arm's); None (default) uses the arm's own.

    The base accelerates at -gravity, so G(q) comes out of the same pass (Featherstone 5.3).
    """
    n = arm.nq
    X = [_joint_transform(j, q[i], None if cs is None else (cs[i], cs[n + i]))
         for i, j in enumerate(arm.joints)]
    w = ca.DM.zeros(3)
    v = ca.DM.zeros(3)
    aw = ca.DM.zeros(3)
    av = ca.DM(-np.asarray(gravity, dtype=float))
    forces = []
    for i, j in enumerate(arm.joints):
        E, r = X[i]
        Sw, Sv = _subspace(j)
        w, v = _motion_to_child(E, r, w, v)
        aw, av = _motion_to_child(E, r, aw, av)
        vjw, vjv = Sw * qd[i], Sv * qd[i]
        w, v = w + vjw, v + vjv
        # a_i = X a_p + S qdd + v_i x (S qd)
        aw = aw + Sw * qdd[i] + ca.cross(w, vjw)
        av = av + Sv * qdd[i] + ca.cross(w, vjv) + ca.cross(v, vjw)
        m, h, Io = _link_inertia(arm, i) if params is None else _param_inertia(params[10 * i:10 * i + 10])
        nI, fI = _inertia_apply(m, h, Io, aw, av)
        nv, fv = _inertia_apply(m, h, Io, w, v)
        # f_i = I a + v x* (I v)
        forces.append([nI + ca.cross(w, nv) + ca.cross(v, fv), fI + ca.cross(w, fv)])
    tau = [None] * n
    for i in reversed(range(n)):
        Sw, Sv = _subspace(arm.joints[i])
        nf, ff = forces[i]
        tau[i] = ca.mtimes(Sw.T, nf) + ca.mtimes(Sv.T, ff) + arm.joints[i].armature * qdd[i]
        if arm.friction is not None:  # the joints' own friction, which the torque must also overcome
            tau[i] += joint_friction(arm, i, qd[i])
        if i > 0:
            E, r = X[i]
            pn, pf = _force_to_parent(E, r, nf, ff)
            forces[i - 1][0] += pn
            forces[i - 1][1] += pf
    return ca.vertcat(*tau)


def crba(arm: Arm, q):
    """Composite-rigid-body algorithm: M(q), SX (n, n), plus the armature on the diagonal."""
    n = arm.nq
    X = [_joint_transform(j, q[i]) for i, j in enumerate(arm.joints)]
    comp = [list(_link_inertia(arm, i)) for i in range(n)]
    for i in reversed(range(1, n)):
        E, r = X[i]
        m, h, Io = _inertia_to_parent(E, r, *comp[i])
        comp[i - 1][0] += m
        comp[i - 1][1] = comp[i - 1][1] + h
        comp[i - 1][2] = comp[i - 1][2] + Io
    M = ca.SX.zeros(n, n)
    for i in range(n):
        Sw, Sv = _subspace(arm.joints[i])
        nf, ff = _inertia_apply(*comp[i], Sw, Sv)
        M[i, i] = ca.mtimes(Sw.T, nf) + ca.mtimes(Sv.T, ff) + arm.joints[i].armature
        for j in reversed(range(i)):
            E, r = X[j + 1]
            nf, ff = _force_to_parent(E, r, nf, ff)
            Sw, Sv = _subspace(arm.joints[j])
            M[i, j] = M[j, i] = ca.mtimes(Sw.T, nf) + ca.mtimes(Sv.T, ff)
    return M


def tip_kinematics(arm: Arm, q, qd):
    """First-order kinematics of the tip in one outward pass, world axes at the tip origin.

    Joint axes z_i and origins p_i with their velocities come from the same recursion as
    the pose, so the geometric Jacobian column [z_i x (p - p_i); z_i] (prismatic [z_i; 0])
    and its time derivative (z_i' = w_i x z_i) cost a few cross products per joint instead
    of differentiating the pose product.

    Parameters
    ----------
    arm : Arm
    q, qd : SX (n, 1)
        Joint coordinates (rad or m) and rates.

    Returns
    -------
    R, p : SX (3, 3), (3, 1)
        Tip rotation and position (m) in the world.
    J : SX (6, n)
        Geometric Jacobian [linear; angular] (Pinocchio's ``LOCAL_WORLD_ALIGNED``).
    drift : SX (6, 1)
        dJ/dt qd: the tip's classical acceleration [a; alpha] at qdd = 0.
    twist : SX (6, 1)
        J qd = [v; w], the tip's velocity, from the recursion itself.
    """
    R, p = ca.DM.eye(3), ca.DM.zeros(3)
    w, v = ca.DM.zeros(3), ca.DM.zeros(3)  # angular velocity of the body, velocity of its origin
    axes = []
    for i, j in enumerate(arm.joints):
        E, r = _joint_transform(j, q[i])
        dp = ca.mtimes(R, r)
        v = v + ca.cross(w, dp)
        p = p + dp
        R = ca.mtimes(R, E)
        z = ca.mtimes(R, ca.DM(j.axis))
        if j.kind == "revolute":
            w = w + z * qd[i]
        else:
            v = v + z * qd[i]
        axes.append((z, p, w, v))
    T = arm.tip
    dp = ca.mtimes(R, ca.DM(T[:3, 3]))
    v_tip, p_tip = v + ca.cross(w, dp), p + dp
    cols, acc, alpha = [], ca.DM.zeros(3), ca.DM.zeros(3)
    for i, (j, (z, pi, wi, vi)) in enumerate(zip(arm.joints, axes)):
        zd = ca.cross(wi, z)
        if j.kind == "revolute":
            cols.append(ca.vertcat(ca.cross(z, p_tip - pi), z))
            acc = acc + (ca.cross(zd, p_tip - pi) + ca.cross(z, v_tip - vi)) * qd[i]
            alpha = alpha + zd * qd[i]
        else:
            cols.append(ca.vertcat(z, ca.DM.zeros(3)))
            acc = acc + zd * qd[i]
    return ca.mtimes(R, ca.DM(T[:3, :3])), p_tip, ca.horzcat(*cols), ca.vertcat(acc, alpha), ca.vertcat(v_tip, w)


def euler_zyx(R):
    """ZYX Euler angles (yaw a, pitch b, roll c) with R = Rz(a) Ry(b) Rx(c); SX or ndarray."""
    mod = ca if isinstance(R, (ca.SX, ca.MX, ca.DM)) else np
    a = mod.arctan2(R[1, 0], R[0, 0])
    b = mod.arctan2(-R[2, 0], mod.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2))
    c = mod.arctan2(R[2, 1], R[2, 2])
    return ca.vertcat(a, b, c) if mod is ca else np.array([a, b, c])


def pose_output(R, p, orientation: str):
    """Task output of one frame: 'zyx' -> (6,), 'none' -> (3,), 'planar' -> [x, y, yaw]."""
    if orientation == "none":
        return p
    e = euler_zyx(R)
    if orientation == "planar":
        return ca.vertcat(p[0], p[1], e[0])
    return ca.vertcat(p, e)


def zyx_sin_cos(R):
    """sin, cos of ZYX yaw a and pitch b read off R (cos b = |R[:2, 0]| >= 0), and 1 / cos b."""
    cb = ca.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2)
    icb = 1 / cb
    return R[1, 0] * icb, R[0, 0] * icb, -R[2, 0], cb, icb


def _euler_rates(sa, ca_, sb, icb, w):
    """ZYX angle rates e' = E(e)^-1 w from the world angular velocity w (the inverse of
    w = a' e_z + b' Rz(a) e_y + c' Rz(a) Ry(b) e_x), given sin/cos of yaw a, sin b and 1/cos b."""
    c = (ca_ * w[0] + sa * w[1]) * icb
    return ca.vertcat(w[2] + sb * c, -sa * w[0] + ca_ * w[1], c)


def euler_rate_map(R):
    """E(e) with w = E(e) e' for the ZYX angles e of R (the inverse of the map in
    :func:`output_kinematics`), SX (3, 3); finite and singular at cos b = 0."""
    sa, ca_, sb, cb, _ = zyx_sin_cos(R)
    return ca.vertcat(ca.horzcat(0, -sa, ca_ * cb), ca.horzcat(0, ca_, sa * cb), ca.horzcat(1, 0, -sb))


def output_kinematics(R, p, J, drift, qd, orientation: str, twist=None):
    """The task output of the tip with its Jacobian and drift, in closed form.

    Position rows are the Jacobian's linear rows.  ZYX angle rates are e' = E(e)^-1 w with
    w = a' e_z + b' Rz(a) e_y + c' Rz(a) Ry(b) e_x, and e'' = E^-1 (w' - E' e'); the sines
    and cosines of yaw and pitch are read off R (cos b = |R[:2, 0]|), so no trigonometric
    call beyond the three atan2 of the angles themselves.  Singular at cos b = 0, as the angles.

    Parameters
    ----------
    R, p : SX (3, 3), (3, 1)
    J, drift : SX (6, n), (6, 1)
        From :func:`tip_kinematics`.
    qd : SX (n, 1)
    orientation : {'zyx', 'none', 'planar'}
    twist : SX (6, 1) or None
        J qd when already known (cheaper than the product).

    Returns
    -------
    y, Jy, Jy_drift, ydot : SX (ny, 1), (ny, n), (ny, 1), (ny, 1)
        ydot = Jy qd.
    """
    y = pose_output(R, p, orientation)
    twist = ca.mtimes(J, qd) if twist is None else twist
    if orientation == "none":
        return y, J[:3, :], drift[:3], twist[:3]
    sa, ca_, sb, cb, icb = zyx_sin_cos(R)

    def rates(x):  # E(e)^-1 x
        return _euler_rates(sa, ca_, sb, icb, x)

    Jw = J[3:, :]
    ed = rates(twist[3:])
    a, b, c = ed[0], ed[1], ed[2]
    # E' e' with (sin a)' = cos a a', (cos a)' = -sin a a', (sin b)' = cos b b', (cos b)' = -sin b b'
    Ed = ca.vertcat(-ca_ * a * b - (sa * a * cb + ca_ * sb * b) * c,
                    -sa * a * b + (ca_ * a * cb - sa * sb * b) * c,
                    -cb * b * c)
    Je = ca.horzcat(*[rates(Jw[:, k]) for k in range(Jw.shape[1])])
    de = rates(drift[3:] - Ed)
    if orientation == "planar":
        return y, ca.vertcat(J[:2, :], Je[0, :]), ca.vertcat(drift[:2], de[0]), ca.vertcat(twist[:2], ed[0])
    return y, ca.vertcat(J[:3, :], Je), ca.vertcat(drift[:3], de), ca.vertcat(twist[:3], ed)


def joint_bounds(system: System) -> tuple[np.ndarray, np.ndarray]:
    """Sampling box of the joint vector: the joint limits where finite, clipped to +-pi rad
    (revolute) or +-0.5 m (prismatic).  Returns (lower, upper), each (nq,)."""
    lo, hi = [], []
    for a in system.arms:
        for j in a.joints:
            span = np.pi if j.kind == "revolute" else 0.5
            lim = j.qlim if j.qlim is not None and np.all(np.isfinite(j.qlim)) else (-span, span)
            lo.append(max(lim[0], -span))
            hi.append(min(lim[1], span))
    return np.array(lo), np.array(hi)


def output_layout(system: System) -> tuple[np.ndarray, np.ndarray]:
    """Where the outputs of `system` sit in the stacked y.

    Returns
    -------
    angles : ndarray of bool, shape (ny,)
        True for an angle (ZYX Euler angle or planar yaw): its errors wrap modulo 2 pi (a
        flexible closed chain's internal-wrench outputs come last, none an angle).
    positions : ndarray of int, shape (frames, 3) or (frames, 2)
        Indices of every output frame's position (x, y, z; planar: x, y): one frame per arm,
        or the object's alone for a closed chain; without the axes of ``task.force``
        (forces, :func:`force_layout`).
    """
    o = system.task.orientation
    per = {"zyx": 6, "none": 3, "planar": 3}[o]
    npos = 2 if o == "planar" else 3
    arms = 1 if system.object is not None else len(system.arms)  # the object's pose, or each tip's
    # a flexible closed chain's internal-wrench outputs follow the pose (forces, not angles)
    angles = np.zeros(per * arms + internal_outputs(system), dtype=bool)
    for i in range(arms):
        angles[i * per + npos:(i + 1) * per] = True
    angles[moment_layout(system)] = False  # a face's moment takes an angle's place (N m, no wrap)
    names = [a.name for a in system.arms]
    force = (lambda i: None) if system.object is not None else (lambda i: system.task.force_axis(names[i]))
    rows = [[i * per + j for j in range(npos) if "xyz"[j] != force(i)] for i in range(arms)]
    # a list of index arrays where the arms differ (a force output on some arms only)
    positions = np.array(rows, dtype=int) if len({len(r) for r in rows}) == 1 else [np.array(r) for r in rows]
    return angles, positions


def moment_layout(system: System) -> np.ndarray:
    """Indices in y of the moment outputs (``task.force``'s mx, my, mz, a face contact's; each
    in the place of the ZYX angle about its axis: mz yaw, my pitch, mx roll), in arm order."""
    if system.object is not None or system.task.orientation != "zyx":
        return np.zeros(0, dtype=int)
    row = {"mz": 3, "my": 4, "mx": 5}
    return np.array(sorted(i * 6 + row[ax] for i, a in enumerate(system.arms)
                           for ax in system.task.wrench_axes(a.name) if ax in row), dtype=int)


def force_layout(system: System) -> np.ndarray:
    """Indices in y of the force outputs (``task.force``): at most one per arm, in arm order;
    empty without."""
    per = {"zyx": 6, "none": 3, "planar": 3}[system.task.orientation]
    return np.array([i * per + FORCE_AXES.index(ax) for i, a in enumerate(system.arms)
                     if (ax := system.task.force_axis(a.name)) is not None], dtype=int)


# ----------------------------------------------------------------------------- models

@dataclass
class ArmModel:
    """Symbolic model of one arm (SX in the arm's own q, qd).

    Attributes
    ----------
    arm : Arm
    q, qd : SX (n, 1)
    pose : SX (4, 4)
        Tip pose in the world.
    y : SX (ny, 1)
    Jy, Jy_drift, ydot : SX (ny, n), (ny, 1), (ny, 1)
        Output Jacobian dy/dq, dJy/dt qd and y' = Jy qd.
    J, J_drift, twist : SX (6, n), (6, 1), (6, 1)
        Geometric tip Jacobian, its drift (the tip's classical acceleration at qdd = 0) and
        the tip twist J qd.
    M, bias, G : SX (n, n), (n, 1), (n, 1)
    """
    arm: Arm
    q: ca.SX
    qd: ca.SX
    pose: ca.SX
    y: ca.SX
    Jy: ca.SX
    Jy_drift: ca.SX
    ydot: ca.SX
    J: ca.SX
    J_drift: ca.SX
    twist: ca.SX
    M: ca.SX
    bias: ca.SX
    G: ca.SX


def in_task_frame(frame: np.ndarray, R, p, J, drift, twist):
    """The tip's kinematics expressed in a task frame fixed in the world (``task.frame``, 000
    sec. 4): R_t' R, R_t' (p - o_t), and the Jacobian, drift and twist with both halves
    rotated by R_t' (the frame does not move, so no drift of its own)."""
    Rt, o = ca.DM(np.asarray(frame)[:3, :3]), ca.DM(np.asarray(frame)[:3, 3])
    Rtt = Rt.T
    E = ca.diagcat(Rtt, Rtt)
    return (ca.mtimes(Rtt, R), ca.mtimes(Rtt, p - o), ca.mtimes(E, J), ca.mtimes(E, drift),
            ca.mtimes(E, twist))


def on_tool(frame: np.ndarray, R, p, J, drift, twist):
    """The world kinematics of a task frame carried by the tip (``task.frame.fixed_to: tool``, 000
    sec. 4): frame (4, 4) in the tip frame, R R_f, p + r with r = R o_f, and the point's
    Jacobian, drift and twist: v_f = v + w x r, so J_v - [r]x J_w; a_f = a + w' x r + w x (w x r)
    at qdd = 0 (the rigid body's acceleration field); the angular rows are the tip's."""
    Rf, of = ca.DM(np.asarray(frame)[:3, :3]), ca.DM(np.asarray(frame)[:3, 3])
    r = ca.mtimes(R, of)
    rx = ca.skew(r)
    w = twist[3:]
    Jf = ca.vertcat(J[:3, :] - ca.mtimes(rx, J[3:, :]), J[3:, :])
    df = ca.vertcat(drift[:3] + ca.cross(drift[3:], r) + ca.cross(w, ca.cross(w, r)), drift[3:])
    tf = ca.vertcat(twist[:3] + ca.cross(w, r), w)
    return ca.mtimes(R, Rf), p + r, Jf, df, tf


def build_arm_model(arm: Arm, gravity: np.ndarray, orientation: str,
                    frame: np.ndarray | None = None, frame_on: str = "world") -> ArmModel:
    """Symbolic kinematics and dynamics of one arm (see :class:`ArmModel`); the output y in
    the task frame `frame` (4, 4) where given (``task.frame``), else in the world; with
    `frame_on` 'tool' the world pose of that frame carried by the tip (``task.frame.fixed_to``).
    ``pose``, ``J``, ``J_drift`` and ``twist`` stay the tip's, in the world."""
    n = arm.nq
    q = ca.SX.sym(f"{arm.name}_q", n)
    qd = ca.SX.sym(f"{arm.name}_qd", n)
    R, p, J, drift, twist = tip_kinematics(arm, q, qd)
    pose = ca.vertcat(ca.horzcat(R, p), ca.DM([[0, 0, 0, 1]]))
    if frame is None:
        y, Jy, Jy_drift, ydot = output_kinematics(R, p, J, drift, qd, orientation, twist)
    elif frame_on == "tool":
        Rf, pf, Jf, df, tf = on_tool(frame, R, p, J, drift, twist)
        y, Jy, Jy_drift, ydot = output_kinematics(Rf, pf, Jf, df, qd, orientation, tf)
    else:
        Rf, pf, Jf, df, tf = in_task_frame(frame, R, p, J, drift, twist)
        y, Jy, Jy_drift, ydot = output_kinematics(Rf, pf, Jf, df, qd, orientation, tf)
    zero = ca.DM.zeros(n)
    return ArmModel(arm=arm, q=q, qd=qd, pose=pose, y=y, Jy=Jy, Jy_drift=Jy_drift, ydot=ydot,
                    J=J, J_drift=drift, twist=twist, M=crba(arm, q),
                    bias=rnea(arm, q, qd, zero, gravity), G=rnea(arm, q, zero, zero, gravity))


class Model:
    """The stacked model of a system's arms, with numeric methods on numpy arrays.

    The joint vector q is the arms' joints in file order; M is block diagonal; the output y
    stacks every arm's output, or is the object pose for a closed chain (``closed_chain``
    then holds the :class:`ClosedChainModel`).  The symbolic parts are ``sym.q, sym.qd, sym.M, sym.bias,
    sym.G, sym.y, sym.Jy, sym.Jy_drift`` (SX) and ``arms`` (list of :class:`ArmModel`);
    ``functions`` holds the CasADi functions behind the numeric methods.  ``params`` are the
    runtime parameters (:class:`RuntimeParameters`): the symbolic parts hold their symbols, the
    numeric methods take them at the file's values.

    Parameters
    ----------
    system : System
    """

    def __init__(self, system: System) -> None:
        self.system = system
        self.params = runtime_parameters(system)
        self.arms = [build_arm_model(a, system.gravity, system.task.orientation, system.task.frame,
                                     system.task.frame_on) for a in system.arms]
        q = ca.vertcat(*[a.q for a in self.arms])
        qd = ca.vertcat(*[a.qd for a in self.arms])
        self.sym = SimpleNamespace(
            q=q, qd=qd, M=ca.diagcat(*[a.M for a in self.arms]),
            bias=ca.vertcat(*[a.bias for a in self.arms]),
            G=ca.vertcat(*[a.G for a in self.arms]), y=ca.vertcat(*[a.y for a in self.arms]),
            Jy=ca.diagcat(*[a.Jy for a in self.arms]),
            Jy_drift=ca.vertcat(*[a.Jy_drift for a in self.arms]),
            ydot=ca.vertcat(*[a.ydot for a in self.arms]))
        s = self.sym
        # the numeric model is the file's: runtime parameters at their defaults
        fixed = self.params.fixed
        self.functions: dict[str, ca.Function] = {
            "mass_matrix": ca.Function("mass_matrix", [q], [fixed(s.M)]),
            "bias": ca.Function("bias", [q, qd], [fixed(s.bias)]),
            "gravity": ca.Function("gravity", [q], [fixed(s.G)]),
            "output": ca.Function("output", [q], [s.y]),
            "output_jacobian": ca.Function("output_jacobian", [q], [s.Jy]),
            "output_drift": ca.Function("output_drift", [q, qd], [s.Jy_drift]),
        }
        for a in self.arms:
            self.functions[f"tip_pose_{a.arm.name}"] = ca.Function(f"tip_pose_{a.arm.name}", [a.q], [a.pose])
            self.functions[f"jacobian_{a.arm.name}"] = ca.Function(
                f"jacobian_{a.arm.name}", [a.q, a.qd], [a.J, a.J_drift])
        self._slices = {}
        start = 0
        for a in self.arms:
            self._slices[a.arm.name] = slice(start, start + a.arm.nq)
            start += a.arm.nq
        self.closed_chain: ClosedChainModel | None = None
        if system.object is not None:
            # the arms hold an object (a closed chain): the output is the object pose, read through arm 0 (see ClosedChainModel)
            cc = self.closed_chain = closed_chain_model(system, self)
            s.y, s.Jy = cc.y, ca.jacobian(cc.y, q)
            s.ydot = ca.jtimes(cc.y, q, qd)
            s.Jy_drift = ca.jtimes(ca.jtimes(cc.y, q, qd), q, qd)
            for k, outs, ins in (("output", s.y, [q]), ("output_jacobian", s.Jy, [q]),
                                 ("output_drift", s.Jy_drift, [q, qd])):
                self.functions[k] = ca.Function(k, ins, [outs])

    @property
    def nq(self) -> int:
        """Number of joint coordinates (all arms)."""
        return int(self.sym.q.numel())

    @property
    def ny(self) -> int:
        """Number of task outputs (all arms)."""
        return int(self.sym.y.numel())

    def arm_slice(self, arm: str) -> slice:
        """Slice of the stacked q belonging to `arm`."""
        return self._slices[arm]

    def _call(self, name: str, *args: Sequence[float]) -> np.ndarray:
        out = self.functions[name](*[np.asarray(a, dtype=float).reshape(-1) for a in args])
        return np.array(out.full()) if not isinstance(out, (list, tuple)) else [np.array(o.full()) for o in out]

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), shape (nq, nq), kg m^2 / kg."""
        return self._call("mass_matrix", q)

    def bias(self, q, qd) -> np.ndarray:
        """C(q, qd) qd + G(q), shape (nq,), N m / N."""
        return self._call("bias", q, qd).ravel()

    def gravity(self, q) -> np.ndarray:
        """G(q), shape (nq,), N m / N."""
        return self._call("gravity", q).ravel()

    def output(self, q) -> np.ndarray:
        """Task output y(q), shape (ny,): m and rad."""
        return self._call("output", q).ravel()

    def output_jacobian(self, q) -> np.ndarray:
        """dy/dq, shape (ny, nq)."""
        return self._call("output_jacobian", q)

    def output_drift(self, q, qd) -> np.ndarray:
        """dJy/dt qd, shape (ny,): the output acceleration at qdd = 0."""
        return self._call("output_drift", q, qd).ravel()

    def tip_pose(self, q, arm: str | int = 0) -> np.ndarray:
        """Tip pose of `arm` (name or index) in the world, shape (4, 4); q is the full vector."""
        name = self.system.arms[arm].name if isinstance(arm, int) else arm
        return self._call(f"tip_pose_{name}", np.asarray(q, dtype=float)[self.arm_slice(name)])

    def jacobian(self, q, qd, arm: str | int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Geometric tip Jacobian (6, n_arm) [linear; angular, world-aligned] and its drift
        dJ/dt qd (6,) for `arm`; q, qd are the full vectors."""
        name = self.system.arms[arm].name if isinstance(arm, int) else arm
        s = self.arm_slice(name)
        J, Jd = self._call(f"jacobian_{name}", np.asarray(q, dtype=float)[s], np.asarray(qd, dtype=float)[s])
        return J, Jd.ravel()

    def instruction_counts(self) -> dict[str, int]:
        """SX instruction count of every CasADi function (a size measure of the graph)."""
        return {k: int(f.n_instructions()) for k, f in self.functions.items()}


@dataclass
class RuntimeParameters:
    """The parameters a controller takes at run time (``codegen.runtime_parameters``).

    Attributes
    ----------
    sym : SX (np, 1)
        Their symbols, in the order of `names` (each arm's payload: :func:`payload_symbols`).
    default : ndarray (np,)
        The file's values.
    names : list of str
        One per entry: ``arms.<arm>.payload.mass``, ... (:data:`mac.describe.PAYLOAD_ENTRIES`),
        then ``object.mass``, ``object.inertia[0..5]`` (:data:`mac.describe.OBJECT_ENTRIES`),
        then ``controller.poles.zeta``, ``controller.poles.omega_n``.
    poles_at : int or None
        Where zeta and omega_n are in the vector (``controller.poles``: the runtime recomputes
        the pole gains from them); None: the gains are constants.
    """
    sym: ca.SX
    default: np.ndarray
    names: list[str]
    poles_at: int | None = None

    @property
    def n(self) -> int:
        """Number of entries (0: none)."""
        return len(self.names)

    def fixed(self, expr: ca.SX) -> ca.SX:
        """`expr` with the parameters at their defaults (itself without parameters)."""
        return ca.substitute(expr, self.sym, ca.DM(self.default)) if self.n else expr


def runtime_parameters(system: System) -> RuntimeParameters:
    """The runtime parameters of `system` (see :class:`RuntimeParameters`): the payloads of its
    arms with ``runtime_payload``, in arm order, then the held object's mass and inertia
    (:data:`mac.describe.OBJECT_ENTRIES`), then the poles."""
    syms, values, names = [], [], []
    for a in system.arms:
        if a.runtime_payload:
            v, n = payload_entries(a)
            syms.append(payload_symbols(a))
            values.append(v)
            names += n
    for sym, (k, n) in zip(object_symbols(system), OBJECT_ENTRIES.items()):
        if sym is not None:
            syms.append(sym)
            values.append(object_entries(system.object)[k])
            names += list(n)
    poles_at = None
    if "controller.poles" in system.codegen.runtime_parameters:
        # no expression holds them: the runtime's pole gains (csrc/mac_params.inc) read them
        poles_at = len(names)
        syms.append(ca.SX.sym("poles", len(POLE_ENTRIES)))
        values.append(np.array([system.controller.zeta, system.controller.omega_n], dtype=float))
        names += [f"controller.poles.{e}" for e in POLE_ENTRIES]
    return RuntimeParameters(ca.vertcat(*syms) if syms else ca.SX(0, 1),
                             np.concatenate(values) if values else np.zeros(0), names, poles_at)


def build_model(system: System) -> Model:
    """Symbolic model of `system` with numeric methods (see :class:`Model`)."""
    return Model(system)


# ----------------------------------------------------------------------------- closed chain

def euler_rates_from_omega(e, w):
    """ZYX Euler-angle rates from the world angular velocity w, in the angles e themselves
    (the engine's object coordinates), closed form, singular at cos b = 0."""
    return _euler_rates(ca.sin(e[0]), ca.cos(e[0]), ca.sin(e[1]), 1 / ca.cos(e[1]), w)


@dataclass
class ClosedChainModel:
    """m arms rigidly holding one object, in object coordinates (000, eq. 3-7; 002, eq. 7-8).

    Generalized coordinates are the object pose y (position + ZYX angles, or planar x, y,
    yaw); generalized velocities the object twist nu = [v_o; w] at the object origin, world
    axes (its k = 6 or 3 in-plane components).  Read from the designated arm 0: the object
    pose is arm 0's tip pose times its grasp inverse, and nu follows from arm 0's tip twist,
    because in the closed chain every arm gives the same answer and arm 0 needs no solve
    (the benchmark's Pinocchio reference, csrc/reference, does the same).  All quantities are SX in the
    measured joint angles and rates of every arm.

    Attributes
    ----------
    theta, theta_d : SX (nu,)
    y : SX (k,)            object pose output
    nu_ : SX (k,)          object twist
    D : SX (k, k)          sum_i J_theta_i' M_i J_theta_i + object inertia
    E : SX (k,)            the matching bias (Coriolis, centrifugal, gravity)
    B : SX (k, nu)         J_theta' : joint torques -> generalized force (002, eq. 8: T = A tau)
    J_theta : list of SX (n_i, k)   d theta_i / d nu
                           (D, E, B, J_theta are None in a redundant chain, an arm with more
                           joints than the k object coordinates: nu does not fix its rates)
    P_J : list of SX (k, n_i)       in-plane rows of each tip Jacobian
    G : SX (k, k m)        grasp matrix: contact wrenches at the tips -> object wrench
    Mo, bo : SX (k, k), (k,)        object inertia and bias at its origin
    PX, acc0 : list of SX (k, k), (k,)   per arm: object twist -> tip twist, and the tip
                           acceleration term at nu' = 0 less the arm's drift, so that
                           (P J_i) theta_i'' = PX_i nu' + acc0_i
    M_arm, nle_arm : list of SX     each arm's M_i and C_i qd_i + G_i
    R_o : SX (3, 3)        object rotation
    p_o : SX (3,)          object origin, world
    rows : list of int     the k rows of [v; w] kept (all 6, or x, y, w_z in the plane)
    hinge_axes : list of SX (3,) or None, or None
                           per arm with a hinge grasp (its last, passive joint) the hinge
                           axis in world axes (None for a rigid grasp); None: no hinge
    dd0 : list of SX (n_i,) or None
                           per arm the joint accelerations at nu' = 0, so that
                           theta_i'' = J_theta_i nu' + dd0_i (None in a redundant chain)
    """
    theta: ca.SX
    theta_d: ca.SX
    y: ca.SX
    nu_: ca.SX
    D: ca.SX
    E: ca.SX
    B: ca.SX
    J_theta: list
    P_J: list
    G: ca.SX
    Mo: ca.SX
    bo: ca.SX
    PX: list
    acc0: list
    M_arm: list
    nle_arm: list
    R_o: ca.SX
    rows: list
    hinge_axes: list | None = None
    dd0: list | None = None
    p_o: ca.SX | None = None
    #: expressions the laws build from the model once and share (by name)
    shared: dict = field(default_factory=dict, repr=False)

    @property
    def redundant(self) -> bool:
        """Some arm has more joints than the object has coordinates (self-motion)."""
        return self.J_theta is None


def closed_chain_model(system: System, model: Model) -> ClosedChainModel:
    """Build the closed-chain dynamics of `system` from the arms' models (see the class)."""
    obj = system.object
    planar = system.task.orientation == "planar"
    rows = [0, 1, 5] if planar else list(range(6))
    P = ca.DM(np.eye(6)[rows])
    theta, theta_d = model.sym.q, model.sym.qd
    per_arm = []
    for am in model.arms:
        s = model.arm_slice(am.arm.name)
        sub = lambda e: ca.substitute([e], [am.q, am.qd], [theta[s], theta_d[s]])[0]
        per_arm.append({k: sub(getattr(am, k)) for k in ("pose", "J", "J_drift", "twist", "M", "bias")})
    # object pose and twist from arm 0
    G0 = obj.grasps[system.arms[0].name]
    T0 = per_arm[0]["pose"]
    Ginv = np.linalg.inv(G0)
    R_o = ca.mtimes(T0[:3, :3], ca.DM(Ginv[:3, :3]))
    p_o = T0[:3, 3] + ca.mtimes(T0[:3, :3], ca.DM(Ginv[:3, 3]))
    y = pose_output(R_o, p_o, system.task.orientation)
    V0 = per_arm[0]["twist"]
    w = V0[3:]
    V_o = ca.vertcat(V0[:3] + ca.cross(w, p_o - T0[:3, 3]), w)
    nu_ = ca.mtimes(P, V_o)
    # object spatial inertia at its origin, world axes, and its bias (Newton-Euler)
    m_rt, I_rt = object_symbols(system)  # codegen.runtime_parameters: object.mass, object.inertia
    m = obj.mass if m_rt is None else m_rt
    rc = ca.mtimes(R_o, ca.DM(obj.com))
    Ic = ca.mtimes([R_o, ca.DM(obj.inertia) if I_rt is None else _symmetric(I_rt), R_o.T])
    S = _skew(rc)
    Mo6 = ca.vertcat(ca.horzcat(m * ca.DM.eye(3), -m * S), ca.horzcat(m * S, Ic - m * ca.mtimes(S, S)))
    g = ca.DM(system.gravity)
    wwr = ca.cross(w, ca.cross(w, rc))
    bo6 = ca.vertcat(m * wwr - m * g, ca.cross(w, ca.mtimes(Ic, w)) + m * ca.cross(rc, wwr) - m * ca.cross(rc, g))
    Mo = ca.mtimes([P, Mo6, P.T])
    bo = ca.mtimes(P, bo6)
    D, E = Mo, bo
    J_theta, P_J, Gcols, B_cols, PXs, accs, dd0s = [], [], [], [], [], [], []
    redundant = any(a.nq > len(rows) for a in system.arms)
    for a, pa in zip(system.arms, per_arm):
        s = model.arm_slice(a.name)
        r = pa["pose"][:3, 3] - p_o
        X = ca.vertcat(ca.horzcat(ca.DM.eye(3), -_skew(r)), ca.horzcat(ca.DM.zeros(3, 3), ca.DM.eye(3)))
        PX = ca.mtimes([P, X, P.T])
        PJ = ca.mtimes(P, pa["J"])
        # tip acceleration at nu' = 0: Xdot V = [w x (w x r); 0]; minus the arm's own drift
        acc0 = ca.mtimes(P, ca.vertcat(ca.cross(w, ca.cross(w, r)), ca.DM.zeros(3)) - pa["J_drift"])
        if redundant:
            # the object twist does not fix this chain's joint rates (self-motion): no J_theta,
            # D, E, B in object coordinates alone (mac.laws.closed_chain distributes the load
            # with the null-space term instead)
            J_theta = D = E = B_cols = dd0s = None
        else:
            sol = solve(PJ, ca.horzcat(PX, acc0))  # J_theta = (P J)^-1 P X P' (002, eq. 6)
            Jth, dd0 = sol[:, :-1], sol[:, -1]
            D = D + product(product(Jth.T, pa["M"]), Jth)                 # (000, eq. 5)
            E = E + ca.mtimes(Jth.T, ca.mtimes(pa["M"], dd0) + pa["bias"])
            J_theta.append(Jth)
            B_cols.append(Jth.T)
            dd0s.append(dd0)
        P_J.append(PJ)
        Gcols.append(PX.T)
        PXs.append(PX)
        accs.append(acc0)
    return ClosedChainModel(theta=theta, theta_d=theta_d, y=y, nu_=nu_, D=D, E=E,
                            B=None if redundant else ca.horzcat(*B_cols), J_theta=J_theta, P_J=P_J,
                            G=ca.horzcat(*Gcols),
                            Mo=Mo, bo=bo, PX=PXs, acc0=accs, M_arm=[pa["M"] for pa in per_arm],
                            nle_arm=[pa["bias"] for pa in per_arm], R_o=R_o, rows=rows,
                            hinge_axes=_hinge_axes(system, per_arm), dd0=dd0s, p_o=p_o)


def chain_gravity(cc: ClosedChainModel, E: ca.SX | None = None) -> ca.SX:
    """G (k,): the closed chain's bias E (default ``cc.E``) at rest, theta' = 0."""
    E = cc.E if E is None else E
    return ca.substitute(E, cc.theta_d, ca.DM.zeros(cc.theta_d.numel()))


def chain_coriolis(cc: ClosedChainModel, x: ca.SX, E: ca.SX | None = None) -> ca.SX:
    """C(nu) x (k,) with C(nu) = 1/2 (dE/dtheta') J_theta: the factorization of the bias E
    (default ``cc.E``) with C(nu) nu = E - G, E - G being quadratic in the rates (not the
    Christoffel one; mac.laws.variable_structure, mac.regressor)."""
    E = cc.E if E is None else E
    return 0.5 * ca.jtimes(E, cc.theta_d, ca.mtimes(ca.vertcat(*cc.J_theta), x))


def _hinge_axes(system: System, per_arm: list) -> list | None:
    """World axis of every hinge grasp (the tip rotation times the axis: the hinge turns
    about it, so before and after the joint give the same), None per rigid grasp."""
    hinges = system.object.hinges
    if not hinges:
        return None
    return [ca.mtimes(pa["pose"][:3, :3], ca.DM(hinges[a.name])) if a.name in hinges else None
            for a, pa in zip(system.arms, per_arm)]


def self_motion(model: "Model", q, qd) -> np.ndarray:
    """Per arm, |N_i qd_i| (rad/s, m/s) with N_i = I - J_i^+ J_i of its tip Jacobian: the part
    of the joint rates that leaves the tip at rest, a redundant chain's self-motion (0 for
    an arm of no more joints than its tip's 6 coordinates, up to round-off).

    Parameters
    ----------
    model : Model
    q, qd : ndarray (nq,)
    """
    out = []
    for am in model.arms:
        a = am.arm
        J, _ = model.jacobian(q, qd, a.name)
        if model.closed_chain is not None:
            J = J[model.closed_chain.rows]
        out.append(np.linalg.norm((np.eye(a.nq) - np.linalg.pinv(J) @ J) @ np.asarray(qd, float)[model.arm_slice(a.name)]))
    return np.array(out)


def closure(system: System, object_pose, q0=None, *, model: "Model | None" = None,
            tol: float = 1e-12, iterations: int = 200) -> np.ndarray:
    """Joint angles of every arm that close the chain around an object pose (numerical IK).

    Parameters
    ----------
    system : System
        With an ``object`` block (its grasps).
    object_pose : ndarray (4, 4) or (6,) or (3,)
        Object frame in the world: a homogeneous transform, [x, y, z, yaw, pitch, roll]
        (ZYX), or planar [x, y, yaw].
    q0 : ndarray (nq,) or None
        Initial guess (default: 0.3 rad on every joint); picks the IK branch.
    model : Model or None
        The system's model, if already built.

    Returns
    -------
    ndarray (nq,)
        Stacked joint angles, arm by arm.

    Raises
    ------
    ValueError
        When an arm does not converge (target out of reach or a singular branch).
    """
    from scipy.spatial.transform import Rotation  # SciPy (~0.3 s): only to solve a closure, not by import mac.model

    T = _object_transform(object_pose)
    model = model or build_model(system)
    q = np.full(system.nq, 0.3) if q0 is None else np.array(q0, dtype=float)
    planar = system.task.orientation == "planar"
    rows = [0, 1, 5] if planar else list(range(6))
    for arm in system.arms:
        s = model.arm_slice(arm.name)
        target = T @ system.object.grasps[arm.name]
        for _ in range(iterations):
            P = model.tip_pose(q, arm.name)
            err = np.concatenate([target[:3, 3] - P[:3, 3],
                                  Rotation.from_matrix(target[:3, :3] @ P[:3, :3].T).as_rotvec()])[rows]
            if np.abs(err).max() < tol:
                break
            J = model.jacobian(q, np.zeros_like(q), arm.name)[0][rows]
            step = np.linalg.lstsq(J, err, rcond=None)[0]
            scale = min(1.0, 0.5 / max(np.abs(step).max(), 1e-300))  # limit the step to 0.5 rad
            q[s] += scale * step
        else:
            raise ValueError(f"closure: arm '{arm.name}' did not reach its grasp (residual "
                             f"{np.abs(err).max():.3g}); try another initial guess q0")
    return q


# ----------------------------------------------------------------------------- constrained object

_CA_FUNCTIONS = {"sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "asin": ca.asin, "acos": ca.acos,
                 "atan": ca.atan, "atan2": ca.atan2, "exp": ca.exp, "log": ca.log, "Abs": ca.fabs,
                 "sinh": ca.sinh, "cosh": ca.cosh, "tanh": ca.tanh}


def sympy_to_casadi(expr, values: dict):
    """A SymPy expression of the system file's parser (:func:`mac.describe.parse_expression`)
    as CasADi, its symbols replaced by `values` (name -> SX)."""
    def walk(e):
        if e.is_Symbol:
            return values[e.name]
        if e.is_Number or e in (sp.pi, sp.E):
            return float(e)
        if e.is_Add:
            out = walk(e.args[0])
            for a in e.args[1:]:
                out = out + walk(a)
            return out
        if e.is_Mul:
            out = walk(e.args[0])
            for a in e.args[1:]:
                out = out * walk(a)
            return out
        if e.is_Pow:
            b, x = e.args
            if x == sp.Rational(1, 2):
                return ca.sqrt(walk(b))
            return walk(b) ** walk(x)
        name = type(e).__name__
        if name in _CA_FUNCTIONS:
            return _CA_FUNCTIONS[name](*[walk(a) for a in e.args])
        raise ValueError(f"no CasADi form for {e}")

    return walk(expr)


def _pose_values(constraint, R, p_o) -> dict:
    """The constraint's names (contact point position, object angles) in the object pose."""
    pc = p_o + ca.mtimes(R, ca.DM(constraint.point))
    e = euler_zyx(R)
    if constraint.names[2] == "yaw":  # planar: x, y, yaw
        return {"x": pc[0], "y": pc[1], "yaw": e[0]}
    return dict(zip(constraint.names, [pc[0], pc[1], pc[2], e[0], e[1], e[2]]))


def pose_transform(y: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The object origin p (3,) and rotation R (3, 3) of a pose vector y (SX): planar
    [x, y, yaw] or [x, y, z, yaw, pitch, roll] with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    if y.numel() == 3:
        p, e = ca.vertcat(y[0], y[1], 0), ca.vertcat(y[2], 0, 0)
    else:
        p, e = y[:3], y[3:]
    c, s = ca.cos(e), ca.sin(e)
    Rz = ca.vertcat(ca.horzcat(c[0], -s[0], 0), ca.horzcat(s[0], c[0], 0), ca.horzcat(0, 0, 1))
    Ry = ca.vertcat(ca.horzcat(c[1], 0, s[1]), ca.horzcat(0, 1, 0), ca.horzcat(-s[1], 0, c[1]))
    Rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c[2], -s[2]), ca.horzcat(0, s[2], c[2]))
    return p, ca.mtimes([Rz, Ry, Rx])


def surface_function(system: System, with_time: bool = False) -> ca.Function:
    """``rho(p_o, R_o) -> [Phi; r_p]`` (k,): the constraints Phi_1 ... Phi_nc (``object.constraint.
    surfaces``; one with ``surface``) and the motion coordinates of the
    object at origin position p_o (3,) and rotation R_o (3, 3, column-major 9), for plants and
    checks that hold the object pose themselves (002 eq. 10-12).  A surface that moves
    (``object.constraint.timed``) is taken at t = 0, or, `with_time`, the Function takes the
    time t (s) as a third input ``rho(p_o, R_o, t)``."""
    c = system.object.constraint
    phis, coords, _ = c.all_expressions()
    p, Rv = ca.SX.sym("p", 3), ca.SX.sym("R", 9)
    vals = _pose_values(c, ca.reshape(Rv, 3, 3), p)
    t = ca.SX.sym("t")
    vals["t"] = t if with_time else ca.SX(0.0)  # a surface that moves: Phi(p, t), else at t = 0
    rho = ca.vertcat(*[sympy_to_casadi(e, vals) for e in [*phis, *coords]])
    if with_time:
        return ca.Function("rho", [p, Rv, t], [rho], ["p", "R", "t"], ["rho"])
    return ca.Function("rho", [p, Rv], [rho], ["p", "R"], ["rho"])


@dataclass
class ConstrainedModel:
    """The closed chain with its object on a surface, in the generalized coordinates
    r = [r_f; r_p] = [Phi; motion coordinates] of 002 (eq. 12-14), as SX in the joints.

    On the surface r_f = Phi = 0, and the dynamics in the object twist nu (ClosedChainModel's D,
    E, B) gain the surface's reaction: ``D nu' + E = B tau - J_phi' f_n`` with f_n the force the
    object exerts along +grad Phi (002 eq. 11) and J_phi = dPhi/dnu, the first row of J_r.

    Attributes
    ----------
    rho : SX (k,)        r = [Phi; r_p] at the measured joints
    J_r : SX (k, k)      dr/dnu: r' = J_r nu (002's J_c in the twist, eq. 13-14)
    r_drift : SX (k,)    r'' = J_r nu' + r_drift (the closed chain's joint accelerations at nu' = 0)
    J_phi : SX (nc, k)   dPhi/dnu: the surfaces' normals in generalized forces (F_c = J_phi' f_n),
                         the first nc rows of J_r (nc the constraints, 1 with ``surface``)
    t : SX (1,) or None  the time (s) a moving surface Phi(p, t) depends on; None: it does not
    r_t, r_t_dot : SX (k,) or None  dr/dt at fixed joints and its total rate along theta' and t:
                         r' = J_r nu + r_t, r'' = J_r nu' + J_r' nu + r_t_dot (J_r' then holds
                         dJ_r/dt too; r_drift the time terms too)
    rate_times : callable    v (k,) -> J_r' v, what :meth:`J_r_dot_times` gives
    """
    rho: ca.SX
    J_r: ca.SX
    r_drift: ca.SX
    J_phi: ca.SX
    rate_times: Callable[[ca.SX], ca.SX] = field(repr=False)
    t: ca.SX | None = None
    r_t: ca.SX | None = None
    r_t_dot: ca.SX | None = None

    def J_r_dot_times(self, v: ca.SX) -> ca.SX:
        """J_r' v (k,), d/dt J_r along the measured rates (and t) times a vector v (k,),
        without forming J_r' (its directional derivatives: a fraction of the instructions of
        the matrix, issue 28)."""
        return self.rate_times(v)



def _object_transform(object_pose) -> np.ndarray:
    """(4, 4) object frame from a transform, [x, y, z, yaw, pitch, roll] (ZYX) or planar
    [x, y, yaw] (m, rad), as :func:`mac.model.closure` reads it."""
    T = np.asarray(object_pose, dtype=float)
    if T.shape == (4, 4):
        return T
    e = np.zeros(6)
    if T.size == 3:
        e[[0, 1, 3]] = T.ravel()
    elif T.size == 6:
        e[:] = T.ravel()
    else:
        raise ValueError(f"object pose: expected [x, y, yaw], [x, y, z, yaw, pitch, roll] or a (4, 4) "
                         f"transform; got {T.size} values")
    from scipy.spatial.transform import Rotation  # SciPy (~0.3 s): only for a pose, not by import mac.model

    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("ZYX", e[3:]).as_matrix()
    out[:3, 3] = e[:3]
    return out


def surface_coordinates(system: System, object_pose) -> np.ndarray:
    """r = [Phi; r_p] (k,) of ``object.constraint`` at an object pose (see
    :func:`_object_transform` for the forms of `object_pose`; 002 eq. 12)."""
    T = _object_transform(object_pose)
    return np.asarray(surface_function(system)(T[:3, 3], T[:3, :3].ravel(order="F")), float).ravel()

def constrained_model(system: System, model: "Model") -> ConstrainedModel:
    """The surface's coordinates and their derivatives along the closed chain (see the class)."""
    cc = model.closed_chain
    if cc is None or cc.redundant:
        raise ValueError("a constrained object needs a non-redundant closed chain")
    th, thd = cc.theta, cc.theta_d
    c = system.object.constraint
    phis, coords, _ = c.all_expressions()
    vals = _pose_values(c, cc.R_o, cc.p_o)
    t = ca.SX.sym("t") if c.timed else None
    if t is not None:
        vals["t"] = t  # a surface that moves, Phi(p, t) (002 eq. 10)
    rho = ca.vertcat(*[sympy_to_casadi(e, vals) for e in [*phis, *coords]])
    drho = ca.jacobian(rho, th)                                  # (k, nq)
    Jth = ca.vertcat(*cc.J_theta)                                # theta' = J_theta nu
    J_r = product(drho, Jth)                                     # (002, eq. 13-14)
    rdot = ca.mtimes(drho, thd)
    k = int(rho.numel())
    # J_r' v = (d drho / dt) J_theta v + drho J_theta' v, J_theta_i' v = (P J_i)^-1 ((P X_i)' v -
    # (P J_i)' J_theta_i v): the inverse's rate in closed form, not differentiated through the
    # solve (so that the solve stays one, numeric_solves), each matrix's rate times its vector
    def rate_times(v: ca.SX) -> ca.SX:
        u = ca.mtimes(Jth, v)
        Ju_d = ca.vertcat(*[solve(PJ, _rate_times(PX, th, thd, v) - _rate_times(PJ, th, thd, ca.mtimes(J, v)))
                            for PJ, PX, J in zip(cc.P_J, cc.PX, cc.J_theta)])
        out = _rate_times(drho, th, thd, u) + ca.mtimes(drho, Ju_d)
        return out if t is None else out + ca.mtimes(ca.reshape(ca.jacobian(ca.vec(J_r), t), k, k), v)
    if t is None:
        # r'' = drho theta'' + (d drho / dt) theta', theta'' = J_theta nu' + dd0
        r_drift = ca.mtimes(drho, ca.vertcat(*cc.dd0)) + ca.jtimes(rdot, th, thd)
        return ConstrainedModel(rho=rho, J_r=J_r, r_drift=r_drift, J_phi=J_r[:c.k, :], rate_times=rate_times)
    # a moving surface: r' = J_r nu + r_t, its rates along theta' and t
    r_t = ca.jacobian(rho, t)
    r_t_dot = ca.jtimes(r_t, th, thd) + ca.jacobian(r_t, t)
    rdot = rdot + r_t
    r_drift = ca.mtimes(drho, ca.vertcat(*cc.dd0)) + ca.jtimes(rdot, th, thd) + ca.jacobian(rdot, t)
    return ConstrainedModel(rho=rho, J_r=J_r, r_drift=r_drift, J_phi=J_r[:c.k, :], rate_times=rate_times,
                            t=t, r_t=r_t, r_t_dot=r_t_dot)


def _rate_times(M: ca.SX, q: ca.SX, qd: ca.SX, v: ca.SX) -> ca.SX:
    """(dM/dt) v along q' = qd, v held (M an SX matrix in q; v any vector expression): one
    directional derivative of M v' at a stand-in symbol for v."""
    s = ca.SX.sym("v", int(v.numel()))
    return ca.substitute(ca.jtimes(ca.mtimes(M, s), q, qd), s, v)


def chain_inertia_times(cc: ClosedChainModel, a: ca.SX) -> ca.SX:
    """D a (k,) without forming D: sum_i J_theta_i' (M_i (J_theta_i a)) + Mo a (000, eq. 5),
    products of a matrix and a vector only (issue 28)."""
    out = ca.mtimes(cc.Mo, a)
    for J, M in zip(cc.J_theta, cc.M_arm):
        out = out + ca.mtimes(J.T, ca.mtimes(M, ca.mtimes(J, a)))
    return out
