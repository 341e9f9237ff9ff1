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

__all__ = ["BOUND_NAMES", "MIN_BOUNDARY", "bound_names", "read_sliding", "state_bounds"]

#: The thinnest boundary layer of the sliding laws (controller.sliding.boundary,
#: controller.adaptation.boundary).
MIN_BOUNDARY = 1e-9

#: The names a state-dependent bound (controller.sliding.bounds, 002 eq. 25) may use besides the
#: pose names of object.constraint: the 1-norms of the equivalent motion's rate and acceleration
#: in r = [Phi; r_p] (|r_eq'|_1, |r_eq''|_1), the factors eq. 25 multiplies delta H, delta C by.
BOUND_NAMES = ("v_eq", "a_eq")


def bound_names(orientation: str) -> tuple[str, ...]:
    """The names of a state-dependent bound: the constraint's pose names, then BOUND_NAMES."""
    pose = ("x", "y", "yaw") if orientation == "planar" else ("x", "y", "z", "yaw", "pitch", "roll")
    return pose + BOUND_NAMES


def state_bounds(rd: "_Reader", v: list, given: Any, context: "OptionsContext") -> tuple[list, "tuple | None"]:
    """``controller.sliding.bounds`` with entries that may be expressions of the state (002 eq.
    25's delta_T(r, r', t)): (the list with each such entry 0, for the numeric checks; the
    expressions per output, "" where a number, or None where every entry is a number).  A
    string without free names stays a number (a constant expression such as '2*pi')."""
    from ...describe.expressions import parse_expression

    names = bound_names(context.task.orientation)
    out, exprs = [], []
    for i, e in enumerate(v):
        if isinstance(e, str):
            key = "controller.sliding.bounds" + (f"[{i}]" if isinstance(given, list) else "")
            try:
                sym = parse_expression(e, names)
            except ValueError as exc:
                raise rd.fail(key, f"expected a number or an expression in {', '.join(names)}: {exc}") from None
            if sym.free_symbols:
                out.append(0.0)
                exprs.append(e)
                continue
        out.append(e)
        exprs.append("")
    return out, (tuple(exprs) if any(exprs) else None)


def read_sliding(law: "Law", rd: "_Reader", extra: dict[str, Any], context: "OptionsContext",
                 check: "Callable[[_Reader, Mapping], None] | None" = None) -> None:
    """The sliding laws' gains (002 eq. 22-25, 003 eq. 38-42) with 002's defaults (the schema's,
    ``controller.sliding.*``); `check` refuses keys of the block a law does not use.  Pole
    placement and the LQ loop are not theirs: the context's controller drops its LQ loop, and
    the internal wrench defaults to 'free' (002 eq. 37)."""
    S = _schema.key
    ny = 3 if context.task.orientation == "planar" else 6  # the object's pose coordinates
    nc = context.object.constraint.k if context.object is not None and context.object.constraint else 1
    extra.setdefault("internal_wrench", "free")
    node = rd.block(_opt(extra.get("sliding")), "controller.sliding", S("controller.sliding"))
    if check is not None:
        check(rd, node)
    sliding = {}
    for key in ("lambda", "R", "epsilon", "boundary", "bounds"):
        ks = S(f"controller.sliding.{key}")
        v = node.get(key, per_output(ks, ny, nc))
        if isinstance(v, (int, float, str)) and not isinstance(v, bool):
            v = [v] * ny
        if key == "bounds" and isinstance(v, list):
            v, exprs = state_bounds(rd, v, node.get(key), context)
            if exprs is not None:
                sliding["bounds_state"] = exprs
        sliding[key] = rd.values(v, f"controller.sliding.{key}", ks, (ny,))
        if key == "boundary" and np.any(sliding[key] < MIN_BOUNDARY):
            i = int(np.argmax(sliding[key] < MIN_BOUNDARY))
            raise rd.fail(f"controller.sliding.boundary" + (f"[{i}]" if isinstance(node.get(key), list) else ""),
                          f"expected a boundary layer of at least {_num(MIN_BOUNDARY)} (the reaching law's "
                          f"gain (epsilon + bounds) / boundary must be a number); got {_num(float(sliding[key][i]))}")
    extra["sliding"] = sliding
    context.controller = dataclasses.replace(context.controller, lq=None)


def per_output(key: "_schema.Key", ny: int, nc: int = 1) -> Any:
    """The default of a sliding gain for `ny` outputs, `nc` of them normal forces: a number for
    every output, or a (motion, force) pair of the schema (the motion coordinates' value, then
    f_n1 ... f_nc's)."""
    d = key.default
    return [float(d[0])] * (ny - nc) + [float(d[1])] * nc if isinstance(d, (list, tuple)) else d
