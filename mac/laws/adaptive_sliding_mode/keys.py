"""The keys of ``formulation: adaptive_sliding_mode`` (``controller.adaptation``: 003 eq.
40-41; of ``controller.sliding`` the gains without the boundary layer), read for
:class:`~mac.laws.adaptive_sliding_mode.AdaptiveSlidingMode` when a file is described.

Loaded by the spec's hook when a file is read, not when the registry is imported (the spec
stays light); describe is loaded by then.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping

from ... import schema as _schema
from ...describe.text import _num, _opt
from ..variable_structure.keys import MIN_BOUNDARY

if TYPE_CHECKING:
    from ...describe.reader import _Reader

__all__ = ["read_adaptation", "refuse_boundary_layer"]


def refuse_boundary_layer(rd: "_Reader", node: Mapping) -> None:
    """``controller.sliding``'s reaching-law keys are variable_structure's: this law's boundary
    layer is ``controller.adaptation.boundary``."""
    for key in ("epsilon", "boundary", "bounds"):
        if key in node:
            raise rd.fail(f"controller.sliding.{key}", "applies to controller.formulation "
                          "variable_structure only (the adaptive law's boundary layer is "
                          "controller.adaptation.boundary); remove the key")


def read_adaptation(rd: "_Reader", extra: dict[str, Any]) -> None:
    """``controller.adaptation``: {gamma, bounds, boundary, force_integral} (003 eq. 40-41)."""
    S = _schema.key
    an = rd.block(_opt(extra.get("adaptation")), "controller.adaptation", S("controller.adaptation"))
    extra["adaptation"] = {key: rd.value(S(f"controller.adaptation.{key}").get(an),
                                         f"controller.adaptation.{key}", S(f"controller.adaptation.{key}"))
                           for key in ("gamma", "bounds", "boundary", "force_integral")}
    if extra["adaptation"]["boundary"] < MIN_BOUNDARY:
        raise rd.fail("controller.adaptation.boundary", f"expected a boundary layer of at least "
                      f"{_num(MIN_BOUNDARY)} (1 / boundary must be a number); got "
                      f"{_num(extra['adaptation']['boundary'])}")
