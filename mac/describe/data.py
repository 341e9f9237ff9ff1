"""The described system as plain data: the dataclasses later stages read (:class:`System` and its
parts), its digest, and the plausible ranges derived from it."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import sympy as sp

from .. import schema as _schema
from ..errors import DescribeError
from .. import laws as _laws
from ..laws import LawOptions
from .expressions import parse_expression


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
        ``dh:<table>`` / ``dh:inline`` / ``urdf:<path>`` / ``mjcf:<path>``.
    urdf, mjcf : Path or None
        The arm's URDF or MJCF file (at most one).
    urdf_tip, urdf_root : str or None
        The tip and root frames of either file.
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
    # issue 29's: absent, the digests of DH and URDF arms are as they were
    mjcf: Path | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)

    @property
    def nq(self) -> int:
        return len(self.joints)

    @property
    def file(self) -> Path | None:
        """The URDF or MJCF file the chain was read from (None for a DH arm)."""
        return self.urdf if self.urdf is not None else self.mjcf

    @property
    def file_format(self) -> str | None:
        """``"urdf"``, ``"mjcf"`` or None (a DH arm): the `fmt` of
        :func:`mac.describe.urdf_chain_model`."""
        return "urdf" if self.urdf is not None else "mjcf" if self.mjcf is not None else None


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
        object's angles) and the time t (s; a surface that moves, :attr:`timed`); with several
        constraints the first, Phi_1.
    point : ndarray (3,)
        The contact point in the object frame, m.
    coordinates : tuple of str
        The motion coordinates r_p on the surface (ny - k expressions in the same names).
    names : tuple of str
        ``x, y, yaw`` (planar) or ``x, y, z, yaw, pitch, roll``.
    more_surfaces : tuple of str
        Phi_2 ... Phi_k of ``object.constraint.surfaces`` (k > 1 simultaneous constraints,
        002 eq. 10-12 with Phi in R^k: an object along an edge or in a corner); () for one.
    """
    surface: str
    point: np.ndarray
    coordinates: tuple[str, ...]
    names: tuple[str, ...]
    max_force: float | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)
    more_surfaces: tuple[str, ...] = field(default=(), metadata=_DIGEST_OMITS_DEFAULT)

    @property
    def surfaces(self) -> tuple[str, ...]:
        """Phi_1 ... Phi_k, the k constraints the object is held on."""
        return (self.surface, *self.more_surfaces)

    @property
    def k(self) -> int:
        """The number of constraints k (and of normal forces f_n1 ... f_nk)."""
        return 1 + len(self.more_surfaces)

    @property
    def timed(self) -> bool:
        """A constraint moves with time: t appears in a Phi_i (Phi(p, t) = 0, 002 eq. 10)."""
        t = sp.Symbol("t", real=True)
        return any(t in parse_expression(e, (*self.names, "t")).free_symbols for e in self.surfaces)

    def expressions(self) -> "tuple[sp.Expr, list[sp.Expr], list[sp.Symbol]]":
        """Phi (the first constraint), the coordinates and the symbols, as SymPy expressions."""
        phis, coords, syms = self.all_expressions()
        return phis[0], coords, syms

    def all_expressions(self) -> "tuple[list[sp.Expr], list[sp.Expr], list[sp.Symbol]]":
        """Phi_1 ... Phi_k, the coordinates and the symbols, as SymPy expressions (a Phi_i may
        hold the time t, the symbol ``Symbol("t", real=True)``, not among the symbols)."""
        phis = [parse_expression(e, (*self.names, "t")) for e in self.surfaces]
        coords = [parse_expression(c, self.names) for c in self.coordinates]
        syms = [sp.Symbol(n, real=True) for n in self.names]
        return phis, coords, syms


@dataclass(frozen=True)
class Task:
    """Task output: ``orientation`` is 'zyx' (position + ZYX Euler angles), 'none'
    (position only) or 'planar' (x, y and the rotation about z, for planar arms); ``force``
    the (arm, axis) pairs whose pose component is a contact force (x, y, z) or moment (mx, my,
    mz) instead (``task.force``, 001 eq. 18, 000 eq. 20-25); ``frame`` the task frame (4, 4),
    fixed in the world, in which the outputs and the force axes are expressed (``task.frame``;
    None: the world frame), or with ``frame_on`` 'tool' fixed in each arm's tip frame
    (``task.frame.fixed_to``); ``weights`` the (axis, W_p, W_F) of 000 eq. 21's diagonal weights
    beyond the selection (``task.weights``; an axis of ``force`` without one is (0, 1))."""
    orientation: str = _schema.key("task.orientation").default
    force: tuple[tuple[str, str], ...] = field(default=(), metadata=_DIGEST_OMITS_DEFAULT)
    frame: np.ndarray | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)
    frame_on: str = field(default="world", metadata=_DIGEST_OMITS_DEFAULT)
    weights: tuple[tuple[str, float, float], ...] = field(default=(), metadata=_DIGEST_OMITS_DEFAULT)

    @property
    def on_tool(self) -> bool:
        """The task frame is carried by each arm's tip (``task.frame.fixed_to: tool``)."""
        return self.frame is not None and self.frame_on == "tool"

    def weight(self, axis: str) -> tuple[float, float]:
        """(W_p, W_F) of a task.force axis's row (000 eq. 21): (0, 1), the force alone, unless
        ``task.weights`` gives it."""
        return next(((wp, wf) for a, wp, wf in self.weights if a == axis), (0.0, 1.0))

    def force_axis(self, arm: str) -> str | None:
        """The axis (x, y or z of the task frame) of `arm`'s force output (``task.force``), or None."""
        return next((ax for a, ax in self.force if a == arm and ax in _schema.FORCE_AXES), None)

    def wrench_axes(self, arm: str) -> tuple[str, ...]:
        """Every force and moment axis of `arm` in ``task.force``, in file order."""
        return tuple(ax for a, ax in self.force if a == arm)

    def axis(self, c: int) -> np.ndarray:
        """The task frame's unit axis c (0, 1, 2) in world coordinates (3,) for a frame fixed
        in the world; in the tip frame for one on the tool (:meth:`axis_at` turns it)."""
        return np.eye(3)[:, c] if self.frame is None else np.asarray(self.frame)[:3, c]

    def axis_at(self, c: int, R_tip: Any) -> Any:
        """The task frame's axis c in world coordinates with the tip's world rotation `R_tip`
        (3, 3), SX or ndarray: R_tip R_frame e_c on the tool (it turns with the tip), else
        :meth:`axis` (a constant)."""
        if not self.on_tool:
            return self.axis(c)
        if isinstance(R_tip, np.ndarray):
            return R_tip @ self.axis(c)
        import casadi as ca  # only for a symbolic rotation (the model's)
        return ca.mtimes(R_tip, ca.DM(self.axis(c)))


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
    expression : str or None
        A curved surface instead of the plane (``environment[].surface.expression``): Phi(x, y,
        z) of the tip's world position, Phi > 0 in free space; point and normal are then NaN
        (the penetration -Phi / |grad Phi| and normal grad Phi / |grad Phi| are the tip's).
    face : (a, b) or None
        A flat tool face (m) along the tip frame's x and y (``environment[].face.size``): the
        plane then exerts the tilt's moment too (a face contact), else nothing but the force
        at the tip origin (a point contact).
    force_from : str
        'sensor' (a wrist sensor, ``sensors[]``) or 'joint_torques': the measured wrench is
        estimated from the joint torques the contact causes, F = (J J')^-1 J tau_s.
    """
    arm: str
    point: np.ndarray
    normal: np.ndarray
    stiffness: float
    damping: float
    contact_threshold: float
    held_by: str | None = None
    face: tuple[float, float] | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)
    expression: str | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)
    force_from: str = field(default="sensor", metadata=_DIGEST_OMITS_DEFAULT)

    @property
    def joint_torques(self) -> bool:
        """The measured wrench is estimated from the arm's joint torques (``force_from:
        joint_torques``, 001 eq. 17-19) instead of read by a wrist sensor."""
        return self.force_from == "joint_torques"

    @property
    def rotational_stiffness(self) -> tuple[float, float]:
        """k_rx, k_ry (N m/rad): the face's tilt stiffness about its x and y, k b^2 / 12 and
        k a^2 / 12 (springs k / (a b) per unit area over the a x b face, ``environment[].face``)."""
        a, b = self.face
        return self.stiffness * b * b / 12.0, self.stiffness * a * a / 12.0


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
    # the default formulation's options, from its law
    options: LawOptions = field(default_factory=lambda: _laws.formulation(Controller.formulation).options())
    input: str = field(default=_schema.key("controller.input").default, metadata=_DIGEST_OMITS_DEFAULT)
    poles: tuple[float | tuple[float, float], ...] | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)


@dataclass(frozen=True)
class Measurement:
    """``simulate.measurement``: what the controller reads instead of the plant's exact state.

    Attributes
    ----------
    noise : dict of str to float
        Standard deviation of the white noise on each reading, per state group (``q`` rad or
        m, ``qd`` rad/s or m/s, ``i`` A, ``theta`` rad, ``theta_d`` rad/s); absent: none.
    encoder : int
        Counts per revolution of the link-side encoders (0: no quantization).
    delay : int
        Ticks between a reading and the tick that uses it.
    seed : int
        Seed of the noise.
    """
    noise: dict = field(default_factory=dict)
    encoder: int = 0
    delay: int = 0
    seed: int = 0


@dataclass(frozen=True)
class Plan:
    """``simulate.plan``: how the move is planned (:mod:`mac.planning`; 001, eq. 35-38).

    Attributes
    ----------
    orientation : str
        'euler' (each angle a coordinate) or 'shortest' (one fixed axis per frame, eq. 38).
    via : ndarray (m, ny)
        Via points, displacements from the start (m, rad); m may be 0.
    limits : dict or None
        'velocity', 'acceleration', 'jerk' -> ndarray (ny,) (m/s^k, rad/s^k), those given;
        None: the move lasts move_time.
    start : float
        With limits: the move's start, s.
    fractions : tuple of float
        ``via_fractions``: where each via point is passed, u in (0, 1); empty: equal fractions.
    """
    orientation: str = "euler"
    via: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    limits: "dict[str, np.ndarray] | None" = None
    start: float = 0.0
    fractions: tuple = ()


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
    plant_stiffness : float
        ``simulate.plant.joint_stiffness``: the plant's springs are K (1 + plant_stiffness).
    measurement : Measurement or None
        ``simulate.measurement``: noise, quantization and delay of the readings (None: the
        controller reads the plant's exact state).
    plan : Plan or None
        ``simulate.plan``: orientation path, via points, limits (None: the straight
        rest-to-rest move over move_time).
    reference : (ndarray (N,), ndarray (N, m + 1, ny)) or None
        ``simulate.reference``: the file's times (s) and outputs with m given derivatives
        (:func:`mac.planning.read_reference_csv`); None: offset, move and plan.
    reference_file : str or None
        The file's path as resolved (for messages).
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
    table: tuple = tuple(_schema.key("simulate.table").default)  # floats; two arms compared (pairs): (a, b)
    object_pose: np.ndarray | None = None
    window: tuple[float, float] | None = None
    torque_scale: float = _schema.key("simulate.torque_scale").default
    plant_object: "tuple[float, np.ndarray] | None" = None
    plant_stiffness: float = 0.0
    measurement: Measurement | None = None
    plan: Plan | None = None
    reference: "tuple[np.ndarray, np.ndarray] | None" = None
    reference_file: str | None = None


@dataclass(frozen=True)
class Codegen:
    """Code generation options: ``real`` is 'double' or 'float'; ``optimize`` 'speed' or
    'size'; ``planner`` the C planner's most via points or None (the last two in the digest
    only when not the default, so that existing files keep theirs)."""
    real: str = _schema.key("codegen.real").default
    optimize: str = field(default=_schema.key("codegen.optimize").default, metadata=_DIGEST_OMITS_DEFAULT)
    #: the C reference generator's most via points (codegen.planner); None: none emitted
    planner: int | None = field(default=None, metadata=_DIGEST_OMITS_DEFAULT)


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
