"""Rigid arms driven by DC motors through gears, armature voltages in: :class:`MotorPlant`.

The contract's motor model (001, eq. 2): ``(M(q) + G^2 Jm) qdd + C qd + g(q) + G^2 B qd = G kt i``
and ``L di/dt = u - R i - ke G qd``; with L = 0 on every joint ``i = (u - ke G qd) / R``.
Pinocchio has no motors: the rotor inertia G^2 Jm is put into ``model.armature`` here from
``arms[].motors`` (never from the file's ``armature:``, which must be off: it would count the
rotor twice, :func:`_no_armature`); the motor constants are the file's, or ``params``' (a campaign's
``--motor-error``: :func:`mac.harness.plants.params.motor_params`), never perturbed.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .params import MOTOR_FIELDS, motor_params
from .rigid import Plant

if TYPE_CHECKING:
    from ...describe import System


def motor_arrays(system: System, keys: tuple[str, ...], *, optional: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """The motors' constants of every arm stacked over the joint vector, (nq,) each.

    Parameters
    ----------
    keys : tuple of str
        :class:`mac.describe.Motors` attributes every arm must give.
    optional : tuple of str
        Attributes that are 0 where an arm gives none (``viscous``, ...).

    Raises
    ------
    ValueError
        An arm without ``motors:`` or without one of `keys`.
    """
    out: dict[str, list] = {k: [] for k in keys + optional}
    for a in system.arms:
        m = a.motors
        if m is None:
            raise ValueError(f"arm {a.name}: the plant needs arms[].motors ({', '.join(keys)})")
        for k in keys + optional:
            v = getattr(m, k)
            if v is None:
                if k in keys:
                    raise ValueError(f"arm {a.name}: the plant needs motors.{k}")
                v = np.zeros(a.nq)
            v = np.broadcast_to(np.asarray(v, dtype=float), (a.nq,))
            out[k].append(v)
    return {k: np.concatenate(v) for k, v in out.items()}


def _no_armature(system: System, models) -> None:
    """The links' models must carry no rotor inertia: the plants add the motors themselves."""
    for a in system.arms:
        if any(jt.armature for jt in a.joints):
            raise ValueError(f"arm {a.name}: armature: true puts the table's rotor inertia into M(q); "
                             "the motor and flexible-joint plants take the rotors from motors: "
                             "(set armature: false)")
    for mdl in models:
        if np.any(np.asarray(mdl.armature) != 0):
            raise ValueError("the links' Pinocchio model has a nonzero armature; the motor and "
                             "flexible-joint plants take the rotors from motors:")


class MotorPlant(Plant):
    """Rigid arms driven by DC motors through gears: armature voltages in (001 eq. 2).

    ``(M(q) + G^2 Jm) qdd + C qd + g(q) + G^2 B qd = G kt i``, ``L di/dt = u - R i - ke G qd``
    per joint.  M, C, g are Pinocchio's (``aba`` with ``model.armature = G^2 Jm`` set here);
    x = [q, qd, i] (A), or [q, qd] when L = 0 on every joint (i = (u - ke G qd) / R).

    Parameters
    ----------
    system : System
        Every arm with ``motors:`` (gear, torque_constant, back_emf, resistance, inductance;
        rotor_inertia and viscous 0 where not given); the arms' ``armature`` off.
    perturbation : float
        Link masses and inertias x (1 + perturbation); the motor constants are exact.
    """

    def __init__(self, system: System, perturbation: float = 0.0, params=None) -> None:
        super().__init__(system, perturbation, params)
        _no_armature(system, [a.model for a in self.arms])
        m = motor_arrays(system, ("gear", "torque_constant", "back_emf", "resistance", "inductance"),
                         optional=("rotor_inertia", "viscous"))
        self.G = m["gear"]
        self.set_motors(motor_params(params, system.arms, m))
        self.Jr = self.G ** 2 * m["rotor_inertia"]   # reflected rotor inertia, link side
        self.Br = self.G ** 2 * m["viscous"]         # reflected viscous friction, link side
        if not np.all(self.R > 0):
            raise ValueError(f"motors.resistance: expected R > 0 on every joint; got {self.R}")
        if np.any(self.L < 0) or (np.any(self.L == 0) and np.any(self.L > 0)):
            raise ValueError(f"motors.inductance: expected L > 0 on every joint, or L = 0 on every "
                             f"joint (the current algebraic); got {self.L}")
        self.electrical = bool(np.all(self.L > 0))
        for a, s in zip(self.arms, self.slices):
            a.model.armature = self.Jr[s].copy()
            a.data = a.model.createData()
        if self.electrical:
            self.nx = 3 * self.nq
            self.state_names = self.state_names + [f"i[{i}]" for i in range(self.nq)]

    def set_motors(self, constants: dict[str, np.ndarray]) -> None:
        """Set kt, ke, R, L (nq,) each (:data:`~mac.harness.plants.params.MOTOR_FIELDS`)."""
        self.kt, self.ke, self.R, self.L = (np.asarray(constants[f], dtype=float) for f in MOTOR_FIELDS)

    def current(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Armature currents i (nq,), A: the state, or (u - ke G qd) / R with L = 0."""
        _, qd, e = self._split(s)
        return e.copy() if self.electrical else (u - self.ke * self.G * qd) / self.R

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The motors' torque on the links, G kt i - G^2 B qd (N m)."""
        qd = self._split(s)[1]
        return self.G * self.kt * self.current(s, u) - self.Br * qd

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        q, qd, i = self._split(s)
        qdd = self.acceleration(q, qd, self.joint_torque(s, u))
        if not self.electrical:
            return np.concatenate([qd, qdd])
        return np.concatenate([qd, qdd, (u - self.R * i - self.ke * self.G * qd) / self.L])

    def holding_current(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The current that gives qdd = 0 at (q, qd): G kt i = C qd + g(q) + G^2 B qd (the
        plant's own links, so the static arm at rest is held exactly)."""
        return (self.nonlinear(q, qd) + self.Br * qd) / (self.G * self.kt)

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        """[q0, qd0, i0]; i0 defaults to :meth:`holding_current` (q0, qd0) (with qd0 = 0:
        g(q0) = G kt i0).  `x0` (the full [q, qd, i]) overrides all."""
        if x0 is not None:
            return self._x0(x0, self.nx).copy()
        q0, qd0 = np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float)
        if not self.electrical:
            return np.concatenate([q0, qd0])
        return np.concatenate([q0, qd0, self.holding_current(q0, qd0)])

    def state(self, s: np.ndarray) -> np.ndarray:
        return s.copy()

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        return {"current": self.current(s, u)}
