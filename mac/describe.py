"""Stage 1, describe: read a system file (YAML) and its DH tables or URDFs into plain data.

Everything later stages need is here as numbers: for every arm a serial chain of joints in
Pinocchio's form (fixed placement in the parent joint frame, then a revolute or prismatic
motion about a unit axis, then the body's inertia in the joint frame), the arm's base and
tool placements, and the task, controller and code-generation options.  Bad input stops
here with a :class:`DescribeError` naming the file, the key path and what was expected.

Expressions written in the file (``pi/2``, ``-160*deg``) are parsed by a small whitelisted
AST walker into SymPy, never with ``eval``.
"""
from __future__ import annotations

import ast
import contextlib
import difflib
import hashlib
import json
import keyword
import math
import os
import stat
import sys
import sysconfig
import tempfile
import types
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np
import sympy as sp
import yaml

from . import schema as _schema
from .errors import DescribeError
from . import laws as _laws
from .laws import LawOptions, TaskSpaceOptions
from .laws import actuation as _actuation
from .laws import formulation as _formulation
# the ranges of the file's numbers live in the schema, beside the keys they bound
from .schema import (HORIZON, LQ_Q_MAX, LQ_R, LQ_RATIO_MAX, MAX_ANGLE, MAX_ARMS, MAX_FORCE,
                     MAX_GRAVITY, MAX_INERTIA, MAX_JOINTS, MAX_LENGTH, MAX_MASS, MAX_MOTOR,
                     MAX_NAME_LENGTH, MAX_STEPS, MAX_ZETA, OMEGA_N, PERTURBATION, SINGULAR_THRESHOLD)

__all__ = [
    "DescribeError", "Placement", "Joint", "Motors", "Arm", "GraspedObject", "Task", "Contact", "Sensor",
    "Controller",
    "Simulation", "Codegen", "System", "load_system", "builtin_tables", "parse_expression", "resolve_urdf",
    "urdf_chain_model",
]

DATA = Path(__file__).with_name("data")
C_KEYWORDS = frozenset(
    # C89, C99, C11 and C23 keywords (the ones with a leading underscore are refused anyway)
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary _Alignas _Alignof _Atomic "
    "_Generic _Noreturn _Static_assert _Thread_local alignas alignof bool constexpr false "
    "nullptr static_assert thread_local true typeof typeof_unqual".split())
C_RESERVED = frozenset("main".split())
"""Not keywords, but names a controller must not take."""
C_HEADERS = frozenset(
    # C11/C23 standard headers and common POSIX ones: <name>.h beside the user's code would
    # shadow <math.h> and friends once OUTDIR/c is on the include path
    "assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal "
    "stdalign stdarg stdatomic stdbit stdbool stdckdint stddef stdint stdio stdlib stdnoreturn "
    "string tgmath threads time uchar wchar wctype alloca dirent dlfcn fcntl malloc memory "
    "poll pthread sched strings syslog termios unistd utime".split())
WINDOWS_DEVICES = frozenset(["con", "prn", "aux", "nul", *(f"com{i}" for i in range(1, 10)),
                             *(f"lpt{i}" for i in range(1, 10))])
# ----------------------------------------------------------------------------- expressions

_FUNCTIONS = {"sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "asin": sp.asin, "acos": sp.acos,
              "atan": sp.atan, "atan2": sp.atan2, "sqrt": sp.sqrt, "exp": sp.exp, "log": sp.log,
              "abs": sp.Abs, "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh}
_CONSTANTS = {"pi": sp.pi, "e": sp.E, "deg": sp.pi / 180}
_MAX_LOG10 = 400  # constant parts of an expression stay within 1e-400 .. 1e400 in magnitude


def _log10_abs(x: sp.Expr) -> float | None:
    """log10 |x| of a constant, cheaply (from bit lengths and binary exponents where it
    can); None for zero, non-constants and values without a magnitude (nan, zoo)."""
    if not x.is_number:
        return None
    if x.is_Rational:
        p, q = abs(int(x.p)), int(x.q)
        return None if p == 0 else (p.bit_length() - q.bit_length()) * math.log10(2)
    if x.is_Float:
        _sign, man, exp, bc = x._mpf_
        return None if not man or not isinstance(exp, int) else (exp + bc) * math.log10(2)
    v = sp.Abs(x.evalf(15))  # bounded: every part of x was checked when it was built
    return _log10_abs(v) if v.is_Float or v.is_Rational else None


def _bounded(v: sp.Expr, node: ast.AST) -> sp.Expr:
    """Refuse a constant sub-expression beyond 1e400 (or below 1e-400) in magnitude."""
    m = _log10_abs(v) if v.is_number else None
    if m is not None and abs(m) > _MAX_LOG10:
        raise ValueError(f"'{_clip(ast.unparse(node), 40)}' is about 1e{m:.0f} in magnitude "
                         f"(constants in 1e-{_MAX_LOG10} .. 1e{_MAX_LOG10})")
    return v


def _power(a: sp.Expr, b: sp.Expr) -> sp.Expr:
    """a ** b, refusing constant exponents that SymPy would expand for ever (9**9**9) and
    constant powers whose magnitude, estimated from log10 |a| before computing, is beyond
    1e400 (((9**64)**64)**64 has 250 000 digits)."""
    if b.is_number:
        try:
            fb = float(b)
        except TypeError:  # a complex exponent
            raise ValueError(f"exponent {_clip(str(b), 30)} is not real") from None
        if abs(fb) > 64:
            raise ValueError(f"exponent {b} is too large (|exponent| <= 64)")
        m = _log10_abs(a) if a.is_number else None
        if m is not None and abs(fb * m) > _MAX_LOG10:
            raise ValueError(f"a power of about 1e{fb * m:.0f} is out of range "
                             f"(constants in 1e-{_MAX_LOG10} .. 1e{_MAX_LOG10})")
    return a ** b


_GROWING = ("exp", "sinh", "cosh")  # overflow 1e400 beyond |x| ~ 921

_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
           ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b, ast.Pow: _power}


def parse_expression(text: str, symbols: Iterable[str] = ()) -> sp.Expr:
    """Parse an arithmetic expression into SymPy without ``eval``.

    Parameters
    ----------
    text : str
        Expression over numbers, ``+ - * / **``, the functions ``sin cos tan asin acos atan
        atan2 sqrt exp log abs sinh cosh tanh``, the constants ``pi``, ``e`` and ``deg``
        (pi/180), and the names in `symbols`.
    symbols : iterable of str
        Free variables the expression may use (for instance ``x``, ``y``, ``t``).

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ValueError
        On any other syntax or name.
    """
    names = {s: sp.Symbol(s, real=True) for s in symbols}

    def walk(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            return sp.nsimplify(node.value) if isinstance(node.value, int) else sp.Float(node.value)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = walk(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _bounded(_BINOPS[type(node.op)](walk(node.left), walk(node.right)), node)
        if isinstance(node, ast.Name):
            if node.id in names:
                return names[node.id]
            if node.id in _CONSTANTS:
                return _CONSTANTS[node.id]
            raise ValueError(f"unknown name '{node.id}'")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in _FUNCTIONS and not node.keywords:
            args = [walk(a) for a in node.args]
            if node.func.id in _GROWING and len(args) == 1 and args[0].is_number:
                m = _log10_abs(args[0])
                if m is not None and m > 3:  # |x| > 1000
                    raise ValueError(f"'{_clip(ast.unparse(node), 40)}' is out of range "
                                     f"(constants in 1e-{_MAX_LOG10} .. 1e{_MAX_LOG10})")
            try:
                return _bounded(_FUNCTIONS[node.func.id](*args), node)
            except TypeError as exc:  # wrong number of arguments
                raise ValueError(f"'{_clip(ast.unparse(node), 40)}': {exc}") from None
        raise ValueError(f"'{ast.unparse(node)}' is not allowed in an expression")

    if len(text) > _schema.MAX_EXPRESSION:
        raise ValueError(f"an expression of {len(text)} characters is too long "
                         f"({_schema.MAX_EXPRESSION} at most)")
    try:
        return walk(ast.parse(text.strip(), mode="eval"))
    except SyntaxError as exc:
        raise ValueError(f"'{text}' is not an expression ({exc.msg})") from None
    except (RecursionError, MemoryError):
        raise ValueError(f"'{text[:40]}...' is nested too deeply") from None


# ----------------------------------------------------------------------------- plain data

def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    i = "xyz".index(axis)
    R = np.eye(3)
    j, k = (i + 1) % 3, (i + 2) % 3
    R[j, j], R[j, k], R[k, j], R[k, k] = c, -s, s, c
    return R


def _clean(a: np.ndarray) -> np.ndarray:
    """Snap round-off of cos(pi/2) and friends to exact 0 and +-1, so that the symbolic
    model multiplies by true zeros and CasADi drops those terms from the graph."""
    a = np.array(a, dtype=float)
    for v in (0.0, 1.0, -1.0):
        a[np.abs(a - v) < 1e-14] = v
    return a


def homogeneous(R: np.ndarray, p: Sequence[float]) -> np.ndarray:
    """4x4 homogeneous transform from a rotation (3, 3) and a translation (3,) in metres."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return _clean(T)


@dataclass(frozen=True)
class Placement:
    """A rigid placement, URDF style: ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    Attributes
    ----------
    xyz : tuple of 3 float
        Translation, m.
    rpy : tuple of 3 float
        Roll, pitch, yaw, rad.
    """
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def matrix(self) -> np.ndarray:
        """The 4x4 homogeneous transform."""
        r, p, y = self.rpy
        return homogeneous(_rot("z", y) @ _rot("y", p) @ _rot("x", r), self.xyz)


@dataclass(frozen=True)
class Joint:
    """One joint of a serial chain and the body it carries, in Pinocchio's form.

    The joint frame is ``parent_frame @ placement @ motion(q)`` with ``motion`` a rotation
    about (revolute) or a translation along (prismatic) `axis`.

    Attributes
    ----------
    name : str
    kind : {'revolute', 'prismatic'}
    axis : ndarray, shape (3,)
        Unit axis in the joint frame.
    placement : ndarray, shape (4, 4)
        Joint frame at q = 0 in the parent joint frame (the arm's world base for joint 1).
    mass : float
        Body mass, kg.
    com : ndarray, shape (3,)
        Centre of mass in the joint frame, m.
    inertia : ndarray, shape (3, 3)
        Rotational inertia about the centre of mass, joint-frame axes, kg m^2.
    armature : float
        Reflected rotor inertia added to M[i, i] (kg m^2 or kg); 0 unless the arm asks.
    qlim : tuple of 2 float or None
        Position limits (rad or m), data only.
    motor : dict
        Motor data from the table (Jm, G, B, Tc, ...), data only.
    passive : bool
        A hinge grasp's joint (``object.grasps.<arm>.joint``): massless, no actuator, its
        torque 0.
    """
    name: str
    kind: str
    axis: np.ndarray
    placement: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    armature: float = 0.0
    qlim: tuple[float, float] | None = None
    motor: Mapping[str, Any] = field(default_factory=dict)
    passive: bool = field(default=False, metadata={"digest": "omit default"})


_DIGEST_OMITS_DEFAULT = {"digest": "omit default"}
"""Field metadata: :func:`_digest` leaves the field out while it holds its default (fields added
after descriptions were digested, so that an unchanged file keeps its digest)."""


@dataclass(frozen=True)
class Motors:
    """An arm's motors, one value per joint (``arms[].motors``), SI units.

    The voltage-driven model (``controller.input: voltage``, 001 eq. 2):
    ``(M(q) + G^2 Jm) qdd + C qd + g(q) + G^2 B qd = G kt i`` and
    ``L di/dt = u - R i - ke G qd``; the flexible-joint model (004) uses G and Jm only.

    Attributes
    ----------
    gear : ndarray (n,)
        G: motor angle = G * joint angle (may be negative).
    rotor_inertia : ndarray (n,) or None
        Jm, kg m^2 (motor side).
    viscous : ndarray (n,)
        B, N m s/rad (motor side); 0 where not given.
    torque_constant, back_emf, resistance, inductance : ndarray (n,) or None
        kt (N m/A), ke (V s/rad), R (ohm), L (H; 0 drops the electrical state); None where
        the file gives none (only ``input: voltage`` needs them).
    source : str
        ``inline`` or ``builtin:<table>``.
    """
    gear: np.ndarray
    rotor_inertia: np.ndarray | None = None
    viscous: np.ndarray | None = None  # describe always fills it (zeros by default)
    torque_constant: np.ndarray | None = None
    back_emf: np.ndarray | None = None
    resistance: np.ndarray | None = None
    inductance: np.ndarray | None = None
    source: str = "inline"


@dataclass(frozen=True)
class Arm:
    """One arm: a serial chain from its base to its tip frame.

    Attributes
    ----------
    name : str
        C identifier.
    joints : list of Joint
        Root to tip; joint 1's placement already includes `base`.
    tip : ndarray, shape (4, 4)
        Tip frame in the last joint frame (includes `tool`).
    base, tool : ndarray, shape (4, 4)
        As written in the file.
    source : str
        ``dh:<table>`` / ``dh:inline`` / ``urdf:<path>``.
    urdf : Path or None
    urdf_tip, urdf_root : str or None
    motors : Motors or None
        ``arms[].motors`` (voltage input, flexible joints).
    joint_stiffness : ndarray (n,) or None
        ``arms[].joint_stiffness`` K, N m/rad (N/m): the joints are elastic (004).
    payload : (float, ndarray (3,), ndarray (3, 3)) or None
        ``arms[].payload``: mass (kg), centre of mass and inertia about it in the tip frame;
        already folded into the last joint's body (``joints[-1]``).
    """
    name: str
    joints: tuple[Joint, ...]
    tip: np.ndarray
    base: np.ndarray
    tool: np.ndarray
    source: str
    urdf: Path | None = None
    urdf_tip: str | None = None
    urdf_root: str | None = None
    # issue 11's fields: absent (their defaults) they leave a description's digest as it was
    motors: Motors | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)
    joint_stiffness: np.ndarray | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)
    payload: tuple | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)

    @property
    def nq(self) -> int:
        return len(self.joints)


@dataclass(frozen=True)
class GraspedObject:
    """The object held rigidly by all arms (closed chain).

    Attributes
    ----------
    mass : float
        kg.
    com : ndarray, shape (3,)
        Centre of mass in the object frame, m.
    inertia : ndarray, shape (3, 3)
        About the centre of mass, kg m^2.
    grasps : dict of str to ndarray (4, 4)
        Per arm: the arm's tip frame in the object frame.
    hinges : dict of str to ndarray (3,)
        Per arm with a hinge grasp (``object.grasps.<arm>.joint``): the unit axis of the
        passive revolute joint in the tip frame.  The joint is the arm's last joint (its
        :attr:`Joint.passive`), the arm's tip frame beyond it.
    """
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    grasps: Mapping[str, np.ndarray]
    hinges: Mapping[str, np.ndarray] = field(default_factory=dict, metadata=_DIGEST_OMITS_DEFAULT)
    constraint: "SurfaceConstraint | None" = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)


@dataclass(frozen=True)
class SurfaceConstraint:
    """``object.constraint``: a rigid, frictionless surface Phi = 0 the object slides on (002,
    eq. 10-12; 003, eq. 7-12).

    Attributes
    ----------
    surface : str
        Phi, an expression in :attr:`names` (the contact point's world position and the
        object's angles).
    point : ndarray (3,)
        The contact point in the object frame, m.
    coordinates : tuple of str
        The motion coordinates r_p on the surface (ny - 1 expressions in the same names).
    names : tuple of str
        ``x, y, yaw`` (planar) or ``x, y, z, yaw, pitch, roll``.
    """
    surface: str
    point: np.ndarray
    coordinates: tuple[str, ...]
    names: tuple[str, ...]
    max_force: float | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)

    def expressions(self) -> "tuple[sp.Expr, list[sp.Expr], list[sp.Symbol]]":
        """Phi, the coordinates and the symbols, as SymPy expressions."""
        phi = parse_expression(self.surface, self.names)
        coords = [parse_expression(c, self.names) for c in self.coordinates]
        syms = [sp.Symbol(n, real=True) for n in self.names]
        return phi, coords, syms


@dataclass(frozen=True)
class Task:
    """Task output: ``orientation`` is 'zyx' (position + ZYX Euler angles), 'none'
    (position only) or 'planar' (x, y and the rotation about z, for planar arms); ``force``
    the (arm, world axis) pairs whose position component is a contact force instead
    (``task.force``, 001 eq. 18)."""
    orientation: str = _schema.key("task.orientation").default
    force: tuple[tuple[str, str], ...] = field(default=(), metadata=_DIGEST_OMITS_DEFAULT)

    def force_axis(self, arm: str) -> str | None:
        """The world axis of `arm`'s force output (``task.force``), or None."""
        return next((ax for a, ax in self.force if a == arm), None)


@dataclass(frozen=True)
class Contact:
    """One ``environment:`` entry: the plane an arm's tip touches (unilateral, frictionless).

    Attributes
    ----------
    arm : str
    point, normal : ndarray (3,)
        A point of the plane (m) and its unit normal out of the surface, world axes.
    stiffness, damping : float
        k (N/m) and b (N s/m): the force is n max(0, k d + b d') while d = (point - p) . n > 0.
    contact_threshold : float
        N: a measured normal force above it counts as contact.
    held_by : str or None
        The plane is a face of what arm `held_by` holds: point and normal are in that arm's tip
        frame, and the contact's reaction acts on it.
    """
    arm: str
    point: np.ndarray
    normal: np.ndarray
    stiffness: float
    damping: float
    contact_threshold: float
    held_by: str | None = None


@dataclass(frozen=True)
class Sensor:
    """One ``sensors:`` entry: a wrist force-torque sensor.

    Attributes
    ----------
    arm : str
    frame : str
        As written (``tip`` or a URDF frame).
    placement : ndarray (4, 4)
        The sensor frame in the arm's last joint frame (fixed to its last link).
    """
    arm: str
    frame: str
    placement: np.ndarray
    # issue 24: the plausible range (None: the default of mac.schema, plausible_wrench)
    max_force: float | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)
    max_moment: float | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)


@dataclass(frozen=True)
class Controller:
    """The ``controller:`` block: the formulation, the linear design of every channel and the
    formulation's own options, a typed object (:mod:`mac.laws.options`) of the formulation's
    registry entry (:func:`mac.laws.formulation`).

    ``input`` is ``torque`` or ``voltage`` (``controller.input``); ``poles`` an explicit list
    of closed-loop poles per channel (``controller.poles: [p1, ..., pr]``, rad/s), or None for
    ``{zeta, omega_n}``."""
    formulation: str = _schema.key("controller.formulation").default
    zeta: float = _schema.key("controller.poles.zeta").default
    omega_n: float = _schema.key("controller.poles.omega_n").default
    lq: Mapping[str, Any] | None = None
    options: LawOptions = field(default_factory=TaskSpaceOptions)
    input: str = field(default=_schema.key("controller.input").default, metadata=_DIGEST_OMITS_DEFAULT)
    poles: tuple[float | tuple[float, float], ...] | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)


@dataclass(frozen=True)
class Simulation:
    """The ``simulate:`` block: the closed-loop run of ``mac simulate``.

    Attributes
    ----------
    q0, qd0 : ndarray (nq,)
        Initial joint state, rad (m) and rad/s (m/s).
    duration, dt : float
        Simulated time and RK4 step, s.
    rate : float or None
        Control rate, Hz (zero-order hold); None = controller at every integration stage.
    offset : ndarray (ny,)
        Initial error: the reference starts at y(q0) + offset.
    move : ndarray (ny,)
        Quintic straight-line move of the reference (001, eq. 36-38) over `move_time`.
    move_time : (float, float)
        Start and end of the move, s.
    perturbation : float
        Plant masses and inertias are the model's times (1 + perturbation).
    table : tuple of float
        Parameter errors of ``mac simulate --table``.
    object_pose : ndarray (ny,) or None
        Closed chain: the object's initial pose; q0 is then the guess of the closure IK.
    window : (float, float) or None
        [t0, t1] (s) the largest errors are taken over (None: the whole run).
    torque_scale : float
        The plant's actuators deliver torque_scale x the commanded torque (1: exact).
    plant_object : (float, ndarray (3, 3)) or None
        ``simulate.plant.object``: the plant's object mass (kg) and inertia about its centre
        of mass (kg m^2), where they differ from the controller's (None: the model's).
    """
    q0: np.ndarray
    qd0: np.ndarray
    duration: float = _schema.key("simulate.duration").default
    dt: float = _schema.key("simulate.dt").default
    rate: float | None = _schema.key("simulate.rate").default
    offset: np.ndarray | None = None
    move: np.ndarray | None = None
    move_time: tuple[float, float] = tuple(_schema.key("simulate.move_time").default)
    perturbation: float = _schema.key("simulate.perturbation").default
    table: tuple = tuple(_schema.key("simulate.table").default)  # floats; leader_follower: (a, b) pairs
    object_pose: np.ndarray | None = None
    window: tuple[float, float] | None = None
    torque_scale: float = _schema.key("simulate.torque_scale").default
    plant_object: "tuple[float, np.ndarray] | None" = None


@dataclass(frozen=True)
class Codegen:
    """Code generation options: ``real`` is 'double' or 'float'."""
    real: str = _schema.key("codegen.real").default


@dataclass(frozen=True)
class System:
    """A parsed system file.

    Attributes
    ----------
    name : str
        C identifier prefixing every generated symbol.
    gravity : ndarray, shape (3,)
        World gravity, m/s^2.
    arms : tuple of Arm
        In file order; the joint vector is the arms' joints stacked in this order.
    object : GraspedObject or None
    task, controller, codegen
    path : Path or None
        The system file.
    digest : str
        SHA-256 of the normalized description (every number that reaches the model).
    """
    name: str
    gravity: np.ndarray
    arms: tuple[Arm, ...]
    object: GraspedObject | None
    task: Task
    controller: Controller
    codegen: Codegen
    path: Path | None
    digest: str
    simulation: Simulation | None = None
    environment: tuple[Contact, ...] = ()
    sensors: tuple[Sensor, ...] = ()

    def contact(self, arm: str) -> Contact | None:
        """The environment entry of `arm`, or None."""
        return next((c for c in self.environment if c.arm == arm), None)

    def sensor(self, arm: str) -> Sensor | None:
        """The force-torque sensor of `arm`, or None."""
        return next((c for c in self.sensors if c.arm == arm), None)

    @property
    def nq(self) -> int:
        return sum(a.nq for a in self.arms)

    def channel_poles(self, r: int) -> list:
        """The explicit poles (``controller.poles: [...]``) of a channel of relative degree `r`,
        as :func:`mac.design.design_channel` takes them.

        Raises
        ------
        DescribeError
            At ``controller.poles`` when the list does not have `r` poles.
        """
        poles = self.controller.poles
        if poles is None:
            raise ValueError("controller.poles is {zeta, omega_n}, not a list of poles")
        if len(poles) != r:
            raise DescribeError(self.path or "<memory>", "controller.poles",
                                f"expected {r} poles for relative degree {r} (the outputs of this "
                                f"system's law have r = {r}); got {len(poles)}")
        return list(poles)


# ----------------------------------------------------------------------------- reading


class _Reader:
    """Typed access to a YAML tree that reports the file and the key path on error."""

    def __init__(self, file: str | os.PathLike) -> None:
        self.file = str(file)
        # inertias must be those of physical bodies, except in a planar task, where only the
        # moment about the plane's normal acts and files leave the others as placeholders
        self.physical = True

    def fail(self, key: str, expected: str) -> DescribeError:
        return DescribeError(self.file, key, expected)

    def mapping(self, node: Any, key: str, allowed: Sequence[str],
                required: Sequence[str] = ()) -> Mapping[str, Any]:
        if not isinstance(node, Mapping):
            raise self.fail(key, f"expected a mapping with keys {', '.join(allowed)}; got {_show(node)}")
        for k in node:
            if k not in allowed:
                near = difflib.get_close_matches(str(k), allowed, n=1)
                hint = f" (did you mean '{near[0]}'?)" if near else ""
                raise self.fail(_join(key, k), f"unknown key{hint}; expected one of {', '.join(allowed)}")
        for k in required:
            if k not in node:
                raise self.fail(_join(key, k), "missing required key")
        return node

    def block(self, node: Any, key: str, spec: _schema.Key) -> Mapping[str, Any]:
        """A mapping with the keys of `spec` (mac.schema), its required ones present."""
        return self.mapping(node, key, spec.names, spec.required_names)

    def value(self, node: Any, key: str, spec: _schema.Key, **bounds: Any) -> float:
        """A number in the range of `spec` (mac.schema); `bounds` override its bounds."""
        return self.number(node, key, **{**spec.bounds(), **bounds})

    def values(self, node: Any, key: str, spec: _schema.Key, sizes: Sequence[int] | None = None,
               **bounds: Any) -> np.ndarray:
        """A list of numbers in the range of `spec`, of `sizes` or the spec's fixed sizes."""
        return self.vector(node, key, spec.sizes if sizes is None else sizes,
                           **{**spec.bounds(), **bounds})

    def number(self, node: Any, key: str, *, positive: bool = False, nonnegative: bool = False,
               lo: float | None = None, hi: float | None = None, unit: str = "") -> float:
        """A finite number, optionally in a range.

        `positive` / `nonnegative` / `lo` bound it below (> 0, >= 0, >= lo); `hi` bounds it
        above, or bounds |v| when there is no lower bound.  `unit` is for the message.
        """
        if isinstance(node, bool):
            raise self.fail(key, f"expected a number; got {_show(node)}")
        if isinstance(node, (int, float)):
            try:
                v = float(node)
            except OverflowError:
                raise self.fail(key, f"expected a finite number; got {_show(node)}") from None
        elif isinstance(node, str):
            try:
                v = float(parse_expression(node).evalf())
            except (ValueError, TypeError, OverflowError) as exc:
                raise self.fail(key, f"expected a number or a constant expression such as "
                                     f"'pi/2'; {exc}") from None
        else:
            raise self.fail(key, f"expected a number; got {_show(node)}")
        if not math.isfinite(v):
            raise self.fail(key, f"expected a finite number; got {v}")
        low = 0.0 if positive or nonnegative else lo
        ok = (not positive or v > 0) and (low is None or v >= low) and \
            (hi is None or (v <= hi if low is not None else abs(v) <= hi))
        if not ok:
            u = f" {unit}" if unit else ""
            if hi is None:
                want = "a positive number" if positive else f"a number >= {_num(low)}{u}"
            elif low is None:
                want = f"a number in [-{_num(hi)}, {_num(hi)}]{u}"
            else:
                want = f"a number in {'(' if positive else '['}{_num(low)}, {_num(hi)}]{u}"
            raise self.fail(key, f"expected {want}; got {_num(v)}")
        return v

    def vector(self, node: Any, key: str, sizes: Sequence[int], **bounds: Any) -> np.ndarray:
        """A list of numbers of one of the lengths `sizes`; `bounds` as for :meth:`number`."""
        if not isinstance(node, (list, tuple)) or len(node) not in sizes:
            want = " or ".join(str(s) for s in sizes)
            raise self.fail(key, f"expected a list of {want} numbers; got {_show(node)}")
        return np.array([self.number(v, f"{key}[{i}]", **bounds) for i, v in enumerate(node)])

    def choice(self, node: Any, key: str, options: Sequence[str]) -> str:
        if node not in options:
            raise self.fail(key, f"expected one of {', '.join(map(str, options))}; got {_show(node)}")
        return node

    def identifier(self, node: Any, key: str, *, file_name: bool = False) -> str:
        """A name that becomes part of C symbols (and, with `file_name`, of file names)."""
        problem = identifier_problem(node, file_name=file_name)
        if problem:
            raise self.fail(key, f"expected a C identifier (ASCII letters, digits and '_', starting "
                                 f"with a letter, at most {MAX_NAME_LENGTH} characters); "
                                 f"got {_show(node)}: {problem}")
        return node

    def placement(self, node: Any, key: str) -> np.ndarray:
        if node is None:
            return np.eye(4)
        spec = _schema.key("arms[].base")
        node = self.block(node, key, spec)
        xs, rs = spec.child("xyz"), spec.child("rpy")
        xyz = self.values(xs.get(node), _join(key, "xyz"), xs)
        rpy = self.values(rs.get(node), _join(key, "rpy"), rs)
        return Placement(tuple(xyz), tuple(rpy)).matrix

    def inertia(self, node: Any, key: str, *, definite: bool = True, physical: bool = True) -> np.ndarray:
        """[Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] -> symmetric (3, 3)."""
        v = self.values(node, key, _schema.key("object.inertia"))
        ixy, ixz, iyz = v[3:] if len(v) == 6 else (0.0, 0.0, 0.0)
        inertia = np.array([[v[0], ixy, ixz], [ixy, v[1], iyz], [ixz, iyz, v[2]]])
        check_inertia(inertia, lambda what: self.fail(key, what), definite=definite,
                      physical=physical and self.physical)
        return inertia


def identifier_problem(name: Any, *, file_name: bool = False) -> str | None:
    """Why `name` cannot prefix the generated C symbols (None if it can).

    Every generated symbol is ``<name>_...`` beside the runtime's ``mac_*``/``MAC_*``, so a
    name may not start with ``mac_`` in any case; leading underscores and ``__`` are reserved
    by C; with `file_name` (the system name, which also names ``<name>.h``) standard header
    names and Windows device names are refused too, case-insensitively for case-insensitive
    file systems.
    """
    if not isinstance(name, str):
        return f"a {type(name).__name__}, not a string"
    if not name:
        return "it is empty"
    if len(name) > MAX_NAME_LENGTH:
        return f"it has {len(name)} characters"
    if not (name.isascii() and name.replace("_", "a").isalnum()):
        return "it has characters other than letters, digits and '_'"
    if name[0] == "_":
        return "a leading '_' is reserved by C"
    if not name[0].isalpha():
        return "it does not start with a letter"
    if "__" in name:
        return "'__' is reserved by C"
    if name.endswith("_"):
        return f"the symbols would read {name}_step ('__' is reserved by C)"
    low = name.lower()
    if low == "mac" or low.startswith("mac_"):
        return "'mac' and 'mac_*' (in any case) are the runtime's names"
    if name in C_KEYWORDS:
        return "it is a C keyword"
    if keyword.iskeyword(name):
        return "it is a Python keyword (the binding's attribute names)"
    if name in C_RESERVED:
        return "it is reserved in C"
    if file_name and low in C_HEADERS:
        return f"the controller's {name}.h would shadow the C header <{low}.h>"
    if file_name and low in WINDOWS_DEVICES:
        return "it is a reserved device name on Windows"
    return None


def _num(x: float) -> str:
    """A number for a message: 1e+06 -> 1e6."""
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def check_inertia(inertia: np.ndarray, fail, *, definite: bool = True, physical: bool = True) -> None:
    """Raise ``fail(message)`` unless `inertia` (3, 3) is symmetric positive (semi)definite,
    with eigenvalues of at most :data:`MAX_INERTIA`, and, if `physical`, principal moments
    that satisfy the triangle inequality (I1 + I2 >= I3: the moments of a real body are
    sums of m (y^2 + z^2) and the like)."""
    if not np.all(np.isfinite(inertia)):
        raise fail("expected a finite inertia tensor")
    eig = np.linalg.eigvalsh(inertia)
    scale = max(1.0, float(np.max(np.abs(eig))))
    show = ", ".join(_num(float(f"{e:.4g}")) for e in eig)
    if definite and eig.min() <= 1e-12 * scale:
        raise fail(f"expected a positive definite inertia tensor; its eigenvalues are {show} kg m^2")
    if not definite and eig.min() < -1e-12 * scale:
        raise fail(f"expected a positive semidefinite inertia tensor; its eigenvalues are {show} kg m^2")
    if eig.max() > MAX_INERTIA:
        raise fail(f"expected principal moments of at most {_num(MAX_INERTIA)} kg m^2; its "
                   f"eigenvalues are {show} kg m^2")
    if physical and eig[0] + eig[1] < eig[2] * (1 - 1e-9):
        raise fail(f"expected principal moments of a physical body (I1 + I2 >= I3, the triangle "
                   f"inequality); its eigenvalues are {show} kg m^2")


def _opt(node: Any) -> Any:
    """An optional block: absent or null means its defaults; anything else is checked as given."""
    return {} if node is None else node


def _join(key: str, k: Any) -> str:
    k = _clip(str(k), 40)  # a key of a hostile file may be megabytes long
    return f"{key}.{k}" if key else k


def _clip(text: str, limit: int) -> str:
    """`text` cut to `limit` characters."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


class _Full(Exception):
    """The bounded repr of :func:`_show` has its characters."""


def _show(node: Any, limit: int = 60) -> str:
    """A short repr of `node` that costs O(limit) however large or nested `node` is."""
    out: list[str] = []
    room = [limit + 1]

    def put(text: str) -> None:
        out.append(text[:room[0]])
        room[0] -= len(text)
        if room[0] <= 0:
            raise _Full

    def walk(x: Any, depth: int) -> None:
        if depth > 8:
            put("...")
        elif isinstance(x, Mapping):
            put("{")
            for i, (k, v) in enumerate(x.items()):
                put(", " if i else "")
                walk(k, depth + 1)
                put(": ")
                walk(v, depth + 1)
            put("}")
        elif isinstance(x, (list, tuple)):
            put("[" if isinstance(x, list) else "(")
            for i, v in enumerate(x):
                put(", " if i else "")
                walk(v, depth + 1)
            put("]" if isinstance(x, list) else ")")
        elif isinstance(x, (str, bytes)):
            put(repr(x[:room[0]]))
        elif isinstance(x, int) and not isinstance(x, bool) and x.bit_length() > 200:
            put(f"<an integer of about {int(x.bit_length() * math.log10(2)) + 1} digits>")
        else:
            put(repr(x))

    try:
        walk(node, 0)
    except _Full:
        pass
    text = "".join(out)
    return text if len(text) <= limit else text[:limit - 3] + "..."


# ----------------------------------------------------------------------------- DH tables

def builtin_tables() -> list[str]:
    """Names of the built-in DH tables (``mac/data/*.yaml``)."""
    return _schema.builtin_tables()


_DH = "arms[].dh"
_ROW = "arms[].dh[]"


def _dh_table(rd: _Reader, node: Any, key: str) -> tuple[str, list[Mapping]]:
    """Return (convention, links) from a DH table mapping or a list of standard rows."""
    spec = _schema.key(_DH)
    most = spec.count[1]
    if isinstance(node, list):
        if not node or len(node) > most:
            raise rd.fail(key, f"expected a non-empty list of at most {most} DH rows; got "
                               f"{len(node)}")
        return "standard", node
    node = rd.block(node, key, spec)
    cs = spec.child("convention")
    conv = rd.choice(cs.get(node), _join(key, "convention"), cs.choices)
    links = node["links"]
    most = spec.child("links").count[1]
    if not isinstance(links, list) or not links or len(links) > most:
        raise rd.fail(_join(key, "links"), f"expected a non-empty list of at most {most} DH "
                                           f"rows; got {_show(links)}")
    return conv, links


def _dh_joints(rd: _Reader, conv: str, links: list, key: str, trusted: bool,
               armature: bool) -> tuple[list[Joint], np.ndarray]:
    """DH rows -> chain joints and the last link frame in the last joint frame.

    Standard DH (Denavit-Hartenberg):  ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``,
    link frame i at the distal end of link i.  Modified DH (Craig):
    ``A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``, link frame i on joint i.
    As in the Robotics Toolbox, the joint variable is theta = q + offset (revolute) or
    d = q + offset (prismatic).  The part of A_i before the joint motion becomes the joint
    placement; the part after it is carried to the next joint (and to the tip).
    """
    joints: list[Joint] = []
    carry = np.eye(4)  # link frame i-1 in joint frame i-1
    spec = _schema.key(_ROW)
    s = spec.child
    for i, row in enumerate(links):
        k = f"{key}[{i}]"
        row = rd.block(row, k, spec)
        kind = rd.choice(s("joint").get(row), _join(k, "joint"), s("joint").choices)
        num = lambda name, **b: rd.value(s(name).get(row), _join(k, name), s(name), **b)
        a, alpha = num("a"), num("alpha")
        offset = num("offset", unit="rad" if kind == "revolute" else "m")
        if kind == "revolute":
            if "theta" in row:
                raise rd.fail(_join(k, "theta"), "a revolute joint's theta is its variable; "
                                                 "give a constant angle as 'offset'")
            d, theta = num("d"), 0.0
        else:
            if "d" in row:
                raise rd.fail(_join(k, "d"), "a prismatic joint's d is its variable; "
                                             "give a constant length as 'offset'")
            d, theta = 0.0, num("theta")
        Rz = lambda ang: homogeneous(_rot("z", ang), (0, 0, 0))
        Tz = lambda s: homogeneous(np.eye(3), (0, 0, s))
        if conv == "standard":
            # joint frame = link frame i-1 * Rz(offset | theta) Tz(d part before the motion)
            pre = Rz(offset) if kind == "revolute" else Rz(theta) @ Tz(offset)
            post = homogeneous(np.eye(3), (a, 0, 0)) @ homogeneous(_rot("x", alpha), (0, 0, 0))
            post = (Tz(d) @ post) if kind == "revolute" else post
        else:
            pre = homogeneous(_rot("x", alpha), (0, 0, 0)) @ homogeneous(np.eye(3), (a, 0, 0)) @ (
                Tz(d) @ Rz(offset) if kind == "revolute" else Rz(theta) @ Tz(offset))
            post = np.eye(4)
        placement = _clean(carry @ pre)
        # a built-in table may give a mass of 0 (the PUMA's unmeasured link 1)
        mass = num("m", **({"positive": False, "nonnegative": True} if trusted else {}))
        r = rd.values(row["r"], _join(k, "r"), s("r"))
        # the built-in tables are published data (the PUMA's lumped link 3 breaks the
        # triangle inequality); written rows must describe physical bodies
        inertia = rd.inertia(row["I"], _join(k, "I"), definite=not trusted, physical=not trusted)
        # inertial data are in link frame i = joint frame i * post
        Rp, pp = post[:3, :3], post[:3, 3]
        motor = {name: row[name] for name in ("Jm", "G", "B", "Tc", "tau_max") if name in row}
        for name in ("Jm", "G", "B"):
            if name in motor:
                motor[name] = num(name)
        if "Tc" in motor:
            motor["Tc"] = tuple(rd.values(motor["Tc"], _join(k, "Tc"), s("Tc")))
        if "tau_max" in motor:
            motor["tau_max"] = num("tau_max")
        qlim = None
        if "qlim" in row:
            qlim = tuple(rd.values(row["qlim"], _join(k, "qlim"), s("qlim")))
            if not qlim[0] < qlim[1]:
                raise rd.fail(_join(k, "qlim"), f"expected [lower, upper] with lower < upper; "
                                                f"got [{_num(qlim[0])}, {_num(qlim[1])}]")
        arm_val = 0.0
        if armature:
            if "Jm" not in motor or "G" not in motor:
                raise rd.fail(k, "armature: true needs the motor inertia 'Jm' and gear ratio 'G'")
            arm_val = motor["Jm"] * motor["G"] ** 2  # rotor inertia reflected through the gear
            if not 0 <= arm_val <= MAX_INERTIA:
                raise rd.fail(k, f"expected a reflected rotor inertia Jm G^2 in [0, "
                                 f"{_num(MAX_INERTIA)}] kg m^2; got {_num(arm_val)}")
        joints.append(Joint(name=f"joint{i + 1}", kind=kind, axis=np.array([0.0, 0.0, 1.0]),
                            placement=placement, mass=mass, com=Rp @ r + pp,
                            inertia=Rp @ inertia @ Rp.T, armature=arm_val, qlim=qlim,
                            motor=motor))
        carry = post
    return joints, _clean(carry)


# ----------------------------------------------------------------------------- URDF

def _site_share() -> list[Path]:
    """Share folders of cmeel-packaged data (example-robot-data installs there)."""
    out = []
    # this interpreter's site folders, then every site folder on sys.path (a venv made with
    # --system-site-packages sees the base installation's packages, and their data)
    sites = [sysconfig.get_paths()[k] for k in ("purelib", "platlib")]
    sites += [e for e in sys.path if e.endswith(("site-packages", "dist-packages"))]
    for site in sites:
        p = Path(site) / "cmeel.prefix" / "share"
        if p.is_dir() and p not in out:
            out.append(p)
    return out


def resolve_urdf(uri: str, base_dir: Path) -> Path:
    """Resolve a URDF reference the way ROS tools do.

    Parameters
    ----------
    uri : str
        A path (relative to `base_dir`), ``file://`` URI or ``package://PKG/REL`` URI.  A
        package is looked up in the installed example-robot-data share folder, then in every
        entry of ``ROS_PACKAGE_PATH`` (the entry itself, ``ENTRY/PKG``, or a folder named
        PKG holding a ``package.xml`` below the entry).
    base_dir : Path
        Folder of the system file.

    Returns
    -------
    Path
        Existing file.

    Raises
    ------
    FileNotFoundError
        With the places that were searched.
    """
    if uri.startswith("file://"):
        uri = uri[len("file://"):]
    if not uri.startswith("package://"):
        try:
            p = (base_dir / uri).resolve()
        except RuntimeError as exc:  # Python 3.11's resolve() on a symbolic-link loop
            raise FileNotFoundError(f"{base_dir / uri}: {exc}") from None
        if not p.is_file():
            raise FileNotFoundError(f"no file {p}")
        return p
    pkg, _, rel = uri[len("package://"):].partition("/")
    roots: list[Path] = [s / pkg for s in _site_share()]
    for entry in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        e = Path(entry)
        roots += [e] if e.name == pkg else [e / pkg]
        if e.is_dir():
            for dirpath, dirnames, filenames in os.walk(e):
                if Path(dirpath).name == pkg and "package.xml" in filenames:
                    roots.append(Path(dirpath))
                    break
                dirnames[:] = [d for d in dirnames if not d.startswith(".")]
    for r in roots:
        if (r / rel).is_file():
            return (r / rel).resolve()
    raise FileNotFoundError(f"package '{pkg}' with '{rel}' not found in "
                            f"{', '.join(str(r) for r in roots) or 'no package folders'} "
                            "(install example-robot-data or set ROS_PACKAGE_PATH)")


_PIN_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _pin_joint_kind(jm) -> tuple[str, np.ndarray] | None:
    """Pinocchio joint model -> ('revolute'|'prismatic', axis), None if unsupported."""
    name = jm.shortname()
    for prefix, kind in (("JointModelRUB", "revolute"), ("JointModelR", "revolute"),
                         ("JointModelP", "prismatic")):
        tail = name[len(prefix):]
        if name.startswith(prefix) and tail in _PIN_AXES:
            return kind, np.array(_PIN_AXES[tail])
    if name in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
        return "revolute", np.array(jm.extract().axis, dtype=float)
    if name == "JointModelPrismaticUnaligned":
        return "prismatic", np.array(jm.extract().axis, dtype=float)
    return None


_URDF_MODELS: dict = {}  # (file, mtime, size, tip, root) -> a parsed chain (copied out)


def urdf_chain_model(path: Path, tip: str, root: str | None, fail) -> tuple[Any, int, Any]:
    """Parse a URDF with Pinocchio and keep only the root -> tip chain.

    A chain parsed before from the same file (path, size and modification time unchanged)
    is copied from memory: plants are built once per closed loop, thousands of times in a
    campaign, and the parse is most of their cost (about 3 ms for the UR5).

    Parameters
    ----------
    path : Path
    tip, root : str
        Frame names (links or joints); `root` None means the URDF's root.
    fail : callable
        ``fail(key, message)`` -> exception to raise.

    Returns
    -------
    model : pinocchio.Model
        Reduced model whose joints are exactly the chain, others locked at their neutral
        position (zero).
    tip_frame : int
        Frame id of `tip` in the reduced model.
    root_placement : pinocchio.SE3
        Pose of the root frame in the reduced model's universe (constant).
    """
    import pinocchio as pin
    try:
        st = os.stat(path)
        key = (str(Path(path).resolve()), st.st_mtime_ns, st.st_size, tip, root)
    except OSError:
        key = None
    if key is not None and key in _URDF_MODELS:
        model, tip_id, root_M = _URDF_MODELS[key]
        return pin.Model(model), tip_id, pin.SE3(root_M)
    out = _parse_urdf_chain(path, tip, root, fail)
    if key is not None:
        if len(_URDF_MODELS) >= 32:
            _URDF_MODELS.clear()
        _URDF_MODELS[key] = (pin.Model(out[0]), out[1], pin.SE3(out[2]))
    return out


def _parse_urdf_chain(path: Path, tip: str, root: str | None, fail) -> tuple[Any, int, Any]:
    import pinocchio as pin
    captured: list[str] = []
    try:
        with _stderr_captured(captured):  # urdfdom prints its errors on fd 2 itself
            full = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
        said = "; ".join(ln.strip() for ln in "".join(captured).splitlines()
                         if ln.strip() and not ln.strip().startswith("at line "))
        raise fail("urdf", f"Pinocchio could not parse {path.name}: "
                           f"{_clip(said or str(exc), 200)}") from None
    ids = {}
    names = sorted({f.name for f in full.frames})
    for key, frame in (("tip", tip), ("root", root)):
        if frame is None:
            continue
        ids[key] = _frame_id(full, frame)
        if ids[key] is None:
            near = difflib.get_close_matches(frame, names, n=3)
            raise fail(key, f"frame '{frame}' is not in {path.name}"
                            + (f" (close: {', '.join(near)})" if near else ""))
    if root is not None and ids["root"] not in _frame_ancestors(full, ids["tip"]):
        raise fail("tip", f"frame '{tip}' is not below root '{root}' in {path.name}; expected a "
                          "tip on a chain that starts at the root")

    def ancestors(j: int) -> list[int]:
        out = []
        while j > 0:
            out.append(j)
            j = full.parents[j]
        return out

    tip_joint = full.frames[ids["tip"]].parentJoint
    root_joint = full.frames[ids["root"]].parentJoint if root else 0
    above_root = set(ancestors(root_joint))
    chain = [j for j in reversed(ancestors(tip_joint)) if j not in above_root]
    if not chain:
        raise fail("tip", f"no moving joint between root '{root or full.names[0]}' and tip '{tip}'")
    for j in chain:
        if _pin_joint_kind(full.joints[j]) is None:
            raise fail("urdf", f"joint '{full.names[j]}' of {path.name} is of type "
                               f"{full.joints[j].shortname()}; supported: revolute, continuous, "
                               "prismatic (and fixed, merged into the parent)")
    on_chain = {full.names[j] for j in chain}
    for follower, leader in _urdf_mimics(path).items():
        # Pinocchio reads a mimic joint as an independent one; mac does not model the coupling
        if follower in on_chain or leader in on_chain:
            what = ("is on the root -> tip chain" if follower in on_chain else
                    f"is off the chain, where it would be held at zero while '{leader}' moves")
            raise fail("urdf", f"joint '{follower}' of {path.name} mimics '{leader}' and {what}; "
                               "mimic joints are not modelled (expected independent joints: "
                               "choose a tip before the coupled joints)")
    lock = [j for j in range(1, full.njoints) if j not in chain]
    _rename_shared_joint_names(full, lock)
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    root_M = data.oMf[_frame_id(model, root)] if root else pin.SE3.Identity()
    return model, _frame_id(model, tip), root_M


@contextlib.contextmanager
def _stderr_captured(into: list[str]) -> Iterator[None]:
    """Point file descriptor 2 at a temporary file while the block runs (C++ libraries write
    there directly, ahead of mac's one-line message); append what was written to `into`."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no fd 2 to redirect
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            into.append(tmp.read(1 << 16).decode("utf-8", "replace"))


def _frame_id(model: Any, name: str) -> int | None:
    """Id of frame `name`, by name and type: a link (BODY frame) first, then a joint, fixed
    joint or other frame, since a URDF may give a link and a joint one name (SO-100's
    'gripper'), where Pinocchio's getFrameId(name) refuses to choose."""
    import pinocchio as pin
    T = pin.FrameType
    for kind in (T.BODY, T.JOINT, T.FIXED_JOINT, T.OP_FRAME, T.SENSOR):
        if model.existFrame(name, kind):
            return int(model.getFrameId(name, kind))
    return None


def _rename_shared_joint_names(model: Any, joints: Iterable[int]) -> None:
    """Give the `joints` whose name a link shares a name of their own (``NAME#joint``), in
    place: buildReducedModel looks locked joints up by name alone and fails on SO-100's
    'gripper' (a link and a joint).  Only locked joints are renamed; chain joints keep theirs."""
    import pinocchio as pin
    taken = {f.name for f in model.frames}
    for j in joints:
        name = model.names[j]
        if sum(f.name == name for f in model.frames) < 2:
            continue
        new = f"{name}#joint"
        while new in taken:
            new += "#"
        taken.add(new)
        fid = model.getFrameId(name, pin.FrameType.JOINT)
        frame = model.frames[fid]
        frame.name = new
        model.frames[fid] = frame
        model.names[j] = new


def _frame_ancestors(model: Any, fid: int) -> set[int]:
    """`fid` and every frame above it in the frame tree (parentFrame) up to the universe."""
    out = {fid}
    while fid != 0 and len(out) <= model.nframes:
        fid = int(model.frames[fid].parentFrame)
        out.add(fid)
    return out


#: The largest URDF read (bytes): Pinocchio and the mimic-joint scan parse a file whole.
MAX_URDF_BYTES = 16 << 20


def _urdf_mimics(path: Path) -> dict[str, str]:
    """Mimic joints of a URDF: follower name -> leader name (empty if the XML is unreadable,
    which Pinocchio has already accepted or refused)."""
    import xml.etree.ElementTree as ET
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError, ValueError):
        return {}
    return {str(j.get("name")): str(m.get("joint")) for j in root.iter("joint")
            for m in j.findall("mimic")}


def _urdf_joints(rd: _Reader, node: Mapping, key: str, base_dir: Path, base: np.ndarray,
                 tool: np.ndarray) -> tuple[list[Joint], np.ndarray, Path]:
    try:
        path = resolve_urdf(str(node["urdf"]), base_dir)
        size = path.stat().st_size
    except (FileNotFoundError, ValueError, OSError, RuntimeError) as exc:
        raise rd.fail(_join(key, "urdf"), f"expected an existing URDF file; {_clip(str(exc), 300)}") from None
    if size > MAX_URDF_BYTES:
        raise rd.fail(_join(key, "urdf"), f"expected a URDF file of at most {MAX_URDF_BYTES} bytes "
                      f"(the largest of example-robot-data has 0.2 MB); {path.name} has {size} bytes")
    tip, root = node.get("tip"), node.get("root")
    if not isinstance(tip, str):
        raise rd.fail(_join(key, "tip"), f"expected the name of the tip frame; got {_show(tip)}")
    if root is not None and not isinstance(root, str):
        raise rd.fail(_join(key, "root"), f"expected a frame name; got {_show(root)}")
    model, tip_id, root_M = urdf_chain_model(
        path, tip, root, lambda k, msg: rd.fail(_join(key, k), msg))
    to_root = base @ np.linalg.inv(root_M.homogeneous)
    joints = []
    for j in range(1, model.njoints):
        if model.parents[j] != j - 1:
            raise rd.fail(_join(key, "urdf"), "the root -> tip chain is not serial")
        kind, axis = _pin_joint_kind(model.joints[j])
        inertia = model.inertias[j]
        jk = _join(key, f"urdf<{model.names[j]}>")
        if not np.isfinite(axis).all() or np.linalg.norm(axis) < 1e-9:
            raise rd.fail(jk, f"expected a non-zero axis for joint '{model.names[j]}'; got "
                              f"{_num(axis[0])} {_num(axis[1])} {_num(axis[2])}")
        if not 0 < inertia.mass <= MAX_MASS:
            raise rd.fail(jk, f"expected a mass in (0, {_num(MAX_MASS)}] kg for the body of joint "
                              f"'{model.names[j]}'; got {_num(inertia.mass)} kg")
        if np.abs(np.array(inertia.lever)).max() > MAX_LENGTH:
            raise rd.fail(jk, f"expected a centre of mass within {_num(MAX_LENGTH)} m for the "
                              f"body of joint '{model.names[j]}'")
        check_inertia(np.array(inertia.inertia), lambda what: rd.fail(jk, what), physical=rd.physical)
        placement = model.jointPlacements[j].homogeneous
        if not np.isfinite(placement).all() or np.abs(placement[:3, 3]).max() > MAX_LENGTH:
            raise rd.fail(jk, f"expected a joint origin within {_num(MAX_LENGTH)} m of its parent")
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
        iq = model.idx_qs[j]
        qlim = (float(lo[iq]), float(hi[iq])) if model.nqs[j] == 1 else None
        motor = {"tau_max": float(model.effortLimit[model.idx_vs[j]])}
        joints.append(Joint(name=model.names[j], kind=kind, axis=_clean(axis / np.linalg.norm(axis)),
                            placement=_clean(to_root @ placement if j == 1 else placement),
                            mass=float(inertia.mass), com=np.array(inertia.lever),
                            inertia=np.array(inertia.inertia), qlim=qlim, motor=motor,
                            armature=float(model.armature[model.idx_vs[j]])))
    f = model.frames[tip_id]
    if f.parentJoint != model.njoints - 1:
        raise rd.fail(_join(key, "tip"), f"frame '{tip}' is not on the last joint of the chain")
    return joints, _clean(f.placement.homogeneous @ tool), path


# ----------------------------------------------------------------------------- system

# The keys, choices, ranges and defaults are mac.schema's (its key() look-ups below), so that
# a key cannot be validated without being documented; these names are derived from it.
_TOP_KEYS = _schema.ROOT.names
_ARM_KEYS = _schema.key("arms[]").names
_CONTROLLER_KEYS = _schema.key("controller").names
FORMULATIONS = _schema.key("controller.formulation").choices
_FORMULATION_ONLY = {c.name: c.formulations for c in _schema.key("controller").children
                     if c.applies_to}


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


MAX_FILE_BYTES = 1 << 20
"""Largest system file read (1 MiB); real ones are a few KB."""
MAX_YAML_NODES = 20_000
"""Most YAML nodes a system file may hold, counted with every alias expanded."""
MAX_YAML_DEPTH = 40
"""Deepest nesting of YAML collections, aliases expanded."""


def read_text_file(path: Path, what: str = "system file") -> str:
    """Read a regular UTF-8 file of at most :data:`MAX_FILE_BYTES`, without ever blocking.

    A FIFO, a device (``/dev/zero``), a directory or an oversized file is refused before it
    is read: the file is opened non-blocking and checked with ``fstat`` on the open
    descriptor (so a file swapped after a ``stat`` cannot slip through), then read with a
    bounded ``read``.

    Raises
    ------
    DescribeError
        At the top level of `path`.
    """
    fail = lambda msg: DescribeError(path, "", msg)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise fail(f"expected a readable {what}; {exc.strerror or exc}") from None
    except ValueError as exc:  # an embedded NUL in the name
        raise fail(f"expected a readable {what}; {exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else
                    "a FIFO" if stat.S_ISFIFO(st.st_mode) else
                    "a character device" if stat.S_ISCHR(st.st_mode) else
                    "a block device" if stat.S_ISBLK(st.st_mode) else
                    "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
            raise fail(f"expected a regular {what}; got {kind}")
        if st.st_size > MAX_FILE_BYTES:
            raise fail(f"expected a {what} of at most {MAX_FILE_BYTES} bytes; got {st.st_size} bytes")
        with os.fdopen(fd, "rb", closefd=True) as f:
            fd = -1
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise fail(f"expected a readable {what}; {exc.strerror or exc}") from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > MAX_FILE_BYTES:  # it grew after fstat
        raise fail(f"expected a {what} of at most {MAX_FILE_BYTES} bytes; got more")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise fail(f"expected UTF-8 text; got byte 0x{data[exc.start]:02x} at line {line} "
                   f"(offset {exc.start})") from None


class _SystemLoader(yaml.SafeLoader):
    """PyYAML's safe loader with bounded work: at most :data:`MAX_YAML_NODES` nodes are
    composed and :data:`MAX_YAML_DEPTH` levels nested, so that a hostile file costs little
    before it is refused (aliases and duplicate keys are checked by :func:`_check_tree`)."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._nodes = 0
        self._depth = 0

    def compose_node(self, parent, index):  # noqa: ANN001, ANN201 (PyYAML's signature)
        self._nodes += 1
        mark = self.peek_event().start_mark
        if self._nodes > MAX_YAML_NODES:
            raise yaml.composer.ComposerError(
                None, None, f"expected at most {MAX_YAML_NODES} YAML nodes; the file has more", mark)
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"expected at most {MAX_YAML_DEPTH} nested levels; got more", mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


_MERGE_TAG = "tag:yaml.org,2002:merge"


def _check_tree(root: yaml.Node, loader: _SystemLoader, file: Path) -> None:
    """Refuse duplicate keys, recursive aliases and alias bombs in a composed YAML tree.

    Sizes and heights are memoized per node, so an alias costs one lookup however large the
    value it stands for (a 381-byte file can stand for 9^9 strings).
    """
    memo: dict[int, tuple[int, int]] = {}
    active: set[int] = set()

    def visit(node: yaml.Node, key: str) -> tuple[int, int]:
        i = id(node)
        if i in memo:
            return memo[i]
        if i in active:
            raise DescribeError(file, key, "expected a tree; this alias stands for a value that "
                                           "contains it (a recursive alias)")
        active.add(i)
        size, height = 1, 0
        children: list[tuple[yaml.Node, str]] = []
        if isinstance(node, yaml.SequenceNode):
            children = [(c, f"{key}[{k}]") for k, c in enumerate(node.value)]
        elif isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for kn, vn in node.value:
                if kn.tag == _MERGE_TAG:  # '<<: *base' may be overridden by explicit keys
                    children.append((vn, key))
                    continue
                if not isinstance(kn, yaml.ScalarNode):
                    raise DescribeError(file, key, "expected plain keys (names); got a "
                                        f"complex key at line {kn.start_mark.line + 1}")
                k = loader.construct_object(kn)
                try:
                    hash(k)
                except TypeError:
                    raise DescribeError(file, key, f"expected plain keys (names); got {_show(k)}") from None
                if k in seen:
                    raise DescribeError(file, _join(key, k), f"duplicate key (lines {seen[k]} and "
                                        f"{kn.start_mark.line + 1}); expected every key once")
                seen[k] = kn.start_mark.line + 1
                children.append((vn, _join(key, k)))
                size += 1
        for c, ck in children:
            s, h = visit(c, ck)
            size, height = size + s, max(height, h + 1)
            if size > MAX_YAML_NODES:
                raise DescribeError(file, key, f"expected at most {MAX_YAML_NODES} YAML nodes once "
                                    "aliases are expanded; this value expands to more (an alias bomb?)")
            if height > MAX_YAML_DEPTH:
                raise DescribeError(file, key, f"expected at most {MAX_YAML_DEPTH} nested levels "
                                    "once aliases are expanded; got more")
        active.discard(i)
        memo[i] = (size, height)
        return size, height

    visit(root, "")


def load_yaml(path: Path) -> Any:
    """Read a YAML file with bounded work; refuse duplicate keys and alias bombs.

    Returns
    -------
    The document (None for an empty file).

    Raises
    ------
    DescribeError
        Naming the file and, for duplicate keys and large aliased values, the key path.
    """
    text = read_text_file(path)
    loader = _SystemLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_tree(node, loader, path)
        return loader.construct_document(node)
    except DescribeError:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise DescribeError(path, "", f"expected valid YAML{where}: "
                                      f"{getattr(exc, 'problem', None) or exc}") from None
    except (ValueError, OverflowError, RecursionError) as exc:
        # PyYAML's constructors raise these for 5000-digit integers or dates like 2020-13-45
        raise DescribeError(path, "", f"expected valid YAML values; {_clip(str(exc), 120)}") from None
    finally:
        loader.dispose()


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

    controller, options = _controller(rd, _opt(doc.get("controller")))
    _check_actuation(rd, arms, arms_node, controller)
    cg = rd.block(_opt(doc.get("codegen")), "codegen", S("codegen"))
    codegen = Codegen(rd.choice(S("codegen.real").get(cg), "codegen.real", S("codegen.real").choices))
    obj = _object(rd, doc["object"], [a.name for a in arms]) if doc.get("object") is not None else None
    holding = controller.formulation in _schema.HOLDING
    constrained = controller.formulation in _schema.CONSTRAINED
    if obj is not None and not holding:
        raise rd.fail("object", f"applies to controller.formulation {' or '.join(_schema.HOLDING)} only "
                                f"(the arms holding it); this file uses {controller.formulation}")
    if obj is not None:
        cnode = doc["object"].get("constraint")
        if cnode is not None and not constrained:
            raise rd.fail("object.constraint", f"applies to controller.formulation "
                          f"{' or '.join(_schema.CONSTRAINED)} only (the laws of an object on a surface); "
                          f"this file uses {controller.formulation}")
        if constrained:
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
            options.setdefault("internal_wrench", "free")
            _constrained_options(rd, options, _opt(doc.get("controller")) or {}, k_obj, controller.formulation)
            controller = dataclasses.replace(controller, lq=None)
    if obj is not None and obj.hinges:
        arms = _hinge_arms(rd, arms, obj, task_node)
    _torque_limits(rd, options, arms)
    if holding:
        if obj is None:
            raise rd.fail("object", f"controller.formulation {controller.formulation} needs an 'object' block")
        _closed_chain_options(rd, options, arms, obj, task)
        if constrained and mobility(arms, task.orientation == "planar") > (3 if task.orientation == "planar" else 6):
            raise rd.fail("arms", f"controller.formulation {controller.formulation} needs a non-redundant "
                          "chain (every arm exactly as many joints as the object has coordinates)")
    if controller.formulation == "leader_follower":
        _leader_follower_options(rd, options, arms, task, controller)
    # the formulation's typed options (every key was checked against the schema above); the
    # threshold's default depends on the real type, so it stays None (resolved when compiling,
    # also after a programmatic change of codegen.real), and writing the default is the same
    # description (and digest) as leaving it out
    if options.get("singular_threshold") == SINGULAR_THRESHOLD[codegen.real]:
        del options["singular_threshold"]
    controller = dataclasses.replace(controller, options=_formulation(controller.formulation).options(**options))
    task = dataclasses.replace(task, force=_force_axes(rd, task_node.get("force"), [a.name for a in arms]))
    environment = _environment(rd, doc.get("environment"), arms)
    sensors = _sensors(rd, doc.get("sensors"), arms, arms_node, path.parent)
    _check_contact(rd, task, environment, sensors, arms, controller)
    # contact keys enter the digest only where present: files without them keep theirs
    digest = _digest(name, gravity, arms, obj, task, controller, codegen,
                     *([environment, sensors] if environment or sensors else []))
    nq = sum(a.nq for a in arms)
    ny = {"zyx": 6, "none": 3, "planar": 3}[task.orientation]
    # a closed chain's object and a leader's outputs (the follower's target follows from them)
    ny *= 1 if holding or controller.formulation == "leader_follower" else len(arms)
    sim = (_simulation(rd, doc["simulate"], nq, ny, pairs=controller.formulation == "leader_follower")
           if doc.get("simulate") is not None else None)
    if constrained:
        if sim is None or sim.object_pose is None:
            raise rd.fail("simulate.object_pose", f"required by controller.formulation "
                          f"{controller.formulation}: the start pose on the surface, where the surface "
                          "and its coordinates and the sliding gains' tick are checked (002 eq. 10); "
                          "expected simulate: {object_pose: [...]}")
        _check_surface_pose(rd, obj, sim.object_pose, sim)
    if sim is not None and sim.plant_object is not None and obj is None:
        raise rd.fail("simulate.plant.object", "expected no plant object: this system holds none "
                      "(object, controller.formulation closed_chain, variable_structure or adaptive_sliding_mode)")
    if sim is not None and sim.plant_object is not None:
        _check_plant_object(rd, obj, sim.plant_object)
    if sim is not None and sim.torque_scale != 1.0 and (
            controller.formulation != "task_space" or controller.input != "torque" or environment
            or sensors or any(a.joint_stiffness is not None for a in arms)):
        raise rd.fail("simulate.torque_scale", "expected 1 here: an actuator gain is simulated for "
                      "torque-driven free arms (task_space, input torque, rigid joints, no "
                      f"environment); got {_num(sim.torque_scale)}")
    return System(name=name, gravity=gravity, arms=tuple(arms), object=obj, task=task,
                  controller=controller, codegen=codegen, path=path, digest=digest, simulation=sim,
                  environment=environment, sensors=sensors)


def _force_axes(rd: _Reader, node: Any, arms: list[str]) -> tuple[tuple[str, str], ...]:
    """``task.force``: [axis] for every arm, or {arm: [axis]}; one world axis x, y, z per arm
    (one plane per arm, one normal force).  Returns (arm, axis) pairs in arm order."""
    if node is None:
        return ()
    axes = _schema.FORCE_AXES

    def one(v: Any, key: str) -> str | None:
        if not isinstance(v, list) or len(v) > 1:
            raise rd.fail(key, f"expected a list of at most one axis ({', '.join(axes)}): one plane per "
                               f"arm exerts one normal force; got {_show(v)}")
        for i, a in enumerate(v):
            if a in ("mx", "my", "mz"):
                raise rd.fail(f"{key}[{i}]", f"'{a}': a point contact on a plane exerts no moment at the "
                              f"contact point; expected a force axis ({', '.join(axes)})")
            rd.choice(a, f"{key}[{i}]", axes)
        return v[0] if v else None

    if isinstance(node, Mapping):
        for k in node:
            if k not in arms:
                raise rd.fail(f"task.force.{k}", f"expected the name of an arm ({', '.join(arms)})")
        picked = {a: one(node[a], f"task.force.{a}") for a in arms if a in node}
    else:
        ax = one(node, "task.force")
        picked = {a: ax for a in arms}
    return tuple((a, picked[a]) for a in arms if picked.get(a) is not None)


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
        out.append(Contact(arm=arm, point=point, normal=normal / length, stiffness=num("stiffness"),
                           damping=num("damping"), contact_threshold=num("contact_threshold"), held_by=held_by))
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
                   arms: list[Arm], controller: Controller) -> None:
    """Force outputs need, per arm, a plane with a normal along the axis and a sensor; contact
    keys exist for free, torque-driven arms only (no closed-chain or motor plant has contact)."""
    if not (task.force or env or sensors):
        return
    where = "task.force" if task.force else "environment" if env else "sensors"
    if controller.formulation not in ("task_space", "leader_follower"):
        raise rd.fail(where, f"applies to controller.formulation task_space or leader_follower only; "
                             f"this file uses {controller.formulation}")
    if controller.formulation == "leader_follower":
        # 001 Fig. 3 loop 2: force feedback at the follower's hand; the leader's outputs are
        # the references' and the follower's targets, poses only
        lead = controller.options.leader
        for i, (arm, _) in enumerate(task.force):
            if arm == lead:
                raise rd.fail(f"task.force.{arm}", "expected force outputs on the follower only: "
                              "the leader's outputs are poses, which the follower's track (001 Fig. 3 loop 2)")
        for key, items in (("environment", env), ("sensors", sensors)):
            for i, e in enumerate(items):
                if e.arm == lead:
                    raise rd.fail(f"{key}[{i}].arm", "expected the follower: with leader_follower the "
                                  "force feedback is at the follower's hand (001 Fig. 3 loop 2)")
    act = _actuation(types.SimpleNamespace(arms=arms, controller=controller))
    if act != "torque":
        raise rd.fail(where, f"contact is modelled for torque-driven rigid arms; this file's arms are "
                             f"{act}-driven (controller.input torque, no joint_stiffness)")
    for arm, axis in task.force:
        c = _schema.FORCE_AXES.index(axis)
        where = "task.force" + ("" if all(task.force_axis(b.name) for b in arms) else f".{arm}")
        if task.orientation == "planar" and axis == "z":
            raise rd.fail(where, "expected x or y: the planar output is x, y, yaw")
        ct = next((e for e in env if e.arm == arm), None)
        if ct is None:
            raise rd.fail("environment", f"missing an entry for arm '{arm}': task.force makes its "
                                         f"{axis} output a contact force, which needs the surface it touches")
        if next((e for e in sensors if e.arm == arm), None) is None:
            raise rd.fail("sensors", f"missing a sensor on arm '{arm}': its force output "
                                     f"({axis}) is measured")
        # a plane on another arm turns with it: its normal is checked by the engine's rank test
        if ct.held_by is None and abs(ct.normal[c]) < 0.1:
            j = env.index(ct)
            raise rd.fail(f"environment[{j}].surface.normal", f"expected a normal with a component "
                          f"along the force axis {axis} (|n_{axis}| >= 0.1, the unit normal's); got "
                          f"{_num(float(ct.normal[c]))}: the force {axis} = n_{axis} k d cannot be steered")


def _simulation(rd: _Reader, node: Any, nq: int, ny: int, pairs: bool = False) -> Simulation:
    """The ``simulate:`` block; `pairs`: leader_follower, whose ``table`` columns are the
    leader's and the follower's errors [a, b] (a number p: [p, p]; default: Table 2 of 001's)."""
    k = "simulate"
    spec = _schema.key(k)
    S = spec.child
    node = rd.block(node, k, spec)
    sizes = {"nq": nq, "ny": ny}
    vec = lambda key: rd.values(node[key], f"{k}.{key}", S(key),
                                [sizes.get(n, n) for n in S(key).sizes]) if key in node else None
    q0 = vec("q0")
    qd0 = vec("qd0")
    rate = S("rate").get(node)
    mt = vec("move_time")
    if mt is not None and not 0 <= mt[0] < mt[1]:
        raise rd.fail(f"{k}.move_time", f"expected [t0, tf] with 0 <= t0 < tf; got {list(mt)}")
    table = node.get("table")
    most = S("table").count[1]
    if table is not None and not isinstance(table, list):
        raise rd.fail(f"{k}.table", f"expected a list of relative parameter errors; got {_show(table)}")
    if table is not None and len(table) > most:
        raise rd.fail(f"{k}.table", f"expected at most {most} parameter errors; got {len(table)}")
    perturb = lambda v, key: check_perturbation(rd.number(v, key), lambda m: rd.fail(key, m))

    def column(v: Any, key: str) -> float | tuple[float, float]:
        if isinstance(v, list):
            if not pairs:
                raise rd.fail(key, f"expected a relative parameter error (a pair [leader, follower] is for "
                                   f"controller.formulation leader_follower); got {_show(v)}")
            if len(v) != 2:
                raise rd.fail(key, f"expected [leader, follower]: two relative parameter errors; got {_show(v)}")
            return (perturb(v[0], f"{key}[0]"), perturb(v[1], f"{key}[1]"))
        p = perturb(v, key)
        return (p, p) if pairs else p

    if table is None:
        table = _schema.TABLE2_COLUMNS if pairs else tuple(S("table").default)
    else:
        table = tuple(column(v, f"{k}.table[{i}]") for i, v in enumerate(table))
    perturbation = perturb(S("perturbation").get(node), f"{k}.perturbation")
    dt = rd.value(S("dt").get(node), f"{k}.dt", S("dt"))
    duration = rd.value(S("duration").get(node), f"{k}.duration", S("duration"))
    if duration / dt > MAX_STEPS:
        raise rd.fail(f"{k}.duration", f"expected at most {MAX_STEPS} integration steps "
                      f"(duration / dt); got {_num(duration / dt)}")
    if rate is not None:
        # the unit is left out of the message: check_rate says what a rate must be
        rate = check_rate(rd.value(rate, f"{k}.rate", S("rate"), unit=""), dt,
                          lambda m: rd.fail(f"{k}.rate", m))
        if 1.0 / rate > duration:
            raise rd.fail(f"{k}.rate", f"expected a control rate of at least one tick in the run, >= "
                          f"1 / duration = {_num(float(f'{1.0 / duration:.6g}'))} Hz; got {_num(rate)} Hz")
    mt = S("move_time").default if mt is None else mt
    window = vec("window")
    if window is not None and not 0 <= window[0] < window[1] <= duration:
        raise rd.fail(f"{k}.window", f"expected [t0, t1] with 0 <= t0 < t1 <= duration "
                      f"({_num(duration)} s); got {[_num(float(v)) for v in window]}")
    torque_scale = rd.value(S("torque_scale").get(node), f"{k}.torque_scale", S("torque_scale"))
    plant_object = None
    pn = rd.block(_opt(node.get("plant")), f"{k}.plant", S("plant"))
    if pn.get("object") is not None:
        on = rd.block(pn["object"], f"{k}.plant.object", S("plant").child("object"))
        po = S("plant").child("object")
        mass = rd.value(on["mass"], f"{k}.plant.object.mass", po.child("mass")) if "mass" in on else None
        inertia = rd.inertia(on["inertia"], f"{k}.plant.object.inertia") if "inertia" in on else None
        plant_object = (mass, inertia)
    return Simulation(
        q0=np.zeros(nq) if q0 is None else q0, qd0=np.zeros(nq) if qd0 is None else qd0,
        duration=duration, dt=dt, rate=rate,
        offset=vec("offset"), move=vec("move"), object_pose=vec("object_pose"),
        move_time=(float(mt[0]), float(mt[1])), perturbation=perturbation, table=table,
        window=None if window is None else (float(window[0]), float(window[1])),
        torque_scale=float(torque_scale), plant_object=plant_object)


#: How far the plant's object (``simulate.plant.object``) may be from the controller's estimate:
#: its mass and largest principal moment at most this many times the estimate's.
PLANT_OBJECT_FACTOR = 100.0


def _check_plant_object(rd: _Reader, obj: GraspedObject, plant: tuple) -> None:
    """``simulate.plant.object``: the true object a model error away from the controller's
    estimate, its mass and largest principal moment at most PLANT_OBJECT_FACTOR times the
    estimate's (a 1e6 kg object on an estimate of 20 kg is another object: the arms cannot
    move it, and the plant's solve failed)."""
    hi = PLANT_OBJECT_FACTOR
    mass, inertia = plant
    if mass is not None and mass > hi * obj.mass:
        raise rd.fail("simulate.plant.object.mass", f"expected at most {_num(hi)} x object.mass = "
                      f"{_num(float(f'{hi * obj.mass:.6g}'))} kg (the true object a model error away from "
                      f"the controller's); got {_num(mass)}")
    if inertia is not None:
        ev_plant = np.linalg.eigvalsh(np.asarray(inertia, float))
        ev_est = np.linalg.eigvalsh(np.asarray(obj.inertia, float))
        if ev_plant.max() > hi * max(ev_est.max(), 1e-12):
            raise rd.fail("simulate.plant.object.inertia", f"expected principal moments at most {_num(hi)} "
                          f"x the largest of object.inertia ({ev_est.max():.3g} kg m^2: the true object a "
                          f"model error away from the controller's); got {ev_plant.max():.3g} kg m^2")


def check_perturbation(p: float, fail) -> float:
    """A plant parameter error p in (-1, 10]: masses and inertias become x (1 + p) > 0."""
    lo, hi = PERTURBATION
    if not (math.isfinite(p) and lo < p <= hi):
        raise fail(f"expected a relative parameter error in ({_num(lo)}, {_num(hi)}] (plant "
                   f"masses and inertias x (1 + error) must stay positive); got {_num(p)}")
    return p


def check_rate(rate: float, dt: float, fail) -> float:
    """A control rate whose period is a whole number k >= 1 of integration steps dt.

    The simulation holds each torque for k RK4 steps (zero-order hold), so the rate must be
    1/(k dt): 1000, 500, 333.33..., 250 Hz for dt = 1 ms.
    """
    per = 1.0 / (rate * dt) if math.isfinite(rate) and rate > 0 else float("nan")
    if not math.isfinite(per) or round(per) < 1 or abs(per - round(per)) > 1e-9 * max(1.0, per):
        near = [1.0 / (k * dt) for k in (max(1, math.floor(per)), max(1, math.ceil(per)))] \
            if math.isfinite(per) and per < 1e15 else [1.0 / dt]
        raise fail(f"expected a control rate whose period is a whole number k >= 1 of integration "
                   f"steps dt = {_num(dt)} s, 1/(k dt) such as "
                   f"{' or '.join(sorted({_num(float(f'{v:.6g}')) for v in near}, key=float))} Hz; "
                   f"got {_num(rate)} Hz (1/(rate dt) = {_num(float(f'{per:.6g}'))})")
    return rate


def _arm(rd: _Reader, node: Any, key: str, base_dir: Path) -> Arm:
    node = rd.block(node, key, _schema.key("arms[]"))
    name = rd.identifier(node["name"], _join(key, "name"))
    if ("dh" in node) == ("urdf" in node):
        raise rd.fail(key, "expected exactly one of 'dh' (a DH table) or 'urdf' (a URDF file)")
    base = rd.placement(node.get("base"), _join(key, "base"))
    tool = rd.placement(node.get("tool"), _join(key, "tool"))
    armature = _schema.key("arms[].armature").get(node)
    if not isinstance(armature, bool):
        raise rd.fail(_join(key, "armature"), f"expected true or false; got {_show(armature)}")
    if "dh" in node:
        for k in ("tip", "root"):
            if k in node:
                raise rd.fail(_join(key, k), "only a URDF arm has tip/root frames; a DH arm's "
                                             "tip is its last link frame (move it with 'tool')")
        dh = node["dh"]
        if isinstance(dh, str):
            if dh not in _schema.key(_DH).choices:
                near = difflib.get_close_matches(dh, builtin_tables(), n=1)
                raise rd.fail(_join(key, "dh"), f"unknown DH table '{dh}'"
                              + (f" (did you mean '{near[0]}'?)" if near else "")
                              + f"; built-in tables: {', '.join(builtin_tables())}")
            table_file = DATA / f"{dh}.yaml"
            trd = _Reader(table_file)
            conv, links = _dh_table(trd, yaml.safe_load(table_file.read_text()), "")
            joints, last = _dh_joints(trd, conv, links, "links", True, armature)
            source = f"dh:{dh}"
        else:
            conv, links = _dh_table(rd, dh, _join(key, "dh"))
            lk = _join(key, "dh") + ("" if isinstance(dh, list) else ".links")
            joints, last = _dh_joints(rd, conv, links, lk, False, armature)
            source = "dh:inline"
        first = joints[0]
        joints[0] = Joint(**{**first.__dict__, "placement": _clean(base @ first.placement)})
        arm = Arm(name=name, joints=tuple(joints), tip=_clean(last @ tool), base=base, tool=tool,
                  source=source)
    else:
        if "tip" not in node:
            raise rd.fail(_join(key, "tip"), "missing required key (the URDF frame whose pose is the output)")
        if armature:
            raise rd.fail(_join(key, "armature"), "a URDF arm takes its armature from the URDF")
        joints, tip, upath = _urdf_joints(rd, node, key, base_dir, base, tool)
        arm = Arm(name=name, joints=tuple(joints), tip=tip, base=base, tool=tool,
                  source=f"urdf:{node['urdf']}", urdf=upath, urdf_tip=node["tip"],
                  urdf_root=node.get("root"))
    return _actuators(rd, node, key, _payload(rd, node.get("payload"), _join(key, "payload"), arm))


def fold_inertia(m1: float, c1: np.ndarray, I1: np.ndarray, m2: float, c2: np.ndarray,
                 I2: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Two rigidly joined bodies as one: (mass, centre of mass, inertia about it), all in one
    frame (the parallel-axis theorem, I_c + m (|r|^2 1 - r r'))."""
    m = m1 + m2
    c = (m1 * np.asarray(c1) + m2 * np.asarray(c2)) / m
    shift = lambda r: float(r @ r) * np.eye(3) - np.outer(r, r)
    return m, c, np.asarray(I1) + m1 * shift(np.asarray(c1) - c) + np.asarray(I2) + m2 * shift(np.asarray(c2) - c)


def _payload(rd: _Reader, node: Any, key: str, arm: Arm) -> Arm:
    """``arms[].payload``: the load's inertia folded into the last joint's body."""
    if node is None:
        return arm
    S = _schema.key
    node = rd.block(node, key, S("arms[].payload"))
    mass = rd.value(node["mass"], _join(key, "mass"), S("arms[].payload.mass"))
    com = rd.values(S("arms[].payload.com").get(node), _join(key, "com"), S("arms[].payload.com"))
    inertia = rd.inertia(node["inertia"], _join(key, "inertia")) if "inertia" in node else np.zeros((3, 3))
    R, p = arm.tip[:3, :3], arm.tip[:3, 3]
    last = arm.joints[-1]
    m, c, I = fold_inertia(last.mass, last.com, last.inertia, mass, R @ com + p, R @ inertia @ R.T)
    joints = arm.joints[:-1] + (Joint(**{**last.__dict__, "mass": m, "com": c, "inertia": _clean(I)}),)
    return dataclasses.replace(arm, joints=joints, payload=(mass, com, inertia))


_MOTORS = "arms[].motors"
#: The smallest motor constants (SI units) a file may give, above the schema's 0 (issue 24):
#: below them the motor's equations leave double precision (an inductance of 5e-324 is 1 / 0).
MIN_MOTOR = {"rotor_inertia": 1e-12, "torque_constant": 1e-9, "back_emf": 1e-9, "resistance": 1e-9,
             "inductance": 1e-9}
#: The softest joint spring, N m/rad (N/m).
MIN_JOINT_STIFFNESS = 1e-3
#: The thinnest boundary layer of the sliding laws (controller.sliding.boundary,
#: controller.adaptation.boundary).
MIN_BOUNDARY = 1e-9
_MOTOR_KEYS = _schema.key(_MOTORS).items.names
NEEDS = {"flexible": ("gear", "rotor_inertia"),
         "voltage": ("gear", "rotor_inertia", "torque_constant", "back_emf", "resistance", "inductance")}
"""The motor keys each actuation's model uses (:func:`mac.laws.actuation`)."""


def _actuators(rd: _Reader, node: Mapping, key: str, arm: Arm) -> Arm:
    """`arm` with its ``motors`` and ``joint_stiffness`` (``arms[].motors``,
    ``arms[].joint_stiffness``); which keys a model needs is checked by
    :func:`_check_actuation` once the controller block is read."""
    motors = _motors(rd, node.get("motors"), _join(key, "motors"), arm.nq)
    stiffness = None
    if node.get("joint_stiffness") is not None:
        ks = _schema.key("arms[].joint_stiffness")
        k = _join(key, "joint_stiffness")
        v = node["joint_stiffness"]
        stiffness = rd.values(v, k, ks, (arm.nq,)) if isinstance(v, list) else \
            np.full(arm.nq, rd.value(v, k, ks))
        if np.any(stiffness < MIN_JOINT_STIFFNESS):
            i = int(np.argmax(stiffness < MIN_JOINT_STIFFNESS))
            raise rd.fail(k + (f"[{i}]" if isinstance(v, list) else ""),
                          f"expected a number in [{_num(MIN_JOINT_STIFFNESS)}, {_num(_schema.MAX_STIFFNESS)}] "
                          "N m/rad: the flexible-joint law divides by K (its gains grow as 1 / K); got "
                          f"{_num(float(stiffness[i]))}")
    if _schema.key("arms[].armature").get(node) is True and (motors or stiffness is not None):
        raise rd.fail(_join(key, "armature"), "expected armature: false with motors or "
                      "joint_stiffness: their rotor inertia is the motors' rotor_inertia (G^2 Jm "
                      "would be counted twice)")
    if arm.urdf is not None and (motors or stiffness is not None) and any(j.armature for j in arm.joints):
        raise rd.fail(_join(key, "motors" if motors else "joint_stiffness"),
                      f"the URDF gives the joints an armature ({', '.join(_num(j.armature) for j in arm.joints)}"
                      " kg m^2) and the motors' rotor_inertia would count it twice; expected a "
                      "URDF without armature")
    return dataclasses.replace(arm, motors=motors, joint_stiffness=stiffness)


def _motors(rd: _Reader, node: Any, key: str, n: int) -> Motors | None:
    """``arms[].motors``: a built-in table's name, a list of one mapping per joint, or one
    mapping for every joint; a key is given for every joint or for none."""
    if node is None:
        return None
    spec = _schema.key(_MOTORS)
    source = "inline"
    if isinstance(node, str):
        if node not in spec.choices:
            near = difflib.get_close_matches(node, spec.choices, n=1)
            raise rd.fail(key, f"unknown motor table '{_clip(node, 40)}'"
                          + (f" (did you mean '{near[0]}'?)" if near else "")
                          + f"; built-in motor tables: {', '.join(spec.choices)}")
        table_file = DATA / f"{node}{_schema.MOTOR_SUFFIX}.yaml"
        table = yaml.safe_load(table_file.read_text())["motors"]
        if len(table) != n:
            raise rd.fail(key, f"the motor table '{node}' has {len(table)} motors; expected one "
                               f"per joint of this arm ({n})")
        trd = _Reader(table_file)
        entries = [(trd, m, f"motors[{i}]") for i, m in enumerate(table)]
        source = f"builtin:{node}"
    elif isinstance(node, Mapping):
        entries = [(rd, node, key)] * n
    elif isinstance(node, list):
        if len(node) != n:
            raise rd.fail(key, f"expected {n} motor mappings (one per joint) or one mapping for "
                               f"every joint; got a list of {len(node)}")
        entries = [(rd, m, f"{key}[{i}]") for i, m in enumerate(node)]
    else:
        raise rd.fail(key, "expected a motor table's name, a list of mappings (one per joint) or "
                           f"one mapping for every joint; got {_show(node)}")
    item = spec.items
    cols: dict[str, list[float | None]] = {k: [] for k in _MOTOR_KEYS}
    checked: dict[int, Mapping] = {}
    for r, m, k in entries:
        if id(m) not in checked:  # one mapping for every joint is read once
            m = r.block(m, k, item)
            checked[id(m)] = {c.name: r.value(m[c.name], _join(k, c.name), c) if c.name in m else
                              (None if c.default is _schema.NO_DEFAULT else float(c.default))
                              for c in item.children}
            for c, lo in MIN_MOTOR.items():
                v = checked[id(m)].get(c)
                if v is not None and v < lo and not (c == "inductance" and v == 0):
                    unit = item.child(c).unit
                    raise r.fail(_join(k, c), f"expected a number in [{_num(lo)}, {_num(_schema.MAX_MOTOR)}] "
                                 f"{unit}" + (" or 0 (no electrical state)" if c == "inductance" else "")
                                 + f": smaller, the motor's equations (kt ke / R, 1 / L) leave double "
                                 f"precision; got {_num(v)}")
            if checked[id(m)]["gear"] == 0:
                raise r.fail(_join(k, "gear"), "expected a non-zero gear ratio (motor angle = "
                                               "gear x joint angle); got 0")
        for c, v in checked[id(m)].items():
            cols[c].append(v)
    for c, vs in cols.items():
        if any(v is None for v in vs) and any(v is not None for v in vs):
            i = vs.index(None)
            r, _, k = entries[i]
            raise r.fail(_join(k, c), f"missing: {c} is given for other joints of this arm; "
                                      "expected it for every joint or for none")
    arr = {c: None if vs[0] is None else np.array(vs, dtype=float) for c, vs in cols.items()}
    return Motors(**arr, source=source)


def _check_actuation(rd: _Reader, arms: list[Arm], arm_nodes: list, controller: Controller) -> None:
    """Flexible joints in every arm or in none, torque-driven; the actuation supported by the
    formulation (the law registry, :data:`mac.laws.REGISTRY`); the motor keys its model uses."""
    flexible = [a.joint_stiffness is not None for a in arms]
    if any(flexible) and not all(flexible):
        i, j = flexible.index(False), flexible.index(True)
        raise rd.fail(f"arms[{i}].joint_stiffness", f"missing: arm '{arms[j].name}' has flexible "
                      "joints (joint_stiffness); expected every arm flexible or none")
    if any(flexible) and controller.input == "voltage":
        raise rd.fail("controller.input", "expected torque with flexible joints (joint_stiffness): "
                      "their model is driven by the link-side motor torque; the voltage law is for "
                      "rigid joints")
    act = _actuation(types.SimpleNamespace(arms=arms, controller=controller))
    form = controller.formulation
    if act not in _laws.actuations_of(form):
        where = "controller.input" if act == "voltage" else "arms[0].joint_stiffness"
        has = [f for f in _laws.formulations() if act in _laws.actuations_of(f)]
        alt = "input: torque" if act == "voltage" else "rigid joints (no joint_stiffness)"
        raise rd.fail(where, f"the {act} law exists for controller.formulation "
                      f"{' and '.join(has) or 'none'} only; this file uses {form} "
                      f"(expected {' or '.join(has + [alt])})")
    if act == "torque":
        return
    why = "controller.input voltage needs" if act == "voltage" else "flexible joints (joint_stiffness) need"
    for i, a in enumerate(arms):
        if a.motors is None:
            raise rd.fail(f"arms[{i}].motors", f"missing: {why} every arm's motors with "
                          f"{', '.join(NEEDS[act])}")
        for c in NEEDS[act]:
            if getattr(a.motors, c) is None:
                where = f"arms[{i}].motors" + ("[0]" if isinstance(arm_nodes[i]["motors"], list) else "")
                raise rd.fail(_join(where, c), f"missing: {why} the motors' {c} (every joint's)")


def _controller(rd: _Reader, node: Any) -> tuple[Controller, dict[str, Any]]:
    """The controller block, and its formulation's options as checked so far (a dict that
    :func:`_torque_limits` and :func:`_closed_chain_options` complete)."""
    S = _schema.key
    node = rd.block(node, "controller", S("controller"))
    fs = S("controller.formulation")
    form = rd.choice(fs.get(node), "controller.formulation", fs.choices)
    ins = S("controller.input")
    act_in = rd.choice(ins.get(node), "controller.input", ins.choices)
    num = lambda n, path, **b: rd.value(S(path).get(n), path, S(path), **b)
    explicit = None
    if isinstance(node.get("poles"), list):
        explicit = _pole_list(rd, node["poles"])
        poles: Mapping[str, Any] = {}
    elif node.get("poles") is not None and not isinstance(node.get("poles"), Mapping):
        raise rd.fail("controller.poles", "expected a mapping with keys zeta, omega_n or a list of "
                                          f"poles (rad/s); got {_show(node['poles'])}")
    else:
        poles = rd.block(_opt(node.get("poles")), "controller.poles", S("controller.poles"))
    zeta = num(poles, "controller.poles.zeta")
    omega = num(poles, "controller.poles.omega_n")
    lq = None
    if "lq" not in node or node["lq"] is not None:
        if node.get("lq") is False:
            raise rd.fail("controller.lq", "expected a mapping {q, r, horizon}; write 'lq: null' to "
                                           "switch the LQ loop off")
        lq = _lq_block(rd, _opt(node.get("lq")), "controller.lq")
    extra = {k: node[k] for k in node if k not in ("formulation", "input", "poles", "lq")}
    for k in extra:  # an option of the other formulation would be silently ignored
        if k in _FORMULATION_ONLY and form not in _FORMULATION_ONLY[k]:
            raise rd.fail(f"controller.{k}", f"applies to controller.formulation "
                          f"{' or '.join(_FORMULATION_ONLY[k])} only; this file uses {form} (remove the key)")
    if "null_damping" in extra:
        extra["null_damping"] = num(extra, "controller.null_damping")
    if "period" in extra:
        extra["period"] = num(extra, "controller.period")
    if "force_integral" in extra:
        fi = extra["force_integral"]
        if not isinstance(fi, bool):
            raise rd.fail("controller.force_integral", f"expected true or false; got {_show(fi)}")
        if fi and explicit is not None:
            raise rd.fail("controller.force_integral", "expected poles {zeta, omega_n} with the force "
                          "integral (its channel has one pole more than the list gives)")
    if "hold_compensation" in extra:
        hc = extra["hold_compensation"]
        if not isinstance(hc, bool):
            raise rd.fail("controller.hold_compensation", f"expected true or false; got {_show(hc)}")
    if "singular_threshold" in extra:
        ts = S("controller.singular_threshold")
        th = num(extra, "controller.singular_threshold")
        if th >= ts.range.hi:
            raise rd.fail("controller.singular_threshold", "expected a conditioning threshold in "
                          f"{ts.range.text()} (about sigma_min / sigma_max of the decoupling matrix); got {th:g}")
        extra["singular_threshold"] = th
    return Controller(formulation=form, zeta=zeta, omega_n=omega, lq=lq, input=act_in,
                      poles=explicit), extra


def _lq_block(rd: _Reader, node: Any, key: str) -> dict[str, Any]:
    """An LQ loop's weights ``{q, r, horizon[, q_rate]}`` (``controller.lq``, and the
    coordinator's ``controller.coordinator``: 001 eq. 14-16 and 30-31), q / r bounded."""
    S = _schema.key
    n = rd.block(node, key, S(key))
    num = lambda k: rd.value(S(f"{key}.{k}").get(n), f"{key}.{k}", S(f"{key}.{k}"))
    lq = {"q": num("q"), "r": num("r"), "horizon": None if n.get("horizon") is None else num("horizon")}
    if n.get("q_rate") is not None:  # only where given: files without it keep their digest
        lq["q_rate"] = num("q_rate")
        if lq["q_rate"] > LQ_RATIO_MAX * lq["r"]:
            raise rd.fail(f"{key}.q_rate", f"expected q_rate / r <= {_num(LQ_RATIO_MAX)}; "
                          f"got q_rate / r = {_num(lq['q_rate'] / lq['r'])}")
    if lq["q"] > LQ_RATIO_MAX * lq["r"]:
        raise rd.fail(key, f"expected q / r <= {_num(LQ_RATIO_MAX)} (LQ gains up to "
                      f"about sqrt(q / r) = 1e6, a well-conditioned Riccati solve); got "
                      f"q / r = {_num(lq['q'] / lq['r'])}")
    return lq


def _pole_list(rd: _Reader, node: list) -> tuple[float | tuple[float, float], ...]:
    """``controller.poles: [p1, ..., pr]``: real poles, or [re, im] pairs of complex ones with
    their conjugates (as :func:`mac.design.parse_poles` takes them), every real part < 0."""
    spec = _schema.key("controller.poles")
    item = spec.items
    lo, most = spec.count
    if not lo <= len(node) <= most:
        raise rd.fail("controller.poles", f"expected a list of {lo} to {most} poles (one per "
                      f"integrator of a channel); got {len(node)}")
    out: list[float | tuple[float, float]] = []
    for i, p in enumerate(node):
        k = f"controller.poles[{i}]"
        if isinstance(p, list):
            re, im = (float(v) for v in rd.values(p, k, item))
        else:
            re, im = rd.value(p, k, item), 0.0
        if not re < 0:
            raise rd.fail(k, f"expected a pole in the open left half-plane (real part < 0, a "
                             f"stable channel); got {_num(re)}" + (f" + {_num(im)}j" if im else ""))
        out.append((re, im) if im else re)
    from .design import parse_poles  # SciPy and python-control: only for a pole list
    try:
        parse_poles(out, len(out))
    except ValueError as exc:
        raise rd.fail("controller.poles", f"expected complex poles in conjugate pairs; {exc}") from None
    return tuple(out)


def mobility(arms: Sequence[Arm], planar: bool) -> int:
    """Kutzbach-Grubler count of m arms rigidly holding one object (000, eq. 1-2).

    Links: the ground, every arm link and the object, n = 2 + sum n_i; joints: every arm
    joint (one degree of freedom each) and m rigid grasps (none), j = sum n_i + m; so
    ``M = lambda (n - 1 - j) + sum f_i = lambda (1 - m) + sum n_i`` with lambda = 6 in space
    and 3 in the plane.  Two 6-joint arms and an object give 6 (001, "Coordinated control of
    indistinguished arms"); two 7-joint arms give 8, the object pose and two freedoms of
    self-motion (a redundant chain).
    """
    lam = 3 if planar else 6
    return lam * (1 - len(arms)) + sum(a.nq for a in arms)


def _torque_limits(rd: _Reader, extra: dict[str, Any], arms: list[Arm]) -> None:
    """controller.torque_limits: true (the arms' data: tau_max of DH rows, URDF effort limits)
    or a list of limits per joint (N m / N); saturates the output with a status bit."""
    ts = _schema.key("controller.torque_limits")
    tl = ts.get(extra)
    extra.pop("torque_limits", None)
    if tl is False or tl is None:
        return
    nq = sum(a.nq for a in arms)
    if tl is True:
        # a hinge grasp's passive joint has no actuator: any positive limit (its torque is 0)
        vals = [1.0 if j.passive else j.motor.get("tau_max") for a in arms for j in a.joints]
        missing = [f"{a.name}.{j.name}" for a in arms for j in a.joints if not j.passive
                   and (not j.motor.get("tau_max") or not np.isfinite(j.motor["tau_max"]))]
        if missing:
            raise rd.fail("controller.torque_limits", "true needs a torque limit for every joint "
                          f"(DH 'tau_max' or URDF effort); missing for {', '.join(missing)}; "
                          "or give a list of limits")
        lim = np.array(vals, dtype=float)
    else:
        # |limit| bounded first, the sign checked below with its own message
        lim = rd.vector(tl, "controller.torque_limits", (nq,), hi=ts.range.hi, unit=ts.unit)
    if np.any(lim <= 0):
        raise rd.fail("controller.torque_limits", f"expected positive limits; got {lim.tolist()}")
    extra["torque_limits"] = lim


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


def hinge_wrench_basis(obj: GraspedObject, arm: str) -> np.ndarray:
    """The wrenches a grasp transmits, object-frame axes at the grasp point, as the columns of
    a (6, 6) or (6, 5) matrix: every wrench for a rigid grasp, all but the moment about the
    axis for a hinge."""
    if arm not in obj.hinges:
        return np.eye(6)
    u = obj.grasps[arm][:3, :3] @ obj.hinges[arm]
    E = np.linalg.svd(np.eye(3) - np.outer(u, u))[0][:, :2]  # an orthonormal basis of u's complement
    out = np.zeros((6, 5))
    out[:3, :3], out[3:, 3:] = np.eye(3), E
    return out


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


def _object(rd: _Reader, node: Any, arm_names: list[str]) -> GraspedObject:
    S = _schema.key
    node = rd.block(node, "object", S("object"))
    mass = rd.value(node["mass"], "object.mass", S("object.mass"))
    com = rd.values(S("object.com").get(node), "object.com", S("object.com"))
    inertia = rd.inertia(node["inertia"], "object.inertia")
    g = node["grasps"]
    if not isinstance(g, Mapping):
        raise rd.fail("object.grasps", f"expected a mapping arm name -> placement; got {_show(g)}")
    grasps, hinges = {}, {}
    gspec = S("object.grasps").values
    for k in g:
        if k not in arm_names:
            raise rd.fail(f"object.grasps.{k}", f"expected the name of an arm ({', '.join(arm_names)})")
        node_k = g[k]
        if isinstance(node_k, Mapping) and "joint" in node_k:
            node_k = dict(rd.block(node_k, f"object.grasps.{k}", gspec))
            joint = node_k.pop("joint")
            if joint is not None:
                js = gspec.child("joint")
                joint = rd.block(joint, f"object.grasps.{k}.joint", js)
                axis = rd.values(joint["axis"], f"object.grasps.{k}.joint.axis", js.child("axis"))
                n = float(np.linalg.norm(axis))
                if not n > 1e-9:
                    raise rd.fail(f"object.grasps.{k}.joint.axis", "expected a non-zero axis (the hinge's "
                                  f"direction in the tip frame); got {axis.tolist()}")
                hinges[k] = axis / n
        grasps[k] = rd.placement(node_k, f"object.grasps.{k}")
    for a in arm_names:
        if a not in grasps:
            raise rd.fail(f"object.grasps.{a}", f"missing: every arm needs a grasp (arm '{a}')")
    return GraspedObject(mass=mass, com=com, inertia=inertia, grasps=grasps, hinges=hinges)


def _constraint(rd: _Reader, node: Any, task: Task, ny: int) -> SurfaceConstraint:
    """``object.constraint``: Phi and the motion coordinates, parsed and checked as expressions
    in the pose names (their independence is checked where a pose is known: mac.model)."""
    S = _schema.key
    k = "object.constraint"
    node = rd.block(node, k, S(k))
    names = ("x", "y", "yaw") if task.orientation == "planar" else ("x", "y", "z", "yaw", "pitch", "roll")
    allowed = ", ".join(names)

    def expr(v: Any, key: str) -> str:
        if not isinstance(v, str):
            raise rd.fail(key, f"expected an expression in {allowed} (a string); got {_show(v)}")
        try:
            e = parse_expression(v, names)
        except ValueError as exc:
            raise rd.fail(key, f"expected an expression in {allowed}: {exc}") from None
        if not e.free_symbols:
            raise rd.fail(key, f"expected an expression of the pose ({allowed}); '{_clip(v, 40)}' is a constant")
        return v

    surface = expr(node["surface"], f"{k}.surface")
    point = rd.values(S(f"{k}.point").get(node), f"{k}.point", S(f"{k}.point"))
    coords = node["coordinates"]
    if not isinstance(coords, list) or len(coords) != ny - 1:
        raise rd.fail(f"{k}.coordinates", f"expected a list of {ny - 1} expressions (the object's "
                      f"{ny} pose coordinates less the one Phi = 0 takes); got {_show(coords)}")
    coordinates = tuple(expr(c, f"{k}.coordinates[{i}]") for i, c in enumerate(coords))
    max_force = None if "max_force" not in node else rd.value(node["max_force"], f"{k}.max_force",
                                                              S(f"{k}.max_force"))
    return SurfaceConstraint(surface=surface, point=point, coordinates=coordinates, names=names,
                             max_force=max_force)


#: The neighbourhood of the start where ``object.constraint``'s expressions are checked: the
#: contact point within this many metres, the object's angles within this many radians (3 deg).
SURFACE_REACH = (0.05, 0.05)
#: The largest magnitude Phi, its first and second derivatives, a coordinate and its first and
#: second derivatives may take in that neighbourhood (SI units): a surface past it is one that
#: overflows a few cm from the start (cosh(900 x) is 1.7e19 5 cm away), not one to slide on.
SURFACE_MAX_VALUE = 1e6


def _surface_points(names: Sequence[str], start: Sequence[float]) -> np.ndarray:
    """The start, steps of 1 mm, 1 cm and SURFACE_REACH along each pose name both ways, and 64
    seeded points in the box of SURFACE_REACH around it: (n, len(names))."""
    reach = np.array([SURFACE_REACH[0] if n in ("x", "y", "z") else SURFACE_REACH[1] for n in names])
    k = len(names)
    pts = [np.zeros(k)]
    for frac in (0.02, 0.2, 1.0):
        for i in range(k):
            for sign in (1.0, -1.0):
                d = np.zeros(k)
                d[i] = sign * frac * reach[i]
                pts.append(d)
    box = np.random.default_rng(24).uniform(-1.0, 1.0, (64, k)) * reach
    return np.asarray(start, dtype=float) + np.vstack([np.array(pts), box])


def _surface_functions(exprs: Sequence[sp.Expr], syms: Sequence[sp.Symbol]) -> list:
    """NumPy functions of the expressions (None where one holds a constant zoo, NaN or oo,
    or cannot be made)."""
    bad = (sp.zoo, sp.nan, sp.oo, -sp.oo)
    out = []
    for e in exprs:
        f = None
        if not any(e.has(b) for b in bad):
            with contextlib.suppress(Exception):
                f = sp.lambdify(list(syms), e, modules="numpy")
        out.append(f)
    return out


def _surface_values(funcs: Sequence, pts: np.ndarray) -> np.ndarray:
    """Every function at every point, (len(funcs), n) complex; NaN where one cannot be
    evaluated (no function, a numerical error)."""
    out = np.full((len(funcs), len(pts)), np.nan, dtype=complex)
    for i, f in enumerate(funcs):
        if f is None:
            continue
        try:
            with np.errstate(all="ignore"), _warnings_off():
                v = np.asarray(f(*pts.T), dtype=complex)
            out[i] = np.broadcast_to(v, (len(pts),))
        except Exception:  # noqa: BLE001 - anything that cannot be evaluated is refused below
            pass
    return out


@contextlib.contextmanager
def _warnings_off():
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def _check_surface_pose(rd: _Reader, obj: GraspedObject, pose: np.ndarray, sim: "Simulation | None" = None) -> None:
    """simulate.object_pose on the surface (|Phi| < 1e-9: 002 eq. 10, the object starts in
    contact), and there the coordinates independent of Phi and of each other (002 eq. 12: the
    Jacobian of [Phi; r_p] in the pose non-singular); the normal of Phi with a position part
    (the contact force is a force, not a moment).  Around the start (SURFACE_REACH) Phi, the
    coordinates and their first and second derivatives are real, finite and at most
    SURFACE_MAX_VALUE: a domain error (sqrt of a negative, log of 0), a pole (tan at pi/2, x/0)
    or an overflow a few cm away is refused at its key, not met by the controller.  With
    `sim`, the same holds at 20 poses along ``simulate.offset`` + ``simulate.move`` (the
    reference's motion coordinates, solved on the surface by Newton from the start): a surface
    that overflows where the move takes the object ((x**64)**64 past |x| = 1.2) is refused."""
    c = obj.constraint
    phi, coords, syms = c.expressions()
    p = np.asarray(pose, dtype=float)
    ang = [p[2], 0.0, 0.0] if len(p) == 3 else list(p[3:])
    R = _rot("z", ang[0]) @ _rot("y", ang[1]) @ _rot("x", ang[2])
    pos = np.r_[p[:2], 0.0] if len(p) == 3 else p[:3]
    pc = pos + R @ c.point
    vals = dict(zip(c.names, [pc[0], pc[1], ang[0]] if len(p) == 3 else [*pc, *ang]))
    start = np.array([vals[sym.name] for sym in syms])
    k = len(syms)
    rows = [(phi, "object.constraint.surface", c.surface)] + [
        (e, f"object.constraint.coordinates[{i}]", t) for i, (e, t) in enumerate(zip(coords, c.coordinates))]
    funcs = []
    for e, _, _ in rows:
        grad = [sp.diff(e, s) for s in syms]
        hess = [sp.diff(g, s) for i, g in enumerate(grad) for s in syms[i:]]
        funcs.append(_surface_functions([e, *grad, *hess], syms))
    reach = f"within {SURFACE_REACH[0]:g} m and {SURFACE_REACH[1]:g} rad of simulate.object_pose"

    def check(pts: np.ndarray, where: str) -> np.ndarray:
        """Refuse a non-finite, complex or too large value at `pts`; the values, (rows, 1 + k + ..., n)."""
        at = lambda j: ", ".join(f"{sym.name} = {pts[j][i]:.4g}" for i, sym in enumerate(syms))
        out = []
        for (e, key, text), fs in zip(rows, funcs):
            v = _surface_values(fs, pts)
            for part, block in (("its value", v[:1]), ("its gradient", v[1:1 + k]),
                                ("its second derivatives", v[1 + k:])):
                ok = np.isfinite(block.real) & np.isfinite(block.imag) & (
                    np.abs(block.imag) <= 1e-12 * np.maximum(1.0, np.abs(block.real)))
                if not ok.all():
                    j = int(np.argmin(ok.all(axis=0)))
                    w = block[:, j][~ok[:, j]][0]
                    got = "not finite" if not (np.isfinite(w.real) and np.isfinite(w.imag)) else f"complex ({w:.3g})"
                    raise rd.fail(key, f"expected an expression real and finite with its derivatives {where} "
                                  f"(the controller evaluates them there); '{_clip(text, 40)}': {part} is {got} "
                                  f"at {at(j)}")
                big = np.abs(block.real).max(axis=0)
                if big.max() > SURFACE_MAX_VALUE:
                    j = int(np.argmax(big))
                    raise rd.fail(key, f"expected an expression whose value and derivatives are at most "
                                  f"{SURFACE_MAX_VALUE:g} in magnitude {where}; '{_clip(text, 40)}': {part} "
                                  f"reaches {big[j]:.3g} at {at(j)}")
            out.append(v.real)
        return np.array(out)

    v = check(_surface_points([sym.name for sym in syms], start), reach)
    J0 = v[:, 1:1 + k, 0]
    v0 = v[0, 0, 0]
    if not abs(v0) < 1e-9:
        raise rd.fail("simulate.object_pose", f"expected a pose on the surface {c.surface} = 0 "
                      f"(|Phi| < 1e-9: the object starts in contact); got Phi = {v0:.3g}")
    npos = np.linalg.norm([J0[0, i] for i, sym in enumerate(syms) if sym.name in ("x", "y", "z")])
    if not npos > 1e-9 * max(1.0, np.linalg.norm(J0[0])):
        raise rd.fail("object.constraint.surface", "expected a surface of the contact point's position: at "
                      f"simulate.object_pose grad Phi has no x, y{', z' if k == 6 else ''} part "
                      f"('{_clip(c.surface, 40)}' there depends on the angles alone), so its normal force "
                      "would be a moment")
    # the Jacobian in the pose names (the contact point moves with the pose's position)
    sv = np.linalg.svd(J0, compute_uv=False)
    if not sv[-1] > 1e-9 * max(sv[0], 1.0):
        raise rd.fail("object.constraint.coordinates", "expected coordinates independent of Phi and of "
                      "each other on the surface (002 eq. 12); at simulate.object_pose the Jacobian of "
                      f"[Phi, {', '.join(c.coordinates)}] is singular")
    if sim is None or (sim.move is None and sim.offset is None):
        return
    # along the reference: [Phi; r_p] = [0; r_p0 + offset + s move], s in (0, 1], by Newton
    delta0 = np.zeros(k - 1) if sim.offset is None else np.asarray(sim.offset, float)[:k - 1]
    delta1 = np.zeros(k - 1) if sim.move is None else np.asarray(sim.move, float)[:k - 1]
    r0 = v[:, 0, 0]
    y = start.copy()
    value_and_grad = [fs[:1 + k] for fs in funcs]
    for frac in np.linspace(0.0, 1.0, 21):
        target = r0 + np.r_[0.0, delta0 + frac * delta1]
        for _ in range(30):
            vg = np.array([_surface_values(fs, y[None, :])[:, 0].real for fs in value_and_grad])
            if not np.all(np.isfinite(vg)):
                break
            try:
                step = np.linalg.solve(vg[:, 1:], target - vg[:, 0])
            except np.linalg.LinAlgError:
                break
            y = y + step
            if np.abs(step).max() < 1e-12 * max(1.0, np.abs(y).max()):
                break
        where = (f"along simulate.offset and simulate.move (at {frac:.0%} of the move, where the "
                 "reference takes the object)")
        check(y[None, :], where)  # a point Newton could not reach is checked where it stopped
        if not np.all(np.isfinite(y)):
            return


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


def _hinge_arms(rd: _Reader, arms: list[Arm], obj: GraspedObject, task_node: Mapping) -> list[Arm]:
    """The arms with their hinge grasps' passive joints appended (:func:`hinged_arm`)."""
    orientation = _schema.key("task.orientation").get(task_node)
    for i, a in enumerate(arms):
        if a.name not in obj.hinges:
            continue
        where = f"object.grasps.{a.name}.joint"
        if orientation != "zyx":
            raise rd.fail(where, f"a hinge grasp needs task.orientation zyx (the object's full pose); "
                                 f"this file uses {orientation}")
        if a.motors is not None or a.joint_stiffness is not None:
            raise rd.fail(where, f"a hinge grasp needs a rigid, torque-driven arm; arm '{a.name}' has "
                                 "motors or joint_stiffness")
    return [hinged_arm(a, obj.hinges[a.name]) if a.name in obj.hinges else a for a in arms]


def hinged_arm(arm: Arm, axis: np.ndarray) -> Arm:
    """`arm` with a hinge grasp's passive revolute joint appended at its tip frame (about
    `axis`, tip-frame axes, through the tip's origin), massless; the new tip frame is the
    joint's frame, which the object's grasp frame follows (001, eq. 32: theta_7 between
    the end effector and the object)."""
    j = Joint(name=f"{arm.name}_hinge", kind="revolute", axis=np.asarray(axis, dtype=float),
              placement=np.asarray(arm.tip, dtype=float), mass=0.0, com=np.zeros(3),
              inertia=np.zeros((3, 3)), passive=True)
    return dataclasses.replace(arm, joints=tuple(arm.joints) + (j,), tip=np.eye(4))


def _is_default(v: Any, f: dataclasses.Field) -> bool:
    if f.default_factory is not dataclasses.MISSING:  # an empty mapping (object.hinges)
        return isinstance(v, Mapping) and not v and not f.default_factory()
    return v is f.default or (isinstance(v, (str, tuple, bool, float)) and v == f.default)


def _digest(*parts: Any) -> str:
    """SHA-256 of every number that reaches the model, rounded to 15 significant digits."""
    def norm(x: Any) -> Any:
        if isinstance(x, np.ndarray):
            return [norm(v) for v in x.tolist()]
        if isinstance(x, float):
            return float(f"{x:.15g}")
        if isinstance(x, (list, tuple)):
            return [norm(v) for v in x]
        if isinstance(x, Mapping):
            return {str(k): norm(v) for k, v in sorted(x.items(), key=lambda kv: str(kv[0]))}
        if isinstance(x, Path):
            return x.name
        if hasattr(x, "__dataclass_fields__"):
            return {k: norm(getattr(x, k)) for k, f in x.__dataclass_fields__.items()
                    if not (f.metadata.get("digest") == "omit default" and _is_default(getattr(x, k), f))}
        return x
    blob = json.dumps(norm(list(parts)), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()


def plausible_force(system: "System") -> float:
    """10 m g (N): m the total mass of the arms' bodies (payloads folded in) and of the object,
    g = max(|gravity|, 9.81 m/s^2); the base of the sensors' default plausible ranges
    (``sensors[].max_force``, ``object.constraint.max_force``, mac.schema)."""
    m = sum(j.mass for a in system.arms for j in a.joints)
    if system.object is not None:
        m += system.object.mass
    g = max(float(np.linalg.norm(system.gravity)), 9.81)
    return 10.0 * m * g


def plausible_wrench(system: "System", sensor: "Sensor") -> tuple[float, float]:
    """(max_force N, max_moment N m) of a wrist sensor: its keys, or the defaults
    10 (m g + k 0.01 m) and max_force x 1 m (k the stiffest contact of the sensor's arm)."""
    f = sensor.max_force
    if f is None:
        k = max([c.stiffness for c in system.environment if c.arm == sensor.arm], default=0.0)
        f = plausible_force(system) + 10.0 * k * 0.01
    return float(f), float(sensor.max_moment if sensor.max_moment is not None else f * 1.0)


def plausible_normal_force(system: "System") -> float:
    """``object.constraint.max_force`` (N), default 10 m g."""
    c = system.object.constraint
    return float(c.max_force) if c.max_force is not None else plausible_force(system)
