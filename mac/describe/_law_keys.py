"""Temporary: the laws' option readers (moving to mac/laws/<law>/keys.py)."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .. import schema as _schema
from .text import _num, _opt, _show
from .data import Arm, Controller, GraspedObject, Task
from .reader import _Reader
from .objects import hinge_wrench_basis, mobility
from .controller import _lq_block


def _leader_follower_options(rd: _Reader, extra: dict[str, Any], arms: list[Arm], task: Task,
                             controller: Controller) -> None:
    """Two arms, the leader named by ``controller.leader``; the offset d (one entry per output
    of one arm) and the coordinator's weights (001, eq. 28-31)."""
    S = _schema.key
    if len(arms) != 2:
        raise rd.fail("arms", f"controller.formulation leader_follower needs exactly two arms (a leader "
                      f"and a follower); got {len(arms)}")
    names = [a.name for a in arms]
    if extra.get("leader") is None:
        raise rd.fail("controller.leader", f"leader_follower needs the leader arm's name (one of "
                      f"{', '.join(names)})")
    lead = extra["leader"]
    if not isinstance(lead, str) or lead not in names:
        raise rd.fail("controller.leader", f"expected one of the arms ({', '.join(names)}); got {_show(lead)}")
    extra["leader"] = lead
    k = {"zyx": 6, "none": 3, "planar": 3}[task.orientation]
    off = extra.get("offset")
    extra["offset"] = np.zeros(k) if off is None else rd.values(off, "controller.offset", S("controller.offset"), (k,))
    co: Any = {"q": S("controller.coordinator.q").default, "r": S("controller.coordinator.r").default,
               "horizon": None}
    if "coordinator" in extra and extra["coordinator"] is None:
        co = None
    elif "coordinator" in extra:
        if extra["coordinator"] is False:
            raise rd.fail("controller.coordinator", "expected a mapping {q, r, horizon}; write "
                          "'coordinator: null' to switch the coordinator off")
        co = _lq_block(rd, extra["coordinator"], "controller.coordinator")
    extra["coordinator"] = co
    if controller.input != "torque" or any(a.joint_stiffness is not None for a in arms):
        raise rd.fail("controller.formulation", "leader_follower drives rigid arms by joint torques "
                      "(input: torque, no joint_stiffness)")


def _closed_chain_options(rd: _Reader, extra: dict[str, Any], arms: list[Arm], obj: GraspedObject,
                          task: Task) -> None:
    """Check the chain's mobility against the outputs; read load weights and internal wrench."""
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


def _check_hinges(rd: _Reader, arms: list[Arm], obj: GraspedObject, extra: dict[str, Any]) -> None:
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


#: The thinnest boundary layer of the sliding laws (controller.sliding.boundary,
#: controller.adaptation.boundary).
MIN_BOUNDARY = 1e-9


def _constrained_options(rd: _Reader, extra: dict[str, Any], controller_node: Mapping, ny: int,
                         form: str) -> None:
    """The sliding laws' gains (002 eq. 22-25, 003 eq. 38-42) with 002's defaults, and 003's
    adaptation; pole placement and the LQ loop are not theirs."""
    S = _schema.key
    for key in ("poles", "lq"):
        if controller_node.get(key) is not None:
            raise rd.fail(f"controller.{key}", f"not used by controller.formulation {form} (its gains are "
                          "controller.sliding); remove the key")
    node = rd.block(_opt(extra.get("sliding")), "controller.sliding", S("controller.sliding"))
    defaults = {"lambda": [20.0] * (ny - 1) + [0.01], "R": [1000.0] * (ny - 1) + [3000.0]}
    if form == "adaptive_sliding_mode":
        for key in ("epsilon", "boundary", "bounds"):
            if key in node:
                raise rd.fail(f"controller.sliding.{key}", "applies to controller.formulation "
                              "variable_structure only (the adaptive law's boundary layer is "
                              "controller.adaptation.boundary); remove the key")
    sliding = {}
    for key in ("lambda", "R", "epsilon", "boundary", "bounds"):
        ks = S(f"controller.sliding.{key}")
        v = node.get(key, defaults.get(key, ks.default))
        if isinstance(v, (int, float, str)) and not isinstance(v, bool):
            v = [v] * ny
        sliding[key] = rd.values(v, f"controller.sliding.{key}", ks, (ny,))
        if key == "boundary" and np.any(sliding[key] < MIN_BOUNDARY):
            i = int(np.argmax(sliding[key] < MIN_BOUNDARY))
            raise rd.fail(f"controller.sliding.boundary" + (f"[{i}]" if isinstance(node.get(key), list) else ""),
                          f"expected a boundary layer of at least {_num(MIN_BOUNDARY)} (the reaching law's "
                          f"gain (epsilon + bounds) / boundary must be a number); got {_num(float(sliding[key][i]))}")
    extra["sliding"] = sliding
    if form == "adaptive_sliding_mode":
        an = rd.block(_opt(extra.get("adaptation")), "controller.adaptation", S("controller.adaptation"))
        extra["adaptation"] = {key: rd.value(S(f"controller.adaptation.{key}").get(an),
                                             f"controller.adaptation.{key}", S(f"controller.adaptation.{key}"))
                               for key in ("gamma", "bounds", "boundary", "force_integral")}
        if extra["adaptation"]["boundary"] < MIN_BOUNDARY:
            raise rd.fail("controller.adaptation.boundary", f"expected a boundary layer of at least "
                          f"{_num(MIN_BOUNDARY)} (1 / boundary must be a number); got "
                          f"{_num(extra['adaptation']['boundary'])}")
