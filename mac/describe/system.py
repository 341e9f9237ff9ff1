"""The system reader: :func:`load_system` and :func:`system_from_dict`, which read the blocks in order."""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .. import schema as _schema
from .. import laws as _laws
from ..schema import SINGULAR_THRESHOLD
from .text import _num, _opt, _show
from .data import _digest, Arm, Codegen, Contact, Controller, GraspedObject, Sensor, System, Task
from .reader import _Reader, load_yaml
from .robots import _arm, _check_actuation, _runtime_parameters
from .objects import _check_surface_pose, _constraint, _hinge_arms, _object
from .contact import (_check_contact, check_curved_start, _environment, _force_axes, _sensors, _task_frame,
                      _task_weights)
from .simulation import _check_plant_object, _simulation
from .controller import _controller, _torque_limits


# The keys, choices, ranges and defaults are mac.schema's (its key() look-ups below), so that
# a key cannot be validated without being documented; these names are derived from it.
_TOP_KEYS = _schema.ROOT.names
_ARM_KEYS = _schema.key("arms[]").names
FORMULATIONS = _schema.key("controller.formulation").choices


@dataclass
class OptionsContext:
    """What describe has read when a law reads its own keys (:meth:`mac.laws.protocol.Law.read_surface`,
    :meth:`~mac.laws.protocol.Law.read_options`, :meth:`~mac.laws.protocol.Law.check_contact`).

    Attributes
    ----------
    arms : list of Arm
        In file order, hinge grasps' passive joints appended.
    object : GraspedObject or None
        The held object (its ``constraint`` parsed), None without one.
    task : Task
        ``task.force`` is read only by :meth:`~mac.laws.protocol.Law.check_contact`.
    controller : Controller
        The design keys; a hook may replace it (the surface laws drop the LQ loop).
    node : mapping
        The ``controller:`` block as written.
    environment, sensors : tuple
        The contact model and the wrist sensors (read after the options: empty before).
    """
    arms: list[Arm]
    object: GraspedObject | None
    task: Task
    controller: Controller
    node: Mapping[str, Any]
    environment: tuple[Contact, ...] = ()
    sensors: tuple[Sensor, ...] = ()


def load_system(path: str | os.PathLike) -> System:
    """Read a system file.

    Parameters
    ----------
    path : str or PathLike
        YAML system file (docs/system-file.md); relative paths inside it are relative
        to its folder.

    Returns
    -------
    System

    Raises
    ------
    DescribeError
        Naming the file, the key path and what was expected.
    """
    path = Path(path)
    return system_from_dict(load_yaml(path), path)


def system_from_dict(doc: Any, path: Path) -> System:
    """Build a :class:`System` from an already loaded YAML tree (see :func:`load_system`)."""
    rd = _Reader(path)
    S = _schema.key
    doc = rd.block(doc, "", _schema.ROOT)
    name = rd.identifier(doc["name"], "name", file_name=True)
    gs = S("gravity")
    gravity = rd.values(gs.get(doc), "gravity", gs)
    if np.linalg.norm(gravity) > gs.range.hi:
        raise rd.fail("gravity", f"expected |g| <= {_num(gs.range.hi)} {gs.unit}; got "
                                 f"{_num(float(np.linalg.norm(gravity)))}")
    task_node = rd.block(_opt(doc.get("task")), "task", S("task"))
    os_ = S("task.orientation")
    task = Task(rd.choice(os_.get(task_node), "task.orientation", os_.choices))
    rd.physical = task.orientation != "planar"
    arms_node = doc["arms"]
    most = S("arms").count[1]
    if not isinstance(arms_node, list) or not arms_node or len(arms_node) > most:
        raise rd.fail("arms", f"expected a non-empty list of at most {most} arms; got {_show(arms_node)}")
    arms = []
    for i, a in enumerate(arms_node):
        arms.append(_arm(rd, a, f"arms[{i}]", path.parent))
    seen: set[str] = set()
    for i, a in enumerate(arms):
        if a.name in seen:
            raise rd.fail(f"arms[{i}].name", f"expected a unique arm name; '{a.name}' is repeated")
        seen.add(a.name)

    # free elastic-joint arms that name no formulation get the default of their actuation
    free = doc.get("object") is None and not doc.get("sensors") and not (_opt(task_node) or {}).get("force")
    elastic = any(a.joint_stiffness is not None for a in arms)
    controller, options = _controller(rd, _opt(doc.get("controller")), "flexible" if free and elastic else None)
    _check_actuation(rd, arms, arms_node, controller)
    cg = rd.block(_opt(doc.get("codegen")), "codegen", S("codegen"))
    planner = S("codegen.planner").get(cg)
    if planner is not None:
        planner = rd.value(planner, "codegen.planner", S("codegen.planner"))
        if planner != int(planner):
            raise rd.fail("codegen.planner", f"expected a whole number of via points; got {planner:g}")
        planner = int(planner)
    codegen = Codegen(rd.choice(S("codegen.real").get(cg), "codegen.real", S("codegen.real").choices),
                      rd.choice(S("codegen.optimize").get(cg), "codegen.optimize", S("codegen.optimize").choices),
                      planner, _runtime_parameters(rd, S("codegen.runtime_parameters").get(cg), arms, controller,
                                                   holds_object=doc.get("object") is not None))
    arms = [dataclasses.replace(a, runtime_payload=True) if f"arms.{a.name}.payload" in codegen.runtime_parameters
            else a for a in arms]
    obj = _object(rd, doc["object"], [a.name for a in arms]) if doc.get("object") is not None else None
    # the law's attributes (mac.laws.protocol.Law), never its name: what it holds, what it reads
    law = _laws.formulation(controller.formulation, holds_object=obj is not None)
    if obj is not None and not law.holds_object:
        raise rd.fail("object", f"applies to controller.formulation {' or '.join(_laws.formulations(holds_object=True))} "
                                f"only (the arms holding it); this file uses {controller.formulation}")
    if obj is not None:
        cnode = doc["object"].get("constraint")
        if cnode is not None and not law.on_surface:
            raise rd.fail("object.constraint", f"applies to controller.formulation "
                          f"{' or '.join(_laws.formulations(on_surface=True))} only (the laws of an object on a "
                          f"surface); this file uses {controller.formulation}")
        if law.on_surface:
            if cnode is None:
                raise rd.fail("object.constraint", f"controller.formulation {controller.formulation} needs "
                              "the surface the object slides on: {surface, point, coordinates}")
            if task.orientation == "none":
                raise rd.fail("task.orientation", "expected zyx or planar: the object's pose (its angles "
                              "with it) gives the constraint's coordinates")
            k_obj = 3 if task.orientation == "planar" else 6
            obj = dataclasses.replace(obj, constraint=_constraint(rd, cnode, task, k_obj))
            if obj.hinges:
                raise rd.fail("object.grasps", "hinge grasps are not supported with a constraint "
                              "surface; expected rigid grasps")
            # the law's keys read with the surface (the sliding gains: mac.laws.<law>.keys)
            early = OptionsContext(arms=arms, object=obj, task=task, controller=controller,
                                   node=_opt(doc.get("controller")) or {})
            law.read_surface(rd, options, early)
            controller = early.controller
    if obj is not None and obj.hinges:
        arms = _hinge_arms(rd, arms, obj, task_node)
    _torque_limits(rd, options, arms)
    if law.holds_object and obj is None:
        raise rd.fail("object", f"controller.formulation {controller.formulation} needs an 'object' block")
    # the formulation's typed options (every key was checked against the schema above); the
    # threshold's default depends on the real type, so it stays None (resolved when compiling,
    # also after a programmatic change of codegen.real), and writing the default is the same
    # description (and digest) as leaving it out
    if options.get("singular_threshold") == SINGULAR_THRESHOLD[codegen.real]:
        del options["singular_threshold"]
    if "sampled" in options and controller.input != "voltage" and \
            not any(a.joint_stiffness is not None for a in arms):
        raise rd.fail("controller.sampled", "applies to controller.input voltage or to arms with "
                      "joint_stiffness only (the motors' dynamics, discretized over the tick); remove the key")
    # the law reads its own keys (controller.leader, controller.sliding, ...): mac.laws.<law>.keys
    context = OptionsContext(arms=arms, object=obj, task=task, controller=controller,
                             node=_opt(doc.get("controller")) or {})
    typed = law.read_options(rd, options, context)  # it may replace context.controller
    controller = dataclasses.replace(context.controller, options=typed)
    task = dataclasses.replace(task, force=_force_axes(rd, task_node.get("force"), [a.name for a in arms]))
    environment = _environment(rd, doc.get("environment"), arms)
    sensors = _sensors(rd, doc.get("sensors"), arms, arms_node, path.parent)
    frame, on = _task_frame(rd, task_node.get("frame"), task,
                            bool(task.force or sensors or any(c.joint_torques for c in environment)), law)
    if frame is not None:
        task = dataclasses.replace(task, frame=frame, frame_on=on)
    weights = _task_weights(rd, task_node.get("weights"), task, law)
    if weights:
        task = dataclasses.replace(task, weights=weights)
    context = dataclasses.replace(context, task=task, controller=controller, environment=environment,
                                  sensors=sensors)
    _check_contact(rd, task, environment, sensors, arms, controller, context)
    # contact keys enter the digest only where present: files without them keep theirs
    digest = _digest(name, gravity, arms, obj, task, controller, codegen,
                     *([environment, sensors] if environment or sensors else []))
    nq = sum(a.nq for a in arms)
    ny = {"zyx": 6, "none": 3, "planar": 3}[task.orientation]
    # a closed chain's object and a leader's outputs (the follower's target follows from them)
    ny *= 1 if law.holds_object or law.pairs else len(arms)
    sim = (_simulation(rd, doc["simulate"], nq, ny, pairs=law.pairs, base=path.parent)
           if doc.get("simulate") is not None else None)
    if any(c.expression is not None for c in environment):
        check_curved_start(rd, task, environment, arms, sim.q0 if sim is not None else np.zeros(nq))
    if law.on_surface and sim is not None and sim.plan is not None and sim.plan.orientation == "shortest":
        raise rd.fail("simulate.plan.orientation", f"expected euler with controller.formulation "
                      f"{controller.formulation}: its outputs are the surface's coordinates and f_n, not a "
                      "pose with a rotation to plan; got shortest")
    if law.on_surface:
        if sim is None or sim.object_pose is None:
            raise rd.fail("simulate.object_pose", f"required by controller.formulation "
                          f"{controller.formulation}: the start pose on the surface, where the surface "
                          "and its coordinates and the sliding gains' tick are checked (002 eq. 10); "
                          "expected simulate: {object_pose: [...]}")
        _check_surface_pose(rd, obj, sim.object_pose, sim)
    if sim is not None and sim.measurement is not None:
        flexible = any(a.joint_stiffness is not None for a in arms)
        has = {"i": controller.input == "voltage" and not flexible, "theta": flexible, "theta_d": flexible,
               "wrench": bool(sensors) or law.on_surface, "moment": bool(sensors),
               "joint_torque": any(c.joint_torques for c in environment)}
        needs = {"i": "armature currents: controller.input voltage", "wrench": "sensed forces: sensors, or an "
                 "object on a surface", "moment": "sensed moments: sensors", "joint_torque": "joint torques: environment[].force_from "
                 "joint_torques", "theta": "motor states: arms with "
                 "joint_stiffness"}
        for n in sim.measurement.noise:
            if not has.get(n, True):
                raise rd.fail(f"simulate.measurement.noise.{n}", "expected no such noise: the plant has no "
                              f"{n} reading ({needs.get(n, needs['theta'])})")
    if sim is not None and sim.plant_stiffness != 0 and not any(a.joint_stiffness is not None for a in arms):
        raise rd.fail("simulate.plant.joint_stiffness", "expected 0 here: the arms have no joint_stiffness "
                      f"(rigid joints); got {_num(sim.plant_stiffness)}")
    if sim is not None and sim.plant_object is not None and obj is None:
        holding = _laws.formulations(holds_object=True)
        raise rd.fail("simulate.plant.object", "expected no plant object: this system holds none "
                      f"(object, controller.formulation {', '.join(holding[:-1])} or {holding[-1]})")
    if sim is not None and sim.plant_object is not None:
        _check_plant_object(rd, obj, sim.plant_object)
    # an actuator gain is simulated for the law of free, torque-driven, rigid arms without contact
    if sim is not None and sim.torque_scale != 1.0 and (
            law.holds_object or law.pairs or controller.input != "torque" or environment
            or sensors or any(a.joint_stiffness is not None for a in arms)):
        free = " or ".join(_laws.formulations(holds_object=False, pairs=False))
        raise rd.fail("simulate.torque_scale", "expected 1 here: an actuator gain is simulated for "
                      f"torque-driven free arms ({free}, input torque, rigid joints, no "
                      f"environment); got {_num(sim.torque_scale)}")
    system = System(name=name, gravity=gravity, arms=tuple(arms), object=obj, task=task,
                    controller=controller, codegen=codegen, path=path, digest=digest, simulation=sim,
                    environment=environment, sensors=sensors)
    if codegen.runtime_parameters and not _laws.law_of(system).runtime_parameters:
        takes = [f"{x.name}" for x in _laws.REGISTRY if x.runtime_parameters]
        raise rd.fail("codegen.runtime_parameters", f"the {_laws.law_of(system).name} law takes no runtime "
                      f"parameters (its model's inertias are constants of its code); expected none, or the "
                      f"law {' or '.join(takes)}")
    return system
