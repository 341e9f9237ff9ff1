"""The keys of ``formulation: flexible_passivity`` (``controller.passivity``: 004 Proposition 1's
Lambda, K_o, K_m), read for :class:`~mac.laws.flexible_passivity.FlexiblePassivity` when a file
is described.

Loaded by the spec's hook when a file is read, not when the registry is imported (the spec
stays light); describe is loaded by then.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from ... import schema as _schema
from ...describe.text import _opt

if TYPE_CHECKING:
    from ...describe.reader import _Reader
    from ...describe.system import OptionsContext
    from ..protocol import Law

__all__ = ["read_passivity"]

_PER = {"zyx": 6, "none": 3, "planar": 3}


def read_passivity(law: "Law", rd: "_Reader", extra: dict[str, Any], context: "OptionsContext") -> None:
    """``controller.passivity`` into ``extra["passivity"]``: ``lambda`` and ``k_o`` per output,
    ``k_m`` per joint, each one number for all or a list; pole placement and the LQ loop are
    not this law's (refused; the context's controller drops its LQ loop)."""
    S = _schema.key
    form = law.formulation
    for key in ("poles", "lq"):
        if context.node.get(key) is not None:
            raise rd.fail(f"controller.{key}", f"not used by controller.formulation {form} (its gains are "
                          "controller.passivity); remove the key")
    ny = _PER[context.task.orientation] * len(context.arms)
    nq = sum(a.nq for a in context.arms)
    node = rd.block(_opt(extra.get("passivity")), "controller.passivity", S("controller.passivity"))
    out = {}
    for key, n in (("lambda", ny), ("k_o", ny), ("k_m", nq)):
        ks = S(f"controller.passivity.{key}")
        v = node.get(key, ks.default)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * n
        out[key] = rd.values(v, f"controller.passivity.{key}", ks, (n,))
    extra["passivity"] = out
    context.controller = dataclasses.replace(context.controller, lq=None)
