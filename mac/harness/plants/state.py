"""The state interface every plant has (:func:`mac.harness.simulate.simulate` uses it).

A full plant state ``s`` (a flat vector: configuration, velocity, then the motors' states), its
time derivative in the tangent space ``derivative(s, u)``, ``advance(s, ds)`` (s "+" ds: a
Lie-group step for an object's free flyer), ``state(s)`` (the measured ``x`` in the controller's
order), ``initial_state(q0, qd0, x0=None)``, ``links(s)`` (q, qd), ``measure_state(s)`` (y, y')
and ``joint_torque(s, u)`` (the torque on the links).
"""
from __future__ import annotations

import numpy as np


class _StatePlant:
    """The general state interface on a (configuration, velocity, extra) layout.

    Subclasses set ``_nc`` (configuration size), ``_nv`` (velocity size), ``nq`` (the arms'
    joints), ``nx``, ``state_names`` and implement ``initial``, ``integrate``,
    ``acceleration``, ``joints``, ``measure``; plants with motor states override
    ``derivative``, ``state`` and ``initial_state``."""

    _nc: int
    _nv: int
    nq: int
    nx: int
    state_names: list[str]

    def _split(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nc, nv = self._nc, self._nv
        return s[:nc], s[nc:nc + nv], s[nc + nv:]

    def _x0(self, x0, n: int) -> np.ndarray:
        x0 = np.asarray(x0, dtype=float).ravel()
        if x0.shape != (n,):
            raise ValueError(f"x0: expected the full state {self.state_names} ({n} values); got {x0.size}")
        return x0

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        """The plant state at t = 0 from the arms' q0, qd0, or from the full measured state `x0`
        (the controller's order, :attr:`state_names`), which takes precedence."""
        if x0 is not None:
            x0 = self._x0(x0, self.nx)
            q0, qd0 = x0[:self.nq], x0[self.nq:2 * self.nq]
        c, v = self.initial(np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float))
        return np.concatenate([c, v])

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The torques acting on the links' joints (nq,): u itself for a torque-driven arm."""
        return u

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ds/dt in the tangent space: [v, a, (motor states)']."""
        c, v, _ = self._split(s)
        return np.concatenate([v, self.acceleration(c, v, self.joint_torque(s, u))])

    def advance(self, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
        """s "+" ds: the configuration by :meth:`integrate`, the rest by addition."""
        c, v, e = self._split(s)
        nv = self._nv
        return np.concatenate([self.integrate(c, ds[:nv]), v + ds[nv:2 * nv], e + ds[2 * nv:]])

    def links(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The arms' joint angles and rates (nq,) each."""
        c, v, _ = self._split(s)
        return self.joints(c, v)

    def state(self, s: np.ndarray) -> np.ndarray:
        """What the controller measures, x (nx,) in its order."""
        return np.concatenate(self.links(s))

    def measure_state(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task output y and its rate, from Pinocchio's kinematics."""
        c, v, _ = self._split(s)
        return self.measure(c, v)

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """The motors' states to record (``current``; ``theta``, ``theta_d``), none here."""
        return {}
