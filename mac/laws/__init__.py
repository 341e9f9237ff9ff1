"""The control laws, one module per formulation, looked up in one registry.

Each law module has ``build(system, model, warn) -> ControlLaw``: it builds the law from the
described system and its model with the linearization engine (:mod:`mac.linearize`) and
hands :mod:`mac.emit` the feedback in the measured state.  Its options are a typed object
(:mod:`mac.laws.options`) that :mod:`mac.describe` validates; new formulations are new
modules and one registry entry, not new branches.

========================  ==================================================================
``task_space``            one or several independent arms, each tip pose an output
``closed_chain``          m arms holding one object, the object pose the output
========================  ==================================================================
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from .options import ClosedChainOptions, LawOptions, TaskSpaceOptions

if TYPE_CHECKING:
    from ..describe import System
    from ..model import Model
    from .base import ControlLaw

__all__ = ["ClosedChainOptions", "Formulation", "LawOptions", "REGISTRY", "TaskSpaceOptions", "formulation"]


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
    """
    name: str
    module: str
    options: type
    holds_object: bool

    def build(self, system: "System", model: "Model", warn: Callable[[str], None] | None = None) -> "ControlLaw":
        """The control law of `system` (see the module's ``build``)."""
        return importlib.import_module(f"{__name__}.{self.module}").build(system, model, warn)


REGISTRY: dict[str, Formulation] = {
    f.name: f for f in (
        Formulation("task_space", "task_space", TaskSpaceOptions, holds_object=False),
        Formulation("closed_chain", "closed_chain", ClosedChainOptions, holds_object=True),
    )
}


def formulation(system_or_name: "System | str") -> Formulation:
    """The registry entry of a system (or of a ``controller.formulation`` name)."""
    name = system_or_name if isinstance(system_or_name, str) else system_or_name.controller.formulation
    return REGISTRY[name]
