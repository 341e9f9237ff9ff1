"""Flexible-joint arms holding one object (004): :class:`FlexibleClosedChainPlant`.

:class:`~mac.harness.plants.closed_chain.ClosedChainPlant`'s constrained links driven by the
springs' torques K (theta - q), the rotors separate inertias ``G^2 Jm theta_dd + K (theta - q) =
u`` (:mod:`mac.harness.plants.flexible`'s model); the outputs the object pose and arm 0's
internal wrench.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...laws import internal_command
from ...model import build_model
from .closed_chain import ClosedChainPlant
from .flexible import _rotor, _stiffness
from .motor import _no_armature
from .params import stiffness_params

if TYPE_CHECKING:
    from ...describe import System


class FlexibleClosedChainPlant(ClosedChainPlant):
    """Flexible arms holding one object: :class:`ClosedChainPlant`'s constrained links driven
    by the springs' torques K (theta - q), the rotors separate inertias
    ``G^2 Jm theta_dd + K (theta - q) = u``; x = [q, qd, theta, theta_d] over every arm's
    joints (in file order).  The links' armature must be off.

    The default start at rest: theta0 = q0 + K^-1 tau0, theta_d0 = 0, with tau0 the torques
    that hold the chain still with arm 0's commanded internal wrench
    (:func:`mac.laws.flexible_closed_chain.holding_torques`, the controller's model: a perturbed
    plant starts off rest by p times the gravity torques); :meth:`holding_torque` is the
    least-norm alternative.
    """

    def __init__(self, system: System, perturbation: float = 0.0,
                 baumgarte: tuple[float, float] = (400.0, 40.0), params=None) -> None:
        _no_armature(system, [])
        super().__init__(system, perturbation, baumgarte, params)
        self.K, self.Jr = stiffness_params(params, system.arms, _stiffness(system)), _rotor(system)
        n = self.nth
        self.nx = 4 * n
        self.state_names = self.state_names + [f"theta[{i}]" for i in range(n)] + [f"theta_d[{i}]" for i in range(n)]

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        c, _, e = self._split(s)
        return self.K * (e[:self.nth] - c[:self.nth])

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        c, v, e = self._split(s)
        th, thd = e[:self.nth], e[self.nth:]
        spring = self.K * (th - c[:self.nth])
        return np.concatenate([v, self.acceleration(c, v, spring), thd, (u - spring) / self.Jr])

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        """The closed chain at q0 (the object pose from arm 0), at rest; theta0, theta_d0 as in
        the class docstring unless `x0` = [q, qd, theta, theta_d] gives them (qd = 0).  The
        springs' holding torques carry the commanded internal wrench of arm 0
        (:func:`mac.laws.internal_command`, by :func:`mac.laws.flexible_closed_chain.holding_torques`),
        so that the force outputs start at their reference."""
        # the law's module loads mac.laws.base and mac.linearize: only for a flexible closed chain
        from ...laws.flexible_closed_chain.law import holding_torques

        n = self.nth
        if x0 is not None:
            x0 = self._x0(x0, self.nx)
            c, v = self.initial(x0[:n], x0[n:2 * n])
            return np.concatenate([c, v, x0[2 * n:]])
        c, v = self.initial(np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float))
        hold = holding_torques(self.system, build_model(self.system), c[:n], internal_command(self.system))
        return np.concatenate([c, v, c[:n] + hold / self.K, np.zeros(n)])

    def internal_output(self, s: np.ndarray) -> np.ndarray:
        """Arm 0's internal contact wrench in object axes (k,): the force outputs, from the
        plant's constraint forces (:meth:`internal_wrench`), independent of the controller."""
        c, v, _ = self._split(s)
        lam = self.internal_wrench(c, v, self.joint_torque(s, None))
        R = self.object_pose(c).rotation
        if self.planar:
            return np.r_[R[:2, :2].T @ lam[:2], lam[2]]
        return np.r_[R.T @ lam[:3], R.T @ lam[3:6]]

    def measure_state(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """[object pose; arm 0's internal wrench] and its rate; the wrench's rate by central
        differences along ds/dt (it depends on q, qd, theta only, so not on u)."""
        y, ydot = super().measure_state(s)
        ds = self.derivative(s, np.zeros(self.nth))
        h = 1e-6
        fdot = (self.internal_output(self.advance(s, h * ds)) - self.internal_output(self.advance(s, -h * ds))) / (2 * h)
        return np.r_[y, self.internal_output(s)], np.r_[ydot, fdot]

    def state(self, s: np.ndarray) -> np.ndarray:
        c, v, e = self._split(s)
        return np.concatenate([c[:self.nth], v[:self.nth], e])

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        e = self._split(s)[2]
        return {"theta": e[:self.nth].copy(), "theta_d": e[self.nth:].copy()}
