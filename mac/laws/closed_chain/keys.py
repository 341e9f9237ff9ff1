"""The keys of ``formulation: closed_chain`` (``controller.load_weights``,
``controller.internal_wrench``), the chain's mobility and its hinge grasps, read for
:class:`~mac.laws.closed_chain.ClosedChain` (and the laws that hold an object like it) when a
file is described.

Loaded by the spec's hook when a file is read, not when the registry is imported (the spec
stays light); describe is loaded by then.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from ... import schema as _schema
from ...describe.objects import hinge_wrench_basis, mobility
from ...describe.text import _num, _opt

if TYPE_CHECKING:
    from ...describe.data import Arm, GraspedObject
    from ...describe.reader import _Reader
    from ...describe.system import OptionsContext
    from ..protocol import Law

__all__ = ["read_chain"]


def read_chain(law: "Law", rd: "_Reader", extra: dict[str, Any], context: "OptionsContext") -> None:
    """Check the chain's mobility against the outputs; read load weights and internal wrench;
    an object on a surface (`law` :attr:`~mac.laws.protocol.Law.on_surface`) needs a
    non-redundant chain."""
    arms, obj, task = context.arms, context.object, context.task
    ny = {"zyx": 6, "none": 3, "planar": 3}[task.orientation]
    mob = mobility(arms, task.orientation == "planar")
    if task.orientation == "none" or mob < ny:
        raise rd.fail("task.orientation" if task.orientation == "none" else "arms",
                      f"the closed chain has mobility {mob} (Kutzbach-Grubler: "
                      f"{3 if task.orientation == 'planar' else 6}(1 - {len(arms)}) + "
                      f"{sum(a.nq for a in arms)} joints) but the object pose has "
                      f"{ny if task.orientation != 'none' else 3} outputs; expected at least as "
                      "many (6 for zyx, 3 for planar; position-only outputs leave the object's "
                      "rotation uncontrolled)")
    for i, a in enumerate(arms):
        if a.nq < ny:
            raise rd.fail(f"arms[{i}]", f"arm '{a.name}' has {a.nq} joints; in a closed chain every "
                          f"arm needs at least {ny} (one per object coordinate: the object's twist "
                          "must be reachable by each arm's joint rates)")
    if mob > ny:
        # a redundant chain: the mobility above the outputs is the self-motion of the arms with
        # more joints than object coordinates, damped in their null spaces (mac.laws.closed_chain)
        if extra.get("internal_wrench", None) == "free":
            raise rd.fail("controller.internal_wrench",
                          f"'free' (the minimum weighted-energy distribution of 002 eq. 37) needs a "
                          f"non-redundant chain; this one has mobility {mob} for {ny} outputs "
                          "(arms of more joints than object coordinates); expected a mapping of "
                          "internal wrenches (zeros when absent)")
        for i, a in enumerate(arms):
            if a.joint_stiffness is not None:
                raise rd.fail(f"arms[{i}].joint_stiffness",
                              f"flexible joints in a redundant closed chain (mobility {mob} for {ny} "
                              "outputs) are not supported; expected rigid arms, or arms of exactly "
                              f"{ny} joints")
    nu = sum(a.nq for a in arms)
    ws = _schema.key("controller.load_weights")
    w = ws.get(extra)
    if isinstance(w, (int, float, str)) and not isinstance(w, bool):
        w = [w] * nu
    weights = rd.values(w, "controller.load_weights", ws, (nu,))
    if weights.max() > 1e12 * weights.min():
        raise rd.fail("controller.load_weights", "expected weights within a factor 1e12 of each "
                      f"other; got {_num(weights.min())} .. {_num(weights.max())}")
    extra["load_weights"] = weights
    iws = _schema.key("controller.internal_wrench")
    iw = extra.get("internal_wrench", None)
    if iw == "free":
        extra["internal_wrench"] = "free"
    else:
        iw = rd.mapping(_opt(iw), "controller.internal_wrench", [a.name for a in arms])
        ws = iws.values
        wrench = {a.name: rd.values(iw.get(a.name, list(ws.default)),
                                    f"controller.internal_wrench.{a.name}", ws)
                  for a in arms}
        # internal: the wrenches moved to the object origin sum to zero (object frame)
        total = np.zeros(6)
        for a in arms:
            r = obj.grasps[a.name][:3, 3]
            f, m = wrench[a.name][:3], wrench[a.name][3:]
            total += np.r_[f, m + np.cross(r, f)]
        if np.abs(total).max() > 1e-9 * max(1.0, max(np.abs(v).max() for v in wrench.values())):
            raise rd.fail("controller.internal_wrench",
                          "expected an internal wrench (the arms' wrenches on the object, moved to "
                          f"the object origin, sum to zero); they sum to {np.round(total, 6).tolist()}")
        extra["internal_wrench"] = wrench
    if obj.hinges:
        if extra["internal_wrench"] == "free":
            raise rd.fail("controller.internal_wrench", "'free' (002 eq. 37) cannot keep a hinge's torque "
                          "at zero; expected a mapping of internal wrenches with hinge grasps")
        _check_hinges(rd, arms, obj, extra)
    if law.on_surface and mob > ny:
        raise rd.fail("arms", f"controller.formulation {law.formulation} needs a non-redundant "
                      "chain (every arm exactly as many joints as the object has coordinates)")


def _check_hinges(rd: "_Reader", arms: "list[Arm]", obj: "GraspedObject", extra: dict[str, Any]) -> None:
    """The object stays controllable (the grasps' transmitted wrenches span every object
    wrench) and a commanded internal wrench has no moment about a hinge's axis."""
    cols = []
    for a in arms:
        r = obj.grasps[a.name][:3, 3]
        X = np.eye(6)
        X[3:, :3] = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        cols.append(X @ hinge_wrench_basis(obj, a.name))
    G = np.hstack(cols)
    sv = np.linalg.svd(G, compute_uv=False)
    if sv[5] < 1e-9 * sv[0]:
        names = ", ".join(obj.hinges)
        raise rd.fail(f"object.grasps.{next(iter(obj.hinges))}.joint",
                      f"the hinges ({names}) leave the object free to turn with every arm at rest (the "
                      "grasps' transmitted wrenches span rank 5 of 6: e.g. axes on one line through the "
                      "grasp points); expected hinge axes that no common rotation of the object satisfies")
    iw = extra.get("internal_wrench")
    if isinstance(iw, Mapping):
        for a in arms:
            if a.name in obj.hinges:
                f = np.asarray(iw[a.name], dtype=float)
                u = obj.grasps[a.name][:3, :3] @ obj.hinges[a.name]
                if f.shape == (6,) and abs(f[3:] @ u) > 1e-9 * max(1.0, np.abs(f).max()):
                    raise rd.fail(f"controller.internal_wrench.{a.name}",
                                  f"expected no moment about the hinge axis {np.round(u, 6).tolist()} "
                                  f"(object frame) of arm '{a.name}''s grasp, which transmits none; "
                                  f"got {float(f[3:] @ u):.6g} N m")
