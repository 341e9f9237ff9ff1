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
from .expressions import parse_expression
from .text import _clip, _num, _show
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


def _task_frame(rd: _Reader, node: Any, task: Task, has_contact: bool, law: Any) -> tuple[np.ndarray | None, str]:
    """``task.frame``: the task frame (4, 4) and what it is fixed to (``fixed_to``: 'world', 'tool'),
    or (None, 'world') (the world frame).  For the free arms' hybrid outputs (task.force or
    sensors) in zyx or none; a leader/follower pair, a held object or a planar output keep the
    world frame.  ``fixed_to: object`` is refused: the hybrid law's arms hold no object whose pose
    the model knows (an ``object`` block is the closed-chain laws', which have no force
    outputs; a payload is rigid on the tip, where ``fixed_to: tool`` puts the frame)."""
    if node is None:
        return None, "world"
    spec = _schema.key("task.frame")
    node = rd.block(node, "task.frame", spec)
    on = rd.choice(spec.child("fixed_to").get(node), "task.frame.fixed_to", spec.child("fixed_to").choices)
    if on == "object":
        raise rd.fail("task.frame.fixed_to", "expected world or tool: 'object' needs a held object whose pose "
                                       "the model knows, and the hybrid law's arms hold none (an object "
                                       "block is the closed-chain laws', without force outputs; a payload "
                                       "is rigid on the tip: use fixed_to: tool)")
    frame = rd.placement({k: v for k, v in node.items() if k != "fixed_to"}, "task.frame")
    if not has_contact:
        raise rd.fail("task.frame", "applies to hybrid outputs only (task.force or sensors); "
                                    "remove the key")
    if law.pairs or law.holds_object:
        raise rd.fail("task.frame", "applies to free arms' hybrid outputs (task.force or sensors), not to a "
                                    "leader/follower pair or a held object; remove the key")
    if task.orientation == "planar":
        raise rd.fail("task.frame", "expected task.orientation zyx or none: a planar output is the "
                                    "world's x, y, yaw")
    return frame, on


def _task_weights(rd: _Reader, node: Any, task: Task, law: Any) -> tuple[tuple[str, float, float], ...]:
    """``task.weights``: {axis: [W_p, W_F]} for axes of task.force (000 eq. 21, diagonal), in
    the order of WRENCH_AXES; () where absent.  W_F = 0 is refused (that row is the pose)."""
    if node is None or (isinstance(node, Mapping) and not node):
        return ()
    spec = _schema.key("task.weights")
    if not isinstance(node, Mapping):
        raise rd.fail("task.weights", f"expected a mapping axis -> [W_p, W_F]; got {_show(node)}")
    if not task.force:
        raise rd.fail("task.weights", "applies to the rows task.force makes wrench rows; "
                                      "this file has no task.force (remove the key)")
    if law.pairs:
        raise rd.fail("task.weights", "applies to the free arms' hybrid law; a leader/follower pair "
                                      "reads its force axes only (remove the key)")
    listed = {ax for _, ax in task.force}
    out = {}
    for ax, v in node.items():
        key = f"task.weights.{ax}"
        if ax not in _schema.WRENCH_AXES:
            raise rd.fail(key, f"expected an axis of task.force ({', '.join(_schema.WRENCH_AXES)}); got {_show(ax)}")
        if ax not in listed:
            raise rd.fail(key, f"expected an axis of task.force ({', '.join(sorted(listed))}): '{ax}' is "
                               "not a wrench row (add it to task.force, or remove the entry)")
        wp, wf = (float(x) for x in rd.values(v, key, spec.values))
        if wf == 0:
            raise rd.fail(key, "expected W_F != 0: a row with W_F = 0 is the pose alone (leave the axis "
                               f"out of task.force); got [{_num(wp)}, 0]")
        out[ax] = (wp, wf)
    return tuple((ax, *out[ax]) for ax in _schema.WRENCH_AXES if ax in out)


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
        expression = _curved(rd, surf, f"{k}.surface")
        if expression is None:
            for key in ("point", "normal"):
                if key not in surf:
                    raise rd.fail(f"{k}.surface.{key}", "missing: a plane needs point and normal "
                                  "(or a curved surface: expression)")
            point = rd.values(surf["point"], f"{k}.surface.point", S("environment[].surface.point"))
            normal = rd.values(surf["normal"], f"{k}.surface.normal", S("environment[].surface.normal"))
        else:  # the normal and penetration come from Phi at the tip: (nan, nan, nan) here
            point = normal = np.full(3, np.nan)
        length = float(np.linalg.norm(normal)) if expression is None else 1.0
        if not length > 1e-9:
            raise rd.fail(f"{k}.surface.normal", "expected a non-zero normal (out of the surface)")
        num = lambda key: rd.value(S(f"environment[].{key}").get(e), f"{k}.{key}", S(f"environment[].{key}"))
        held_by = surf.get("held_by")
        if expression is not None and held_by is not None:
            raise rd.fail(f"{k}.surface.held_by", "expected a fixed surface with expression: a curved "
                          "surface another arm holds is not modelled; remove held_by or expression")
        if expression is not None and e.get("face") is not None:
            raise rd.fail(f"{k}.face", "expected a plane (point, normal): a flat face on a curved "
                          "surface is not modelled; remove face or surface.expression")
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
                           face=face, expression=expression, force_from=force_from))
    return tuple(out)


#: the names a curved surface's Phi may use: the tip frame origin's world position
CURVED_NAMES = ("x", "y", "z")


def _curved(rd: _Reader, surf: Mapping, key: str) -> str | None:
    """``environment[].surface.expression``: Phi(x, y, z) parsed by the system file's parser
    (:func:`mac.describe.parse_expression`, as ``object.constraint.surface``), or None for a
    plane.  Refused: with point or normal, not a string, not an expression in x, y, z, a constant."""
    if surf.get("expression") is None:
        return None
    text = surf["expression"]
    k = f"{key}.expression"
    extra = [n for n in ("point", "normal") if n in surf]
    if extra:
        raise rd.fail(k, f"expected either expression or point and normal; got expression and "
                         f"{' and '.join(extra)}")
    if not isinstance(text, str):
        raise rd.fail(k, f"expected an expression Phi(x, y, z) (a string); got {_show(text)}")
    try:
        phi = parse_expression(text, CURVED_NAMES)
    except ValueError as exc:
        raise rd.fail(k, f"expected an expression in x, y, z: {exc}") from None
    if not phi.free_symbols:
        raise rd.fail(k, f"expected an expression of the tip's position (x, y, z); '{_clip(text, 40)}' "
                         "is a constant")
    return text


def tip_position(arm: Arm, q: np.ndarray) -> np.ndarray:
    """The tip frame origin of `arm` at q, world (3,), m: the chain's placements and joint
    motions multiplied out (numpy; the describe stage has no kinematics library)."""
    T = np.eye(4)
    for jt, qi in zip(arm.joints, np.asarray(q, float)):
        axis = np.asarray(jt.axis, float) / np.linalg.norm(jt.axis)
        M = np.eye(4)
        if jt.kind == "revolute":
            K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            M[:3, :3] = np.eye(3) + np.sin(qi) * K + (1 - np.cos(qi)) * K @ K  # Rodrigues
        else:
            M[:3, 3] = qi * axis
        T = T @ np.asarray(jt.placement, float) @ M
    return (T @ np.asarray(arm.tip, float))[:3, 3]


def check_curved_start(rd: _Reader, task: Task, env: tuple[Contact, ...], arms: list[Arm], q0: np.ndarray) -> None:
    """A curved surface at the start (simulate.q0, zeros without it): Phi and grad Phi real and
    finite at the tip, grad Phi not zero there (the normal n = grad Phi / |grad Phi| and the
    penetration -Phi / |grad Phi| are defined), and the force axis's component of n at least
    0.1 (the force k d steerable beside the other position rows, as a plane's normal)."""
    import sympy as sp

    q0 = np.asarray(q0, float)
    start = 0
    for a in arms:
        q = q0[start:start + a.nq]
        start += a.nq
        ct = next((c for c in env if c.arm == a.name), None)
        if ct is None or ct.expression is None:
            continue
        j = env.index(ct)
        key = f"environment[{j}].surface.expression"
        p = tip_position(a, q)
        syms = [sp.Symbol(n, real=True) for n in CURVED_NAMES]
        phi = parse_expression(ct.expression, CURVED_NAMES)
        at = dict(zip(syms, p))
        try:
            vals = [complex(sp.N(e.subs(at))) for e in [phi, *[sp.diff(phi, s) for s in syms]]]
        except (TypeError, ValueError):
            vals = [complex(np.nan)]
        where = f"at the start tip ({', '.join(f'{n} = {v:.4g}' for n, v in zip(CURVED_NAMES, p))})"
        if not all(np.isfinite(v.real) and abs(v.imag) <= 1e-12 * max(1.0, abs(v.real)) for v in vals):
            raise rd.fail(key, f"expected Phi and grad Phi real and finite {where}; "
                               f"'{_clip(ct.expression, 40)}' is not")
        g = np.array([v.real for v in vals[1:]])
        if not np.linalg.norm(g) > 1e-9:
            raise rd.fail(key, f"expected grad Phi not zero {where} (its direction is the contact "
                               f"normal); '{_clip(ct.expression, 40)}' has grad Phi = {_show(g.tolist())}")
        n = g / np.linalg.norm(g)
        for arm, axis in task.force:
            if arm != a.name or axis not in _schema.FORCE_AXES:
                continue
            nc = float(task.axis(_schema.FORCE_AXES.index(axis)) @ n)
            if abs(nc) < 0.1:
                raise rd.fail(key, f"expected a normal with a component along the force axis {axis} "
                                   f"(|n_{axis}| >= 0.1) {where}; got {_num(nc)}: the normal force "
                                   "k d cannot be steered beside the other positions")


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
        elif arm.file is None:
            raise rd.fail(f"{k}.frame", f"expected 'tip': arm '{name}' is a DH arm, whose only named "
                                        f"frame is its tip; got '{frame}'")
        else:
            model, _, _ = urdf_chain_model(arm.file, arm.urdf_tip, arm.urdf_root,
                                           lambda key, msg: rd.fail(f"{k}.frame", msg), arm.file_format)
            fid = _frame_id(model, frame)
            if fid is None:
                near = difflib.get_close_matches(frame, sorted({f.name for f in model.frames}), n=3)
                raise rd.fail(f"{k}.frame", f"frame '{frame}' is not in {arm.file.name}'s chain"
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
        if ct.expression is not None:
            if _laws.formulation(controller.formulation).pairs:
                raise rd.fail(f"environment[{env.index(ct)}].surface.expression", "a curved surface is "
                              f"modelled for the free arms' hybrid law; controller.formulation "
                              f"{controller.formulation} pairs its arms (use a plane: point, normal)")
            if task.weights or task.on_tool:
                raise rd.fail(f"environment[{env.index(ct)}].surface.expression", "a curved surface's "
                              "force row is its normal force k d; expected neither task.weights nor "
                              "task.frame.fixed_to: tool with it (use a plane: point, normal)")
            continue  # its normal varies: checked at the start tip (check_curved_start)
        # a frame on the tool turns with it: its axis's normal component is the engine's rank test's
        nc = float(task.axis(c) @ ct.normal)
        if axis in _schema.FORCE_AXES and ct.held_by is None and not task.on_tool and abs(nc) < 0.1:
            j = env.index(ct)
            along = f"the force axis {axis}" + ("" if task.frame is None else " of task.frame")
            raise rd.fail(f"environment[{j}].surface.normal", f"expected a normal with a component "
                          f"along {along} (|n_{axis}| >= 0.1, the unit normal's); got "
                          f"{_num(nc)}: the force {axis} = n_{axis} k d cannot be steered")
        wp, wf = task.weight(axis)
        if axis in _schema.FORCE_AXES and ct.held_by is None and not task.on_tool and wp != 0:
            # y = W_p e.(p - o) + W_F n_c k (point - p).n moves along e by W_p - W_F k n_c^2 per
            # metre (its gradient in p, W_p e - W_F n_c k n, along e): zero, and the position
            # block of the decoupling matrix is singular (000 eq. 22's lambda)
            along, size = wp - wf * ct.stiffness * nc ** 2, abs(wp) + abs(wf) * ct.stiffness * nc ** 2
            if abs(along) < 0.1 * size:
                raise rd.fail(f"task.weights.{axis}", f"the row W_p {axis} + W_F f{axis} barely moves along "
                              f"{axis}: W_p - W_F k n_{axis}^2 = {_num(float(f'{along:.4g}'))}; expected "
                              f"|W_p - W_F k n_{axis}^2| >= 0.1 (|W_p| + |W_F| k n_{axis}^2) (the position "
                              "and the spring force cancel, the decoupling matrix is singular)")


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
