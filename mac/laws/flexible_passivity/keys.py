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
    if key in ("lambda", "k_f"):
        return DEFAULTS[key]
    if key == "k_o":
        per = _PER[context.task.orientation]
        ang = {"zyx": [False] * 3 + [True] * 3, "none": [False] * 3, "planar": [False, False, True]}
        rows = ang[context.task.orientation] * max(ny // per, 1)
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


def _read_chain(law: "Law", rd: "_Reader", extra: dict[str, Any], context: "OptionsContext") -> None:
    """The held object's keys (the chain variant, 004 eq. 39-44): two arms in the plane, each
    of as many joints as the object has coordinates (the closed chain's mobility, hinges and
    ``controller.internal_wrench`` as :func:`mac.laws.closed_chain.read_chain` reads them: the
    desired internal wrench, arm 0's kept rows f_d), no ``load_weights`` (004 distributes the
    load by G^+), ``controller.period`` (the internal force integral's)."""
    from ..closed_chain import read_chain

    arms, obj = context.arms, context.object
    if context.task.orientation != "planar":
        raise rd.fail("task.orientation", f"expected planar for flexible_passivity holding an object "
                      f"(the load's law runs on its pose (x, y, yaw), whose rates are the object's twist: "
                      f"the proof's D* - 2 C* skew needs them; zyx is not implemented); got "
                      f"{context.task.orientation}")
    if len(arms) != 2:
        raise rd.fail("arms", f"expected two arms for flexible_passivity holding an object (arm 0's "
                      f"internal wrench fixes the other's for two arms only); this file has {len(arms)}")
    if obj.hinges:
        name = next(iter(obj.hinges))
        raise rd.fail(f"object.grasps.{name}.joint", "expected rigid grasps for flexible_passivity "
                      "(004 assumes the load rigidly grasped; a hinge grasp is not implemented)")
    if "load_weights" in extra:
        raise rd.fail("controller.load_weights", "not used by controller.formulation flexible_passivity "
                      "(004 distributes the load by G^+ = G' (G G')^-1); remove the key")
    if extra.get("internal_wrench", None) == "free":
        raise rd.fail("controller.internal_wrench", "expected a mapping of internal wrenches (zeros "
                      "when absent): 'free' is the minimum weighted-energy distribution of 002, not "
                      "004's G^+ with a desired internal force")
    read_chain(law, rd, extra, context)
    extra.pop("load_weights", None)
    if "period" in extra:
        extra["period"] = float(extra["period"])


def read_passivity(law: "Law", rd: "_Reader", extra: dict[str, Any], context: "OptionsContext") -> None:
    """``controller.passivity`` into ``extra["passivity"]``: ``lambda`` and ``k_o`` per output,
    ``k_m`` per joint, each one number for all or a list; with a held object also ``k_f`` per
    internal force row and the chain's keys (:func:`_read_chain`); pole placement and the LQ
    loop are not this law's (refused; the context's controller drops its LQ loop)."""
    S = _schema.key
    # (poles, lq, null_damping and hold_compensation: refused by describe, Law.unused; period
    # only the held-object variant takes)
    held = context.object is not None
    node = rd.block(_opt(extra.get("passivity")), "controller.passivity", S("controller.passivity"))
    if held:
        _read_chain(law, rd, extra, context)
        ny = 3
    else:
        for key in ("period", "internal_wrench", "load_weights"):
            if key in extra:
                why = {"period": "its tick integrates nothing without a held object"}.get(
                    key, "the arms hold no object")
                raise rd.fail(f"controller.{key}", f"not used by controller.formulation flexible_passivity "
                              f"({why}); remove the key")
        if node.get("k_f", None) is not None:
            raise rd.fail("controller.passivity.k_f", "not used without a held object (K_f is the "
                          "internal force's gain, 004 eq. 44); remove the key")
        ny = _PER[context.task.orientation] * len(context.arms)
    nq = sum(a.nq for a in context.arms)
    out = {}
    for key, n in (("lambda", ny), ("k_o", ny), ("k_m", nq)) + ((("k_f", 3),) if held else ()):
        ks = S(f"controller.passivity.{key}")
        v = node.get(key, None)
        if v is None:
            v = _default(law, key, context, ny)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * n
        out[key] = rd.values(v, f"controller.passivity.{key}", ks, (n,))
    extra["passivity"] = out
    context.controller = dataclasses.replace(context.controller, lq=None)
