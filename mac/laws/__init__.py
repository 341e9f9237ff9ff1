"""The control laws, one module per formulation, looked up in one registry.

Each law module has ``build(system, model, warn) -> ControlLaw``: it builds the law from the
described system and its model with the linearization engine (:mod:`mac.linearize`) and
hands :mod:`mac.emit` the feedback in the measured state.  Its options are a typed object
(:mod:`mac.laws.options`) that :mod:`mac.describe` validates; new formulations are new
modules and one registry entry, not new branches.

========================  ==================================================================
``task_space``            one or several independent arms, each tip pose an output
``closed_chain``          m arms holding one object, the object pose the output
``leader_follower``       two arms: the leader tracks the references, the follower the
                          leader's measured output plus an offset, with the optimal
                          coordinator on the relative error (001, eq. 24-31)
``variable_structure``    m arms holding one object that slides on a rigid surface: motion on
                          it and the normal force by variable-structure control (002, eq. 22-37)
``adaptive_sliding_mode`` the same by adaptive sliding mode with the inertial-parameter
                          regressor (003, eq. 35-43)
========================  ==================================================================

``task_space`` with ``task.force`` or wrist ``sensors`` is :mod:`mac.laws.hybrid` (mixed
pose/force outputs, the measured wrench an input of the step).

Each formulation has one module per *actuation* of the arms (:func:`actuation`): ``torque``
(rigid joints, joint torques in), ``voltage`` (rigid joints driven by DC motors, armature
voltages in, 001 eq. 2 and 20-23) and ``flexible`` (elastic joints, 004).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Mapping

from .options import ClosedChainOptions, ConstrainedOptions, LawOptions, LeaderFollowerOptions, TaskSpaceOptions

if TYPE_CHECKING:
    from ..describe import System
    from ..model import Model
    from .base import ControlLaw

__all__ = ["ACTUATIONS", "ClosedChainOptions", "ConstrainedOptions", "Formulation", "LawOptions", "LeaderFollowerOptions", "REGISTRY",
           "TaskSpaceOptions",
           "actuation", "formulation", "internal_command", "internal_outputs", "unused_motor_data"]


@dataclass(frozen=True)
class Formulation:
    """One entry of the registry.

    Attributes
    ----------
    name : str
        The value of ``controller.formulation``.
    module : str
        The law module under mac.laws (imported on first use: it loads CasADi).
    options : type
        Its typed options (a :class:`~mac.laws.options.LawOptions`).
    holds_object : bool
        The arms hold one object whose pose is the output (one closed chain), instead of
        each arm's tip pose being its own outputs.
    actuations : dict of str to str
        The law module of every actuation the formulation supports (``torque`` is `module`).
    contact : str or None
        The law module with measured contact wrenches (``task.force``, ``sensors``).
    """
    name: str
    module: str
    options: type
    holds_object: bool
    actuations: Mapping[str, str] = field(default_factory=dict)
    contact: str | None = None

    def module_for(self, act: str, contact: bool = False) -> str:
        """The law module of actuation `act` (KeyError where the formulation has none);
        `contact`: the system has force outputs or wrist sensors (``contact`` module)."""
        if contact:
            if act != "torque" or self.contact is None:
                raise KeyError(f"{self.name}/{act} with contact")
            return self.contact
        return self.module if act == "torque" else self.actuations[act]

    def build(self, system: "System", model: "Model", warn: Callable[[str], None] | None = None) -> "ControlLaw":
        """The control law of `system` (see the module's ``build``)."""
        act = actuation(system)
        if warn is not None:
            for m in unused_motor_data(system, act):
                warn(m)
        mod = self.module_for(act, bool(system.task.force or system.sensors))
        return importlib.import_module(f"{__name__}.{mod}").build(system, model, warn)


REGISTRY: dict[str, Formulation] = {
    f.name: f for f in (
        Formulation("task_space", "task_space", TaskSpaceOptions, holds_object=False,
                    actuations={"voltage": "motor_voltage", "flexible": "flexible_joint"},
                    contact="hybrid"),
        Formulation("closed_chain", "closed_chain", ClosedChainOptions, holds_object=True,
                    actuations={"flexible": "flexible_closed_chain"}),
        Formulation("leader_follower", "leader_follower", LeaderFollowerOptions, holds_object=False,
                    contact="leader_follower"),
        Formulation("variable_structure", "variable_structure", ConstrainedOptions, holds_object=True),
        Formulation("adaptive_sliding_mode", "adaptive_sliding_mode", ConstrainedOptions, holds_object=True),
    )
}


ACTUATIONS = ("torque", "voltage", "flexible")


def actuation(system: "System") -> str:
    """How the arms are driven: ``flexible`` when they have ``joint_stiffness`` (004),
    ``voltage`` for ``controller.input: voltage`` (001 eq. 2), else ``torque``."""
    if any(a.joint_stiffness is not None for a in system.arms):
        return "flexible"
    return "voltage" if system.controller.input == "voltage" else "torque"


def unused_motor_data(system: "System", act: str | None = None) -> list[str]:
    """Compile-time warnings for motor data the system's model does not use: ``motors`` of a
    rigid, torque-driven arm (its rotor inertia is ``armature: true``) and ``viscous`` of
    flexible joints (the model of 004, docs/laws/flexible_joint.md, has no motor friction)."""
    import numpy as np

    act = act or actuation(system)
    out = []
    for i, a in enumerate(system.arms):
        if a.motors is None:
            continue
        if act == "torque":
            out.append(f"arms[{i}].motors: not used by the rigid, torque-driven law (its rotor "
                       "inertia is armature: true; motors drive controller.input voltage or flexible joints)")
        elif act == "flexible" and a.motors.viscous is not None and np.any(np.asarray(a.motors.viscous) != 0):
            out.append(f"arms[{i}].motors.viscous: not part of the flexible-joint model (004: "
                       "G^2 Jm theta_dd + K (theta - q) = u); ignored")
    return out


def internal_outputs(system: "System") -> int:
    """How many outputs follow the object pose: arm 0's internal contact wrench (k rows) for a
    closed chain of flexible arms (:mod:`mac.laws.flexible_closed_chain`), else 0."""
    if system.object is None or actuation(system) != "flexible":
        return 0
    return 3 if system.task.orientation == "planar" else 6


def internal_command(system: "System") -> "np.ndarray":
    """The commanded internal wrench of a flexible closed chain's force outputs (k,): arm 0's
    ``controller.internal_wrench`` (object axes, kept rows; 0 where absent or 'free')."""
    import numpy as np

    k = internal_outputs(system)
    iw = getattr(system.controller.options, "internal_wrench", None)
    full = np.zeros(6)
    if isinstance(iw, dict) and system.arms[0].name in iw:
        full = np.asarray(iw[system.arms[0].name], dtype=float)
    return full[[0, 1, 5]] if k == 3 else full[:k]


def formulation(system_or_name: "System | str") -> Formulation:
    """The registry entry of a system (or of a ``controller.formulation`` name)."""
    name = system_or_name if isinstance(system_or_name, str) else system_or_name.controller.formulation
    return REGISTRY[name]
