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
import difflib
import hashlib
import json
import keyword
import math
import os
import sysconfig
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import sympy as sp
import yaml

__all__ = [
    "DescribeError", "Placement", "Joint", "Arm", "GraspedObject", "Task", "Controller",
    "Simulation", "Codegen", "System", "load_system", "builtin_tables", "parse_expression", "resolve_urdf",
    "urdf_chain_model",
]

DATA = Path(__file__).with_name("data")
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary".split())


class DescribeError(ValueError):
    """Bad input: names the file, the key path and what was expected.

    Parameters
    ----------
    file : str
        The file that holds the bad value.
    key : str
        Dotted key path inside the file (``arms[1].dh.links[0].m``).
    expected : str
        What the key should have held, and what it held.
    """

    def __init__(self, file: str | os.PathLike, key: str, expected: str) -> None:
        self.file, self.key, self.expected = str(file), key, expected
        super().__init__(f"{self.file}: {key or '<top level>'}: {expected}")


# ----------------------------------------------------------------------------- expressions

_FUNCTIONS = {"sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "asin": sp.asin, "acos": sp.acos,
              "atan": sp.atan, "atan2": sp.atan2, "sqrt": sp.sqrt, "exp": sp.exp, "log": sp.log,
              "abs": sp.Abs, "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh}
_CONSTANTS = {"pi": sp.pi, "e": sp.E, "deg": sp.pi / 180}
def _power(a: sp.Expr, b: sp.Expr) -> sp.Expr:
    """a ** b, refusing constant exponents that SymPy would expand for ever (9**9**9)."""
    if b.is_number and abs(float(b)) > 64:
        raise ValueError(f"exponent {b} is too large (|exponent| <= 64)")
    return a ** b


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
            return _BINOPS[type(node.op)](walk(node.left), walk(node.right))
        if isinstance(node, ast.Name):
            if node.id in names:
                return names[node.id]
            if node.id in _CONSTANTS:
                return _CONSTANTS[node.id]
            raise ValueError(f"unknown name '{node.id}'")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in _FUNCTIONS and not node.keywords:
            return _FUNCTIONS[node.func.id](*[walk(a) for a in node.args])
        raise ValueError(f"'{ast.unparse(node)}' is not allowed in an expression")

    if len(text) > 500:
        raise ValueError(f"an expression of {len(text)} characters is too long (500 at most)")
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
    """
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    grasps: Mapping[str, np.ndarray]


@dataclass(frozen=True)
class Task:
    """Task output: ``orientation`` is 'zyx' (position + ZYX Euler angles), 'none'
    (position only) or 'planar' (x, y and the rotation about z, for planar arms)."""
    orientation: str = "zyx"


@dataclass(frozen=True)
class Controller:
    """Controller options (see DESIGN.md); `extra` keeps the formulation-specific keys."""
    formulation: str = "task_space"
    zeta: float = 1.0
    omega_n: float = 10.0
    lq: Mapping[str, Any] | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)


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
    """
    q0: np.ndarray
    qd0: np.ndarray
    duration: float = 2.0
    dt: float = 1e-3
    rate: float | None = 1000.0
    offset: np.ndarray | None = None
    move: np.ndarray | None = None
    move_time: tuple[float, float] = (0.0, 1.0)
    perturbation: float = 0.0
    table: tuple[float, ...] = (0.0, -0.05, 0.05, -0.1, 0.1, -0.2, 0.2, -0.3, 0.3)
    object_pose: np.ndarray | None = None


@dataclass(frozen=True)
class Codegen:
    """Code generation options: ``real`` is 'double' or 'float'."""
    real: str = "double"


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

    @property
    def nq(self) -> int:
        return sum(a.nq for a in self.arms)


# ----------------------------------------------------------------------------- reading


class _Reader:
    """Typed access to a YAML tree that reports the file and the key path on error."""

    def __init__(self, file: str | os.PathLike) -> None:
        self.file = str(file)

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

    def number(self, node: Any, key: str, *, positive: bool = False,
               nonnegative: bool = False) -> float:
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
        if positive and v <= 0:
            raise self.fail(key, f"expected a positive number; got {v:g}")
        if nonnegative and v < 0:
            raise self.fail(key, f"expected a number >= 0; got {v:g}")
        return v

    def vector(self, node: Any, key: str, sizes: Sequence[int]) -> np.ndarray:
        if not isinstance(node, (list, tuple)) or len(node) not in sizes:
            want = " or ".join(str(s) for s in sizes)
            raise self.fail(key, f"expected a list of {want} numbers; got {_show(node)}")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(node)])

    def choice(self, node: Any, key: str, options: Sequence[str]) -> str:
        if node not in options:
            raise self.fail(key, f"expected one of {', '.join(map(str, options))}; got {_show(node)}")
        return node

    def identifier(self, node: Any, key: str) -> str:
        if not isinstance(node, str) or not node.isidentifier() or not node.isascii() \
                or node in C_KEYWORDS or keyword.iskeyword(node):
            raise self.fail(key, "expected a C identifier (letters, digits and '_', not starting "
                                 f"with a digit, not a keyword); got {_show(node)}")
        return node

    def placement(self, node: Any, key: str) -> np.ndarray:
        if node is None:
            return np.eye(4)
        node = self.mapping(node, key, ("xyz", "rpy"))
        xyz = self.vector(node.get("xyz", [0, 0, 0]), _join(key, "xyz"), (3,))
        rpy = self.vector(node.get("rpy", [0, 0, 0]), _join(key, "rpy"), (3,))
        return Placement(tuple(xyz), tuple(rpy)).matrix

    def inertia(self, node: Any, key: str, *, definite: bool = True) -> np.ndarray:
        """[Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] -> symmetric (3, 3)."""
        v = self.vector(node, key, (3, 6))
        ixy, ixz, iyz = v[3:] if len(v) == 6 else (0.0, 0.0, 0.0)
        inertia = np.array([[v[0], ixy, ixz], [ixy, v[1], iyz], [ixz, iyz, v[2]]])
        check_inertia(inertia, lambda what: self.fail(key, what), definite=definite)
        return inertia


def check_inertia(inertia: np.ndarray, fail, *, definite: bool = True) -> None:
    """Raise ``fail(message)`` unless `inertia` (3, 3) is symmetric positive (semi)definite."""
    eig = np.linalg.eigvalsh(inertia)
    scale = max(1.0, float(np.max(np.abs(eig))))
    if definite and eig.min() <= 1e-12 * scale:
        raise fail(f"expected a positive definite inertia tensor; its eigenvalues are "
                   f"{', '.join(f'{e:.4g}' for e in eig)} kg m^2")
    if not definite and eig.min() < -1e-12 * scale:
        raise fail(f"expected a positive semidefinite inertia tensor; its eigenvalues are "
                   f"{', '.join(f'{e:.4g}' for e in eig)} kg m^2")


def _opt(node: Any) -> Any:
    """An optional block: absent or null means its defaults; anything else is checked as given."""
    return {} if node is None else node


def _join(key: str, k: Any) -> str:
    return f"{key}.{k}" if key else str(k)


def _show(node: Any) -> str:
    text = repr(node)
    return text if len(text) < 60 else text[:57] + "..."


# ----------------------------------------------------------------------------- DH tables

def builtin_tables() -> list[str]:
    """Names of the built-in DH tables (``mac/data/*.yaml``)."""
    return sorted(p.stem for p in DATA.glob("*.yaml"))


_DH_LINK_KEYS = ("joint", "a", "d", "alpha", "theta", "offset", "m", "r", "I",
                 "Jm", "G", "B", "Tc", "qlim", "tau_max")


def _dh_table(rd: _Reader, node: Any, key: str) -> tuple[str, list[Mapping]]:
    """Return (convention, links) from a DH table mapping or a list of standard rows."""
    if isinstance(node, list):
        if not node:
            raise rd.fail(key, "expected a non-empty list of DH rows")
        return "standard", node
    node = rd.mapping(node, key, ("name", "source", "convention", "links"), ("links",))
    conv = rd.choice(node.get("convention", "standard"), _join(key, "convention"),
                     ("standard", "modified"))
    links = node["links"]
    if not isinstance(links, list) or not links:
        raise rd.fail(_join(key, "links"), f"expected a non-empty list of DH rows; got {_show(links)}")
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
    for i, row in enumerate(links):
        k = f"{key}[{i}]"
        row = rd.mapping(row, k, _DH_LINK_KEYS, ("a", "alpha", "m", "r", "I"))
        kind = rd.choice(row.get("joint", "revolute"), _join(k, "joint"), ("revolute", "prismatic"))
        num = lambda name, default=0.0: rd.number(row.get(name, default), _join(k, name))
        a, alpha, offset = num("a"), num("alpha"), num("offset")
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
        mass = rd.number(row["m"], _join(k, "m"), nonnegative=trusted, positive=not trusted)
        r = rd.vector(row["r"], _join(k, "r"), (3,))
        inertia = rd.inertia(row["I"], _join(k, "I"), definite=not trusted)
        # inertial data are in link frame i = joint frame i * post
        Rp, pp = post[:3, :3], post[:3, 3]
        motor = {name: row[name] for name in ("Jm", "G", "B", "Tc", "tau_max") if name in row}
        for name in ("Jm", "G", "B"):
            if name in motor:
                motor[name] = rd.number(motor[name], _join(k, name))
        if "Tc" in motor:
            motor["Tc"] = tuple(rd.vector(motor["Tc"], _join(k, "Tc"), (2,)))
        if "tau_max" in motor:
            motor["tau_max"] = rd.number(motor["tau_max"], _join(k, "tau_max"), positive=True)
        qlim = tuple(rd.vector(row["qlim"], _join(k, "qlim"), (2,))) if "qlim" in row else None
        arm_val = 0.0
        if armature:
            if "Jm" not in motor or "G" not in motor:
                raise rd.fail(k, "armature: true needs the motor inertia 'Jm' and gear ratio 'G'")
            arm_val = motor["Jm"] * motor["G"] ** 2  # rotor inertia reflected through the gear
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
    for key in ("purelib", "platlib"):
        p = Path(sysconfig.get_paths()[key]) / "cmeel.prefix" / "share"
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
        p = (base_dir / uri).resolve()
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


def urdf_chain_model(path: Path, tip: str, root: str | None, fail) -> tuple[Any, int, Any]:
    """Parse a URDF with Pinocchio and keep only the root -> tip chain.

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
        full = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
        raise fail("urdf", f"Pinocchio could not parse {path}: {exc}") from None
    names = [f.name for f in full.frames]
    for key, frame in (("tip", tip), ("root", root)):
        if frame is not None and not full.existFrame(frame):
            near = difflib.get_close_matches(frame, names, n=3)
            raise fail(key, f"frame '{frame}' is not in {path.name}"
                            + (f" (close: {', '.join(near)})" if near else ""))

    def ancestors(j: int) -> list[int]:
        out = []
        while j > 0:
            out.append(j)
            j = full.parents[j]
        return out

    tip_joint = full.frames[full.getFrameId(tip)].parentJoint
    root_joint = full.frames[full.getFrameId(root)].parentJoint if root else 0
    above_root = set(ancestors(root_joint))
    chain = [j for j in reversed(ancestors(tip_joint)) if j not in above_root]
    if root and root_joint not in (0,) and root_joint not in ancestors(tip_joint):
        raise fail("root", f"frame '{root}' is not between the URDF root and tip '{tip}'")
    if not chain:
        raise fail("tip", f"no moving joint between root '{root or full.names[0]}' and tip '{tip}'")
    for j in chain:
        if _pin_joint_kind(full.joints[j]) is None:
            raise fail("urdf", f"joint '{full.names[j]}' of {path.name} is of type "
                               f"{full.joints[j].shortname()}; supported: revolute, continuous, "
                               "prismatic (and fixed, merged into the parent)")
    lock = [j for j in range(1, full.njoints) if j not in chain]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    root_M = data.oMf[model.getFrameId(root)] if root else pin.SE3.Identity()
    return model, model.getFrameId(tip), root_M


def _urdf_joints(rd: _Reader, node: Mapping, key: str, base_dir: Path, base: np.ndarray,
                 tool: np.ndarray) -> tuple[list[Joint], np.ndarray, Path]:
    try:
        path = resolve_urdf(str(node["urdf"]), base_dir)
    except (FileNotFoundError, ValueError, OSError) as exc:
        raise rd.fail(_join(key, "urdf"), f"expected an existing URDF file; {exc}") from None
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
        if inertia.mass <= 0:
            raise rd.fail(jk, f"expected a positive mass for the body of joint '{model.names[j]}'"
                              f"; got {inertia.mass:g} kg")
        check_inertia(np.array(inertia.inertia), lambda what: rd.fail(jk, what))
        placement = model.jointPlacements[j].homogeneous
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

_TOP_KEYS = ("name", "gravity", "arms", "object", "task", "controller", "codegen", "simulate")
_ARM_KEYS = ("name", "dh", "urdf", "tip", "root", "base", "tool", "armature")
_CONTROLLER_KEYS = ("formulation", "poles", "lq", "load_weights", "internal_wrench",
                    "singular_threshold", "torque_limits", "null_damping")
FORMULATIONS = ("task_space", "closed_chain")


def load_system(path: str | os.PathLike) -> System:
    """Read a system file.

    Parameters
    ----------
    path : str or PathLike
        YAML system file (DESIGN.md, "System file"); relative paths inside it are relative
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
    try:
        text = path.read_text()
    except OSError as exc:
        raise DescribeError(path, "", f"expected a readable system file; {exc.strerror}") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise DescribeError(path, "", f"expected valid YAML{where}: "
                                      f"{getattr(exc, 'problem', exc)}") from None
    return system_from_dict(doc, path)


def system_from_dict(doc: Any, path: Path) -> System:
    """Build a :class:`System` from an already loaded YAML tree (see :func:`load_system`)."""
    rd = _Reader(path)
    doc = rd.mapping(doc, "", _TOP_KEYS, ("name", "arms"))
    name = rd.identifier(doc["name"], "name")
    gravity = rd.vector(doc.get("gravity", [0, 0, -9.81]), "gravity", (3,))
    arms_node = doc["arms"]
    if not isinstance(arms_node, list) or not arms_node:
        raise rd.fail("arms", f"expected a non-empty list of arms; got {_show(arms_node)}")
    arms = []
    for i, a in enumerate(arms_node):
        arms.append(_arm(rd, a, f"arms[{i}]", path.parent))
    seen: set[str] = set()
    for i, a in enumerate(arms):
        if a.name in seen:
            raise rd.fail(f"arms[{i}].name", f"expected a unique arm name; '{a.name}' is repeated")
        seen.add(a.name)

    task_node = rd.mapping(_opt(doc.get("task")), "task", ("orientation",))
    task = Task(rd.choice(task_node.get("orientation", "zyx"), "task.orientation",
                          ("zyx", "none", "planar")))
    controller = _controller(rd, _opt(doc.get("controller")))
    cg = rd.mapping(_opt(doc.get("codegen")), "codegen", ("real",))
    codegen = Codegen(rd.choice(cg.get("real", "double"), "codegen.real", ("double", "float")))
    obj = _object(rd, doc["object"], [a.name for a in arms]) if doc.get("object") is not None else None
    controller = _torque_limits(rd, controller, arms)
    if controller.formulation == "closed_chain":
        if obj is None:
            raise rd.fail("object", "controller.formulation closed_chain needs an 'object' block")
        controller = _closed_chain_options(rd, controller, arms, obj, task)
    digest = _digest(name, gravity, arms, obj, task, controller, codegen)
    nq = sum(a.nq for a in arms)
    ny = {"zyx": 6, "none": 3, "planar": 3}[task.orientation]
    ny *= 1 if controller.formulation == "closed_chain" else len(arms)
    sim = _simulation(rd, doc["simulate"], nq, ny) if doc.get("simulate") is not None else None
    return System(name=name, gravity=gravity, arms=tuple(arms), object=obj, task=task,
                  controller=controller, codegen=codegen, path=path, digest=digest, simulation=sim)


def _simulation(rd: _Reader, node: Any, nq: int, ny: int) -> Simulation:
    k = "simulate"
    node = rd.mapping(node, k, ("q0", "qd0", "object_pose", "duration", "dt", "rate", "offset",
                                "move", "move_time", "perturbation", "table"))
    vec = lambda key, n: rd.vector(node[key], f"{k}.{key}", (n,)) if key in node else None
    q0 = vec("q0", nq)
    qd0 = vec("qd0", nq)
    rate = node.get("rate", 1000.0)
    mt = vec("move_time", 2)
    if mt is not None and not 0 <= mt[0] < mt[1]:
        raise rd.fail(f"{k}.move_time", f"expected [t0, tf] with 0 <= t0 < tf; got {list(mt)}")
    table = node.get("table")
    if table is not None and not isinstance(table, list):
        raise rd.fail(f"{k}.table", f"expected a list of relative parameter errors; got {_show(table)}")
    for i, v in enumerate(table or []):
        if rd.number(v, f"{k}.table[{i}]") <= -1:
            raise rd.fail(f"{k}.table[{i}]", f"expected an error > -1 (plant parameters x (1 + error)); got {v}")
    if "perturbation" in node and rd.number(node["perturbation"], f"{k}.perturbation") <= -1:
        raise rd.fail(f"{k}.perturbation", "expected a value > -1 (plant parameters x (1 + value))")
    dt = rd.number(node.get("dt", 1e-3), f"{k}.dt", positive=True)
    if rate is not None:
        per = 1.0 / (rd.number(rate, f"{k}.rate", positive=True) * dt)
        if abs(per - round(per)) > 1e-9 or round(per) < 1:
            raise rd.fail(f"{k}.rate", f"expected a control period that is a whole number of "
                          f"integration steps dt = {dt:g} s; 1/(rate dt) = {per:g}")
    return Simulation(
        q0=np.zeros(nq) if q0 is None else q0, qd0=np.zeros(nq) if qd0 is None else qd0,
        duration=rd.number(node.get("duration", 2.0), f"{k}.duration", positive=True),
        dt=rd.number(node.get("dt", 1e-3), f"{k}.dt", positive=True),
        rate=None if rate is None else rd.number(rate, f"{k}.rate", positive=True),
        offset=vec("offset", ny), move=vec("move", ny), object_pose=vec("object_pose", ny),
        move_time=(0.0, 1.0) if mt is None else (float(mt[0]), float(mt[1])),
        perturbation=rd.number(node.get("perturbation", 0.0), f"{k}.perturbation"),
        table=Simulation.table if table is None else
        tuple(rd.number(v, f"{k}.table[{i}]") for i, v in enumerate(table)))


def _arm(rd: _Reader, node: Any, key: str, base_dir: Path) -> Arm:
    node = rd.mapping(node, key, _ARM_KEYS, ("name",))
    name = rd.identifier(node["name"], _join(key, "name"))
    if ("dh" in node) == ("urdf" in node):
        raise rd.fail(key, "expected exactly one of 'dh' (a DH table) or 'urdf' (a URDF file)")
    base = rd.placement(node.get("base"), _join(key, "base"))
    tool = rd.placement(node.get("tool"), _join(key, "tool"))
    armature = node.get("armature", False)
    if not isinstance(armature, bool):
        raise rd.fail(_join(key, "armature"), f"expected true or false; got {_show(armature)}")
    if "dh" in node:
        for k in ("tip", "root"):
            if k in node:
                raise rd.fail(_join(key, k), "only a URDF arm has tip/root frames; a DH arm's "
                                             "tip is its last link frame (move it with 'tool')")
        dh = node["dh"]
        if isinstance(dh, str):
            if dh not in builtin_tables():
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
        return Arm(name=name, joints=tuple(joints), tip=_clean(last @ tool), base=base, tool=tool,
                   source=source)
    if "tip" not in node:
        raise rd.fail(_join(key, "tip"), "missing required key (the URDF frame whose pose is the output)")
    if armature:
        raise rd.fail(_join(key, "armature"), "a URDF arm takes its armature from the URDF")
    joints, tip, upath = _urdf_joints(rd, node, key, base_dir, base, tool)
    return Arm(name=name, joints=tuple(joints), tip=tip, base=base, tool=tool,
               source=f"urdf:{node['urdf']}", urdf=upath, urdf_tip=node["tip"], urdf_root=node.get("root"))


def _controller(rd: _Reader, node: Any) -> Controller:
    node = rd.mapping(node, "controller", _CONTROLLER_KEYS)
    form = rd.choice(node.get("formulation", "task_space"), "controller.formulation", FORMULATIONS)
    poles = rd.mapping(_opt(node.get("poles")), "controller.poles", ("zeta", "omega_n"))
    zeta = rd.number(poles.get("zeta", 1.0), "controller.poles.zeta", positive=True)
    omega = rd.number(poles.get("omega_n", 10.0), "controller.poles.omega_n", positive=True)
    lq = None
    if "lq" not in node or node["lq"] is not None:
        if node.get("lq") is False:
            raise rd.fail("controller.lq", "expected a mapping {q, r, horizon}; write 'lq: null' to "
                                           "switch the LQ loop off")
        lqn = rd.mapping(_opt(node.get("lq")), "controller.lq", ("q", "r", "horizon"))
        lq = {"q": rd.number(lqn.get("q", 100.0), "controller.lq.q", nonnegative=True),
              "r": rd.number(lqn.get("r", 0.01), "controller.lq.r", positive=True),
              "horizon": None if lqn.get("horizon") is None else
              rd.number(lqn["horizon"], "controller.lq.horizon", positive=True)}
    extra = {k: node[k] for k in node if k not in ("formulation", "poles", "lq")}
    if "null_damping" in extra:
        extra["null_damping"] = rd.number(extra["null_damping"], "controller.null_damping", nonnegative=True)
    if "singular_threshold" in extra:
        th = rd.number(extra["singular_threshold"], "controller.singular_threshold", positive=True)
        if th >= 1:
            raise rd.fail("controller.singular_threshold", "expected a conditioning threshold in (0, 1) "
                          f"(min/max |pivot| of the decoupling matrix); got {th:g}")
        extra["singular_threshold"] = th
    return Controller(formulation=form, zeta=zeta, omega_n=omega, lq=lq, extra=extra)


def mobility(arms: Sequence[Arm], planar: bool) -> int:
    """Kutzbach-Grubler count of m arms rigidly holding one object (000, eq. 1-2).

    Links: the ground, every arm link and the object, n = 2 + sum n_i; joints: every arm
    joint (one degree of freedom each) and m rigid grasps (none), j = sum n_i + m; so
    ``M = lambda (n - 1 - j) + sum f_i = lambda (1 - m) + sum n_i`` with lambda = 6 in space
    and 3 in the plane.  Two 6-joint arms and an object give 6 (001, "Coordinated control of
    indistinguished arms").
    """
    lam = 3 if planar else 6
    return lam * (1 - len(arms)) + sum(a.nq for a in arms)


def _torque_limits(rd: _Reader, c: Controller, arms: list[Arm]) -> Controller:
    """controller.torque_limits: true (the arms' data: tau_max of DH rows, URDF effort limits)
    or a list of limits per joint (N m / N); saturates the output with a status bit."""
    tl = c.extra.get("torque_limits", False)
    if tl is False or tl is None:
        return c
    nq = sum(a.nq for a in arms)
    if tl is True:
        vals = [j.motor.get("tau_max") for a in arms for j in a.joints]
        missing = [f"{a.name}.{j.name}" for a in arms for j in a.joints
                   if not j.motor.get("tau_max") or not np.isfinite(j.motor["tau_max"])]
        if missing:
            raise rd.fail("controller.torque_limits", "true needs a torque limit for every joint "
                          f"(DH 'tau_max' or URDF effort); missing for {', '.join(missing)}; "
                          "or give a list of limits")
        lim = np.array(vals, dtype=float)
    else:
        lim = rd.vector(tl, "controller.torque_limits", (nq,))
    if np.any(lim <= 0):
        raise rd.fail("controller.torque_limits", f"expected positive limits; got {lim.tolist()}")
    return Controller(formulation=c.formulation, zeta=c.zeta, omega_n=c.omega_n, lq=c.lq,
                      extra={**c.extra, "torque_limits": lim})


def _closed_chain_options(rd: _Reader, c: Controller, arms: list[Arm], obj: GraspedObject,
                          task: Task) -> Controller:
    """Check the chain's mobility against the outputs; read load weights and internal wrench."""
    ny = {"zyx": 6, "none": 3, "planar": 3}[task.orientation]
    mob = mobility(arms, task.orientation == "planar")
    if task.orientation == "none" or mob != ny:
        raise rd.fail("task.orientation" if task.orientation == "none" else "arms",
                      f"the closed chain has mobility {mob} (Kutzbach-Grubler: "
                      f"{3 if task.orientation == 'planar' else 6}(1 - {len(arms)}) + "
                      f"{sum(a.nq for a in arms)} joints) but the object pose has "
                      f"{ny if task.orientation != 'none' else 3} outputs; expected equal "
                      "(6 for zyx, 3 for planar; position-only outputs leave the object's "
                      "rotation uncontrolled)")
    for i, a in enumerate(arms):
        if a.nq != ny:
            raise rd.fail(f"arms[{i}]", f"arm '{a.name}' has {a.nq} joints; in a closed chain every "
                          f"arm needs exactly {ny} (one per object coordinate: the object pose must "
                          "fix its joint angles)")
    nu = sum(a.nq for a in arms)
    extra = dict(c.extra)
    w = extra.get("load_weights", 1.0)
    if isinstance(w, (int, float, str)) and not isinstance(w, bool):
        w = [w] * nu
    weights = rd.vector(w, "controller.load_weights", (nu,))
    if np.any(weights <= 0):
        raise rd.fail("controller.load_weights", f"expected positive weights; got {list(weights)}")
    extra["load_weights"] = weights
    iw = extra.get("internal_wrench", None)
    if iw == "free":
        extra["internal_wrench"] = "free"
    else:
        iw = rd.mapping(_opt(iw), "controller.internal_wrench", [a.name for a in arms])
        wrench = {a.name: rd.vector(iw.get(a.name, [0] * 6), f"controller.internal_wrench.{a.name}", (6,))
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
    return Controller(formulation=c.formulation, zeta=c.zeta, omega_n=c.omega_n, lq=c.lq, extra=extra)


def _object(rd: _Reader, node: Any, arm_names: list[str]) -> GraspedObject:
    node = rd.mapping(node, "object", ("mass", "com", "inertia", "grasps"),
                      ("mass", "inertia", "grasps"))
    mass = rd.number(node["mass"], "object.mass", positive=True)
    com = rd.vector(node.get("com", [0, 0, 0]), "object.com", (3,))
    inertia = rd.inertia(node["inertia"], "object.inertia")
    g = node["grasps"]
    if not isinstance(g, Mapping):
        raise rd.fail("object.grasps", f"expected a mapping arm name -> placement; got {_show(g)}")
    grasps = {}
    for k in g:
        if k not in arm_names:
            raise rd.fail(f"object.grasps.{k}", f"expected the name of an arm ({', '.join(arm_names)})")
        grasps[k] = rd.placement(g[k], f"object.grasps.{k}")
    for a in arm_names:
        if a not in grasps:
            raise rd.fail(f"object.grasps.{a}", f"missing: every arm needs a grasp (arm '{a}')")
    return GraspedObject(mass=mass, com=com, inertia=inertia, grasps=grasps)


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
            return {k: norm(getattr(x, k)) for k in x.__dataclass_fields__}
        return x
    blob = json.dumps(norm(list(parts)), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()
