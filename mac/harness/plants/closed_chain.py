"""All arms and the held object as one Pinocchio model: :class:`ClosedChainPlant`.

The object is a free-floating body, every grasp a rigid constraint (a 6-D one, or for a hinge
grasp two 3-D points of its axis) solved by Pinocchio's ``constraintDynamics`` with Baumgarte
stabilization; the plant knows nothing of the controller's closed-chain model (J_theta, D, E).
The flexible and the surface plants are subclasses.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ...model import euler_zyx
from ..reference import add_chain, euler_zyx_rate_matrix
from .params import apply_params, friction_params, joint_friction
from .state import _StatePlant

if TYPE_CHECKING:
    from ...describe import System


#: m: the second point of a hinge grasp's axis that ClosedChainPlant holds to the object
HINGE_POINT = 0.1


class ClosedChainPlant(_StatePlant):
    """All arms and the object as one Pinocchio model, closed by rigid 6-D constraints.

    The object is a free-floating body; every grasp is a ``RigidConstraintModel`` (CONTACT_6D)
    between the arm's last joint (at its tip frame) and the object (at the grasp), solved by
    ``constraintDynamics`` with Baumgarte stabilization.  A hinge grasp (``object.grasps.<arm>.
    joint``) is no Pinocchio joint: two CONTACT_3D constraints hold two points of its axis
    (the tip's origin and HINGE_POINT along the axis) to the object, a 5-D constraint (one of
    the six rows dependent; the proximal solver's regularization handles it), and
    :meth:`joints` reads the hinge angle and rate off the tip's and the object's poses.  The plant is independent of the
    controller's closed-chain model: it knows nothing of J_theta, D or E.  Its state is the
    arms' angles and the object's pose (XYZ + quaternion), then their velocities (the free
    flyer's local); x = [q, qd] of the arms.

    Parameters
    ----------
    system : System
    perturbation : float
        Masses and inertias of the arms and the object scaled by 1 + perturbation.
    baumgarte : (float, float)
        Position and velocity gains of the constraint stabilization.
    """

    def __init__(self, system: System, perturbation: float = 0.0,
                 baumgarte: tuple[float, float] = (400.0, 40.0), params=None) -> None:
        self.system = system
        self.baumgarte = tuple(float(b) for b in baumgarte)
        scale = 1.0 + perturbation
        model = pin.Model()
        o = system.object
        # a hinge grasp: the arm without its passive joint (mac.describe.hinged_arm), the tip at
        # the hinge; the joint itself is the 5-D constraint below, not a Pinocchio joint
        self.hinges = [o.hinges.get(a.name) for a in system.arms]
        chains = [a if u is None else dataclasses.replace(a, joints=a.joints[:-1], tip=a.joints[-1].placement)
                  for a, u in zip(system.arms, self.hinges)]
        self.tips = [(add_chain(model, a, f"{a.name}_", scale), pin.SE3(a.tip)) for a in chains]
        self.nth = sum(a.nq for a in chains)
        # the controller's joints (hinge angles included) that are the plant's
        self._act = np.array([i for i, jt in enumerate(jt for a in system.arms for jt in a.joints)
                              if not jt.passive], dtype=int)
        self.obj = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object")
        model.appendBodyToJoint(self.obj, pin.Inertia(o.mass * scale, np.asarray(o.com, float),
                                                      np.asarray(o.inertia, float) * scale), pin.SE3.Identity())
        model.armature = np.concatenate([[jt.armature for a in system.arms for jt in a.joints], np.zeros(6)])
        model.gravity = pin.Motion(np.asarray(system.gravity, dtype=float), np.zeros(3))
        self.model = model
        apply_params(params, self.param_slots())
        self.friction = friction_params(params, system.arms)
        self.data = model.createData()
        self.cmodels = pin.StdVec_RigidConstraintModel()
        for (j, tip), a, u in zip(self.tips, system.arms, self.hinges):
            g = pin.SE3(o.grasps[a.name])
            if u is None:
                cms = [pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, j, tip, self.obj, g,
                                                pin.ReferenceFrame.LOCAL)]
            else:
                # a hinge: two points of its axis held together (3-D each, 5 independent rows),
                # the object free to turn about the axis
                d = pin.SE3(np.eye(3), HINGE_POINT * np.asarray(u, float))
                cms = [pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, j, tip * e, self.obj, g * e,
                                                pin.ReferenceFrame.LOCAL) for e in (pin.SE3.Identity(), d)]
            for cm in cms:
                cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(*baumgarte))
                self.cmodels.append(cm)
        self.cdatas = pin.StdVec_RigidConstraintData()
        for cm in self.cmodels:
            self.cdatas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.cmodels, self.cdatas)
        # a hinge's two point constraints have one dependent row: the proximal iterations need
        # a regularization well above round-off to converge to the exact accelerations (mu =
        # 1e-6: the exactness test's error 2.3e-9 relative, the same at 1e-4 and 1e-3; 1e-10
        # gives 8.6e-6 and 1e-12 2.5e-3, not converged)
        self.prox = pin.ProximalSettings(1e-12, 1e-12, 20) if not any(u is not None for u in self.hinges) \
            else pin.ProximalSettings(1e-14, 1e-6, 300)
        self.planar = system.task.orientation == "planar"
        self.nq = sum(a.nq for a in system.arms)
        self._nc, self._nv = model.nq, model.nv
        self.nx = 2 * self.nq
        self.state_names = [f"q[{i}]" for i in range(self.nq)] + [f"qd[{i}]" for i in range(self.nq)]

    def param_slots(self) -> dict:
        """{arm name: (the chain's pin.Model, its links' joint ids), "object": (model, [free flyer])}."""
        out = {a.name: (self.model, list(range(j - a.nq + 1, j + 1))) for (j, _), a in zip(self.tips, self.system.arms)}
        out["object"] = (self.model, [self.obj])
        return out

    def initial(self, theta: np.ndarray, theta_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closed configuration from the arms' angles: the object pose follows from arm 0
        (through its hinge angle, the last of its joints, for a hinge grasp)."""
        a0 = self.system.arms[0]
        theta = np.asarray(theta, dtype=float)
        x = np.concatenate([theta[self._act], np.zeros(7)])
        pin.framesForwardKinematics(self.model, self.data, x)
        j, tip = self.tips[0]
        T_tip = self.data.oMi[j] * tip
        if self.hinges[0] is not None:
            T_tip = T_tip * pin.SE3(pin.AngleAxis(float(theta[a0.nq - 1]), np.asarray(self.hinges[0], float)).matrix(),
                                    np.zeros(3))
        T_o = T_tip * pin.SE3(self.system.object.grasps[a0.name]).inverse()
        x[self.nth:] = pin.SE3ToXYZQUAT(T_o)
        v = np.concatenate([np.asarray(theta_d, dtype=float)[self._act], np.zeros(6)])
        if np.any(theta_d):
            raise ValueError("the closed-chain plant starts at rest (qd0 = 0)")
        return x, v

    def integrate(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return pin.integrate(self.model, x, dx)

    def acceleration(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if self.friction is not None:
            tau = tau - joint_friction(v[:self.nth], *self.friction)
        if len(tau) != self.nth:
            tau = np.asarray(tau)[self._act]  # the controller's torques: a hinge's (0) dropped
        full = np.concatenate([tau, np.zeros(6)])
        return pin.constraintDynamics(self.model, self.data, x, v, full, self.cmodels, self.cdatas,
                                      self.prox).copy()

    def joints(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if len(self._act) == self.nq:
            return x[:self.nth], v[:self.nth]
        # hinge angles and rates from the relative pose and rates of tip and object:
        # Rot(u, phi) = R_tip' R_o R_grasp, phi' = u . (w_o - w_tip) (world)
        pin.forwardKinematics(self.model, self.data, x, v)
        T_o = self.object_pose(x)
        w_o = T_o.rotation @ v[self.nth + 3:self.nth + 6]
        q, qd = np.zeros(self.nq), np.zeros(self.nq)
        q[self._act], qd[self._act] = x[:self.nth], v[:self.nth]
        end = 0
        for (j, tip), a, u in zip(self.tips, self.system.arms, self.hinges):
            end += a.nq
            if u is None:
                continue
            T_tip = self.data.oMi[j] * tip
            R = T_tip.rotation.T @ T_o.rotation @ self.system.object.grasps[a.name][:3, :3]
            u = np.asarray(u, float)
            q[end - 1] = np.arctan2(0.5 * u @ np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]),
                                    0.5 * (np.trace(R) - 1.0))
            w_tip = self.data.oMi[j].rotation @ self.data.v[j].angular
            qd[end - 1] = (T_tip.rotation @ u) @ (w_o - w_tip)
        return q, qd

    def object_pose(self, x: np.ndarray) -> pin.SE3:
        return pin.XYZQUATToSE3(x[self.nth:self.nth + 7])

    def measure(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Object pose output and its rate from the free flyer (not through the arms)."""
        T = self.object_pose(x)
        R = T.rotation
        e = euler_zyx(R)
        w = R @ v[self.nth + 3:self.nth + 6]
        vo = R @ v[self.nth:self.nth + 3]  # free-flyer velocity is local: origin velocity in world
        if self.planar:
            return np.array([T.translation[0], T.translation[1], e[0]]), np.array([vo[0], vo[1], w[2]])
        return np.concatenate([T.translation, e]), np.concatenate([vo, np.linalg.solve(euler_zyx_rate_matrix(e), w)])

    def drift(self, x: np.ndarray) -> float:
        """Largest distance between an arm's tip and its grasp point on the object, m."""
        pin.framesForwardKinematics(self.model, self.data, x[:self._nc])
        T_o = self.object_pose(x)
        out = 0.0
        for (j, tip), a, u in zip(self.tips, self.system.arms, self.hinges):
            d = (self.data.oMi[j] * tip).translation - (T_o * pin.SE3(self.system.object.grasps[a.name])).translation
            out = max(out, float(np.linalg.norm(d)))
            if u is not None:  # a hinge: the second point of its axis too
                e = pin.SE3(np.eye(3), HINGE_POINT * np.asarray(u, float))
                d = (self.data.oMi[j] * tip * e).translation - (T_o * pin.SE3(self.system.object.grasps[a.name]) * e).translation
                out = max(out, float(np.linalg.norm(d)))
        return out

    def contact_wrenches(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Wrench each arm exerts on the object at its tip, world axes [f; m], stacked (6 m)."""
        self.acceleration(x, v, tau)
        return self._tip_wrenches(self.data.lambda_c)

    def _tip_wrenches(self, lambda_c: np.ndarray) -> np.ndarray:
        """:meth:`contact_wrenches` from the grasps' multipliers `lambda_c` (Pinocchio's layout
        and sign, ``M a + nle = tau + J' lambda_c``), the tips' poses of the last kinematics."""
        out = []
        for i, (j, tip) in enumerate(self.tips):
            lam = lambda_c[6 * i:6 * i + 6]  # on the arm (joint 1 side), local tip axes
            u = self.hinges[i]
            if u is not None:  # the hinge's two point forces: at the tip and HINGE_POINT along u
                lam = np.concatenate([lam[:3] + lam[3:], np.cross(HINGE_POINT * np.asarray(u, float), lam[3:])])
            R = (self.data.oMi[j] * tip).rotation
            out.append(-np.concatenate([R @ lam[:3], R @ lam[3:]]))
        return np.concatenate(out)

    def internal_wrench(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Internal part of the contact wrenches: (I - G^+ G) lambda with the grasp matrix G
        of the tips (the same projection the controller commands), kept rows only."""
        lam = self.contact_wrenches(x, v, tau)
        pin.framesForwardKinematics(self.model, self.data, x)
        p_o = self.object_pose(x).translation
        rows = [0, 1, 5] if self.planar else list(range(6))
        cols = []
        for (j, tip) in self.tips:
            r = (self.data.oMi[j] * tip).translation - p_o
            Xt = np.eye(6)
            Xt[3:, :3] = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
            cols.append(Xt[np.ix_(rows, rows)])
        G = np.hstack(cols)
        lr = np.concatenate([lam[6 * i:6 * i + 6][rows] for i in range(len(self.tips))])
        if all(u is None for u in self.hinges):
            return lr - G.T @ np.linalg.solve(G @ G.T, G @ lr)
        # hinge grasps transmit no moment about their axes: the complement of the minimum-norm
        # wrenches within that subspace, Q G' (G Q G')^-1 G (the law's distribution)
        Q = np.eye(G.shape[1])
        for i, ((j, tip), u) in enumerate(zip(self.tips, self.hinges)):
            if u is not None:
                uw = (self.data.oMi[j] * tip).rotation @ np.asarray(u, float)
                Q[6 * i + 3:6 * i + 6, 6 * i + 3:6 * i + 6] -= np.outer(uw, uw)
        return lr - Q @ G.T @ np.linalg.solve(G @ Q @ G.T, G @ lr)

    # the general interface's closed-chain records
    def drift_state(self, s: np.ndarray) -> float:
        return self.drift(self._split(s)[0])

    def internal_state(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        c, v, _ = self._split(s)
        return self.internal_wrench(c, v, self.joint_torque(s, u))

    def holding_torque(self, x: np.ndarray) -> np.ndarray:
        """The smallest joint torques (2-norm) that hold the closed chain at rest in
        configuration `x` (every acceleration zero).  The constrained acceleration is affine in
        tau, a(tau) = a(0) + A tau, so A is exact from nth + 1 evaluations; the internal
        wrenches (the null space of A) are left out: the proximal solver's regularization
        leaves their singular values at ~1e-14 of the largest (not 0), hence rcond = 1e-9
        (with numpy's default they are inverted: torques of 2e4 N m instead of 190 N m for
        the two planar arms)."""
        v = np.zeros(self._nv)
        a0 = self.acceleration(x, v, np.zeros(self.nth))
        A = np.column_stack([self.acceleration(x, v, e) - a0 for e in np.eye(self.nth)])  # (no hinge torque)
        return np.linalg.lstsq(A, -a0, rcond=1e-9)[0]
