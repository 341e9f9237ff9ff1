"""The keys of ``formulation: flexible_passivity`` (``controller.passivity``: 004 Proposition 1's
Lambda, K_o, K_m), read for :class:`~mac.laws.flexible_passivity.FlexiblePassivity` when a file
is described.

Loaded by the spec's hook when a file is read, not when the registry is imported (the spec
stays light); describe is loaded by then.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from ... import schema as _schema
from ...describe.text import _opt
from . import DEFAULTS

if TYPE_CHECKING:
    from ...describe.reader import _Reader
    from ...describe.system import OptionsContext
    from ..protocol import Law

__all__ = ["read_passivity"]


def _default(law: "Law", key: str, context: "OptionsContext", ny: int):
    """The documented default of a gain (:data:`mac.laws.flexible_passivity.DEFAULTS`): k_o
    by the output rows' kind, k_m from each joint's K and Jr = G^2 Jm (where the arms lack
    them the law's build refuses the file; 1.0 stands in meanwhile)."""
    if key == "lambda":
        return DEFAULTS["lambda"]
    if key == "k_o":
        per = _PER[context.task.orientation]
        ang = {"zyx": [False] * 3 + [True] * 3, "none": [False] * 3, "planar": [False, False, True]}
        rows = ang[context.task.orientation] * (ny // per)
        return [DEFAULTS["k_o"][1] if a else DEFAULTS["k_o"][0] for a in rows]
    out = []
    for a in context.arms:
        K = a.joint_stiffness
        m = a.motors
        for i in range(a.nq):
            try:
                k = float(np.atleast_1d(K)[i if np.size(K) > 1 else 0])
                jr = float(np.atleast_1d(m.gear)[i]) ** 2 * float(np.atleast_1d(m.rotor_inertia)[i])
                out.append(2 * DEFAULTS["zeta_m"] * np.sqrt(k * jr))
            except (TypeError, AttributeError, IndexError):
                out.append(1.0)
    return out

_PER = {"zyx": 6, "none": 3, "planar": 3}


def read_passivity(law: "Law", rd: "_Reader", extra: dict[str, Any], context: "OptionsContext") -> None:
    """``controller.passivity`` into ``extra["passivity"]``: ``lambda`` and ``k_o`` per output,
    ``k_m`` per joint, each one number for all or a list; pole placement and the LQ loop are
    not this law's (refused; the context's controller drops its LQ loop)."""
    S = _schema.key
    # (poles, lq, period, null_damping and hold_compensation: refused by describe, Law.unused)
    ny = _PER[context.task.orientation] * len(context.arms)
    nq = sum(a.nq for a in context.arms)
    node = rd.block(_opt(extra.get("passivity")), "controller.passivity", S("controller.passivity"))
    out = {}
    for key, n in (("lambda", ny), ("k_o", ny), ("k_m", nq)):
        ks = S(f"controller.passivity.{key}")
        v = node.get(key, None)
        if v is None:
            v = _default(law, key, context, ny)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * n
        out[key] = rd.values(v, f"controller.passivity.{key}", ks, (n,))
    extra["passivity"] = out
    context.controller = dataclasses.replace(context.controller, lq=None)
