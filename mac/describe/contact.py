"""``task.force``, ``environment:`` and ``sensors:``: the contact model and the wrist sensors."""
from __future__ import annotations

import difflib
import types
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from .. import schema as _schema
from .. import laws as _laws
from ..laws import actuation as _actuation
from .text import _num, _show
from .data import _clean, Arm, Contact, Controller, Sensor, Task
from .reader import _Reader
from .urdf import _frame_id, urdf_chain_model

if TYPE_CHECKING:
    from .system import OptionsContext


def _force_axes(rd: _Reader, node: Any, arms: list[str]) -> tuple[tuple[str, str], ...]:
    """``task.force``: [axis, ...] for every arm, or {arm: [axis, ...]}; distinct axes of the
    task frame, forces x, y, z and moments mx, my, mz (000 eq. 20-25's W_F).  What the arm's
    contact can exert is checked here too: a point on a plane exerts one normal force and no
    moment, so one force axis per arm.  Returns (arm, axis) pairs in arm order, each arm's
    axes in file order."""
    if node is None:
        return ()
    axes, forces = _schema.WRENCH_AXES, _schema.FORCE_AXES

    def some(v: Any, key: str) -> tuple[str, ...]:
        if not isinstance(v, list) or len(v) > len(axes):
            raise rd.fail(key, f"expected a list of distinct axes ({', '.join(axes)}); got {_show(v)}")
        for i, a in enumerate(v):
            rd.choice(a, f"{key}[{i}]", axes)
            if a in v[:i]:
                raise rd.fail(f"{key}[{i}]", f"'{a}' is listed twice; expected distinct axes")
        fs = [a for a in v if a in forces]
        if len(fs) > 1:
            raise rd.fail(key, f"expected at most one force axis per arm ({', '.join(forces)}): one plane "
                               f"exerts one normal force, whose components along {' and '.join(fs)} are "
                               f"proportional; got {_show(v)}")
        return tuple(v)

    if isinstance(node, Mapping):
        for k in node:
            if k not in arms:
                raise rd.fail(f"task.force.{k}", f"expected the name of an arm ({', '.join(arms)})")
        picked = {a: some(node[a], f"task.force.{a}") for a in arms if a in node}
    else:
        ax = some(node, "task.force")
        picked = {a: ax for a in arms}
    return tuple((a, x) for a in arms for x in picked.get(a, ()))


def _task_frame(rd: _Reader, node: Any, task: Task, has_contact: bool, law: Any) -> np.ndarray | None:
    """``task.frame``: the task frame (4, 4) fixed in the world, or None (the world frame).  For
    the free arms' hybrid outputs (task.force or sensors) in zyx or none; a leader/follower pair,
    a held object or a planar output keep the world frame."""
    if node is None:
        return None
    frame = rd.placement(node, "task.frame")
    if not has_contact:
        raise rd.fail("task.frame", "applies to hybrid outputs only (task.force or sensors); "
                                    "remove the key")
    if law.pairs or law.holds_object:
        raise rd.fail("task.frame", "applies to free arms' hybrid outputs (task.force or sensors), not to a "
                                    "leader/follower pair or a held object; remove the key")
    if task.orientation == "planar":
        raise rd.fail("task.frame", "expected task.orientation zyx or none: a planar output is the "
                                    "world's x, y, yaw")
    return frame


def _items(rd: _Reader, node: Any, key: str) -> list:
    if node is None:
        return []
    most = _schema.key(key).count[1]
    if not isinstance(node, list) or len(node) > most:
        raise rd.fail(key, f"expected a list of at most {most} mappings; got {_show(node)}")
    return node


def _arm_ref(rd: _Reader, node: Mapping, key: str, arms: list[Arm], seen: set[str]) -> str:
    """The ``arm`` of an environment or sensor entry: an arm's name, at most once per list."""
    name = node["arm"]
    names = [a.name for a in arms]
    if name not in names:
        raise rd.fail(f"{key}.arm", f"expected the name of an arm ({', '.join(names)}); got {_show(name)}")
    if name in seen:
        raise rd.fail(f"{key}.arm", f"arm '{name}' is listed twice; expected one entry per arm")
    seen.add(name)
    return name


def _environment(rd: _Reader, node: Any, arms: list[Arm]) -> tuple[Contact, ...]:
    S = _schema.key
    out, seen = [], set()
    for i, e in enumerate(_items(rd, node, "environment")):
        k = f"environment[{i}]"
        e = rd.block(e, k, S("environment[]"))
        arm = _arm_ref(rd, e, k, arms, seen)
        surf = rd.block(e["surface"], f"{k}.surface", S("environment[].surface"))
        point = rd.values(surf["point"], f"{k}.surface.point", S("environment[].surface.point"))
        normal = rd.values(surf["normal"], f"{k}.surface.normal", S("environment[].surface.normal"))
        length = float(np.linalg.norm(normal))
        if not length > 1e-9:
            raise rd.fail(f"{k}.surface.normal", "expected a non-zero normal (out of the surface)")
        num = lambda key: rd.value(S(f"environment[].{key}").get(e), f"{k}.{key}", S(f"environment[].{key}"))
        held_by = surf.get("held_by")
        if held_by is not None and (held_by not in [a.name for a in arms] or held_by == arm):
            raise rd.fail(f"{k}.surface.held_by", f"expected the name of another arm (the one holding the "
                          f"surface); got {_show(held_by)}")
        face = None
        if e.get("face") is not None:
            fb = rd.block(e["face"], f"{k}.face", S("environment[].face"))
            face = tuple(float(v) for v in rd.values(fb["size"], f"{k}.face.size", S("environment[].face.size")))
            if held_by is not None:
                raise rd.fail(f"{k}.face", "expected a fixed plane: a face on a surface another arm holds "
                                           "is not modelled; remove face or surface.held_by")
        force_from = rd.choice(S("environment[].force_from").get(e), f"{k}.force_from",
                               S("environment[].force_from").choices)
        out.append(Contact(arm=arm, point=point, normal=normal / length, stiffness=num("stiffness"),
                           damping=num("damping"), contact_threshold=num("contact_threshold"), held_by=held_by,
                           face=face, force_from=force_from))
    return tuple(out)


def _sensors(rd: _Reader, node: Any, arms: list[Arm], arm_nodes: list, base_dir: Path) -> tuple[Sensor, ...]:
    S = _schema.key
    out, seen = [], set()
    by_name = {a.name: (a, n) for a, n in zip(arms, arm_nodes)}
    for i, e in enumerate(_items(rd, node, "sensors")):
        k = f"sensors[{i}]"
        e = rd.block(e, k, S("sensors[]"))
        name = _arm_ref(rd, e, k, arms, seen)
        frame = S("sensors[].frame").get(e)
        arm, _ = by_name[name]
        if not isinstance(frame, str):
            raise rd.fail(f"{k}.frame", f"expected 'tip' or a frame name; got {_show(frame)}")
        if frame == "tip":
            placement = arm.tip
        elif arm.urdf is None:
            raise rd.fail(f"{k}.frame", f"expected 'tip': arm '{name}' is a DH arm, whose only named "
                                        f"frame is its tip; got '{frame}'")
        else:
            model, _, _ = urdf_chain_model(arm.urdf, arm.urdf_tip, arm.urdf_root,
                                           lambda key, msg: rd.fail(f"{k}.frame", msg))
            fid = _frame_id(model, frame)
            if fid is None:
                near = difflib.get_close_matches(frame, sorted({f.name for f in model.frames}), n=3)
                raise rd.fail(f"{k}.frame", f"frame '{frame}' is not in {arm.urdf.name}'s chain"
                              + (f" (close: {', '.join(near)})" if near else ""))
            f = model.frames[fid]
            if f.parentJoint != model.njoints - 1:
                raise rd.fail(f"{k}.frame", f"frame '{frame}' is not fixed to the last link of arm "
                                            f"'{name}' (after its last joint); a wrist sensor must be")
            placement = _clean(f.placement.homogeneous)
        lim = {key: None if key not in e else rd.value(e[key], f"{k}.{key}", S(f"sensors[].{key}"))
               for key in ("max_force", "max_moment")}
        out.append(Sensor(arm=name, frame=frame, placement=placement, **lim))
    return tuple(out)


def _check_contact(rd: _Reader, task: Task, env: tuple[Contact, ...], sensors: tuple[Sensor, ...],
                   arms: list[Arm], controller: Controller, context: "OptionsContext") -> None:
    """Force outputs need, per arm, a plane with a normal along the axis and a sensor; contact
    keys exist for free, torque-driven arms only (no closed-chain or motor plant has contact),
    of a formulation with a law for measured contact wrenches (:attr:`mac.laws.protocol.Law.contact`),
    and as that law allows (:meth:`mac.laws.protocol.Law.check_contact`)."""
    if not (task.force or env or sensors):
        return
    where = "task.force" if task.force else "environment" if env else "sensors"
    if not any(law.contact for law in _laws.laws_of(controller.formulation)):
        has = [f for f in _laws.formulations() if any(law.contact for law in _laws.laws_of(f))]
        raise rd.fail(where, f"applies to controller.formulation {' or '.join(has)} only; "
                             f"this file uses {controller.formulation}")
    _laws.formulation(controller.formulation).check_contact(rd, context)
    act = _actuation(types.SimpleNamespace(arms=arms, controller=controller))
    if act != "torque":
        raise rd.fail(where, f"contact is modelled for torque-driven rigid arms; this file's arms are "
                             f"{act}-driven (controller.input torque, no joint_stiffness)")
    _check_joint_torques(rd, env, sensors, arms, controller)
    every = all(task.wrench_axes(b.name) for b in arms)
    for arm, axis in task.force:
        where = "task.force" + ("" if every else f".{arm}")
        if axis in _schema.MOMENT_AXES:
            at = f"{where}[{task.wrench_axes(arm).index(axis)}]"
            ct = next((e for e in env if e.arm == arm), None)
            if ct is not None and ct.face is None:
                j = env.index(ct)
                raise rd.fail(at, f"'{axis}': a point contact on a plane exerts no moment at the contact "
                                  f"point; expected a force axis ({', '.join(_schema.FORCE_AXES)}), or a face "
                                  f"contact (environment[{j}].face)")
            if task.orientation != "zyx":
                raise rd.fail(at, f"'{axis}' takes the place of a ZYX angle; expected task.orientation zyx, "
                                  f"got {task.orientation}")
            if _laws.formulation(controller.formulation).pairs:
                raise rd.fail(at, f"'{axis}': moment outputs are the free arms' hybrid law's (a face contact); "
                                  f"controller.formulation {controller.formulation} pairs its arms")
        c = _schema.WRENCH_AXES.index(axis) % 3
        if task.orientation == "planar" and axis == "z":
            raise rd.fail(where, "expected x or y: the planar output is x, y, yaw")
        ct = next((e for e in env if e.arm == arm), None)
        if ct is None:
            raise rd.fail("environment", f"missing an entry for arm '{arm}': task.force makes its "
                                         f"{axis} output a contact force, which needs the surface it touches")
        if next((e for e in sensors if e.arm == arm), None) is None and not ct.joint_torques:
            raise rd.fail("sensors", f"missing a sensor on arm '{arm}': its force output "
                                     f"({axis}) is measured (or environment[{env.index(ct)}].force_from: "
                                     f"joint_torques)")
        # a plane on another arm turns with it: its normal is checked by the engine's rank test
        nc = float(task.axis(c) @ ct.normal)
        if axis in _schema.FORCE_AXES and ct.held_by is None and abs(nc) < 0.1:
            j = env.index(ct)
            along = f"the force axis {axis}" + ("" if task.frame is None else " of task.frame")
            raise rd.fail(f"environment[{j}].surface.normal", f"expected a normal with a component "
                          f"along {along} (|n_{axis}| >= 0.1, the unit normal's); got "
                          f"{_num(nc)}: the force {axis} = n_{axis} k d cannot be steered")


def _check_joint_torques(rd: _Reader, env: tuple[Contact, ...], sensors: tuple[Sensor, ...],
                         arms: list[Arm], controller: Controller) -> None:
    """``environment[].force_from: joint_torques``: the wrench estimated from the joint torques
    the contact causes, F = (J J')^-1 J tau_s (001 eq. 17-19), needs J (6 x n) of full row rank,
    so an arm of at least 6 joints; instead of a wrist sensor, not beside one; the free arms'
    hybrid law (a leader/follower pair reads its follower's sensor); and joint torques that carry
    this contact alone (not the reaction of a surface the arm holds for another arm)."""
    by_name = {a.name: a for a in arms}
    for j, ct in enumerate(env):
        if not ct.joint_torques:
            continue
        key = f"environment[{j}].force_from"
        if _laws.formulation(controller.formulation).pairs:
            raise rd.fail(key, f"joint_torques is the free arms' hybrid law's; controller.formulation "
                               f"{controller.formulation} pairs its arms (expected sensor)")
        nq = by_name[ct.arm].nq
        if nq < 6:
            raise rd.fail(key, f"joint_torques needs an arm of 6 or more joints (the 6 x n tip Jacobian "
                               f"of full row rank, F = (J J')^-1 J tau_s); arm '{ct.arm}' has {nq} "
                               f"(expected sensor and a sensors[] entry)")
        s = next((i for i, sn in enumerate(sensors) if sn.arm == ct.arm), None)
        if s is not None:
            raise rd.fail(key, f"joint_torques estimates the wrench instead of a wrist sensor; arm "
                               f"'{ct.arm}' also has sensors[{s}] (expected one of them: remove "
                               f"sensors[{s}] or force_from)")
        h = next((i for i, c in enumerate(env) if c.held_by == ct.arm), None)
        if h is not None:
            raise rd.fail(key, f"arm '{ct.arm}' holds the surface of environment[{h}] (held_by), whose "
                               f"reaction its joint torques carry too (expected sensor)")
