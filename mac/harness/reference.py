"""The numeric reference: the same arms built in Pinocchio.

A URDF arm is Pinocchio's own parse of the URDF, reduced to the root -> tip chain; a DH arm
is its chain of joints (placements, axes, inertias from :mod:`mac.describe`) handed to
Pinocchio joint by joint.  Kinematics and dynamics then come from Pinocchio's algorithms
(``crba``, ``nonLinearEffects``, ``computeGeneralizedGravity``, frame Jacobians and
classical accelerations), independent of the CasADi recursions in :mod:`mac.model`.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.linalg import block_diag
from scipy.spatial.transform import Rotation

from ..describe import Arm, System, urdf_chain_model
from ..laws import formulation

__all__ = ["PinocchioArm", "PinocchioSystem", "add_chain", "build_pin_model", "euler_zyx_rate_matrix", "pose_rates"]


def add_chain(model: pin.Model, arm: Arm, prefix: str = "", scale: float = 1.0) -> int:
    """Append the joints of `arm` (:class:`mac.describe.Joint`) under the universe of `model`,
    masses and inertias times `scale`; returns the last joint's id."""
    parent = 0
    for jt in arm.joints:
        axis = np.asarray(jt.axis, dtype=float)
        jm = (pin.JointModelRevoluteUnaligned if jt.kind == "revolute" else pin.JointModelPrismaticUnaligned)(axis)
        parent = model.addJoint(parent, jm, pin.SE3(jt.placement), prefix + jt.name)
        model.appendBodyToJoint(parent, pin.Inertia(jt.mass * scale, np.asarray(jt.com, dtype=float),
                                                    np.asarray(jt.inertia, dtype=float) * scale),
                                pin.SE3.Identity())
    return parent


def build_pin_model(arm: Arm) -> tuple[pin.Model, int]:
    """A Pinocchio model of a chain of :class:`mac.describe.Joint` and its tip frame id."""
    model = pin.Model()
    parent = add_chain(model, arm)
    model.armature = np.array([jt.armature for jt in arm.joints], dtype=float)
    tip = model.addFrame(pin.Frame("tip", parent, pin.SE3(arm.tip), pin.FrameType.OP_FRAME))
    return model, tip


def euler_zyx_rate_matrix(e: np.ndarray) -> np.ndarray:
    """B(a, b) with world angular velocity w = B [a', b', c'] for R = Rz(a) Ry(b) Rx(c)."""
    a, b = e[0], e[1]
    return np.array([[0.0, -np.sin(a), np.cos(a) * np.cos(b)],
                     [0.0, np.cos(a), np.sin(a) * np.cos(b)],
                     [1.0, 0.0, -np.sin(b)]])


class PinocchioArm:
    """One arm in Pinocchio, with q in the arm's own (angle) coordinates.

    Parameters
    ----------
    arm : Arm
    gravity : ndarray, shape (3,)
        World gravity, m/s^2.
    """

    def __init__(self, arm: Arm, gravity: np.ndarray) -> None:
        self.arm = arm
        if arm.file is not None:
            def fail(key, msg):
                return ValueError(f"{arm.file}: {key}: {msg}")
            self.model, self.tip, root = urdf_chain_model(arm.file, arm.urdf_tip, arm.urdf_root, fail,
                                                          arm.file_format)
            if arm.payload is not None:  # (the DH chain has it in its last joint's body already)
                m, c, I = arm.payload
                last = self.model.njoints - 1
                self.model.inertias[last] = self.model.inertias[last] + pin.SE3(arm.tip).act(
                    pin.Inertia(float(m), np.asarray(c, float), np.asarray(I, float)))
            # world <- the file's universe: base * root^-1; Pinocchio's gravity lives in its universe
            self.world = pin.SE3(arm.base) * root.inverse()
            self.tool = pin.SE3(arm.tool)
        else:
            self.model, self.tip = build_pin_model(arm)
            self.world, self.tool = pin.SE3.Identity(), pin.SE3.Identity()
        self.model.gravity = pin.Motion(self.world.rotation.T @ np.asarray(gravity, dtype=float),
                                        np.zeros(3))
        f = self.model.frames[self.tip]
        # the tool offset as a frame of its own, for Jacobians and accelerations at the tip
        self.tool_frame = self.model.addFrame(pin.Frame(
            "mac_tool", f.parentJoint, f.placement * self.tool, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()

    def pin_q(self, q: np.ndarray) -> np.ndarray:
        """Angles (nv,) -> Pinocchio configuration (nq,): continuous joints become (cos, sin)."""
        out = np.empty(self.model.nq)
        for j in range(1, self.model.njoints):
            iq, iv = self.model.idx_qs[j], self.model.idx_vs[j]
            if self.model.nqs[j] == 2:
                out[iq:iq + 2] = np.cos(q[iv]), np.sin(q[iv])
            else:
                out[iq] = q[iv]
        return out

    def mass_matrix(self, q):
        M = pin.crba(self.model, self.data, self.pin_q(q))
        return np.triu(M) + np.triu(M, 1).T

    def bias(self, q, qd):
        return pin.nonLinearEffects(self.model, self.data, self.pin_q(q), np.asarray(qd, float)).copy()

    def gravity(self, q):
        return pin.computeGeneralizedGravity(self.model, self.data, self.pin_q(q)).copy()

    def tip_pose(self, q) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, self.pin_q(q))
        return (self.world * self.data.oMf[self.tip] * self.tool).homogeneous

    def jacobian(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """World-aligned tip Jacobian (6, n) [linear; angular] and its drift (6,)."""
        pq, v = self.pin_q(q), np.asarray(qd, dtype=float)
        pin.forwardKinematics(self.model, self.data, pq, v, np.zeros(self.model.nv))
        pin.computeJointJacobians(self.model, self.data, pq)
        pin.updateFramePlacements(self.model, self.data)
        fid = self.tool_frame
        J = pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
        a = pin.getFrameClassicalAcceleration(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
        Rw = self.world.rotation
        rot = np.block([[Rw, np.zeros((3, 3))], [np.zeros((3, 3)), Rw]])
        return rot @ J, rot @ a.vector

    def output(self, q, orientation: str) -> np.ndarray:
        T = self.tip_pose(q)
        if orientation == "none":
            return T[:3, 3].copy()
        e = Rotation.from_matrix(T[:3, :3]).as_euler("ZYX")  # intrinsic z-y'-x'': Rz Ry Rx
        if orientation == "planar":
            return np.array([T[0, 3], T[1, 3], e[0]])
        return np.concatenate([T[:3, 3], e])

    def output_jacobian_and_drift(self, q, qd, orientation: str) -> tuple[np.ndarray, np.ndarray]:
        """dy/dq and dJy/dt qd from the frame Jacobian and classical acceleration."""
        J, drift = self.jacobian(q, qd)
        return pose_rates(self.tip_pose(q)[:3, :3], J, drift, qd, orientation)


def pose_rates(R: np.ndarray, J: np.ndarray, drift: np.ndarray, qd: np.ndarray,
               orientation: str) -> tuple[np.ndarray, np.ndarray]:
    """Output Jacobian and drift of a frame's pose output from its world-aligned Jacobian J
    (6, n) [linear; angular] and classical acceleration at qdd = 0 (6,): the Euler rates are
    B^-1 w, so their second derivative at qdd = 0 is B^-1 (w' - B' e')."""
    if orientation == "none":
        return J[:3], drift[:3]
    e = Rotation.from_matrix(R).as_euler("ZYX")
    B = euler_zyx_rate_matrix(e)
    Jr = np.linalg.solve(B, J[3:])
    ed = Jr @ qd
    a, b = e[0], e[1]
    dB = np.array([[0, -np.cos(a) * ed[0], -np.sin(a) * np.cos(b) * ed[0] - np.cos(a) * np.sin(b) * ed[1]],
                   [0, -np.sin(a) * ed[0], np.cos(a) * np.cos(b) * ed[0] - np.sin(a) * np.sin(b) * ed[1]],
                   [0, 0, -np.cos(b) * ed[1]]])
    er = np.linalg.solve(B, drift[3:] - dB @ ed)
    Jy, dy = np.vstack([J[:3], Jr]), np.concatenate([drift[:3], er])
    if orientation == "planar":
        return Jy[[0, 1, 3]], dy[[0, 1, 3]]
    return Jy, dy


class PinocchioSystem:
    """Every arm of a system in Pinocchio, with the stacked (block-diagonal) quantities."""

    def __init__(self, system: System) -> None:
        self.system = system
        self.arms = [PinocchioArm(a, system.gravity) for a in system.arms]
        self.slices, start = [], 0
        for a in system.arms:
            self.slices.append(slice(start, start + a.nq))
            start += a.nq

    def _stack(self, fn, *vs):
        return [fn(arm, *[v[s] for v in vs]) for arm, s in zip(self.arms, self.slices)]

    def mass_matrix(self, q):
        return block_diag(*self._stack(PinocchioArm.mass_matrix, q))

    def bias(self, q, qd):
        return np.concatenate(self._stack(PinocchioArm.bias, q, qd))

    def gravity(self, q):
        return np.concatenate(self._stack(PinocchioArm.gravity, q))

    def _holds_object(self) -> bool:
        """The arms hold one object (closed_chain and the surface formulations): y is its pose."""
        return formulation(self.system).holds_object

    def _object(self, q):
        """Closed chain: object frame through arm 0 (its tip pose times the inverse grasp)."""
        a0 = self.arms[0]
        T = a0.tip_pose(q[self.slices[0]]) @ np.linalg.inv(self.system.object.grasps[a0.arm.name])
        return a0, T

    def output(self, q):
        o = self.system.task.orientation
        if self._holds_object():
            T = self._object(q)[1]
            e = Rotation.from_matrix(T[:3, :3]).as_euler("ZYX")
            return np.array([T[0, 3], T[1, 3], e[0]]) if o == "planar" else np.concatenate([T[:3, 3], e])
        if self.system.task.frame is not None:
            return np.concatenate(self._stack(lambda a, x: self._framed(a, x)[0], q))
        return np.concatenate(self._stack(lambda a, x: a.output(x, o), q))

    def _framed(self, a: "PinocchioArm", q, qd=None):
        """The pose output of arm `a` in ``task.frame`` (F^-1 T), and with qd its Jacobian and
        drift (the world-aligned ones rotated by R_F'); on the tool the world pose T F and the
        rigid body's Jacobian and drift at F's origin."""
        o, F = self.system.task.orientation, np.asarray(self.system.task.frame)
        tool = self.system.task.on_tool
        # on the tool: the world pose T F of the frame the tip carries (task.frame.fixed_to: tool)
        T = a.tip_pose(q) @ F if tool else np.linalg.solve(F, a.tip_pose(q))
        e = Rotation.from_matrix(T[:3, :3]).as_euler("ZYX")
        y = T[:3, 3].copy() if o == "none" else np.concatenate([T[:3, 3], e])
        if qd is None:
            return y, None
        J, drift = a.jacobian(q, qd)
        if tool:  # the frame's origin: v + w x r, a + w' x r + w x (w x r), r = R_tip o_F
            r = T[:3, 3] - a.tip_pose(q)[:3, 3]
            rx = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
            w = J[3:] @ np.asarray(qd, float)
            Jo = np.vstack([J[:3] - rx @ J[3:], J[3:]])
            do = np.concatenate([drift[:3] - rx @ drift[3:] + np.cross(w, np.cross(w, r)), drift[3:]])
            return y, pose_rates(T[:3, :3], Jo, do, qd, o)
        E = block_diag(F[:3, :3].T, F[:3, :3].T)
        return y, pose_rates(T[:3, :3], E @ J, E @ drift, qd, o)

    def output_jacobian_and_drift(self, q, qd):
        o = self.system.task.orientation
        if self._holds_object():
            # object origin: v_o = v_tip + w x r, a_o = a_tip + w' x r + w x (w x r), r = p_o - p_tip
            a0, T = self._object(q)
            s = self.slices[0]
            J, drift = a0.jacobian(q[s], qd[s])
            r = T[:3, 3] - a0.tip_pose(q[s])[:3, 3]
            rx = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
            w = J[3:] @ qd[s]
            Jo = np.vstack([J[:3] - rx @ J[3:], J[3:]])
            do = np.concatenate([drift[:3] - rx @ drift[3:] + np.cross(w, np.cross(w, r)), drift[3:]])
            Jy, dy = pose_rates(T[:3, :3], Jo, do, qd[s], o)
            full = np.zeros((Jy.shape[0], q.size))
            full[:, s] = Jy
            return full, dy
        if self.system.task.frame is not None:
            parts = self._stack(lambda a, x, xd: self._framed(a, x, xd)[1], q, qd)
        else:
            parts = self._stack(lambda a, x, xd: a.output_jacobian_and_drift(x, xd, o), q, qd)
        return block_diag(*[p[0] for p in parts]), np.concatenate([p[1] for p in parts])
