"""Arms with elastic joints (004), link-side motor torques in: :class:`FlexiblePlant`.

``M(q) qdd + C qd + g(q) = K (theta - q)`` and ``G^2 Jm theta_dd + K (theta - q) = u`` (theta =
motor angle / G, link side; M the links' alone; the motors' viscous B is not in this model).
Pinocchio has no elastic joints: the links are Pinocchio's, the rotors separate inertias coupled
to them by the springs; K and G^2 Jm are exact (not perturbed).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .motor import _no_armature, motor_arrays
from .params import stiffness_params
from .rigid import Plant

if TYPE_CHECKING:
    from ...describe import System


def _stiffness(system: System) -> np.ndarray:
    """K of every joint (nq,), N m/rad (N/m); every arm must be elastic."""
    parts = []
    for a in system.arms:
        if a.joint_stiffness is None:
            raise ValueError(f"arm {a.name}: no joint_stiffness, but another arm has one (a plant "
                             "with rigid and elastic arms together is not implemented)")
        parts.append(np.broadcast_to(np.asarray(a.joint_stiffness, dtype=float), (a.nq,)))
    K = np.concatenate(parts)
    if not np.all(K > 0):
        raise ValueError(f"joint_stiffness: expected K > 0 on every joint; got {K}")
    return K


def _rotor(system: System) -> np.ndarray:
    """G^2 Jm of every joint (nq,), kg m^2 (kg), link side."""
    m = motor_arrays(system, ("gear", "rotor_inertia"))
    J = m["gear"] ** 2 * m["rotor_inertia"]
    if not np.all(J > 0):
        raise ValueError(f"motors: flexible joints need G^2 Jm > 0 on every joint; got {J}")
    return J


class FlexiblePlant(Plant):
    """Arms with elastic joints (004): the links' Pinocchio model, the rotors separate.

    ``M(q) qdd + C qd + g(q) = K (theta - q)`` (``aba`` of the links alone) and
    ``G^2 Jm theta_dd + K (theta - q) = u``; x = [q, qd, theta, theta_d], u = the link-side
    motor torques (N m).

    Parameters
    ----------
    system : System
        Every arm with ``joint_stiffness`` and ``motors:`` gear and rotor_inertia; the arms'
        ``armature`` off.
    perturbation : float
        Link masses and inertias x (1 + perturbation); K and G^2 Jm are exact.
    """

    def __init__(self, system: System, perturbation: float = 0.0, params=None) -> None:
        super().__init__(system, perturbation, params)
        _no_armature(system, [a.model for a in self.arms])
        self.K, self.Jr = stiffness_params(params, system.arms, _stiffness(system)), _rotor(system)
        n = self.nq
        self.nx = 4 * n
        self.state_names = self.state_names + [f"theta[{i}]" for i in range(n)] + [f"theta_d[{i}]" for i in range(n)]

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The springs' torques on the links, K (theta - q)."""
        q, _, e = self._split(s)
        return self.K * (e[:self.nq] - q)

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        q, qd, e = self._split(s)
        th, thd = e[:self.nq], e[self.nq:]
        spring = self.K * (th - q)
        return np.concatenate([qd, self.acceleration(q, qd, spring), thd, (u - spring) / self.Jr])

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        """[q0, qd0, theta0, theta_d0]; by default theta0 = q0 + K^-1 (C qd0 + g(q0)) (the
        springs hold the links: qdd = 0, with qd0 = 0 the static deflection K^-1 g(q0)) and
        theta_d0 = qd0.  `x0` (the full state) overrides all."""
        if x0 is not None:
            return self._x0(x0, self.nx).copy()
        q0, qd0 = np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float)
        return np.concatenate([q0, qd0, q0 + self.nonlinear(q0, qd0) / self.K, qd0])

    def state(self, s: np.ndarray) -> np.ndarray:
        return s.copy()

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        e = self._split(s)[2]
        return {"theta": e[:self.nq].copy(), "theta_d": e[self.nq:].copy()}
