"""Stage 1, describe: read a system file (YAML) and its DH tables or URDFs into plain data.

Everything later stages need is here as numbers: for every arm a serial chain of joints in
Pinocchio's form (fixed placement in the parent joint frame, then a revolute or prismatic
motion about a unit axis, then the body's inertia in the joint frame), the arm's base and
tool placements, and the task, controller and code-generation options.  Bad input stops
here with a :class:`DescribeError` naming the file, the key path and what was expected.

Expressions written in the file (``pi/2``, ``-160*deg``) are parsed by a small whitelisted
AST walker into SymPy, never with ``eval``.

One module per concern; this package re-exports their names (``from mac.describe import
System``):

===============  ==========================================================================
``reader``       the bounded YAML loader (file size, nodes, depth, aliases) and ``_Reader``
``text``         numbers, key paths and bounded reprs for messages
``expressions``  :func:`parse_expression`
``names``        :func:`identifier_problem`: names that become C symbols and file names
``data``         the dataclasses (:class:`System`, :class:`Arm`, ...), the digest
``robots``       DH tables, payloads, motors and joint stiffness
``urdf``         :func:`resolve_urdf`, :func:`urdf_chain_model`, URDF arms
``objects``      the held object, hinge grasps, mobility, the constraint surface
``contact``      ``task.force``, ``environment``, ``sensors``
``simulation``   the ``simulate:`` block
``controller``   the ``controller:`` block's design keys
``system``       :func:`load_system`, :func:`system_from_dict`
===============  ==========================================================================

A law's own options (``controller.leader``, ``controller.sliding``, ...) are read by the law
(:meth:`mac.laws.protocol.Law.read_options`), not here.
"""
from __future__ import annotations

from ..errors import DescribeError
# the ranges of the file's numbers live in the schema, beside the keys they bound
from ..schema import (HORIZON, LQ_Q_MAX, LQ_R, LQ_RATIO_MAX, MAX_ANGLE, MAX_ARMS, MAX_FORCE,
                      MAX_GRAVITY, MAX_INERTIA, MAX_JOINTS, MAX_LENGTH, MAX_MASS, MAX_MOTOR,
                      MAX_NAME_LENGTH, MAX_STEPS, MAX_ZETA, OMEGA_N, PERTURBATION, SINGULAR_THRESHOLD)
from .text import _clip, _join, _num, _opt, _show
from .expressions import parse_expression
from .names import C_HEADERS, C_KEYWORDS, C_RESERVED, WINDOWS_DEVICES, identifier_problem
from .data import (Arm, Codegen, Contact, Controller, GraspedObject, Joint, Measurement, Motors, Placement, Sensor,
                   Simulation, SurfaceConstraint, System, Task, _clean, _digest, _rot, homogeneous,
                   plausible_force, plausible_normal_force, plausible_wrench)
from .reader import (MAX_FILE_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES, _Reader, check_inertia, load_yaml,
                     read_text_file)
from .urdf import MAX_URDF_BYTES, _frame_id, resolve_urdf, urdf_chain_model
from .robots import (DATA, MIN_JOINT_STIFFNESS, MIN_MOTOR, NEEDS, builtin_tables, fold_inertia, object_entries,
                     payload_entries, OBJECT_ENTRIES, PAYLOAD_ENTRIES, POLE_ENTRIES)
from .objects import SURFACE_MAX_VALUE, SURFACE_REACH, hinge_wrench_basis, hinged_arm, mobility
from .simulation import PLANT_OBJECT_FACTOR, check_perturbation, check_rate
from .controller import _CONTROLLER_KEYS, _FORMULATION_ONLY
from .system import _ARM_KEYS, _TOP_KEYS, FORMULATIONS, OptionsContext, load_system, system_from_dict

__all__ = [
    "DescribeError", "Placement", "Joint", "Motors", "Arm", "GraspedObject", "Task", "Contact", "Sensor",
    "Controller", "Measurement",
    "Simulation", "Codegen", "System", "load_system", "builtin_tables", "object_entries", "payload_entries", "OBJECT_ENTRIES", "PAYLOAD_ENTRIES", "POLE_ENTRIES", "parse_expression", "resolve_urdf",
    "urdf_chain_model",
]
