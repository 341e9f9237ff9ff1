"""Stage 2, model: CasADi SX expressions of the arms' kinematics and rigid-body dynamics.

Per arm, from the plain chain of :mod:`mac.describe`:

* tip pose in the world (a symbolic forward-kinematics product),
* the task output y (position + ZYX Euler angles, position only, or planar x, y, yaw),
* the geometric Jacobian (world-aligned, linear rows first, as Pinocchio's
  ``LOCAL_WORLD_ALIGNED``) and the output Jacobian dy/dq, and their drifts dJ/dt qd,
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

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Sequence

import casadi as ca
import numpy as np

from .describe import Arm, Joint, System

__all__ = ["ArmModel", "Model", "build_model", "euler_zyx", "output_layout", "pose_output"]


# ----------------------------------------------------------------------------- spatial algebra

def _skew(v):
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]),
                      ca.horzcat(-v[1], v[0], 0))


def _axis_rotation(axis: np.ndarray, c, s):
    """Rodrigues' formula R = I + s K + (1 - c) K^2 for a constant unit axis."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    K2 = K @ K
    return ca.DM(np.eye(3)) + s * ca.DM(K) + (1 - c) * ca.DM(K2)


def _joint_transform(joint: Joint, q):
    """(E, r): the joint frame in its parent frame at coordinate q (E rotation, r origin)."""
    P = joint.placement
    PR, Pp = ca.DM(P[:3, :3]), ca.DM(P[:3, 3])
    if joint.kind == "revolute":
        return ca.mtimes(PR, _axis_rotation(joint.axis, ca.cos(q), ca.sin(q))), Pp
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


def _subspace(joint: Joint):
    a = ca.DM(joint.axis)
    z = ca.DM.zeros(3)
    return (a, z) if joint.kind == "revolute" else (z, a)


def rnea(arm: Arm, q, qd, qdd, gravity: np.ndarray):
    """Recursive Newton-Euler: tau = M(q) qdd + C(q, qd) qd + G(q) (SX, shape (n, 1)).

    The base accelerates at -gravity, so G(q) comes out of the same pass (Featherstone 5.3).
    """
    n = arm.nq
    X = [_joint_transform(j, q[i]) for i, j in enumerate(arm.joints)]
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
        m, h, Io = _body_inertia(j)
        nI, fI = _inertia_apply(m, h, Io, aw, av)
        nv, fv = _inertia_apply(m, h, Io, w, v)
        # f_i = I a + v x* (I v)
        forces.append([nI + ca.cross(w, nv) + ca.cross(v, fv), fI + ca.cross(w, fv)])
    tau = [None] * n
    for i in reversed(range(n)):
        Sw, Sv = _subspace(arm.joints[i])
        nf, ff = forces[i]
        tau[i] = ca.mtimes(Sw.T, nf) + ca.mtimes(Sv.T, ff)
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
    comp = [list(_body_inertia(j)) for j in arm.joints]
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


def forward_kinematics(arm: Arm, q):
    """World frames of every joint and the tip: list of (R, p) SX, joints then tip."""
    R, p = ca.DM.eye(3), ca.DM.zeros(3)
    frames = []
    for i, j in enumerate(arm.joints):
        E, r = _joint_transform(j, q[i])
        p = p + ca.mtimes(R, r)
        R = ca.mtimes(R, E)
        frames.append((R, p))
    T = arm.tip
    frames.append((ca.mtimes(R, ca.DM(T[:3, :3])), p + ca.mtimes(R, ca.DM(T[:3, 3]))))
    return frames


def geometric_jacobian(arm: Arm, frames) -> ca.SX:
    """Tip Jacobian (6, n), world-aligned at the tip origin, rows [linear; angular]."""
    p_tip = frames[-1][1]
    cols = []
    for i, j in enumerate(arm.joints):
        R, p = frames[i]
        z = ca.mtimes(R, ca.DM(j.axis))
        cols.append(ca.vertcat(ca.cross(z, p_tip - p), z) if j.kind == "revolute"
                    else ca.vertcat(z, ca.DM.zeros(3)))
    return ca.horzcat(*cols)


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


def output_layout(system: System) -> tuple[np.ndarray, np.ndarray]:
    """Where the outputs of `system` sit in the stacked y.

    Returns
    -------
    angles : ndarray of bool, shape (ny,)
        True for an angle (ZYX Euler angle or planar yaw): its errors wrap modulo 2 pi.
    positions : ndarray of int, shape (arms, 3) or (arms, 2)
        Indices of every arm's tip position (x, y, z; planar: x, y).
    """
    o = system.task.orientation
    per = {"zyx": 6, "none": 3, "planar": 3}[o]
    npos = 2 if o == "planar" else 3
    arms = len(system.arms)
    angles = np.zeros(per * arms, dtype=bool)
    for i in range(arms):
        angles[i * per + npos:(i + 1) * per] = True
    positions = np.array([[i * per + j for j in range(npos)] for i in range(arms)], dtype=int)
    return angles, positions


def _drift(Jqd, q, qd):
    """dJ/dt qd = d(J qd)/dq qd, as a forward directional derivative (a third of the
    instructions of forming d(J qd)/dq first)."""
    return ca.jtimes(Jqd, q, qd)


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
    Jy, Jy_drift : SX (ny, n), (ny, 1)
        Output Jacobian dy/dq and dJy/dt qd.
    J, J_drift : SX (6, n), (6, 1)
        Geometric tip Jacobian and its drift (the tip's classical acceleration at qdd = 0).
    M, bias, G : SX (n, n), (n, 1), (n, 1)
    """
    arm: Arm
    q: ca.SX
    qd: ca.SX
    pose: ca.SX
    y: ca.SX
    Jy: ca.SX
    Jy_drift: ca.SX
    J: ca.SX
    J_drift: ca.SX
    M: ca.SX
    bias: ca.SX
    G: ca.SX


def build_arm_model(arm: Arm, gravity: np.ndarray, orientation: str) -> ArmModel:
    """Symbolic kinematics and dynamics of one arm (see :class:`ArmModel`)."""
    n = arm.nq
    q = ca.SX.sym(f"{arm.name}_q", n)
    qd = ca.SX.sym(f"{arm.name}_qd", n)
    frames = forward_kinematics(arm, q)
    R, p = frames[-1]
    pose = ca.vertcat(ca.horzcat(R, p), ca.DM([[0, 0, 0, 1]]))
    y = pose_output(R, p, orientation)
    Jy = ca.jacobian(y, q)
    J = geometric_jacobian(arm, frames)
    zero = ca.DM.zeros(n)
    # y'' = Jy qdd + d/dt(Jy) qd, with Jy qd = y's directional derivative along qd
    return ArmModel(arm=arm, q=q, qd=qd, pose=pose, y=y, Jy=Jy,
                    Jy_drift=_drift(ca.jtimes(y, q, qd), q, qd),
                    J=J, J_drift=_drift(ca.mtimes(J, qd), q, qd), M=crba(arm, q),
                    bias=rnea(arm, q, qd, zero, gravity), G=rnea(arm, q, zero, zero, gravity))


class Model:
    """The stacked model of a system's arms, with numeric methods on numpy arrays.

    The joint vector q is the arms' joints in file order; M is block diagonal; the output y
    stacks every arm's output.  The symbolic parts are ``sym.q, sym.qd, sym.M, sym.bias,
    sym.G, sym.y, sym.Jy, sym.Jy_drift`` (SX) and ``arms`` (list of :class:`ArmModel`);
    ``functions`` holds the CasADi functions behind the numeric methods.

    Parameters
    ----------
    system : System
    """

    def __init__(self, system: System) -> None:
        self.system = system
        self.arms = [build_arm_model(a, system.gravity, system.task.orientation)
                     for a in system.arms]
        q = ca.vertcat(*[a.q for a in self.arms])
        qd = ca.vertcat(*[a.qd for a in self.arms])
        self.sym = SimpleNamespace(
            q=q, qd=qd, M=ca.diagcat(*[a.M for a in self.arms]),
            bias=ca.vertcat(*[a.bias for a in self.arms]),
            G=ca.vertcat(*[a.G for a in self.arms]), y=ca.vertcat(*[a.y for a in self.arms]),
            Jy=ca.diagcat(*[a.Jy for a in self.arms]),
            Jy_drift=ca.vertcat(*[a.Jy_drift for a in self.arms]))
        s = self.sym
        self.functions: dict[str, ca.Function] = {
            "mass_matrix": ca.Function("mass_matrix", [q], [s.M]),
            "bias": ca.Function("bias", [q, qd], [s.bias]),
            "gravity": ca.Function("gravity", [q], [s.G]),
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


def build_model(system: System) -> Model:
    """Symbolic model of `system` with numeric methods (see :class:`Model`)."""
    return Model(system)
