"""The keys of ``formulation: variable_structure`` (``controller.sliding``: 002 eq. 22-25),
read for :class:`~mac.laws.variable_structure.VariableStructure` and the adaptive law of 003
(which reads its gains alike) when a file is described.

Loaded by the spec's hook when a file is read, not when the registry is imported (the spec
stays light); describe is loaded by then.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from ... import schema as _schema
from ...describe.text import _num, _opt

if TYPE_CHECKING:
    from ...describe.reader import _Reader
    from ...describe.system import OptionsContext
    from ..protocol import Law

__all__ = ["MIN_BOUNDARY", "read_sliding"]

#: The thinnest boundary layer of the sliding laws (controller.sliding.boundary,
#: controller.adaptation.boundary).
MIN_BOUNDARY = 1e-9


def read_sliding(law: "Law", rd: "_Reader", extra: dict[str, Any], context: "OptionsContext",
                 check: "Callable[[_Reader, Mapping], None] | None" = None) -> None:
    """The sliding laws' gains (002 eq. 22-25, 003 eq. 38-42) with 002's defaults (the schema's,
    ``controller.sliding.*``); `check` refuses keys of the block a law does not use.  Pole
    placement and the LQ loop are not theirs: the context's controller drops its LQ loop, and
    the internal wrench defaults to 'free' (002 eq. 37)."""
    S = _schema.key
    ny = 3 if context.task.orientation == "planar" else 6  # the object's pose coordinates
    extra.setdefault("internal_wrench", "free")
    node = rd.block(_opt(extra.get("sliding")), "controller.sliding", S("controller.sliding"))
    if check is not None:
        check(rd, node)
    sliding = {}
    for key in ("lambda", "R", "epsilon", "boundary", "bounds"):
        ks = S(f"controller.sliding.{key}")
        v = node.get(key, per_output(ks, ny))
        if isinstance(v, (int, float, str)) and not isinstance(v, bool):
            v = [v] * ny
        sliding[key] = rd.values(v, f"controller.sliding.{key}", ks, (ny,))
        if key == "boundary" and np.any(sliding[key] < MIN_BOUNDARY):
            i = int(np.argmax(sliding[key] < MIN_BOUNDARY))
            raise rd.fail(f"controller.sliding.boundary" + (f"[{i}]" if isinstance(node.get(key), list) else ""),
                          f"expected a boundary layer of at least {_num(MIN_BOUNDARY)} (the reaching law's "
                          f"gain (epsilon + bounds) / boundary must be a number); got {_num(float(sliding[key][i]))}")
    extra["sliding"] = sliding
    context.controller = dataclasses.replace(context.controller, lq=None)


def per_output(key: "_schema.Key", ny: int) -> Any:
    """The default of a sliding gain for `ny` outputs: a number for every output, or a
    (motion, force) pair of the schema (the motion coordinates' value, then f_n's)."""
    d = key.default
    return [float(d[0])] * (ny - 1) + [float(d[1])] if isinstance(d, (list, tuple)) else d
