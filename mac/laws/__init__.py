"""The control laws, one package per law, looked up in one registry.

Every law is a :class:`~mac.laws.protocol.Law`: the formulation it answers, the actuation it
drives, and the hooks the stages and the harness call (they never compare a formulation's
name).  Its package ``mac/laws/<name>/`` holds the spec (``__init__.py``, light) and the
feedback (``law.py``: ``build(system, model, warn) -> ControlLaw | DirectLaw``, from the
described system and its model with the linearization engine, :mod:`mac.linearize`).  A new
law is a new package and one line of :data:`PACKAGES` (docs/architecture.md, "Adding a law").

=========================  ================================================================
``task_space``             one or several independent arms, each tip pose an output
``motor_voltage``          the same, DC motors driven by armature voltages (001, eq. 2, 20-23)
``flexible_joint``         the same, elastic joints (004)
``hybrid``                 the same with ``task.force`` or wrist ``sensors`` (001, eq. 17-19)
``closed_chain``           m arms holding one object, the object pose the output
``flexible_closed_chain``  the same, elastic joints, with an internal wrench output (004)
``leader_follower``        two arms or more: the leader tracks the references, each follower
                           the leader's measured output or plan plus its offset (001, Fig. 3)
``variable_structure``     m arms holding one object that slides on a rigid surface (002)
``adaptive_sliding_mode``  the same by adaptive sliding mode (003, eq. 35-43)
=========================  ================================================================

A system's law (:func:`law_of`) is chosen by ``controller.formulation``, the *actuation* of
its arms (:func:`actuation`: ``torque``, ``voltage``, ``flexible``), whether it measures
contact wrenches and whether its arms hold an object.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .options import ClosedChainOptions, ConstrainedOptions, LawOptions, LeaderFollowerOptions, TaskSpaceOptions
from .protocol import Law

if TYPE_CHECKING:
    from ..describe import System
    import numpy as np

__all__ = ["ACTUATIONS", "ClosedChainOptions", "ConstrainedOptions", "Law", "LawOptions", "LeaderFollowerOptions", "PACKAGES", "REGISTRY",
           "TaskSpaceOptions", "actuation", "actuations_of", "formulation", "formulations", "internal_command",
           "internal_outputs", "law_keys", "law_of", "laws_of", "takes", "unused", "unused_motor_data"]



#: the law packages, one line each, in registry order (a package's spec holds its ``LAWS``, or
#: its one ``LAW``; the first law of a formulation is its torque-driven, contact-free one)
PACKAGES = (
    "task_space",
    "motor_voltage",
    "flexible_joint",
    "hybrid",
    "closed_chain",
    "flexible_closed_chain",
    "leader_follower",
    "variable_structure",
    "adaptive_sliding_mode",
    "flexible_passivity",
)


def _specs(packages: tuple[str, ...]) -> tuple[Law, ...]:
    """Every package's laws (its spec only: light, no NumPy or CasADi)."""
    import importlib  # (the registry is built once, at import)

    mods = [importlib.import_module(f"{__name__}.{p}") for p in packages]
    return tuple(law for m in mods for law in getattr(m, "LAWS", (m.LAW,)))


#: every law, in the order of :data:`PACKAGES`
REGISTRY: tuple[Law, ...] = _specs(PACKAGES)


def formulations(**attributes: bool) -> tuple[str, ...]:
    """The values of ``controller.formulation``, in registry order; with `attributes`
    (``holds_object=True``, ``pairs=False``, ...: :class:`~mac.laws.protocol.Law`'s) those with
    a law that has them all."""
    return tuple(dict.fromkeys(law.formulation for law in REGISTRY
                               if all(getattr(law, k) == v for k, v in attributes.items())))


def unused(name: str) -> dict[str, str]:
    """The shared ``controller:`` keys that no law of formulation `name` takes
    (:attr:`Law.unused`), each with the reason its first law gives."""
    laws = laws_of(name)
    return {k: why for k, why in laws[0].unused.items() if all(k in law.unused for law in laws[1:])}


def default_formulation(actuation: str, keys=()) -> str | None:
    """The ``controller.formulation`` of a file that names none, for free arms of `actuation`
    whose controller block sets `keys`: the formulation of the law marked :attr:`Law.default`
    for that actuation, unless `keys` hold one it does not take (None: the schema's default)."""
    for law in REGISTRY:
        if law.default and law.actuation == actuation and not law.holds_object and not law.contact:
            # (the keys this law does not take: its formulation's held-object variant may take
            # some, e.g. flexible_passivity's period, which free arms still cannot use)
            return None if any(k in law.unused for k in keys) else law.formulation
    return None


def takes(key: str) -> tuple[str, ...] | None:
    """The formulations shared ``controller.<key>`` applies to (some law of theirs takes it),
    in registry order; None: every one (the schema's ``applies_to``)."""
    out = tuple(f for f in formulations() if key not in unused(f))
    return None if out == formulations() else out


def law_keys() -> tuple:
    """The ``controller:`` keys the laws declare beside their specs (:attr:`Law.keys`), in
    registry order, each once, applying to the formulations of every law that has it (a law
    whose spec derives from another's has its keys too: adaptive sliding mode has variable
    structure's ``sliding``); the schema hangs them under ``controller``."""
    import dataclasses  # (the registry itself imports nothing: mac schema stays light)

    keys: dict[str, object] = {}
    forms: dict[str, list[str]] = {}
    for law in REGISTRY:
        for k in law.keys:
            keys.setdefault(k.name, k)
            if law.formulation not in forms.setdefault(k.name, []):
                forms[k.name].append(law.formulation)
    return tuple(dataclasses.replace(k, applies_to=tuple(forms[n])) for n, k in keys.items())


def laws_of(name: str) -> list[Law]:
    """The laws answering ``controller.formulation: name`` (KeyError where there is none)."""
    out = [law for law in REGISTRY if law.formulation == name]
    if not out:
        raise KeyError(name)
    return out


def actuations_of(name: str) -> set[str]:
    """The actuations formulation `name` has a law for."""
    return {law.actuation for law in laws_of(name)}


def law_of(system: "System") -> Law:
    """The law of `system`: its formulation, its actuation, whether it measures contact
    wrenches (``task.force`` or ``sensors``) and whether its arms hold an object."""
    act, contact, held = actuation(system), bool(system.task.force or system.sensors), system.object is not None
    for law in laws_of(system.controller.formulation):
        if law.actuation == act and law.contact == contact and law.holds_object == held:
            return law
    raise KeyError(f"{system.controller.formulation}/{act}{' with contact' if contact else ''}"
                   f"{' holding an object' if held else ''}")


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
    """How many outputs follow the motion outputs as commanded internal wrenches
    (:meth:`Law.internal_outputs`)."""
    return law_of(system).internal_outputs(system)


def internal_command(system: "System") -> "np.ndarray":
    """The commanded internal wrench of those outputs (:meth:`Law.internal_command`)."""
    return law_of(system).internal_command(system)


def formulation(system_or_name: "System | str", holds_object: bool | None = None) -> Law:
    """The law of a system (:func:`law_of`), or the first law of a ``controller.formulation``
    name (what its laws share: options, on_surface, pairs); with `holds_object`, its first law
    that holds an object or not (the first law when it has none such: describe then refuses
    the file's object, or its missing one)."""
    if isinstance(system_or_name, str):
        laws = laws_of(system_or_name)
        return next((law for law in laws if holds_object in (None, law.holds_object)), laws[0])
    return law_of(system_or_name)
