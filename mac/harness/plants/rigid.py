"""The rigid, torque-driven free arms: :class:`Plant`, x = [q, qd], joint torques in.

Every arm's links in Pinocchio (``aba``), ``M(q) qdd + C qd + g(q) = tau - tau_f``, their masses
and inertias scaled by ``1 + perturbation`` and then set from ``params`` where it gives them
(:mod:`mac.harness.plants.params`); ``torque_scale`` an actuator gain the controller does not
model (001's available torque set lower than the nominal).  The motor and contact plants are
subclasses.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..reference import PinocchioSystem
from .params import apply_params, friction_params, joint_friction
from .state import _StatePlant

if TYPE_CHECKING:
    from ...describe import System


class Plant(PinocchioSystem, _StatePlant):
    """The arms of `system` in Pinocchio, masses and inertias scaled by ``1 + perturbation``;
    joint torques in, x = [q, qd].

    Parameters
    ----------
    system : System
    perturbation : float
        Relative error of the actual dynamic parameters w.r.t. the controller's model.
    params : mapping or None
        The links' actual parameters (:func:`nominal_params`'s layout, absolute values),
        applied after `perturbation`; absent keys keep the (perturbed) model's values.
    torque_scale : float
        The actuators deliver ``torque_scale * u`` (an actuator gain the controller does not
        model: 001's available torque set lower than the nominal); 1 is exact.
    """

    torque_scale: float = 1.0

    def __init__(self, system: System, perturbation: float = 0.0, params=None, torque_scale: float = 1.0) -> None:
        super().__init__(system)
        if not (np.isfinite(torque_scale) and torque_scale > 0):
            raise ValueError(f"torque_scale: expected a gain > 0, got {torque_scale!r}")
        self.torque_scale = float(torque_scale)
        if perturbation:
            s = 1.0 + perturbation
            for a in self.arms:
                for j in range(1, a.model.njoints):
                    I = a.model.inertias[j]
                    a.model.inertias[j] = pin.Inertia(I.mass * s, I.lever, I.inertia * s)
                a.data = a.model.createData()
        if params:
            apply_params(params, self.param_slots())
            for a in self.arms:
                a.data = a.model.createData()
        self.friction = friction_params(params, system.arms)
        self.nq = self._nc = self._nv = sum(a.nq for a in system.arms)
        self.nx = 2 * self.nq
        self.state_names = [f"q[{i}]" for i in range(self.nq)] + [f"qd[{i}]" for i in range(self.nq)]

    def param_slots(self) -> dict:
        """{arm name: (its pin.Model, the joint ids of its links)} (``params``' layout)."""
        return {a.arm.name: (a.model, list(range(1, a.model.njoints))) for a in self.arms}

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The torques on the links' joints (nq,): the actuators' ``torque_scale * u``."""
        return u if self.torque_scale == 1.0 else self.torque_scale * np.asarray(u, dtype=float)

    def acceleration(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics qdd = ABA(q, qd, tau - friction), stacked over the arms."""
        if self.friction is not None:
            tau = tau - joint_friction(qd, *self.friction)
        out = np.empty_like(q)
        for a, s in zip(self.arms, self.slices):
            out[s] = pin.aba(a.model, a.data, a.pin_q(q[s]), qd[s], tau[s])
        return out

    def nonlinear(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + g(q) of the plant's own (perturbed) links, stacked (RNEA, qdd = 0)."""
        out = np.empty_like(q)
        for a, s in zip(self.arms, self.slices):
            out[s] = pin.rnea(a.model, a.data, a.pin_q(q[s]), qd[s], np.zeros(a.model.nv))
        return out

    def initial(self, q0: np.ndarray, qd0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Plant configuration and velocity from the arms' joint state."""
        return np.array(q0, dtype=float), np.array(qd0, dtype=float)

    def integrate(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return x + dx

    def joints(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the controller reads: joint angles and rates of every arm."""
        return x, v

    def measure(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task output y and its rate, from Pinocchio's kinematics."""
        Jy, _ = self.output_jacobian_and_drift(x, v)
        return self.output(x), Jy @ v
