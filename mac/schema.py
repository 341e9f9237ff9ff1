"""The system file's schema: every key, its type, unit, default, range and meaning, in one tree.

:mod:`mac.describe` validates a system file by reading its key lists, choices, ranges and
defaults from this tree (:func:`key`), so a key cannot be accepted without being documented
here; ``mac schema`` prints the tree (:func:`text`, :func:`markdown`, the generated table of
docs/system-file.md) and ``mac schema --json`` a JSON Schema of the file (:func:`json_schema`,
committed as ``schema/mac-system.schema.json`` for editors).  tests/test_schema.py checks that
the three agree with the validator.

This module imports nothing heavy (no NumPy, SymPy or CasADi): ``mac schema`` and
``mac explain`` stay as fast as ``mac --help``.  The formulations and which keys belong to
which are the law registry's (:data:`mac.laws.REGISTRY`, its light specs: the laws' attributes
holds_object, on_surface, pairs), which imports nothing of this module.
"""
from __future__ import annotations

import difflib
import json
import re
import textwrap
import dataclasses
from pathlib import Path
from typing import Any, Iterator

from . import laws as _laws
from .keys import (HORIZON, LQ_Q_MAX, LQ_R, MAX_FORCE, MAX_LENGTH, MAX_NAME_LENGTH, NO_DEFAULT, Key, Range,  # noqa: F401
                   _lq_defaults, _lq_keys, _num, _yaml)  # (re-exported: the file's vocabulary, shared with the laws' keys)
from .laws.options import NULL_DAMPING  # controller.null_damping's default, beside the options that use it

__all__ = ["Key", "Range", "NO_DEFAULT", "ROOT", "key", "keys", "explain", "text", "markdown",
           "json_schema", "json_text", "normalize_path", "builtin_tables", "builtin_motor_tables",
           "MARKDOWN_BEGIN",
           "MARKDOWN_END", "UnknownKey"]

DATA = Path(__file__).with_name("data")

# Sane ranges of the numbers of a system file: far beyond any real arm, but small enough that
# products in the model and the Riccati solve stay finite.  mac.describe re-exports them.
MAX_MASS = 1e6            # kg
MAX_INERTIA = 1e6         # kg m^2, principal moments (and reflected rotor inertia)
MAX_ANGLE = 1e3           # rad
MAX_GRAVITY = 100.0       # m/s^2, |g|
MAX_MOTOR = 1e6           # |Jm|, |G|, |B|, |Tc|
MAX_STIFFNESS = 1e9       # N m/rad (N/m): joint stiffness, contact stiffness and damping
FORCE_AXES = ("x", "y", "z")  # task.force: the (task frame's) axes a force output may take
MOMENT_AXES = ("mx", "my", "mz")  # task.force: moments about the task frame's axes
WRENCH_AXES = FORCE_AXES + MOMENT_AXES
CONTACT_THRESHOLD = 1.0   # N: environment[].contact_threshold's default
MAX_POLES = 16            # explicit poles of one channel (its relative degree)
OMEGA_N = (1e-3, 1e3)     # rad/s; design.py's Riccati solve is checked (and fast) on this box
MAX_ZETA = 100.0
LQ_RATIO_MAX = 1e12       # q / r: LQ gains up to about sqrt(q / r) = 1e6
MAX_ARMS = 16
#: every controller.formulation, in the order of the law registry (the order the docs list them)
FORMULATIONS = _laws.formulations()


#: the (leader, follower) parameter errors of Table 2 of 001, simulate.table's default there
TABLE2_COLUMNS = ((0.0, 0.0), (0.1, 0.1), (-0.1, 0.1), (-0.2, 0.2), (0.3, 0.3))
#: the formulations of a constrained object: sliding on a surface (002, 003)
CONSTRAINED = _laws.formulations(on_surface=True)
#: the formulations of arms holding one object
HOLDING = _laws.formulations(holds_object=True)
MAX_JOINTS = 64           # per arm
MAX_STEPS = 10_000_000    # simulate.duration / simulate.dt
PERTURBATION = (-1.0, 10.0)  # plant parameters x (1 + p): p > -1 keeps masses positive
MAX_TABLE = 100           # simulate.table entries
MAX_RUNTIME_PARAMETERS = 8  # codegen.runtime_parameters' paths
MAX_VIA = 50              # simulate.plan.via points
MAX_RATE_LIMIT = 1e6      # simulate.plan.limits: |v|, |a|, |j| per output (m/s^k, rad/s^k)
MAX_ENCODER = 2 ** 32     # simulate.measurement.encoder: counts per revolution
MAX_DELAY = 10            # simulate.measurement.delay: ticks
TORQUE_SCALE = 10.0       # simulate.torque_scale: (0, 10]
"""Longest system or arm name: ``<name>_control.h`` and ``_mac_<name>_<hash>.so`` stay short."""
MAX_EXPRESSION = 500      # characters of a constant expression
SINGULAR_THRESHOLD = {"double": 1e-6, "float": 1e-3}  # controller.singular_threshold by codegen.real


MOTOR_SUFFIX = "_motors"
"""``mac/data/<table>_motors.yaml`` is the motor table ``arms[].motors: <table>``."""


def builtin_tables() -> list[str]:
    """Names of the built-in DH tables (``mac/data/*.yaml``, the motor tables excepted)."""
    return sorted(p.stem for p in DATA.glob("*.yaml") if not p.stem.endswith(MOTOR_SUFFIX))


def builtin_motor_tables() -> list[str]:
    """Names of the built-in motor tables (``mac/data/<name>_motors.yaml``)."""
    return sorted(p.stem[:-len(MOTOR_SUFFIX)] for p in DATA.glob(f"*{MOTOR_SUFFIX}.yaml"))


# ----------------------------------------------------------------------------- the tree

_LENGTH = Range(hi=MAX_LENGTH)
_ANGLE = Range(hi=MAX_ANGLE)
_INERTIA = Range(hi=MAX_INERTIA)


def _placement(name: str, meaning: str, example: Any = None) -> Key:
    return Key(name, "mapping", meaning, default_text="identity", nullable=True,
               example={"xyz": [0, 0, 0.1], "rpy": [0, 0, "pi/2"]} if example is None else example,
               children=(
                   Key("xyz", "numbers", "Translation.", unit="m", sizes=(3,), range=_LENGTH,
                       default=[0, 0, 0], example=[0.1, 0, 0]),
                   Key("rpy", "numbers", "Roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll) "
                       "(URDF's convention).", unit="rad", sizes=(3,), range=_ANGLE,
                       default=[0, 0, 0], example=[0, 0, "pi/2"])))


def _task_frame_key() -> Key:
    """task.frame: a placement, and what it is fixed to (task.frame.fixed_to)."""
    p = _placement("frame", "The task frame (000 sec. 4): its origin (xyz) and axes (rpy), in "
                   "world coordinates (fixed_to: world) or in the arm's tip frame (fixed_to: tool). Fixed in "
                   "the world, the arms' outputs are expressed in it: the tip's position relative "
                   "to its origin along its axes, the ZYX angles of the tip's rotation relative to "
                   "it, task.force's axes its axes. On the tool, each arm's pose rows are the world "
                   "pose of the frame carried by its tip (its origin's world position, the ZYX "
                   "angles of its world rotation), and task.force's axes are the frame's axes as the "
                   "tool turns (e_axis(q) = R_tip(q) R_frame e_axis). For the hybrid outputs "
                   "(task.force or sensors) of task_space with orientation zyx or none. Default: "
                   "the world frame.", example={"xyz": [0.5, 0.1, 0.4], "rpy": [0.1, 0, 0]})
    return dataclasses.replace(p, children=p.children + (
        Key("fixed_to", "choice", "What the frame is fixed to: world (xyz, rpy in the world), tool (in "
            "each arm's tip frame, moving with it), object (a held object's frame: refused, the "
            "hybrid law's arms hold no object whose pose the model knows; a payload is rigid on "
            "the tip, so fixed_to: tool is a frame on it).", choices=("world", "tool", "object"),
            default="world", example="tool"),))


def _grasp() -> Key:
    """object.grasps.<arm>: a placement, and optionally the passive hinge of the grasp."""
    p = _placement("<arm>", "The arm's tip frame in the object frame.")
    return dataclasses.replace(p, children=p.children + (
        Key("joint", "mapping", "A hinge grasp: a passive revolute joint at the tip frame's "
            "origin, the object free to turn about its axis (5-D constraint; Kutzbach-Grubler "
            "counts it). Its angle (after the arm's joints in q, measured like theirs) gets "
            "zero torque.", nullable=True, example={"axis": [0, 0, 1]}, children=(
                Key("axis", "numbers", "The hinge axis in the tip frame (= the grasp frame); "
                    "non-zero, normalized.", sizes=(3,), range=_LENGTH, required=True,
                    example=[0, 0, 1]),)),))


def _inertia(name: str, meaning: str, example: Any, default_text: str = "") -> Key:
    return Key(name, "inertia", meaning + " [Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]; "
               "positive definite, principal moments <= 1e6 with I1 + I2 >= I3 (not in a planar "
               "task, nor for the built-in tables).", unit="kg m^2", sizes=(3, 6), range=_INERTIA,
               required=not default_text, default_text=default_text, example=example)


_ROW = Key("[]", "mapping", "One DH row (link i); standard: a_i, alpha_i, d_i, theta_i; modified "
           "(Craig): alpha_{i-1}, a_{i-1}, d_i, theta_i.",
           example={"a": 0.5, "alpha": 0, "m": 1, "r": [0, 0, 0], "I": [0.01, 0.01, 0.01]},
           children=(
    Key("joint", "choice", "Joint type.", choices=("revolute", "prismatic"), default="revolute",
        example="revolute"),
    Key("a", "number", "Link length.", unit="m", range=_LENGTH, required=True,
        example=0.3),
    Key("d", "number", "Link offset (a revolute joint's constant d).", unit="m", range=_LENGTH,
        default=0.0, when=("joint", "revolute"), example=0.1),
    Key("alpha", "number", "Link twist.", unit="rad", range=_ANGLE, required=True,
        example="pi/2"),
    Key("theta", "number", "Joint angle of a prismatic joint (its constant theta).", unit="rad",
        range=_ANGLE, default=0.0, when=("joint", "prismatic"), example="pi/2"),
    Key("offset", "number", "Joint variable offset: theta = q + offset (revolute) or "
        "d = q + offset (prismatic), as in the Robotics Toolbox.",
        unit="rad or m", range=_ANGLE, default=0.0, example="-pi/2"),
    Key("m", "number", "Link mass (the built-in tables may give 0).", unit="kg",
        range=Range(0, MAX_MASS, lo_open=True), required=True, example=2.0),
    Key("r", "numbers", "Centre of mass in the link frame.", unit="m", sizes=(3,), range=_LENGTH,
        required=True, example=[0, 0, 0.1]),
    _inertia("I", "Inertia about the centre of mass, link-frame axes:", [0.01, 0.02, 0.02]),
    Key("Jm", "number", "Motor (rotor) inertia, motor side; armature: true adds G^2 Jm.",
        unit="kg m^2", range=Range(hi=MAX_MOTOR), message_unit="", example=2e-4),
    Key("G", "number", "Gear ratio (motor / joint).", range=Range(hi=MAX_MOTOR), example=60),
    Key("B", "number", "Viscous friction, motor side (data only).", unit="N m s/rad",
        range=Range(hi=MAX_MOTOR), message_unit="", example=1e-3),
    Key("Tc", "numbers", "Coulomb friction [positive, negative direction], motor side (data "
        "only).", unit="N m", sizes=(2,), range=Range(hi=MAX_MOTOR), message_unit="",
        example=[0.4, -0.4]),
    Key("qlim", "numbers", "Joint limits [lower, upper], lower < upper (the default start of "
        "mac simulate lies within them).", unit="rad or m", sizes=(2,), example=[-3, 3]),
    Key("tau_max", "number", "Torque (force) limit, used by controller.torque_limits: true.",
        unit="N m or N", range=Range(0, MAX_FORCE, lo_open=True), example=50),
))


_MOTOR_CONSTANT = Range(0, MAX_MOTOR, lo_open=True)

_MOTOR = Key("[]", "mapping", "One joint's motor and gear, motor side. Only the keys a model uses "
             "are required: gear and rotor_inertia for flexible joints; gear, rotor_inertia, "
             "torque_constant, back_emf, resistance and inductance for controller.input voltage. "
             "A key is given for every joint or for none.", children=(
    Key("gear", "number", "Gear ratio G: motor angle = G x joint angle (may be negative, not 0).",
        range=Range(hi=MAX_MOTOR), required=True, example=100),
    Key("rotor_inertia", "number", "Rotor inertia Jm, motor side (G^2 Jm at the joint).",
        unit="kg m^2", range=_MOTOR_CONSTANT, example=2e-4),
    Key("viscous", "number", "Viscous friction B, motor side (G^2 B qd at the joint).",
        unit="N m s/rad", range=Range(0, MAX_MOTOR), default=0.0, example=1e-3),
    Key("torque_constant", "number", "kt: motor torque = kt x armature current.", unit="N m/A",
        range=_MOTOR_CONSTANT, example=0.2),
    Key("back_emf", "number", "ke: back EMF = ke x motor speed (in SI units equal to kt for a DC "
        "motor).", unit="V s/rad", range=_MOTOR_CONSTANT, example=0.2),
    Key("resistance", "number", "Armature resistance R.", unit="ohm", range=_MOTOR_CONSTANT,
        example=2.0),
    Key("inductance", "number", "Armature inductance L; 0: the current follows the voltage at "
        "once (no electrical state).", unit="H", range=Range(0, MAX_MOTOR), example=2e-3),
))


_ARM = Key("[]", "mapping", "One arm: a DH table (dh), a URDF chain (urdf, tip, root) or an "
           "MJCF chain (mjcf, tip, root).",
           example={"name": "arm", "dh": "planar3"}, children=(
    Key("name", "identifier", "The arm's name (C identifier, unique among the arms): names its "
        "joints, outputs and grasp.", required=True, example="left"),
    Key("dh", "dh", "The arm's DH table: a built-in table's name ("
        + ", ".join(builtin_tables()) + "), a list of standard-DH rows, or a mapping "
        "{convention, links}. Exactly one of dh, urdf and mjcf.", choices=tuple(builtin_tables()),
        count=(1, MAX_JOINTS), example="puma560", items=_ROW, children=(
            Key("name", "any", "The table's name (informational)."),
            Key("source", "any", "Where the table's numbers come from (informational)."),
            Key("convention", "choice", "standard (DH) or modified (Craig) rows.",
                choices=("standard", "modified"), default="standard", example="modified"),
            Key("links", "list", "The rows, root to tip.", required=True, count=(1, MAX_JOINTS),
                items=_ROW, example=[_ROW.example]))),
    Key("urdf", "string", "A URDF file: a path relative to the system file or a "
        "package://PKG/... URI (installed example-robot-data, then ROS_PACKAGE_PATH). Masses, "
        "inertias, joint limits, effort limits and armature come from the file. Exactly one of "
        "dh, urdf and mjcf.",
        example="package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"),
    Key("mjcf", "string", "A MuJoCo MJCF file (MuJoCo Menagerie style): a path relative to the "
        "system file (or package://PKG/... as urdf). Read by Pinocchio, checked by MuJoCo's "
        "compiler; masses and inertias (an explicit <inertial> per body), joint ranges, "
        "actuatorfrcrange and armature come from the file; no joint damping, frictionloss or "
        "stiffness on the chain. mac simulate --plant mujoco loads this file. Exactly one of dh, "
        "urdf and mjcf.", example="mjcf/ur5-style.xml"),
    Key("tip", "string", "The file's frame whose pose is the arm's output (a URDF link or "
        "joint; an MJCF body, joint or site); required for a URDF or MJCF arm.",
        when=(("urdf", "mjcf"), None), example="tool0"),
    Key("root", "string", "The file's frame (a URDF link, an MJCF body) the chain starts at; "
        "joints off the root -> tip chain are held at zero.", default_text="the file's root",
        when=(("urdf", "mjcf"), None), example="base_link"),
    _placement("base", "World pose of the arm's root frame (DH frame 0, or the URDF or MJCF root)."),
    _placement("tool", "Tip frame in the last link frame (a URDF or MJCF arm: in the tip frame)."),
    Key("armature", "bool", "true adds the reflected rotor inertia G^2 Jm of the DH table to M "
        "(needs Jm and G in every row); a URDF or MJCF arm takes its armature from its file. Not with "
        "motors or joint_stiffness (their rotor inertia is the motors' Jm).",
        default=False, example=True),
    Key("motors", "motors", "The joints' motors and gears (controller.input voltage, flexible "
        "joints): a built-in table's name (" + ", ".join(builtin_motor_tables()) + "), a list "
        "with one mapping per joint, or one mapping for every joint. With rigid joints and "
        "input torque they are data only.", choices=tuple(builtin_motor_tables()),
        count=(1, MAX_JOINTS), items=_MOTOR, nullable=True, example={"gear": 50, "rotor_inertia": 1e-4}),
    Key("payload", "mapping", "A rigid load at the arm's tip (an object it holds: 001's "
        "worker folds the object's mass into its own dynamics); added to the last link in the "
        "model and in the plants.", nullable=True,
        example={"mass": 1.0, "com": [0, 0, 0.05], "inertia": [0.002, 0.002, 0.002]}, children=(
            Key("mass", "number", "Mass.", unit="kg", range=Range(0, MAX_MASS, lo_open=True),
                required=True, example=1.0),
            Key("com", "numbers", "Centre of mass in the tip frame.", unit="m", sizes=(3,),
                range=_LENGTH, default=[0, 0, 0], example=[0, 0, 0.05]),
            Key("inertia", "inertia", "Inertia about the centre of mass, tip-frame axes: [Ixx, Iyy, "
                "Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], positive definite.", unit="kg m^2",
                sizes=(3, 6), range=_INERTIA, default_text="zeros (a point mass)",
                example=[0.002, 0.002, 0.002]))),
    Key("joint_stiffness", "numbers", "Elastic joints (004): the spring K between motor and "
        "link, one number for every joint or one per joint; needs motors with gear and "
        "rotor_inertia, input torque, and every arm flexible or none.",
        unit="N m/rad (N/m)", sizes=("nq/arm",), scalar=True,
        range=Range(0, MAX_STIFFNESS, lo_open=True), message_unit="N m/rad", nullable=True,
        example=1e4),
    Key("friction", "mapping", "The joints' friction, which the law compensates (its torque adds "
        "b qd + fc tanh(qd / 0.05 rad/s), the smoothing the plants use): rigid torque-driven arms "
        "under a law whose torque comes from the arm's Newton-Euler recursion ("
        + ", ".join(_laws.formulations(joint_friction=True)) + "). The plants apply it too, unless "
        "a campaign draws its own.",
        nullable=True, example={"viscous": 0.5, "coulomb": 1.0}, children=(
            Key("viscous", "numbers", "Viscous friction b, one number for every joint or one per joint.",
                unit="N m s/rad (N s/m)", sizes=("nq/arm",), scalar=True, range=Range(0, MAX_MOTOR),
                default=0, example=0.5),
            Key("coulomb", "numbers", "Coulomb friction fc, one number for every joint or one per joint.",
                unit="N m (N)", sizes=("nq/arm",), scalar=True, range=Range(0, MAX_MOTOR),
                default=0, example=1.0))),
))


_WEIGHT = Range(0, 1e12, lo_open=True)


#: simulate.table's default (relative parameter errors)
_TABLE = [0.0, -0.05, 0.05, -0.1, 0.1, -0.2, 0.2, -0.3, 0.3]


ROOT = Key("", "mapping", "A mac system file.", children=(
    Key("name", "identifier", "The controller's name: prefixes every generated C symbol and "
        "names <name>.h (so not a C or POSIX header name, nor mac/mac_*, a C keyword or main).",
        required=True, example="demo"),
    Key("gravity", "numbers", "Gravity in world axes, |g| <= 100.", unit="m/s^2", sizes=(3,),
        range=Range(hi=MAX_GRAVITY), default=[0, 0, -9.81], example=[0, 0, -9.80665]),
    Key("arms", "list", "The arms; the joint vector q is their joints in file order, each root "
        "-> tip.", required=True, count=(1, MAX_ARMS), items=_ARM, example=[_ARM.example]),
    Key("object", "mapping", "The object all arms hold rigidly (a closed chain).",
        applies_to=HOLDING, nullable=True, children=(
            Key("mass", "number", "Mass.", unit="kg", range=Range(0, MAX_MASS, lo_open=True),
                required=True, example=4.0),
            Key("com", "numbers", "Centre of mass in the object frame.", unit="m", sizes=(3,),
                range=_LENGTH, default=[0, 0, 0], example=[0, 0, 0.01]),
            _inertia("inertia", "Inertia about the centre of mass, object-frame axes:",
                     [0.1, 0.1, 0.1]),
            Key("grasps", "mapping", "Per arm (every arm, by name): its tip frame in the object "
                "frame.", required=True,
                example={"left": {"xyz": [-0.2, 0, 0]}, "right": {"xyz": [0.2, 0, 0]}},
                values=_grasp()),
            Key("constraint", "mapping", "A rigid, frictionless surface the object slides on "
                "(002 eq. 10-12, 003 eq. 7-12): Phi = 0 in the world position x, y, z of the "
                "contact point and the object's angles yaw, pitch, roll (planar: x, y, yaw). "
                "The outputs are the motion coordinates on the surface, then the normal force "
                "f_n the object exerts along +grad Phi; required there.",
                applies_to=CONSTRAINED, children=(
                    Key("surface", "string", "Phi, an expression in x, y, z, yaw, pitch, roll "
                        "(planar: x, y, yaw); Phi = 0 on the surface, grad Phi not zero there. It may "
                        "hold the time t (s): a surface that moves, Phi(p, t) = 0 (002 eq. 10), at rest "
                        "at t = 0 where the run starts; the law then reads the tick's t "
                        "(variable_structure only). Required unless surfaces is given (one of the two).",
                        example="sqrt(x**2 + y**2) - 1"),
                    Key("surfaces", "list", "k > 1 simultaneous constraints Phi_1 = ... = Phi_k = 0 "
                        "in place of surface (002 eq. 10-12 with Phi in R^k: an object along an edge, "
                        "in a corner): expressions as surface's (t allowed), their gradients independent at "
                        "simulate.object_pose, each with a position part. The outputs are then the "
                        "ny - k motion coordinates, then the k normal forces f_n1 ... f_nk (each along "
                        "+grad Phi_i); variable_structure only.",
                        count=(1, 5), example=["1 - y", "-x"],
                        items=Key("[]", "string", "A constraint expression Phi_i.", example="1 - y")),
                    Key("point", "numbers", "The contact point in the object frame.", unit="m",
                        sizes=(3,), range=_LENGTH, default=[0, 0, 0], example=[0, 0.1, 0]),
                    Key("max_force", "number", "The plausible range of the measured normal force "
                        "(the sliding laws' meas f_n), |f_n| <= max_force: a reading beyond it sets status "
                        "IMPLAUSIBLE_INPUT and the tick reads the force reference instead, as for a "
                        "non-finite one (the force integral and the estimates do not see it). Default: "
                        "10 m g, m the total mass of the arms and the object, g = max(|gravity|, 9.81 "
                        "m/s^2): ten times the weight the arms hold up.", unit="N",
                        range=Range(0, MAX_FORCE, lo_open=True), default_text="10 m g", example=5000.0),
                    Key("coordinates", "list", "The motion coordinates r_p on the surface, "
                        "expressions in the same names (002: curvilinear, -sqrt(x**2 + y**2) * "
                        "atan2(y, x) and yaw, or world, x and yaw): ny - k of them (k the number of "
                        "constraints: with one surface 2 planar, 5 zyx), independent of Phi and of "
                        "each other on the surface.",
                        required=True, count=(1, 5), example=["atan2(y, x)", "yaw"],
                        items=Key("[]", "string", "A coordinate expression.",
                                  example="atan2(y, x)")))))),
    Key("task", "mapping", "The task output.", nullable=True, children=(
        Key("orientation", "choice", "The output per arm (or of the object): zyx = position + "
            "ZYX Euler angles yaw, pitch, roll; none = position; planar = x, y, yaw.",
            choices=("zyx", "none", "planar"), default="zyx", example="planar"),
        Key("force", "mapping", "Components of the arms' outputs that are contact forces, N, "
            "instead of pose components (000 eq. 20-25, 001 eq. 18's selection W_p, W_F): a list of "
            "axes for every arm, or a mapping arm -> [axis] for some; x, y, z are forces along the "
            "axes of task.frame (the world's without it), mx, my, mz moments about them. A force "
            "takes the place of the position of its axis (force: [z] with zyx gives x, y, fz, "
            "yaw, pitch, roll) and is the environment's spring force (e_axis . n) k d (needs that "
            "arm's environment and sensor; task_space, torque input; on a curved surface, "
            "environment[].surface.expression, the normal force k d). A moment takes the place "
            "of an angle (mz of yaw, my of pitch, mx of roll; zyx only) and is the face's moment "
            "e_axis . m(q) (environment[].face). A plane exerts one normal force, so one force "
            "axis per arm; a point contact exerts no moment.", count=(0, 6), default=[],
            example=["y"], items=Key("[]", "choice", "A force or moment axis.", choices=WRENCH_AXES),
            values=Key("<arm>", "list", "That arm's force axes.", count=(1, 6),
                       items=Key("[]", "choice", "A force or moment axis.", choices=WRENCH_AXES))),
        _task_frame_key(),
        Key("weights", "mapping", "000 eq. 21's (001 eq. 18's) weights beyond task.force's 0/1 "
            "selection, diagonal: per axis of task.force, [W_p, W_F], and that row of every arm "
            "listing the axis becomes y = W_p p + W_F F, p the pose component the axis takes the "
            "place of (its position, or for mz, my, mx the ZYX yaw, pitch, roll) and F the "
            "contact's force (e_axis . n) k d or the face's moment e_axis . m along it (the "
            "row's unit: W_p's times m or rad, W_F's times N or N m). An axis of task.force "
            "without an entry is [0, 1] (the force itself). W_F must not be 0 (that row is the "
            "pose: leave the axis out of task.force). Free arms' hybrid law only.",
            default={}, example={"z": [1.0, 0.0005]},
            values=Key("<axis>", "numbers", "[W_p, W_F] of that axis's row.", sizes=(2,),
                       range=Range(-1e6, 1e6), example=[1.0, 0.0005])),)),
    Key("environment", "list", "The contact model the controller assumes, one entry per arm "
        "that touches something: a plane, unilateral (it pushes, never pulls), frictionless; "
        "the contact point is the arm's tip frame origin. The force is n max(0, k d + b d') "
        "while d > 0, d = (point - p_tip) . n (a curved surface: d = -Phi / |grad Phi|, "
        "n = grad Phi / |grad Phi| at the tip).", count=(0, MAX_ARMS), default=[],
        example=[{"arm": "arm", "surface": {"point": [0, 1.6, 0], "normal": [0, 1, 0]},
                  "stiffness": 2e4, "damping": 30}],
        items=Key("[]", "mapping", "One arm's contact.", children=(
            Key("arm", "identifier", "The arm that touches the surface.", required=True,
                example="arm"),
            Key("surface", "mapping", "A plane: a point on it and its normal (out of the "
                "surface, into free space; normalized); or a curved surface: expression.",
                required=True, children=(
                    Key("point", "numbers", "A point of the plane, world (with normal; not with "
                        "expression).", unit="m", sizes=(3,), range=_LENGTH, example=[0, 1.6, 0]),
                    Key("normal", "numbers", "The plane's normal, world, pointing into free "
                        "space (not zero; with point).", sizes=(3,), range=Range(hi=1e6),
                        example=[0, 1, 0]),
                    Key("expression", "string", "A curved surface instead of point and normal: "
                        "Phi(x, y, z), an expression (the parser of object.constraint.surface) in "
                        "the tip frame origin's world position, Phi = 0 on the surface, Phi > 0 in "
                        "free space. The contact is the plane's at first order: the penetration "
                        "d = -Phi / |grad Phi| and the normal n = grad Phi / |grad Phi|, both at "
                        "the tip (exact for a distance such as sqrt(x**2 + y**2 + z**2) - R); the "
                        "force is n max(0, k d + b d') while d > 0, and task.force's axis takes "
                        "the normal force k d (N) in the place of its position row. grad Phi must "
                        "not vanish at simulate.q0's tip. Not with held_by or face.",
                        example="sqrt((x - 0.5)**2 + (z - 0.1)**2) - 0.3"),
                    Key("held_by", "identifier", "The plane is a face of what this other arm holds: "
                        "point and normal are in that arm's tip frame, the plane moves with it, "
                        "and the contact's reaction acts on it (001's worker / co-worker).",
                        example="arm2"))),
            Key("stiffness", "number", "k: the spring along the normal.", unit="N/m",
                range=Range(0, MAX_STIFFNESS, lo_open=True), required=True, example=2e4),
            Key("damping", "number", "b: the damper along the normal (acts while in "
                "contact).", unit="N s/m", range=Range(0, MAX_STIFFNESS), default=0.0,
                example=30),
            Key("contact_threshold", "number", "Measured normal force above which the arm "
                "counts as in contact: the force channel then tracks the measured force; "
                "below it, the model's distance to the surface (approach, status NO_CONTACT). "
                "Above the sensor's noise.", unit="N", range=Range(0, MAX_FORCE, lo_open=True),
                default=CONTACT_THRESHOLD, example=0.5),
            Key("force_from", "choice", "Where the controller's measured wrench of this contact "
                "comes from: sensor, a wrist force-torque sensor (sensors[]); joint_torques, no "
                "wrist sensor: each joint's torque due to the contact, tau_s = J' F (the joint "
                "torque sensors' reading less the arm's own dynamics), from which the runtime "
                "estimates the wrench at the tip origin, F = (J J')^-1 J tau_s (001 eq. 17-19; J "
                "the 6 x n tip Jacobian, world axes; for n > 6 the pseudo-inverse's transpose J^+', "
                "for n = 6 J'^-1 tau_s). The step's meas then holds, after the sensors' wrenches, "
                "tau_s of each such arm (environment order, n values, N m or N); a free arm of 6 "
                "or more joints without a sensors[] entry.", choices=("sensor", "joint_torques"),
                default="sensor", example="joint_torques"),
            Key("face", "mapping", "A flat tool face pressed on the plane (a compliant face "
                "contact): a rectangle with sides a, b (size) along the tip frame's x and y, "
                "centred at its origin, its outward normal the tip frame's z (flush with the plane "
                "when z = -n). The plane acts on it as springs spread evenly over the face (k / (a b) "
                "per unit area): the normal force n k d of the face's centre as for a point, and "
                "the tilt's moment about it, k b^2 / 12 and k a^2 / 12 per radian about the face's "
                "x and y for small tilts, which task.force's mx, my, mz can take. The damper acts "
                "along the normal only; the model holds while the whole face is in the surface.",
                nullable=True, example={"size": [0.05, 0.04]}, children=(
                    Key("size", "numbers", "The face's sides a, b along the tip frame's x and y.",
                        unit="m", sizes=(2,), range=Range(0, 1.0, lo_open=True), required=True,
                        example=[0.05, 0.04]),))))),
    Key("sensors", "list", "Wrist force-torque sensors, one per arm at most. The step's meas "
        "holds, per sensor in file order, [fx, fy, fz, mx, my, mz]: the wrench the environment "
        "exerts on the arm, at the sensor frame's origin, world axes (N, N m).",
        count=(0, MAX_ARMS), default=[], example=[{"arm": "arm", "frame": "tip"}],
        items=Key("[]", "mapping", "One sensor.", children=(
            Key("arm", "identifier", "The arm it is mounted on.", required=True, example="arm"),
            Key("frame", "string", "Where it measures: 'tip' (the arm's tip frame), or a URDF "
                "frame fixed to the arm's last link (tool0).", default="tip", example="tip"),
            Key("max_force", "number", "The plausible range of each force reading, |fx|, |fy|, "
                "|fz| <= max_force: a reading beyond it (a spike, a broken cable) sets status "
                "IMPLAUSIBLE_INPUT, and the tick reads the contact model's wrench instead, as for a "
                "non-finite one; it enters no integral. Default: 10 (m g + k 0.01 m), m the total "
                "mass of the arms (links and payloads) and of any object, g = max(|gravity|, 9.81 "
                "m/s^2), k the stiffest environment[] contact of this arm (0 without one): ten times "
                "the weight of everything plus the force of a 1 cm penetration.", unit="N",
                range=Range(0, MAX_FORCE, lo_open=True), default_text="10 (m g + k 0.01 m)",
                example=2000.0),
            Key("max_moment", "number", "The plausible range of each moment reading, |mx|, |my|, "
                "|mz| <= max_moment (as max_force). Default: max_force x 1 m (a lever arm beyond "
                "any tool's).", unit="N m", range=Range(0, MAX_FORCE, lo_open=True),
                default_text="max_force x 1 m", example=500.0)))),
    Key("controller", "mapping", "The controller's design.", nullable=True, children=(
        Key("formulation", "choice", "task_space: every arm's tip on its own; closed_chain: "
            "the arms hold one object (needs object); leader_follower: two arms or more, the leader "
            "tracks the references, each follower the leader's measured output or plan plus its "
            "offset (001, eq. 24-31, Fig. 3). Not given: task_space, except for free arms with elastic joints "
            "(joint_stiffness), which get flexible_passivity (004's law: the exact linearization "
            "diverges at 1 % model error) unless the block sets a key that law does not take (poles, lq, "
            "period, null_damping, hold_compensation, sampled).", choices=FORMULATIONS,
            default="task_space", example="task_space"),
        Key("input", "choice", "What drives the joints: torque (joint torques, or the flexible "
            "joints' link-side motor torques) or voltage (armature voltages of the arms' motors, "
            "which then need the electrical keys; task_space only).",
            choices=("torque", "voltage"), default="torque", example="voltage"),
        Key("poles", "mapping", "Pole placement per decoupled channel of relative degree r: "
            "{zeta, omega_n}, the polynomial (s^2 + 2 zeta omega_n s + omega_n^2) (s + "
            "omega_n)^(r - 2) (r = 2: k1 = omega_n^2, k2 = 2 zeta omega_n), or an explicit list "
            "of r poles (rad/s), the same for every channel.", nullable=True,
            count=(1, MAX_POLES), applies_to=_laws.takes("poles"),
            items=Key("[]", "numbers", "One pole: a real number < 0, or [re, im] with re < 0 "
                      "(a complex pole, listed together with its conjugate [re, -im]).",
                      unit="rad/s", sizes=(2,), scalar=True, range=Range(hi=OMEGA_N[1])),
            children=(
                Key("zeta", "number", "Damping ratio.", range=Range(0, MAX_ZETA, lo_open=True),
                    default=1.0, example=0.9),
                Key("omega_n", "number", "Natural frequency.", unit="rad/s",
                    range=Range(*OMEGA_N), default=10.0, example=20))),
        _lq_defaults(Key("lq", "mapping", "The LQ error-correcting loop (q / r <= 1e12); null switches "
                         "it off.", nullable=True, applies_to=_laws.takes("lq"),
                         children=_lq_keys("[e, e']", "Finite horizon of the Riccati table", 2.0, integral=True))),
        Key("load_weights", "numbers", "Weights of the load distribution among the joints "
            "(minimum weighted effort), within a factor 1e12 of each other.", sizes=("nq",),
            range=_WEIGHT, default=1.0, scalar=True, applies_to=HOLDING, example=2.0),
        Key("internal_wrench", "mapping", "The internal wrench each arm applies to the object "
            "(f, m at its grasp, object frame; the wrenches must sum to zero), or free (the "
            "minimum weighted-energy distribution).", also=("free",), nullable=True,
            default_text=f"zeros ({', '.join(CONSTRAINED)}: free)", applies_to=HOLDING,
            example="free",
            values=Key("<arm>", "numbers", "The arm's wrench [fx, fy, fz, mx, my, mz].",
                       unit="N, N m", sizes=(6,), range=Range(hi=MAX_FORCE),
                       message_unit="N or N m", default=[0, 0, 0, 0, 0, 0], example=[0] * 6)),
        Key("singular_threshold", "number", "Conditioning (estimate of sigma_min / sigma_max "
            "of the decoupling matrix) below which a tick is damped (status SINGULAR).",
            range=Range(0, 1, lo_open=True, hi_open=True),
            default_text=f"{_num(SINGULAR_THRESHOLD['double'])} (double), "
                         f"{_num(SINGULAR_THRESHOLD['float'])} (float)", example=1e-4),
        Key("torque_limits", "numbers", "Saturate the torques (status SATURATED): a limit per "
            "joint, or true for the arms' data (DH tau_max, URDF effort limits).",
            unit="N m or N", sizes=("nq",), range=Range(0, MAX_FORCE, lo_open=True),
            also=("true", "false"), nullable=True, default=False, example=[100] * 3),
        Key("hold_compensation", "bool", "Extrapolate every tick's input by half a tick, u + (u - "
            "u_last) / 2, against the half-period lag of the zero-order hold (second order in "
            "the period instead of first; for the voltage and flexible-joint laws at a sampled "
            "rate). Assumes uniform ticks; off for a controller evaluated continuously.",
            default=False, applies_to=_laws.takes("hold_compensation"), example=True),
        Key("period", "number", "The tick period the integrals (controller.lq.integral, "
            "force_integral; the sliding laws' force integral and adaptation; flexible_passivity's "
            "internal force integral, with a held object) accumulate over, and controller.sampled's "
            "law is discretized over (one call of the step per period).",
            unit="s", range=Range(0, 1.0, lo_open=True),
            default=0.001, applies_to=_laws.takes("period"), example=0.002),
        Key("null_damping", "number", "A redundant arm's null-space damping: H = "
            "-null_damping qd; in a redundant closed chain (arms with more joints than object "
            "coordinates) each such arm's self-motion is damped alike.", unit="1/s",
            range=Range(0, 1e6), default=NULL_DAMPING, applies_to=_laws.takes("null_damping"), example=5.0),
        # the keys a law declares beside its spec (Law.keys), each applying to its formulation
        *_laws.law_keys(),
    )),
    Key("codegen", "mapping", "Code generation.", nullable=True, children=(
        Key("real", "choice", "The C real type of the controller.", choices=("double", "float"),
            default="double", example="float"),
        Key("optimize", "choice", "What the generated C and its firmware build favour: speed (the "
            "unrolled LU, -O2) or size (the LU, its solve and the conditioning estimate as loops in "
            "the same operation order, -Os, and mac compile --target's flash measured after a "
            "--gc-sections link that keeps every function of <name>.h); the same torques to "
            "round-off, every status check kept.", choices=("speed", "size"), default="speed",
            example="size"),
        Key("planner", "number", "Also emit the reference generator <name>_plan.c / .h: the "
            "rest-to-rest and via-point planner of simulate.plan (001, eq. 35-38: the shortest "
            "rotation, via points, the duration from limits) in the firmware, for at most this "
            "many via points (<NAME>_PLAN_MAX_VIA, a whole number; 0: rest-to-rest moves only; "
            "docs/c-api.md). Null: no planner.", range=Range(0, MAX_VIA), nullable=True,
            default=None, example=8),
        Key("runtime_parameters", "list", "Parameters the generated code takes at run time "
            "instead of as constants, each a key path as mac explain prints it with the arm's "
            "name: arms.<arm>.payload (the arm's payload, 10 entries: mass, com[0..2], "
            "inertia[0..5] = xx, xy, xz, yy, yz, zz about the centre of mass, tip-frame axes; "
            "the file's payload, or none, is the default), object.mass and object.inertia (a held "
            "object's mass, and its inertia about the centre of mass in the same order, object-frame "
            "axes; after the payloads) and controller.poles (zeta, omega_n, last; the form {zeta, "
            "omega_n}, with controller.lq null or steady: horizon null, no integral). "
            "<name>_set_params sets them, checked (docs/c-api.md); the model, the pole gains and "
            "the steady LQ gain follow them. The task_space and closed_chain laws.", count=(0, MAX_RUNTIME_PARAMETERS), default=[],
            example=["arms.arm.payload"],
            items=Key("[]", "string", "A key path, as mac explain prints it with the arm's name.")),)),
    Key("simulate", "mapping", "The closed-loop run of mac simulate (without it: a "
        "conditioned default start and move).", nullable=True, children=(
            Key("q0", "numbers", "Initial joint positions (closed chain: the closure IK's "
                "guess).", unit="rad or m", sizes=("nq",), range=_LENGTH, message_unit="",
                default_text="zeros", example=[0.1, 0.2, 0.3]),
            Key("qd0", "numbers", "Initial joint rates (zeros for a closed chain).",
                unit="rad/s or m/s", sizes=("nq",), range=_LENGTH, message_unit="",
                default_text="zeros", example=[0, 0, 0]),
            Key("object_pose", "numbers", "Closed chain: the object's initial pose (the "
                "output coordinates); required there.", unit="m, rad", sizes=("ny",),
                range=_LENGTH, message_unit="", example=[0, 1.5, 0]),
            Key("duration", "number", "Simulated time (at most 1e7 steps of dt); with plan.limits, at "
                "least the planned move's end (mac simulate, report and campaign refuse a shorter run).", unit="s",
                range=Range(0, 1e4, lo_open=True), default=2.0, example=1.0),
            Key("dt", "number", "RK4 integration step.", unit="s", range=Range(1e-6, 1.0),
                default=1e-3, example=5e-4),
            Key("rate", "number", "Control rate, 1/(k dt) for a whole k >= 1 (zero-order "
                "hold); null: the controller at every integration stage.", unit="Hz",
                range=Range(0, None, lo_open=True), default=1000.0, nullable=True,
                example=500),
            Key("offset", "numbers", "Initial error: the reference starts at y(q0) + offset.",
                unit="m, rad", sizes=("ny",), range=_LENGTH, message_unit="",
                default_text="zeros", example=[0.01, 0, 0]),
            Key("move", "numbers", "The reference's quintic straight-line move over "
                "move_time (with plan: the goal, after its via points).", unit="m, rad", sizes=("ny",), range=_LENGTH, message_unit="",
                default_text="zeros", example=[0.05, 0, 0.1]),
            Key("move_time", "numbers", "[t0, tf] of the move, 0 <= t0 < tf (not with "
                "plan.limits, which set the duration).", unit="s",
                sizes=(2,), range=_LENGTH, message_unit="", default=[0.0, 1.0],
                example=[0, 0.5]),
            Key("plan", "mapping", "How the move is planned (001, eq. 35-38): the orientation's "
                "path, via points, and the move's duration from velocity, acceleration and jerk "
                "limits. Absent: every output (each ZYX angle too) moves along the rest-to-rest "
                "polynomial over move_time.", nullable=True, children=(
                    Key("orientation", "choice", "euler: each ZYX angle (a planar yaw) moves as a "
                        "coordinate of its own; shortest: every frame turns from its start to its "
                        "goal orientation about one fixed axis, the angle following the position's "
                        "time-scaling (001, eq. 38), through the via points' orientations (each "
                        "within a half turn of the start); a planar yaw by the wrapped difference.",
                        choices=("euler", "shortest"), default="euler", example="shortest"),
                    Key("via", "list", "Via points the move passes through with continuous "
                        "velocity and acceleration, each an output displacement from the start "
                        "like move; passed at equal fractions of the move, or at via_fractions (the "
                        "interpolating spline of the time-scaling's degree, at rest at both ends).",
                        count=(0, MAX_VIA), default=[], example=[[0.02, 0.01, 0.05]],
                        items=Key("[]", "numbers", "A via point: displacement from the start "
                                  "(output coordinates).", unit="m, rad", sizes=("ny",),
                                  range=_LENGTH, message_unit="")),
                    Key("via_fractions", "numbers", "Where each via point is passed: fractions "
                        "of the move's duration, increasing, in (0, 1), one per via point.",
                        range=Range(0, 1, lo_open=True, hi_open=True), sizes=("via",),
                        default_text="equal fractions, i / (m + 1) for m via points",
                        when=("via", None), example=[0.4]),
                    Key("limits", "mapping", "Per-output limits the move's duration is chosen "
                        "from: the smallest duration T whose peaks of |y_d'|, |y_d''| and "
                        "|y_d'''| are within them (the move then ends at start + T).",
                        nullable=True, children=tuple(
                            Key(n, "numbers", f"Largest |{d}| of every output.", unit=u,
                                sizes=("ny",), range=Range(0, MAX_RATE_LIMIT, lo_open=True),
                                default_text="none", example=ex)
                            for n, d, u, ex in (
                                ("velocity", "y_d'", "m/s, rad/s", [0.5, 0.5, 1.0]),
                                ("acceleration", "y_d''", "m/s^2, rad/s^2", [2.0, 2.0, 4.0]),
                                ("jerk", "y_d'''", "m/s^3, rad/s^3", [20.0, 20.0, 40.0])))),
                    Key("start", "number", "With limits: the start of the move (its end follows "
                        "from the limits; move_time is then not given).", unit="s",
                        range=Range(0, 1e4), default=0.0, when=("limits", None), example=0.2))),
            Key("reference", "string", "A CSV file of the reference instead of offset, move and "
                "plan: a path relative to the system file; rows t, y_1..y_ny (the reference's "
                "outputs in output order) and optionally their rates, then accelerations "
                "(1 + ny, 1 + 2 ny or 1 + 3 ny columns); times strictly increasing, at least 4 "
                "rows; '#' lines and a first header row are skipped. Without rates mac "
                "differentiates an interpolating spline; outside the file's times the reference "
                "holds the first or last row at rest.", example="planar3_reference.csv"),
            Key("perturbation", "number", "Plant parameter error: masses and inertias x "
                "(1 + perturbation).", range=Range(*PERTURBATION, lo_open=True), default=0.0,
                example=0.1),
            Key("window", "numbers", "[t0, t1] within [0, duration], t0 < t1: the interval "
                "the largest errors of the report and of --table are taken over (001's errors "
                "along the trajectory, after the arm has converged from an initial offset); "
                "the final error is the run's last sample.", unit="s", sizes=(2,),
                range=_LENGTH, message_unit="", default_text="the whole run",
                example=[0.5, 1.5]),
            Key("torque_scale", "number", "The plant's actuators deliver torque_scale times "
                "the commanded joint torque (an actuator gain the controller does not model, "
                "001's available torque lower than the nominal); torque-driven free arms only.",
                range=Range(0, TORQUE_SCALE, lo_open=True), default=1.0, example=0.9),
            Key("plant", "mapping", "What the simulated plant has that the controller's model "
                "does not (the model's values where absent).", nullable=True, children=(
                    Key("object", "mapping", "The held object's true inertial parameters (002's "
                        "m0 = 40 kg against the controller's 20 kg).", nullable=True, children=(
                            Key("mass", "number", "Mass.", unit="kg",
                                range=Range(0, MAX_MASS, lo_open=True), default_text="object.mass",
                                example=40.0),
                            _inertia("inertia", "Inertia about the centre of mass, object-frame axes:",
                                     [0.1, 0.1, 4.0], default_text="object.inertia"))),
                    Key("joint_stiffness", "number", "The elastic joints' stiffness error: every "
                        "joint's spring is K (1 + joint_stiffness) in the plant, K in the controller "
                        "(arms with joint_stiffness only).", range=Range(*PERTURBATION, lo_open=True),
                        default=0.0, example=-0.2))),
            Key("measurement", "mapping", "What the controller reads instead of the plant's "
                "exact state, as a drive measures it: white noise, encoder quantization and a "
                "delay of whole ticks (a sampled controller: simulate.rate; every option off "
                "by default). The results record the plant's true state.", nullable=True,
                children=(
                    Key("noise", "mapping", "Standard deviations of the white noise added to "
                        "each reading, per tick.", nullable=True, children=tuple(
                            Key(n, "number", f"On every {what} reading.", unit=u, range=Range(0, hi),
                                default=0.0, example=ex)
                            for n, what, u, hi, ex in (
                                ("q", "joint position", "rad or m", 1.0, 1e-5),
                                ("qd", "joint rate", "rad/s or m/s", 10.0, 1e-3),
                                ("i", "armature current (controller.input voltage)", "A", 100.0, 0.01),
                                ("theta", "motor position, link side (flexible joints)", "rad", 1.0, 1e-5),
                                ("theta_d", "motor rate, link side (flexible joints)", "rad/s", 10.0, 1e-3),
                                ("wrench", "sensed force: each force/torque sensor's force components "
                                 "(sensors) and the normal force f_n (an object on a surface); delayed "
                                 "with the state", "N", 1e4, 0.1),
                                ("moment", "sensed moment: each force/torque sensor's moment components "
                                 "(sensors); delayed with the state", "N m", 1e3, 0.005),
                                ("joint_torque", "joint torque due to the contact, tau_s "
                                 "(environment[].force_from joint_torques); delayed with the state",
                                 "N m or N", 1e3, 0.01)))),
                    Key("encoder", "number", "Encoder counts per revolution, link side: every "
                        "revolute joint's position (and its motor's, flexible joints) is read as "
                        "the nearest multiple of 2 pi / encoder; 0: not quantized. Prismatic "
                        "joints are not quantized.", range=Range(0, MAX_ENCODER), default=0,
                        example=524288),
                    Key("delay", "number", "Whole ticks between a reading and the tick that "
                        "uses it (0: the tick reads the state at its own instant).",
                        range=Range(0, MAX_DELAY), default=0, example=1),
                    Key("seed", "number", "Seed of the noise (the same seed, the same run).",
                        range=Range(0, 2 ** 32 - 1), default=0, example=7))),
            Key("table", "list", "The parameter errors of mac simulate --table, each in "
                f"{Range(*PERTURBATION, lo_open=True).text()}; with leader_follower a column is "
                "[leader, follower] (a number p: [p, p]).", count=(0, MAX_TABLE),
                default=_TABLE,
                default_text=f"{_yaml(_TABLE)}; {', '.join(_laws.formulations(pairs=True))}: "
                             f"{_yaml(TABLE2_COLUMNS)} (Table 2 of 001)",
                example=[0, 0.1],
                items=Key("[]", "numbers", "A relative parameter error, or [leader, follower].",
                          sizes=(2,), scalar=True, range=Range(*PERTURBATION, lo_open=True))),
    )),
))


# ----------------------------------------------------------------------------- look-up

def _walk(k: Key, path: str, seen: dict[int, str]) -> Iterator[tuple[str, Key, str | None]]:
    """(path, key, same_as) for `k` and everything below it, depth first; a key object met
    a second time (the DH rows under dh.links[]) is given with the path it was first met at
    and not descended into again."""
    if id(k) in seen and k.children:
        yield path, k, seen[id(k)]
        return
    seen[id(k)] = path
    yield path, k, None
    if k.items is not None:
        yield from _walk(k.items, f"{path}[]", seen)
    if k.values is not None:
        yield from _walk(k.values, f"{path}.{k.values.name}", seen)
    for c in k.children:
        yield from _walk(c, f"{path}.{c.name}" if path else c.name, seen)


def keys() -> list[tuple[str, Key, str | None]]:
    """Every key of the file: (path, key, same_as) in document order, the root excluded;
    `same_as` is the path of the entry that documents a repeated sub-tree."""
    return [t for t in _walk(ROOT, "", {}) if t[0]]


_INDEX: dict[str, Key] | None = None


def _index() -> dict[str, Key]:
    """Path -> key, repeated sub-trees under every path they occur at."""
    global _INDEX
    if _INDEX is None:
        out: dict[str, Key] = {"": ROOT}

        def add(k: Key, path: str) -> None:
            out[path] = k
            if k.items is not None:
                add(k.items, f"{path}[]")
            if k.values is not None:
                add(k.values, f"{path}.{k.values.name}")
            for c in k.children:
                add(c, f"{path}.{c.name}" if path else c.name)
        for c in ROOT.children:
            add(c, c.name)
        _INDEX = out
    return _INDEX


def key(path: str) -> Key:
    """The key at a schema path such as ``controller.lq.horizon`` or ``arms[].dh[].m``.

    Raises
    ------
    KeyError
        For a path the schema does not have (a programming error in the validator).
    """
    return _index()[path]


class UnknownKey(LookupError):
    """A path that is not in the schema; `near` holds the closest ones."""

    def __init__(self, path: str, near: list[str]) -> None:
        super().__init__(path)
        self.path, self.near = path, near


def normalize_path(path: str) -> str:
    """A user's key path as a schema path: indices dropped (``arms[0].dh[2].m`` ->
    ``arms[].dh[].m``), ``[]`` added where a list was skipped (``arms.name``), an arm's name
    under ``object.grasps`` / ``controller.internal_wrench`` read as ``<arm>``.

    Raises
    ------
    UnknownKey
    """
    parts = re.sub(r"\[\s*\d*\s*\]", "[]", path.strip()).replace("[]", ".[]").split(".")
    k, out = ROOT, ""
    for part in filter(None, parts):
        if part == "[]" and k.items is not None:
            k, out = k.items, out + "[]"
            continue
        names = {c.name: c for c in k.children}
        if part not in names and k.items is not None and part not in ("[]",):
            names_items = {c.name: c for c in k.items.children}
            if part in names_items:  # 'arms.name': the list's items were meant
                k, out = k.items, out + "[]"
                names = names_items
        if part in names:
            k, out = names[part], f"{out}.{part}" if out else part
        elif k.values is not None and part != "[]":
            k, out = k.values, f"{out}.{k.values.name}"
        else:
            near = difflib.get_close_matches(re.sub(r"\[\s*\d*\s*\]", "[]", path.strip()),
                                             [p for p, _, _ in keys()], n=3, cutoff=0.5)
            raise UnknownKey(path, near)
    return out


# ----------------------------------------------------------------------------- documents

_PREAMBLE = ("Every number may be a constant expression of at most "
             f"{MAX_EXPRESSION} characters (+ - * / **, sin cos tan asin acos atan atan2 sqrt "
             "exp log abs sinh cosh tanh, pi, e, deg = pi/180; e.g. pi/2, -160*deg). Units are "
             "SI; nq = the joints of all arms, ny = the outputs (6 per arm with zyx, 3 with none "
             "or planar; the object's in a closed chain).")


def explain(path: str) -> str:
    """The documentation of one key, several lines (``mac explain PATH``).

    Raises
    ------
    UnknownKey
    """
    p = normalize_path(path)
    k = key(p)
    shown = p
    for q, kk, same in keys():  # the path the document lists it under
        if kk is k and same is None:
            shown = q
            break
    lines = [shown if shown == p else f"{p} (documented as {shown})"]
    rows = [("type", k.type_text(long=True)), ("unit", k.unit or "-"),
            ("default", k.default_words() or ("- (required)" if k.required else "-"))]
    if k.condition():
        rows.append(("applies", k.condition()))
    if k.children:
        rows.append(("keys", ", ".join(k.names)))
    if k.items is not None and k.items.children:
        rows.append(("items", f"{shown}[] (keys {', '.join(k.items.names)})"))
    lines += [f"  {a + ':':<9}{b}" for a, b in rows]
    lines += textwrap.wrap(k.meaning, 96, initial_indent="  ", subsequent_indent="  ")
    return "\n".join(lines)


def _rows() -> list[tuple[str, str, str, str, bool, str]]:
    """(path, type, unit, default, default is a YAML value, meaning) of every key, in
    document order."""
    out = []
    for p, k, same in keys():
        if same is not None:
            out.append((p, "mapping", "", "", False, f"A row as {same} (the same keys)."))
            continue
        cond = k.condition()
        meaning = k.meaning + (f" {cond[0].upper()}{cond[1:]}." if cond else "")
        value = not k.default_text and k.default is not NO_DEFAULT
        out.append((p, k.type_text(), k.unit, k.default_words(), value, meaning))
    return out


def text(width: int = 100) -> str:
    """The whole schema as an aligned table, the meaning below each key (``mac schema``)."""
    rows = _rows()
    w0 = max(len(r[0]) for r in rows)
    w1 = min(48, max(len(r[1]) for r in rows))
    w2 = max(len(r[2]) for r in rows)
    head = f"{'KEY':<{w0}}  {'TYPE':<{w1}}  {'UNIT':<{w2}}  DEFAULT"
    lines = textwrap.wrap(_PREAMBLE, width) + ["", head]
    for path, typ, unit, default, _value, meaning in rows:
        lines.append(f"{path:<{w0}}  {typ:<{w1}}  {unit or '-':<{w2}}  {default or '-'}".rstrip())
        lines += textwrap.wrap(meaning, width - 4, initial_indent="    ", subsequent_indent="    ")
    return "\n".join(lines)


MARKDOWN_BEGIN = "<!-- schema:begin (generated by `mac schema --markdown`; tests/test_schema.py checks it is current) -->"
MARKDOWN_END = "<!-- schema:end -->"


def markdown() -> str:
    """The schema as a Markdown table (the generated section of docs/system-file.md,
    between :data:`MARKDOWN_BEGIN` and :data:`MARKDOWN_END`)."""
    # '|' would end the cell, '<name>' would be read as an HTML tag, '*' as emphasis
    cell = lambda s: s.replace("|", "\\|").replace("<", "&lt;").replace("*", "\\*")
    lines = [cell(_PREAMBLE), "",
             "| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
    for path, typ, unit, default, value, meaning in _rows():
        default = f"`{default}`" if value else cell(default)
        lines.append(f"| `{path}` | {cell(typ)} | {cell(unit)} | {default} | {cell(meaning)} |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- JSON Schema

_EXPR = {"type": "string", "maxLength": MAX_EXPRESSION, "pattern": r"^[-+*/(). ,0-9A-Za-z_]+$",
         "description": "a constant expression: pi/2, -160*deg"}


def _number_json(r: Range | None) -> dict:
    return {"anyOf": [{"type": "number", **(r.json() if r else {})}, _EXPR]}


def _key_json(k: Key) -> dict:
    """The JSON Schema of one key's value."""
    desc = k.meaning + (f" Unit: {k.unit}." if k.unit else "") + \
        (f" Default: {k.default_words()}." if k.default_words() else "")
    kind = k.kind
    if kind == "number":
        s = _number_json(k.range)
    elif kind in ("numbers", "inertia"):
        item = _number_json(k.range)
        forms = [{"type": "array", "items": item, **({"minItems": n, "maxItems": n}
                                                     if isinstance(n, int) else {"minItems": 1})}
                 for n in k.sizes]
        if k.scalar:
            forms.append(item)
        s = forms[0] if len(forms) == 1 else {"anyOf": forms}
    elif kind == "choice":
        s = {"enum": list(k.choices)}
    elif kind == "bool":
        s = {"type": "boolean"}
    elif kind == "identifier":
        s = {"type": "string", "maxLength": MAX_NAME_LENGTH,
             "pattern": r"^[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*$",
             "not": {"pattern": r"^[Mm][Aa][Cc](_|$)"}}
    elif kind == "string":
        s = {"type": "string"}
    elif kind == "any":
        s = {}
    elif kind == "list":
        s = {"type": "array", "items": _key_json(k.items) if k.items else {}}
        if k.count:
            s.update(minItems=k.count[0], maxItems=k.count[1])
    elif kind == "dh":
        rows = {"type": "array", "items": _key_json(k.items), "minItems": k.count[0],
                "maxItems": k.count[1]}
        s = {"anyOf": [{"enum": list(k.choices)}, rows, _mapping_json(k)]}
    elif kind == "motors":
        one = _key_json(k.items)
        s = {"anyOf": [{"enum": list(k.choices)}, {"type": "array", "items": one,
                                                    "minItems": k.count[0], "maxItems": k.count[1]},
                       one]}
    elif k.items is not None:  # a mapping, or a list of items (controller.poles)
        s = {"anyOf": [_mapping_json(k), {"type": "array", "items": _key_json(k.items),
                                          "minItems": k.count[0], "maxItems": k.count[1]}]}
    else:
        s = _mapping_json(k)
    extra = [t for t, on in (("string", "free" in k.also), ("boolean", "true" in k.also),
                             ("null", k.nullable)) if on]
    if extra and isinstance(s.get("type"), str):
        # one type list rather than anyOf: an editor then reports the mapping's own errors
        s["type"] = [s["type"], *extra]
        if "free" in k.also:
            s["if"], s["then"] = {"type": "string"}, {"const": "free"}
    elif extra:
        s = {"anyOf": [*(s["anyOf"] if "anyOf" in s and kind not in ("dh", "motors") else [s]),
                       *({"type": t} if t != "string" else {"const": "free"} for t in extra)]}
    return {"description": desc, **s}


def _mapping_json(k: Key) -> dict:
    s: dict[str, Any] = {"type": "object"}
    if k.children:
        s["properties"] = {c.name: _key_json(c) for c in k.children}
        s["additionalProperties"] = False
        if k.required_names:
            s["required"] = list(k.required_names)
    elif k.values is not None:
        s["additionalProperties"] = _key_json(k.values)
    conds = []
    needs = {c.name: [c.when[0]] for c in k.children if c.when and c.when[1] is None and isinstance(c.when[0], str)}
    if needs:
        s["dependentRequired"] = needs
    for c in k.children:  # a key that needs one of several siblings
        if c.when and c.when[1] is None and isinstance(c.when[0], tuple):
            conds.append({"if": {"required": [c.name]},
                          "then": {"anyOf": [{"required": [sib]} for sib in c.when[0]]}})
    for c in k.children:
        if c.when and c.when[1] is not None:
            sib, val = c.when
            default = k.child(sib).default
            cond: dict[str, Any] = {"properties": {sib: {"const": val}}}
            if val != default:
                cond["required"] = [sib]
            conds.append({"if": cond, "else": {"not": {"required": [c.name]}}})
    if k is _ARM:  # exactly one source of the chain
        conds.append({"oneOf": [{"required": ["dh"]}, {"required": ["urdf"]}, {"required": ["mjcf"]}]})
    if conds:
        s["allOf"] = conds
    return s


def json_schema() -> dict:
    """A JSON Schema (draft 2020-12) of the system file.

    It checks the structure, types, ranges and choices of every key, and which options
    belong to which controller.formulation; what needs the arms' data (list lengths nq and
    ny, inertia definiteness, URDF frames, rates that divide dt) is left to ``mac``.
    """
    s = _key_json(ROOT)
    s.pop("anyOf", None)
    top = {"$schema": "https://json-schema.org/draft/2020-12/schema",
           "title": "mac system file", **s}
    # options of the other formulations are refused; a law that holds an object needs one (with
    # a surface for the laws of an object on a surface), the others have none; two arms whose
    # outputs are compared name their leader
    def uses(form: str) -> dict:
        return {"required": ["controller"], "properties": {"controller": {
            "type": "object", "required": ["formulation"],
            "properties": {"formulation": {"const": form}}}}}

    only = lambda form: {c.name: False for c in ROOT.child("controller").children
                         if c.applies_to and form not in c.formulations}

    def then(form: str) -> dict:
        law = _laws.formulation(form)
        holds = {each.holds_object for each in _laws.laws_of(form)}  # {True}, {False} or both
        controller: dict = {"properties": only(form)}
        out: dict = {"properties": {"controller": controller}}
        if holds == {True}:
            out["required"] = ["object"]
        if True in holds:
            out["properties"]["object"] = ({"type": "object", "required": ["constraint"]} if law.on_surface
                                           else {"type": ["object", "null"] if False in holds else "object",
                                                 "properties": {"constraint": False}})
        else:
            out["properties"]["object"] = {"type": "null"}
        if law.pairs:
            out["required"] = ["controller"]
            controller["required"] = ["leader"]
        return out

    default, *others = FORMULATIONS  # the first is controller.formulation's default
    chain = then(default)
    for form in reversed(others):
        chain = {"if": uses(form), "then": then(form), "else": chain}
    top["allOf"] = [chain]
    return top


def json_text() -> str:
    """:func:`json_schema` as the committed file writes it (sorted keys, 2-space indent)."""
    return json.dumps(json_schema(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"


#: the page that holds the generated table, relative to the repository
MARKDOWN_PAGE = Path("docs") / "system-file.md"


def write_files(root: Path) -> list[Path]:
    """Regenerate ``schema/mac-system.schema.json`` and the table of ``docs/system-file.md``
    (:data:`MARKDOWN_PAGE`, between the markers) under `root`."""
    out = root / "schema" / "mac-system.schema.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json_text())
    page = root / MARKDOWN_PAGE
    t = page.read_text()
    a, b = t.index(MARKDOWN_BEGIN) + len(MARKDOWN_BEGIN), t.index(MARKDOWN_END)
    page.write_text(t[:a] + "\n" + markdown() + "\n" + t[b:])
    return [out, page]


if __name__ == "__main__":  # python -m mac.schema: regenerate the committed documents
    import sys

    root = Path(__file__).resolve().parent.parent
    if not (root / "pyproject.toml").is_file() or not (root / MARKDOWN_PAGE).is_file():
        # an installed copy: the documents belong to the repository, not to site-packages
        sys.exit(f"mac: error: {root}: expected a checkout of the mac repository (python -m mac.schema "
                 f"rewrites its {MARKDOWN_PAGE.as_posix()} and schema/; install it with "
                 "python -m pip install -e .)")
    for p in write_files(root):
        print(f"wrote {p}")
