"""The simulated arms ("plants"): Pinocchio for the links, the motors and springs beside it.

One plant per actuation of :func:`mac.laws.actuation`:

=========================  ================================  ===============================
plant                      state ``x`` the controller reads  input ``u``
=========================  ================================  ===============================
:class:`Plant`             ``[q, qd]``                       joint torques (N m, N)
:class:`ContactPlant`      ``[q, qd]`` (and ``meas``)        joint torques; arms touching planes
:class:`MotorPlant`        ``[q, qd, i]`` (L = 0: ``[q, qd]``)  armature voltages (V)
:class:`FlexiblePlant`     ``[q, qd, theta, theta_d]``       link-side motor torques (N m)
:class:`ClosedChainPlant`  ``[q, qd]`` of every arm          joint torques
:class:`FlexibleClosedChainPlant`  ``[q, qd, theta, theta_d]``  link-side motor torques
:class:`SurfacePlant`      ``[q, qd]`` of every arm          joint torques; the object on Phi = 0
=========================  ================================  ===============================

The models are the contract's (the design brief's Extensions; 001 eq. 2, 004):

* motors: ``(M(q) + G^2 Jm) qdd + C qd + g(q) + G^2 B qd = G kt i`` and
  ``L di/dt = u - R i - ke G qd``; with L = 0 on every joint ``i = (u - ke G qd) / R``;
* flexible joints: ``M(q) qdd + C qd + g(q) = K (theta - q)`` and
  ``G^2 Jm theta_dd + K (theta - q) = u`` (theta = motor angle / G, link side; M the links'
  alone; the motors' viscous B is not in this model).

Pinocchio has neither motors nor elastic joints: the links are Pinocchio's (``aba``,
``constraintDynamics`` for a closed chain), the rotor inertia G^2 Jm is put into the motor
plant's ``model.armature`` here from ``arms[].motors`` (never from the file's ``armature:``,
which must be off: it would count the rotor twice), and the flexible plants' rotors are
separate inertias coupled to the links by the springs.  Masses and inertias of the links
(and of a held object) are scaled by ``1 + perturbation``; the motor constants and springs
are exact.  Joint friction the controller does not model, ``tau_f = b qd + fc tanh(qd /
FRICTION_EPS)`` per joint (viscous b, N m s/rad; Coulomb fc, N m, smoothed over
``FRICTION_EPS`` = 0.05 rad/s so that the fixed-step RK4 stays stable: its slope fc / (eps I) on a
joint of inertia I must stay well below 2.8 / dt), opposes the torque on
the links in every plant; none unless ``params`` gives ``viscous`` / ``coulomb``.

Every plant has the interface :func:`mac.harness.simulate.simulate` uses: a full plant state
``s`` (a flat vector: configuration, velocity, then the motors' states), its time derivative
in the tangent space ``derivative(s, u)``, ``advance(s, ds)`` (s "+" ds: a Lie-group step for
the object's free flyer), ``state(s)`` (the measured ``x`` in the controller's order),
``initial_state(q0, qd0, x0=None)``, ``links(s)`` (q, qd), ``measure_state(s)`` (y, y') and
``joint_torque(s, u)`` (the torque on the links).
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from ..schema import FORCE_AXES
from .reference import PinocchioSystem, add_chain

if TYPE_CHECKING:
    from ..describe import System

__all__ = ["FRICTION_EPS", "BoxPlant", "ClosedChainPlant", "ContactPlant", "FlexibleClosedChainPlant", "FlexiblePlant", "MotorPlant", "Plant",
           "SurfacePlant", "SurfaceSolution", "check_on_surface", "surface_coordinates", "surface_value",
           "apply_params", "joint_friction", "make_plant", "motor_arrays", "nominal_params"]

#: the rate over which the Coulomb friction's sign is smoothed (tanh), rad/s (m/s)
FRICTION_EPS = 0.05
#: the friction fields of ``params`` (per arm, one value per joint, >= 0)
FRICTION_FIELDS = ("viscous", "coulomb")


def joint_friction(qd: np.ndarray, viscous: np.ndarray, coulomb: np.ndarray) -> np.ndarray:
    """The joints' friction torques b qd + fc tanh(qd / FRICTION_EPS) (N m, N), opposing the
    motion: they are subtracted from the torque on the links."""
    return viscous * qd + coulomb * np.tanh(qd / FRICTION_EPS)


def motor_arrays(system: System, keys: tuple[str, ...], *, optional: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """The motors' constants of every arm stacked over the joint vector, (nq,) each.

    Parameters
    ----------
    keys : tuple of str
        :class:`mac.describe.Motors` attributes every arm must give.
    optional : tuple of str
        Attributes that are 0 where an arm gives none (``viscous``, ...).

    Raises
    ------
    ValueError
        An arm without ``motors:`` or without one of `keys`.
    """
    out: dict[str, list] = {k: [] for k in keys + optional}
    for a in system.arms:
        m = a.motors
        if m is None:
            raise ValueError(f"arm {a.name}: the plant needs arms[].motors ({', '.join(keys)})")
        for k in keys + optional:
            v = getattr(m, k)
            if v is None:
                if k in keys:
                    raise ValueError(f"arm {a.name}: the plant needs motors.{k}")
                v = np.zeros(a.nq)
            v = np.broadcast_to(np.asarray(v, dtype=float), (a.nq,))
            out[k].append(v)
    return {k: np.concatenate(v) for k, v in out.items()}


def _stiffness(system: System) -> np.ndarray:
    """K of every joint (nq,), N m/rad (N/m); every arm must be elastic."""
    parts = []
    for a in system.arms:
        if a.joint_stiffness is None:
            raise ValueError(f"arm {a.name}: no joint_stiffness, but another arm has one (a plant "
                             "with rigid and elastic arms together is not implemented)")
        parts.append(np.broadcast_to(np.asarray(a.joint_stiffness, dtype=float), (a.nq,)))
    K = np.concatenate(parts)
    if not np.all(K > 0):
        raise ValueError(f"joint_stiffness: expected K > 0 on every joint; got {K}")
    return K


def _rotor(system: System) -> np.ndarray:
    """G^2 Jm of every joint (nq,), kg m^2 (kg), link side."""
    m = motor_arrays(system, ("gear", "rotor_inertia"))
    J = m["gear"] ** 2 * m["rotor_inertia"]
    if not np.all(J > 0):
        raise ValueError(f"motors: flexible joints need G^2 Jm > 0 on every joint; got {J}")
    return J


def _no_armature(system: System, models) -> None:
    """The links' models must carry no rotor inertia: the plants add the motors themselves."""
    for a in system.arms:
        if any(jt.armature for jt in a.joints):
            raise ValueError(f"arm {a.name}: armature: true puts the table's rotor inertia into M(q); "
                             "the motor and flexible-joint plants take the rotors from motors: "
                             "(set armature: false)")
    for mdl in models:
        if np.any(np.asarray(mdl.armature) != 0):
            raise ValueError("the links' Pinocchio model has a nonzero armature; the motor and "
                             "flexible-joint plants take the rotors from motors:")


# ------------------------------------------------------------------ per-sample link parameters
#
# ``params`` = {arm_name: {"mass": (n,), "com": (n, 3), "inertia": (n, 3, 3)},
#               "object": {"mass": float, "com": (3,), "inertia": (3, 3)}}
# the plant's actual link parameters, absolute values, in the link frames of the plant's
# Pinocchio model (n = the arm's joints; com = the lever from the joint frame, inertia about
# the centre of mass); any key (arm, object, field) may be absent: the model's value.

def _check_params(params, slots: dict) -> None:
    """ValueError for an unknown arm or field, or a value of the wrong shape."""
    if params is None:
        return
    for name, p in params.items():
        if name not in slots:
            raise ValueError(f"params: {name!r} is neither an arm of the system nor 'object' "
                             f"(expected keys among {sorted(slots)})")
        if not isinstance(p, dict):
            raise ValueError(f"params[{name!r}]: expected a mapping of mass, com, inertia")
        n = len(slots[name][1])
        obj = name == "object"
        shapes = {"mass": () if obj else (n,), "com": (3,) if obj else (n, 3),
                  "inertia": (3, 3) if obj else (n, 3, 3)}
        if not obj:
            shapes.update({k: (n,) for k in FRICTION_FIELDS})
        for k, v in p.items():
            if k not in shapes:
                raise ValueError(f"params[{name!r}]: unknown field {k!r} (expected {', '.join(shapes)})")
            if np.shape(v) != shapes[k]:
                raise ValueError(f"params[{name!r}][{k!r}]: expected shape {shapes[k]}, got {np.shape(v)}")
            if k in FRICTION_FIELDS and not np.all(np.asarray(v, float) >= 0):
                raise ValueError(f"params[{name!r}][{k!r}]: expected friction coefficients >= 0, got {v!r}")


def apply_params(params, slots: dict) -> None:
    """Set the inertias of `slots` ({name: (pin.Model, [joint ids])}) from `params` (the
    layout above): ``pin.Inertia(mass, com, inertia)``, the model's value where a key is absent."""
    _check_params(params, slots)
    if not params:
        return
    for name, p in params.items():
        model, ids = slots[name]
        for k, j in enumerate(ids):
            I = model.inertias[j]
            pick = (lambda key, nominal: np.asarray(p[key], float)) if name == "object" else \
                   (lambda key, nominal: np.asarray(p[key], float)[k])
            mass = float(pick("mass", None)) if "mass" in p else I.mass
            com = pick("com", None).copy() if "com" in p else I.lever.copy()
            inertia = pick("inertia", None).copy() if "inertia" in p else I.inertia.copy()
            model.inertias[j] = pin.Inertia(mass, com, inertia)


def friction_params(params, arms) -> tuple[np.ndarray, np.ndarray] | None:
    """(viscous, coulomb) stacked over `arms` (the system's) from `params`, or None when
    `params` gives no friction."""
    if not params or not any(k in params.get(a.name, {}) for a in arms for k in FRICTION_FIELDS):
        return None
    viscous, coulomb = (np.concatenate([np.asarray(params.get(a.name, {}).get(k, np.zeros(a.nq)), float)
                                        for a in arms]) for k in FRICTION_FIELDS)
    return viscous, coulomb


def _read_params(slots: dict) -> dict:
    out = {}
    for name, (model, ids) in slots.items():
        I = [model.inertias[j] for j in ids]
        if name == "object":
            out[name] = {"mass": float(I[0].mass), "com": I[0].lever.copy(), "inertia": I[0].inertia.copy()}
        else:
            out[name] = {"mass": np.array([i.mass for i in I]), "com": np.array([i.lever for i in I]),
                         "inertia": np.array([i.inertia for i in I])}
    return out


def scaled_params(system: System, errors: "dict[str, float]") -> dict:
    """The nominal link parameters (:func:`nominal_params`) with each named arm's masses and
    inertias times ``1 + errors[arm]`` (its centres of mass unchanged): the per-arm
    "actual" parameter sets of 001's Table 2, in the layout of ``params``."""
    p = nominal_params(system)
    for arm, e in errors.items():
        p[arm] = {"mass": p[arm]["mass"] * (1 + e), "inertia": p[arm]["inertia"] * (1 + e)}
    return p


def nominal_params(system: System) -> dict:
    """The plant's link parameters of `system` as its model has them (no perturbation), in
    the layout of ``params`` (:func:`make_plant`): ``{arm: {"mass": (n,), "com": (n, 3),
    "inertia": (n, 3, 3)}, "object": {...}}`` (the object only for a closed chain).
    ``make_plant(system, params=nominal_params(system))`` is the nominal plant exactly."""
    return _read_params(make_plant(system).param_slots())


class _StatePlant:
    """The general state interface on a (configuration, velocity, extra) layout.

    Subclasses set ``_nc`` (configuration size), ``_nv`` (velocity size), ``nq`` (the arms'
    joints), ``nx``, ``state_names`` and implement ``initial``, ``integrate``,
    ``acceleration``, ``joints``, ``measure``; plants with motor states override
    ``derivative``, ``state`` and ``initial_state``."""

    _nc: int
    _nv: int
    nq: int
    nx: int
    state_names: list[str]

    def _split(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nc, nv = self._nc, self._nv
        return s[:nc], s[nc:nc + nv], s[nc + nv:]

    def _x0(self, x0, n: int) -> np.ndarray:
        x0 = np.asarray(x0, dtype=float).ravel()
        if x0.shape != (n,):
            raise ValueError(f"x0: expected the full state {self.state_names} ({n} values); got {x0.size}")
        return x0

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        """The plant state at t = 0 from the arms' q0, qd0, or from the full measured state `x0`
        (the controller's order, :attr:`state_names`), which takes precedence."""
        if x0 is not None:
            x0 = self._x0(x0, self.nx)
            q0, qd0 = x0[:self.nq], x0[self.nq:2 * self.nq]
        c, v = self.initial(np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float))
        return np.concatenate([c, v])

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The torques acting on the links' joints (nq,): u itself for a torque-driven arm."""
        return u

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ds/dt in the tangent space: [v, a, (motor states)']."""
        c, v, _ = self._split(s)
        return np.concatenate([v, self.acceleration(c, v, self.joint_torque(s, u))])

    def advance(self, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
        """s "+" ds: the configuration by :meth:`integrate`, the rest by addition."""
        c, v, e = self._split(s)
        nv = self._nv
        return np.concatenate([self.integrate(c, ds[:nv]), v + ds[nv:2 * nv], e + ds[2 * nv:]])

    def links(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The arms' joint angles and rates (nq,) each."""
        c, v, _ = self._split(s)
        return self.joints(c, v)

    def state(self, s: np.ndarray) -> np.ndarray:
        """What the controller measures, x (nx,) in its order."""
        return np.concatenate(self.links(s))

    def measure_state(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task output y and its rate, from Pinocchio's kinematics."""
        c, v, _ = self._split(s)
        return self.measure(c, v)

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """The motors' states to record (``current``; ``theta``, ``theta_d``), none here."""
        return {}


class Plant(PinocchioSystem, _StatePlant):
    """The arms of `system` in Pinocchio, masses and inertias scaled by ``1 + perturbation``;
    joint torques in, x = [q, qd].

    Parameters
    ----------
    system : System
    perturbation : float
        Relative error of the actual dynamic parameters w.r.t. the controller's model.
    params : mapping or None
        The links' actual parameters (:func:`nominal_params`'s layout, absolute values),
        applied after `perturbation`; absent keys keep the (perturbed) model's values.
    torque_scale : float
        The actuators deliver ``torque_scale * u`` (an actuator gain the controller does not
        model: 001's available torque set lower than the nominal); 1 is exact.
    """

    torque_scale: float = 1.0

    def __init__(self, system: System, perturbation: float = 0.0, params=None, torque_scale: float = 1.0) -> None:
        super().__init__(system)
        if not (np.isfinite(torque_scale) and torque_scale > 0):
            raise ValueError(f"torque_scale: expected a gain > 0, got {torque_scale!r}")
        self.torque_scale = float(torque_scale)
        if perturbation:
            s = 1.0 + perturbation
            for a in self.arms:
                for j in range(1, a.model.njoints):
                    I = a.model.inertias[j]
                    a.model.inertias[j] = pin.Inertia(I.mass * s, I.lever, I.inertia * s)
                a.data = a.model.createData()
        if params:
            apply_params(params, self.param_slots())
            for a in self.arms:
                a.data = a.model.createData()
        self.friction = friction_params(params, system.arms)
        self.nq = self._nc = self._nv = sum(a.nq for a in system.arms)
        self.nx = 2 * self.nq
        self.state_names = [f"q[{i}]" for i in range(self.nq)] + [f"qd[{i}]" for i in range(self.nq)]

    def param_slots(self) -> dict:
        """{arm name: (its pin.Model, the joint ids of its links)} (``params``' layout)."""
        return {a.arm.name: (a.model, list(range(1, a.model.njoints))) for a in self.arms}

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The torques on the links' joints (nq,): the actuators' ``torque_scale * u``."""
        return u if self.torque_scale == 1.0 else self.torque_scale * np.asarray(u, dtype=float)

    def acceleration(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics qdd = ABA(q, qd, tau - friction), stacked over the arms."""
        if self.friction is not None:
            tau = tau - joint_friction(qd, *self.friction)
        out = np.empty_like(q)
        for a, s in zip(self.arms, self.slices):
            out[s] = pin.aba(a.model, a.data, a.pin_q(q[s]), qd[s], tau[s])
        return out

    def nonlinear(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + g(q) of the plant's own (perturbed) links, stacked (RNEA, qdd = 0)."""
        out = np.empty_like(q)
        for a, s in zip(self.arms, self.slices):
            out[s] = pin.rnea(a.model, a.data, a.pin_q(q[s]), qd[s], np.zeros(a.model.nv))
        return out

    def initial(self, q0: np.ndarray, qd0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Plant configuration and velocity from the arms' joint state."""
        return np.array(q0, dtype=float), np.array(qd0, dtype=float)

    def integrate(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return x + dx

    def joints(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the controller reads: joint angles and rates of every arm."""
        return x, v

    def measure(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task output y and its rate, from Pinocchio's kinematics."""
        Jy, _ = self.output_jacobian_and_drift(x, v)
        return self.output(x), Jy @ v


def contact_overrides(system: System, environment, keys: tuple[str, ...]) -> dict:
    """A plant's own contact, ``{arm: {key: value}}`` with `keys` only, checked against the
    system's environment entries (ValueError naming the arm or key)."""
    out = {}
    for k, o in (environment or {}).items():
        if system.contact(k) is None:
            raise ValueError(f"environment: {k!r} is not an arm with an environment entry "
                             f"(expected one of {[c.arm for c in system.environment]})")
        bad = set(o) - set(keys)
        if bad:
            raise ValueError(f"environment[{k!r}]: unknown keys {sorted(bad)} (expected {', '.join(keys)})")
        out[k] = dict(o)
    return out


class ContactPlant(Plant):
    """Free, torque-driven arms touching the planes of ``environment:``, with wrist sensors.

    Each plane pushes on its arm's tip frame origin with ``f = n max(0, k d + b d')`` while
    the penetration ``d = (point - p_tip) . n`` is positive, nothing otherwise (unilateral,
    frictionless: contact is made and lost during a run); ``M qdd + C qd + g = tau - tau_f +
    J' f`` (Pinocchio's ``aba`` with the joint torques of f from its frame Jacobian).  A
    sensor reads ``[f, (p_tip - p_s) x f]`` at its frame's origin, world axes, plus a bias and
    white noise when asked.

    Parameters
    ----------
    system, perturbation, params
        As :class:`Plant`.
    environment : mapping or None
        The plant's actual contact per arm, ``{arm: {"stiffness", "damping", "point",
        "normal"}}`` (absent keys: the file's), so that the controller's model can be wrong.
    sensor_noise : float or (nmeas,)
        Standard deviation of the white noise on every sensor value (N, N m), drawn per reading
        (one number: every value's).
    sensor_bias : (nmeas,) or None
        A constant offset of the readings (N, N m).
    seed : int
        Of the noise.
    """

    def __init__(self, system: System, perturbation: float = 0.0, params=None, *, environment=None,
                 sensor_noise: float = 0.0, sensor_bias=None, seed: int = 0) -> None:
        super().__init__(system, perturbation, params)
        names = [a.name for a in system.arms]
        overrides = contact_overrides(system, environment, ("stiffness", "damping", "point", "normal"))
        self.contacts = []  # per arm: (k, b, point, normal, holder index or None) or None
        for a in system.arms:
            ct = system.contact(a.name)
            if ct is None:
                self.contacts.append(None)
                continue
            o = overrides.get(a.name, {})
            n = np.asarray(o.get("normal", ct.normal), float)
            self.contacts.append((float(o.get("stiffness", ct.stiffness)), float(o.get("damping", ct.damping)),
                                  np.asarray(o.get("point", ct.point), float), n / np.linalg.norm(n),
                                  None if ct.held_by is None else names.index(ct.held_by)))
        self.sensor_arms = [names.index(sn.arm) for sn in system.sensors]
        self.sensor_frames = []
        for sn in system.sensors:
            pa = self.arms[names.index(sn.arm)]
            joint = pa.model.frames[pa.tool_frame].parentJoint
            self.sensor_frames.append(pa.model.addFrame(pin.Frame(
                "mac_sensor", joint, pin.SE3(sn.placement), pin.FrameType.OP_FRAME)))
            pa.data = pa.model.createData()
        self.nmeas = 6 * len(system.sensors)
        self.sensor_noise = np.broadcast_to(np.asarray(sensor_noise, float), (self.nmeas,)).copy()
        self.sensor_bias = np.zeros(self.nmeas) if sensor_bias is None else np.asarray(sensor_bias, float)
        if self.sensor_bias.shape != (self.nmeas,):
            raise ValueError(f"sensor_bias: expected {self.nmeas} values; got {self.sensor_bias.size}")
        self._rng = np.random.default_rng(seed)

    def _tip(self, i: int, q: np.ndarray, qd: np.ndarray):
        """Arm i's tip position, rotation, linear and angular velocity (world) and its
        Jacobian (6, n) [linear; angular], from Pinocchio."""
        a, sl = self.arms[i], self.slices[i]
        pq, v = a.pin_q(q[sl]), np.asarray(qd[sl], float)
        pin.forwardKinematics(a.model, a.data, pq, v)
        pin.updateFramePlacements(a.model, a.data)
        fid, Rw = a.tool_frame, a.world.rotation
        M = a.world * a.data.oMf[fid]
        tw = pin.getFrameVelocity(a.model, a.data, fid, pin.LOCAL_WORLD_ALIGNED)
        J = pin.computeFrameJacobian(a.model, a.data, pq, fid, pin.LOCAL_WORLD_ALIGNED)
        return M.translation, M.rotation, Rw @ tw.linear, Rw @ tw.angular, np.vstack([Rw @ J[:3], Rw @ J[3:]])

    def _plane(self, i: int, q: np.ndarray, qd: np.ndarray):
        """Arm i's plane in the world: point, unit normal and their rates (zero for a fixed one)."""
        _, _, point, n, h = self.contacts[i]
        if h is None:
            return point, n, np.zeros(3), np.zeros(3)
        p, R, v, w, _ = self._tip(h, q, qd)
        r, nw = R @ point, R @ n
        return p + r, nw, v + np.cross(w, r), np.cross(w, nw)

    def contact_force(self, i: int, q: np.ndarray, qd: np.ndarray):
        """Arm i's contact: (f (3,) on the arm, world, N; the spring part k max(d, 0), N; tip p;
        tip Jacobian (6, n); d, d') or None."""
        ct = self.contacts[i]
        if ct is None:
            return None
        k, b = ct[0], ct[1]
        P, n, Pd, nd = self._plane(i, q, qd)
        p, _, v, _, J = self._tip(i, q, qd)
        d = float((P - p) @ n)
        dd = float((Pd - v) @ n + (P - p) @ nd)
        fn = max(0.0, k * d + b * dd) if d > 0 else 0.0
        f = fn * n + (self._tangential(i, p, v, n) if d > 0 else 0.0)
        return f, k * max(d, 0.0), p, J, d, dd

    def _tangential(self, i: int, p: np.ndarray, v: np.ndarray, n: np.ndarray):
        """The tangential force on arm i's tip in contact: none on the law's frictionless planes."""
        return 0.0

    def acceleration(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics with the planes' forces on the tips, ABA(q, qd, tau + J' f), and
        their reactions on the arms that hold a plane (at the contact point)."""
        tau = np.array(tau, dtype=float)
        for i, sl in enumerate(self.slices):
            c = self.contact_force(i, q, qd)
            if c is None:
                continue
            f, _, p, J, _, _ = c
            tau[sl] += J[:3].T @ f  # (001, eq. 17): the environment's wrench on the arm
            h = self.contacts[i][4]
            if h is not None:
                ph, _, _, _, Jh = self._tip(h, q, qd)
                tau[self.slices[h]] -= Jh[:3].T @ f + Jh[3:].T @ np.cross(p - ph, f)
        return super().acceleration(q, qd, tau)

    def wrench(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """What every sensor would read without noise or bias (nmeas,): [f, (p_tip - p_s) x f]."""
        out = np.zeros(self.nmeas)
        for j, (i, fid) in enumerate(zip(self.sensor_arms, self.sensor_frames)):
            c = self.contact_force(i, q, qd)
            if c is None:
                continue
            a = self.arms[i]  # contact_force computed arm i's tip last: its placements are at q
            p_s = a.world.act(pin.updateFramePlacement(a.model, a.data, fid).translation)
            out[6 * j:6 * j + 3] = c[0]
            out[6 * j + 3:6 * j + 6] = np.cross(c[2] - p_s, c[0])
        return out

    def wrench_state(self, s: np.ndarray) -> np.ndarray:
        """:meth:`wrench` at the plant state s."""
        return self.wrench(*self.links(s))

    def sensor(self, s: np.ndarray) -> np.ndarray:
        """One reading of every sensor at plant state s (nmeas,): wrench + bias + noise."""
        out = self.wrench_state(s) + self.sensor_bias
        if np.any(self.sensor_noise > 0):
            out = out + self._rng.normal(0.0, 1.0, self.nmeas) * self.sensor_noise
        return out

    def measure(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The task output, the force rows ``n_c k d`` (N) with the plant's k and its rate: the
        spring force while the tip is in the surface (d > 0), k times the (negative) height
        above it otherwise, the quantity the force channel tracks (:mod:`mac.laws.hybrid`)."""
        y, yd = super().measure(x, v)
        per = len(y) // len(self.system.arms)
        for i, a in enumerate(self.system.arms):
            ax = self.system.task.force_axis(a.name)
            if ax is None:
                continue
            c, k = FORCE_AXES.index(ax), self.contacts[i][0]
            _, n, _, nd = self._plane(i, x, v)
            d, dd = self.contact_force(i, x, v)[4:]
            y[i * per + c] = n[c] * k * d
            yd[i * per + c] = k * (nd[c] * d + n[c] * dd)
        return y, yd


class BoxPlant(ContactPlant):
    """Free arms squeezing a free box (000 sec. 4): every environment plane is a face of the
    box, fixed to it where the file puts it at t = 0, and the box is a rigid body that only the
    contacts and gravity move.  The controller knows nothing of the box.

    A face pushes as :class:`ContactPlant`'s plane and, while in contact, holds the tip
    tangentially with a spring-damper to the point where the tip met it (a sticking contact:
    what carries the box's weight), ``f_t = -k_t dt - b_t dt'``; the box feels the opposite of
    every contact force at the tip.  State: the arms' (q, qd) and the box's position,
    quaternion (x, y, z, w), velocity and angular velocity (world); the controller reads
    x = [q, qd].

    Parameters
    ----------
    box : mapping
        ``mass`` (kg), ``inertia`` (3, 3) about the centre of mass in the box frame,
        ``pose`` (4, 4): the box frame (at its centre of mass) in the world at t = 0,
        ``tangential`` k_t (N/m, default the faces' k) and ``tangential_damping`` b_t (N s/m,
        default their b).
    others
        As :class:`ContactPlant`.
    """

    def __init__(self, system: System, perturbation: float = 0.0, params=None, *, box, **contact) -> None:
        super().__init__(system, perturbation, params, **contact)
        bad = set(box) - {"mass", "inertia", "pose", "tangential", "tangential_damping"}
        if bad or not {"mass", "inertia", "pose"} <= set(box):
            raise ValueError(f"box: expected mass, inertia, pose[, tangential, tangential_damping]; got {sorted(box)}")
        self.box_mass = float(box["mass"])
        self.box_inertia = np.asarray(box["inertia"], float).reshape(3, 3)
        T0 = np.asarray(box["pose"], float)
        self._T0 = T0
        Ri, ci = T0[:3, :3].T, T0[:3, 3]
        self.faces = []  # per arm: (point, normal) in the box frame, or None
        for ct in self.contacts:
            self.faces.append(None if ct is None else (Ri @ (ct[2] - ci), Ri @ ct[3]))
        self.k_t = [None if ct is None else float(box.get("tangential", ct[0])) for ct in self.contacts]
        self.b_t = [None if ct is None else float(box.get("tangential_damping", ct[1])) for ct in self.contacts]
        self.anchors = [None] * len(self.contacts)
        self._nc, self._nv = self.nq + 7, self.nq + 6
        self._box = None

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        s = super().initial_state(q0, qd0, x0)
        q, qd = s[:self.nq], s[self.nq:]
        quat = Rotation.from_matrix(self._T0[:3, :3]).as_quat()
        s = np.concatenate([q, self._T0[:3, 3], quat, qd, np.zeros(6)])
        self._set_box(s)
        # the tangential springs are slack at the start: each anchor where its tip is
        c, R = self._box[0], self._box[1]
        self.anchors = [None if f is None else R.T @ (self._tip(i, q, qd)[0] - c) for i, f in enumerate(self.faces)]
        return s

    def _set_box(self, s: np.ndarray) -> None:
        n = self.nq
        c, quat = s[n:n + 3], s[n + 3:n + 7]
        v, w = s[2 * n + 7:2 * n + 10], s[2 * n + 10:2 * n + 13]
        self._box = (c, Rotation.from_quat(quat).as_matrix(), v, w)

    def _plane(self, i: int, q: np.ndarray, qd: np.ndarray):
        c, R, v, w = self._box
        point, n = self.faces[i]
        r, nw = R @ point, R @ n
        return c + r, nw, v + np.cross(w, r), np.cross(w, nw)

    def _tangential(self, i: int, p: np.ndarray, v: np.ndarray, n: np.ndarray):
        """The sticking spring-damper to the point where the tip met the face."""
        if self.anchors[i] is None:
            return 0.0
        c, R, vb, w = self._box
        A = c + R @ self.anchors[i]
        dt, vt = p - A, v - (vb + np.cross(w, A - c))
        dt, vt = dt - (dt @ n) * n, vt - (vt @ n) * n
        return -self.k_t[i] * dt - self.b_t[i] * vt

    def links(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.nq
        return s[:n], s[n + 7:2 * n + 7]

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        self._set_box(s)
        q, qd = self.links(s)
        c, R, v, w = self._box
        force, torque = self.box_mass * np.asarray(self.system.gravity, float), np.zeros(3)
        for i in range(len(self.arms)):
            ct = self.contact_force(i, q, qd)
            if ct is not None:
                force -= ct[0]  # the box feels the opposite of the force on the tip
                torque -= np.cross(ct[2] - c, ct[0])
        Iw = R @ self.box_inertia @ R.T
        alpha = np.linalg.solve(Iw, torque - np.cross(w, Iw @ w))  # Euler's equations, world axes
        qdd = self.acceleration(q, qd, u)
        return np.concatenate([qd, v, w, qdd, force / self.box_mass, alpha])

    def advance(self, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
        """s "+" ds: the box's rotation by exp(dtheta) R (world increment), the rest by addition."""
        n = self.nq
        out = np.array(s, dtype=float)
        out[:n] += ds[:n]
        out[n:n + 3] += ds[n:n + 3]
        R = Rotation.from_rotvec(ds[n + 3:n + 6]) * Rotation.from_quat(s[n + 3:n + 7])
        out[n + 3:n + 7] = R.as_quat()
        out[n + 7:] += ds[n + 6:]
        return out

    def wrench_state(self, s: np.ndarray) -> np.ndarray:
        self._set_box(s)
        return super().wrench_state(s)

    def measure_state(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._set_box(s)
        return self.measure(*self.links(s))

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """The box's pose: centre of mass (m) and rotation vector (rad), world."""
        n = self.nq
        return {"box": np.r_[s[n:n + 3], Rotation.from_quat(s[n + 3:n + 7]).as_rotvec()]}


class MotorPlant(Plant):
    """Rigid arms driven by DC motors through gears: armature voltages in (001 eq. 2).

    ``(M(q) + G^2 Jm) qdd + C qd + g(q) + G^2 B qd = G kt i``, ``L di/dt = u - R i - ke G qd``
    per joint.  M, C, g are Pinocchio's (``aba`` with ``model.armature = G^2 Jm`` set here);
    x = [q, qd, i] (A), or [q, qd] when L = 0 on every joint (i = (u - ke G qd) / R).

    Parameters
    ----------
    system : System
        Every arm with ``motors:`` (gear, torque_constant, back_emf, resistance, inductance;
        rotor_inertia and viscous 0 where not given); the arms' ``armature`` off.
    perturbation : float
        Link masses and inertias x (1 + perturbation); the motor constants are exact.
    """

    def __init__(self, system: System, perturbation: float = 0.0, params=None) -> None:
        super().__init__(system, perturbation, params)
        _no_armature(system, [a.model for a in self.arms])
        m = motor_arrays(system, ("gear", "torque_constant", "back_emf", "resistance", "inductance"),
                         optional=("rotor_inertia", "viscous"))
        self.G, self.kt, self.ke = m["gear"], m["torque_constant"], m["back_emf"]
        self.R, self.L = m["resistance"], m["inductance"]
        self.Jr = self.G ** 2 * m["rotor_inertia"]   # reflected rotor inertia, link side
        self.Br = self.G ** 2 * m["viscous"]         # reflected viscous friction, link side
        if not np.all(self.R > 0):
            raise ValueError(f"motors.resistance: expected R > 0 on every joint; got {self.R}")
        if np.any(self.L < 0) or (np.any(self.L == 0) and np.any(self.L > 0)):
            raise ValueError(f"motors.inductance: expected L > 0 on every joint, or L = 0 on every "
                             f"joint (the current algebraic); got {self.L}")
        self.electrical = bool(np.all(self.L > 0))
        for a, s in zip(self.arms, self.slices):
            a.model.armature = self.Jr[s].copy()
            a.data = a.model.createData()
        if self.electrical:
            self.nx = 3 * self.nq
            self.state_names = self.state_names + [f"i[{i}]" for i in range(self.nq)]

    def current(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Armature currents i (nq,), A: the state, or (u - ke G qd) / R with L = 0."""
        _, qd, e = self._split(s)
        return e.copy() if self.electrical else (u - self.ke * self.G * qd) / self.R

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The motors' torque on the links, G kt i - G^2 B qd (N m)."""
        qd = self._split(s)[1]
        return self.G * self.kt * self.current(s, u) - self.Br * qd

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        q, qd, i = self._split(s)
        qdd = self.acceleration(q, qd, self.joint_torque(s, u))
        if not self.electrical:
            return np.concatenate([qd, qdd])
        return np.concatenate([qd, qdd, (u - self.R * i - self.ke * self.G * qd) / self.L])

    def holding_current(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The current that gives qdd = 0 at (q, qd): G kt i = C qd + g(q) + G^2 B qd (the
        plant's own links, so the static arm at rest is held exactly)."""
        return (self.nonlinear(q, qd) + self.Br * qd) / (self.G * self.kt)

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        """[q0, qd0, i0]; i0 defaults to :meth:`holding_current` (q0, qd0) (with qd0 = 0:
        g(q0) = G kt i0).  `x0` (the full [q, qd, i]) overrides all."""
        if x0 is not None:
            return self._x0(x0, self.nx).copy()
        q0, qd0 = np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float)
        if not self.electrical:
            return np.concatenate([q0, qd0])
        return np.concatenate([q0, qd0, self.holding_current(q0, qd0)])

    def state(self, s: np.ndarray) -> np.ndarray:
        return s.copy()

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        return {"current": self.current(s, u)}


class FlexiblePlant(Plant):
    """Arms with elastic joints (004): the links' Pinocchio model, the rotors separate.

    ``M(q) qdd + C qd + g(q) = K (theta - q)`` (``aba`` of the links alone) and
    ``G^2 Jm theta_dd + K (theta - q) = u``; x = [q, qd, theta, theta_d], u = the link-side
    motor torques (N m).

    Parameters
    ----------
    system : System
        Every arm with ``joint_stiffness`` and ``motors:`` gear and rotor_inertia; the arms'
        ``armature`` off.
    perturbation : float
        Link masses and inertias x (1 + perturbation); K and G^2 Jm are exact.
    """

    def __init__(self, system: System, perturbation: float = 0.0, params=None) -> None:
        super().__init__(system, perturbation, params)
        _no_armature(system, [a.model for a in self.arms])
        self.K, self.Jr = _stiffness(system), _rotor(system)
        n = self.nq
        self.nx = 4 * n
        self.state_names = self.state_names + [f"theta[{i}]" for i in range(n)] + [f"theta_d[{i}]" for i in range(n)]

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The springs' torques on the links, K (theta - q)."""
        q, _, e = self._split(s)
        return self.K * (e[:self.nq] - q)

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        q, qd, e = self._split(s)
        th, thd = e[:self.nq], e[self.nq:]
        spring = self.K * (th - q)
        return np.concatenate([qd, self.acceleration(q, qd, spring), thd, (u - spring) / self.Jr])

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        """[q0, qd0, theta0, theta_d0]; by default theta0 = q0 + K^-1 (C qd0 + g(q0)) (the
        springs hold the links: qdd = 0, with qd0 = 0 the static deflection K^-1 g(q0)) and
        theta_d0 = qd0.  `x0` (the full state) overrides all."""
        if x0 is not None:
            return self._x0(x0, self.nx).copy()
        q0, qd0 = np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float)
        return np.concatenate([q0, qd0, q0 + self.nonlinear(q0, qd0) / self.K, qd0])

    def state(self, s: np.ndarray) -> np.ndarray:
        return s.copy()

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        e = self._split(s)[2]
        return {"theta": e[:self.nq].copy(), "theta_d": e[self.nq:].copy()}


#: m: the second point of a hinge grasp's axis that ClosedChainPlant holds to the object
HINGE_POINT = 0.1


class ClosedChainPlant(_StatePlant):
    """All arms and the object as one Pinocchio model, closed by rigid 6-D constraints.

    The object is a free-floating body; every grasp is a ``RigidConstraintModel`` (CONTACT_6D)
    between the arm's last joint (at its tip frame) and the object (at the grasp), solved by
    ``constraintDynamics`` with Baumgarte stabilization.  A hinge grasp (``object.grasps.<arm>.
    joint``) is no Pinocchio joint: two CONTACT_3D constraints hold two points of its axis
    (the tip's origin and HINGE_POINT along the axis) to the object, a 5-D constraint (one of
    the six rows dependent; the proximal solver's regularization handles it), and
    :meth:`joints` reads the hinge angle and rate off the tip's and the object's poses.  The plant is independent of the
    controller's closed-chain model: it knows nothing of J_theta, D or E.  Its state is the
    arms' angles and the object's pose (XYZ + quaternion), then their velocities (the free
    flyer's local); x = [q, qd] of the arms.

    Parameters
    ----------
    system : System
    perturbation : float
        Masses and inertias of the arms and the object scaled by 1 + perturbation.
    baumgarte : (float, float)
        Position and velocity gains of the constraint stabilization.
    """

    def __init__(self, system: System, perturbation: float = 0.0,
                 baumgarte: tuple[float, float] = (400.0, 40.0), params=None) -> None:
        self.system = system
        self.baumgarte = tuple(float(b) for b in baumgarte)
        scale = 1.0 + perturbation
        model = pin.Model()
        o = system.object
        # a hinge grasp: the arm without its passive joint (mac.describe.hinged_arm), the tip at
        # the hinge; the joint itself is the 5-D constraint below, not a Pinocchio joint
        self.hinges = [o.hinges.get(a.name) for a in system.arms]
        chains = [a if u is None else dataclasses.replace(a, joints=a.joints[:-1], tip=a.joints[-1].placement)
                  for a, u in zip(system.arms, self.hinges)]
        self.tips = [(add_chain(model, a, f"{a.name}_", scale), pin.SE3(a.tip)) for a in chains]
        self.nth = sum(a.nq for a in chains)
        # the controller's joints (hinge angles included) that are the plant's
        self._act = np.array([i for i, jt in enumerate(jt for a in system.arms for jt in a.joints)
                              if not jt.passive], dtype=int)
        self.obj = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object")
        model.appendBodyToJoint(self.obj, pin.Inertia(o.mass * scale, np.asarray(o.com, float),
                                                      np.asarray(o.inertia, float) * scale), pin.SE3.Identity())
        model.armature = np.concatenate([[jt.armature for a in system.arms for jt in a.joints], np.zeros(6)])
        model.gravity = pin.Motion(np.asarray(system.gravity, dtype=float), np.zeros(3))
        self.model = model
        apply_params(params, self.param_slots())
        self.friction = friction_params(params, system.arms)
        self.data = model.createData()
        self.cmodels = pin.StdVec_RigidConstraintModel()
        for (j, tip), a, u in zip(self.tips, system.arms, self.hinges):
            g = pin.SE3(o.grasps[a.name])
            if u is None:
                cms = [pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, j, tip, self.obj, g,
                                                pin.ReferenceFrame.LOCAL)]
            else:
                # a hinge: two points of its axis held together (3-D each, 5 independent rows),
                # the object free to turn about the axis
                d = pin.SE3(np.eye(3), HINGE_POINT * np.asarray(u, float))
                cms = [pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, j, tip * e, self.obj, g * e,
                                                pin.ReferenceFrame.LOCAL) for e in (pin.SE3.Identity(), d)]
            for cm in cms:
                cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(*baumgarte))
                self.cmodels.append(cm)
        self.cdatas = pin.StdVec_RigidConstraintData()
        for cm in self.cmodels:
            self.cdatas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.cmodels, self.cdatas)
        # a hinge's two point constraints have one dependent row: the proximal iterations need
        # a regularization well above round-off to converge to the exact accelerations (mu =
        # 1e-6: the exactness test's error 2.3e-9 relative, the same at 1e-4 and 1e-3; 1e-10
        # gives 8.6e-6 and 1e-12 2.5e-3, not converged)
        self.prox = pin.ProximalSettings(1e-12, 1e-12, 20) if not any(u is not None for u in self.hinges) \
            else pin.ProximalSettings(1e-14, 1e-6, 300)
        self.planar = system.task.orientation == "planar"
        self.nq = sum(a.nq for a in system.arms)
        self._nc, self._nv = model.nq, model.nv
        self.nx = 2 * self.nq
        self.state_names = [f"q[{i}]" for i in range(self.nq)] + [f"qd[{i}]" for i in range(self.nq)]

    def param_slots(self) -> dict:
        """{arm name: (the chain's pin.Model, its links' joint ids), "object": (model, [free flyer])}."""
        out = {a.name: (self.model, list(range(j - a.nq + 1, j + 1))) for (j, _), a in zip(self.tips, self.system.arms)}
        out["object"] = (self.model, [self.obj])
        return out

    def initial(self, theta: np.ndarray, theta_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closed configuration from the arms' angles: the object pose follows from arm 0
        (through its hinge angle, the last of its joints, for a hinge grasp)."""
        a0 = self.system.arms[0]
        theta = np.asarray(theta, dtype=float)
        x = np.concatenate([theta[self._act], np.zeros(7)])
        pin.framesForwardKinematics(self.model, self.data, x)
        j, tip = self.tips[0]
        T_tip = self.data.oMi[j] * tip
        if self.hinges[0] is not None:
            T_tip = T_tip * pin.SE3(pin.AngleAxis(float(theta[a0.nq - 1]), np.asarray(self.hinges[0], float)).matrix(),
                                    np.zeros(3))
        T_o = T_tip * pin.SE3(self.system.object.grasps[a0.name]).inverse()
        x[self.nth:] = pin.SE3ToXYZQUAT(T_o)
        v = np.concatenate([np.asarray(theta_d, dtype=float)[self._act], np.zeros(6)])
        if np.any(theta_d):
            raise ValueError("the closed-chain plant starts at rest (qd0 = 0)")
        return x, v

    def integrate(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return pin.integrate(self.model, x, dx)

    def acceleration(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if self.friction is not None:
            tau = tau - joint_friction(v[:self.nth], *self.friction)
        if len(tau) != self.nth:
            tau = np.asarray(tau)[self._act]  # the controller's torques: a hinge's (0) dropped
        full = np.concatenate([tau, np.zeros(6)])
        return pin.constraintDynamics(self.model, self.data, x, v, full, self.cmodels, self.cdatas,
                                      self.prox).copy()

    def joints(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if len(self._act) == self.nq:
            return x[:self.nth], v[:self.nth]
        # hinge angles and rates from the relative pose and rates of tip and object:
        # Rot(u, phi) = R_tip' R_o R_grasp, phi' = u . (w_o - w_tip) (world)
        pin.forwardKinematics(self.model, self.data, x, v)
        T_o = self.object_pose(x)
        w_o = T_o.rotation @ v[self.nth + 3:self.nth + 6]
        q, qd = np.zeros(self.nq), np.zeros(self.nq)
        q[self._act], qd[self._act] = x[:self.nth], v[:self.nth]
        end = 0
        for (j, tip), a, u in zip(self.tips, self.system.arms, self.hinges):
            end += a.nq
            if u is None:
                continue
            T_tip = self.data.oMi[j] * tip
            R = T_tip.rotation.T @ T_o.rotation @ self.system.object.grasps[a.name][:3, :3]
            u = np.asarray(u, float)
            q[end - 1] = np.arctan2(0.5 * u @ np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]),
                                    0.5 * (np.trace(R) - 1.0))
            w_tip = self.data.oMi[j].rotation @ self.data.v[j].angular
            qd[end - 1] = (T_tip.rotation @ u) @ (w_o - w_tip)
        return q, qd

    def object_pose(self, x: np.ndarray) -> pin.SE3:
        return pin.XYZQUATToSE3(x[self.nth:self.nth + 7])

    def measure(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Object pose output and its rate from the free flyer (not through the arms)."""
        from ..model import euler_zyx
        from .reference import euler_zyx_rate_matrix

        T = self.object_pose(x)
        R = T.rotation
        e = euler_zyx(R)
        w = R @ v[self.nth + 3:self.nth + 6]
        vo = R @ v[self.nth:self.nth + 3]  # free-flyer velocity is local: origin velocity in world
        if self.planar:
            return np.array([T.translation[0], T.translation[1], e[0]]), np.array([vo[0], vo[1], w[2]])
        return np.concatenate([T.translation, e]), np.concatenate([vo, np.linalg.solve(euler_zyx_rate_matrix(e), w)])

    def drift(self, x: np.ndarray) -> float:
        """Largest distance between an arm's tip and its grasp point on the object, m."""
        pin.framesForwardKinematics(self.model, self.data, x[:self._nc])
        T_o = self.object_pose(x)
        out = 0.0
        for (j, tip), a, u in zip(self.tips, self.system.arms, self.hinges):
            d = (self.data.oMi[j] * tip).translation - (T_o * pin.SE3(self.system.object.grasps[a.name])).translation
            out = max(out, float(np.linalg.norm(d)))
            if u is not None:  # a hinge: the second point of its axis too
                e = pin.SE3(np.eye(3), HINGE_POINT * np.asarray(u, float))
                d = (self.data.oMi[j] * tip * e).translation - (T_o * pin.SE3(self.system.object.grasps[a.name]) * e).translation
                out = max(out, float(np.linalg.norm(d)))
        return out

    def contact_wrenches(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Wrench each arm exerts on the object at its tip, world axes [f; m], stacked (6 m)."""
        self.acceleration(x, v, tau)
        return self._tip_wrenches(self.data.lambda_c)

    def _tip_wrenches(self, lambda_c: np.ndarray) -> np.ndarray:
        """:meth:`contact_wrenches` from the grasps' multipliers `lambda_c` (Pinocchio's layout
        and sign, ``M a + nle = tau + J' lambda_c``), the tips' poses of the last kinematics."""
        out = []
        for i, (j, tip) in enumerate(self.tips):
            lam = lambda_c[6 * i:6 * i + 6]  # on the arm (joint 1 side), local tip axes
            u = self.hinges[i]
            if u is not None:  # the hinge's two point forces: at the tip and HINGE_POINT along u
                lam = np.concatenate([lam[:3] + lam[3:], np.cross(HINGE_POINT * np.asarray(u, float), lam[3:])])
            R = (self.data.oMi[j] * tip).rotation
            out.append(-np.concatenate([R @ lam[:3], R @ lam[3:]]))
        return np.concatenate(out)

    def internal_wrench(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Internal part of the contact wrenches: (I - G^+ G) lambda with the grasp matrix G
        of the tips (the same projection the controller commands), kept rows only."""
        lam = self.contact_wrenches(x, v, tau)
        pin.framesForwardKinematics(self.model, self.data, x)
        p_o = self.object_pose(x).translation
        rows = [0, 1, 5] if self.planar else list(range(6))
        cols = []
        for (j, tip) in self.tips:
            r = (self.data.oMi[j] * tip).translation - p_o
            Xt = np.eye(6)
            Xt[3:, :3] = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
            cols.append(Xt[np.ix_(rows, rows)])
        G = np.hstack(cols)
        lr = np.concatenate([lam[6 * i:6 * i + 6][rows] for i in range(len(self.tips))])
        if all(u is None for u in self.hinges):
            return lr - G.T @ np.linalg.solve(G @ G.T, G @ lr)
        # hinge grasps transmit no moment about their axes: the complement of the minimum-norm
        # wrenches within that subspace, Q G' (G Q G')^-1 G (the law's distribution)
        Q = np.eye(G.shape[1])
        for i, ((j, tip), u) in enumerate(zip(self.tips, self.hinges)):
            if u is not None:
                uw = (self.data.oMi[j] * tip).rotation @ np.asarray(u, float)
                Q[6 * i + 3:6 * i + 6, 6 * i + 3:6 * i + 6] -= np.outer(uw, uw)
        return lr - Q @ G.T @ np.linalg.solve(G @ Q @ G.T, G @ lr)

    # the general interface's closed-chain records
    def drift_state(self, s: np.ndarray) -> float:
        return self.drift(self._split(s)[0])

    def internal_state(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        c, v, _ = self._split(s)
        return self.internal_wrench(c, v, self.joint_torque(s, u))

    def holding_torque(self, x: np.ndarray) -> np.ndarray:
        """The smallest joint torques (2-norm) that hold the closed chain at rest in
        configuration `x` (every acceleration zero).  The constrained acceleration is affine in
        tau, a(tau) = a(0) + A tau, so A is exact from nth + 1 evaluations; the internal
        wrenches (the null space of A) are left out: the proximal solver's regularization
        leaves their singular values at ~1e-14 of the largest (not 0), hence rcond = 1e-9
        (with numpy's default they are inverted: torques of 2e4 N m instead of 190 N m for
        the two planar arms)."""
        v = np.zeros(self._nv)
        a0 = self.acceleration(x, v, np.zeros(self.nth))
        A = np.column_stack([self.acceleration(x, v, e) - a0 for e in np.eye(self.nth)])  # (no hinge torque)
        return np.linalg.lstsq(A, -a0, rcond=1e-9)[0]


class FlexibleClosedChainPlant(ClosedChainPlant):
    """Flexible arms holding one object: :class:`ClosedChainPlant`'s constrained links driven
    by the springs' torques K (theta - q), the rotors separate inertias
    ``G^2 Jm theta_dd + K (theta - q) = u``; x = [q, qd, theta, theta_d] over every arm's
    joints (in file order).  The links' armature must be off.

    The default start at rest: theta0 = q0 + K^-1 tau0, theta_d0 = 0, with tau0 the torques
    that hold the chain still with arm 0's commanded internal wrench
    (:func:`mac.laws.flexible_closed_chain.holding_torques`, the controller's model: a perturbed
    plant starts off rest by p times the gravity torques); :meth:`holding_torque` is the
    least-norm alternative.
    """

    def __init__(self, system: System, perturbation: float = 0.0,
                 baumgarte: tuple[float, float] = (400.0, 40.0), params=None) -> None:
        _no_armature(system, [])
        super().__init__(system, perturbation, baumgarte, params)
        self.K, self.Jr = _stiffness(system), _rotor(system)
        n = self.nth
        self.nx = 4 * n
        self.state_names = self.state_names + [f"theta[{i}]" for i in range(n)] + [f"theta_d[{i}]" for i in range(n)]

    def joint_torque(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        c, _, e = self._split(s)
        return self.K * (e[:self.nth] - c[:self.nth])

    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        c, v, e = self._split(s)
        th, thd = e[:self.nth], e[self.nth:]
        spring = self.K * (th - c[:self.nth])
        return np.concatenate([v, self.acceleration(c, v, spring), thd, (u - spring) / self.Jr])

    def initial_state(self, q0, qd0, x0=None) -> np.ndarray:
        """The closed chain at q0 (the object pose from arm 0), at rest; theta0, theta_d0 as in
        the class docstring unless `x0` = [q, qd, theta, theta_d] gives them (qd = 0).  The
        springs' holding torques carry the commanded internal wrench of arm 0
        (:func:`mac.laws.internal_command`, by :func:`mac.laws.flexible_closed_chain.holding_torques`),
        so that the force outputs start at their reference."""
        from ..laws import internal_command
        from ..laws.flexible_closed_chain.law import holding_torques
        from ..model import build_model

        n = self.nth
        if x0 is not None:
            x0 = self._x0(x0, self.nx)
            c, v = self.initial(x0[:n], x0[n:2 * n])
            return np.concatenate([c, v, x0[2 * n:]])
        c, v = self.initial(np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float))
        hold = holding_torques(self.system, build_model(self.system), c[:n], internal_command(self.system))
        return np.concatenate([c, v, c[:n] + hold / self.K, np.zeros(n)])

    def internal_output(self, s: np.ndarray) -> np.ndarray:
        """Arm 0's internal contact wrench in object axes (k,): the force outputs, from the
        plant's constraint forces (:meth:`internal_wrench`), independent of the controller."""
        c, v, _ = self._split(s)
        lam = self.internal_wrench(c, v, self.joint_torque(s, None))
        R = self.object_pose(c).rotation
        if self.planar:
            return np.r_[R[:2, :2].T @ lam[:2], lam[2]]
        return np.r_[R.T @ lam[:3], R.T @ lam[3:6]]

    def measure_state(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """[object pose; arm 0's internal wrench] and its rate; the wrench's rate by central
        differences along ds/dt (it depends on q, qd, theta only, so not on u)."""
        y, ydot = super().measure_state(s)
        ds = self.derivative(s, np.zeros(self.nth))
        h = 1e-6
        fdot = (self.internal_output(self.advance(s, h * ds)) - self.internal_output(self.advance(s, -h * ds))) / (2 * h)
        return np.r_[y, self.internal_output(s)], np.r_[ydot, fdot]

    def state(self, s: np.ndarray) -> np.ndarray:
        c, v, e = self._split(s)
        return np.concatenate([c[:self.nth], v[:self.nth], e])

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        e = self._split(s)[2]
        return {"theta": e[:self.nth].copy(), "theta_d": e[self.nth:].copy()}


# ------------------------------------------------------------------ object on a rigid surface

#: the largest |Phi| (m, or the surface expression's unit) a start pose may have
SURFACE_TOLERANCE = 1e-9


def _object_transform(object_pose) -> np.ndarray:
    """(4, 4) object frame from a transform, [x, y, z, yaw, pitch, roll] (ZYX) or planar
    [x, y, yaw] (m, rad), as :func:`mac.model.closure` reads it."""
    T = np.asarray(object_pose, dtype=float)
    if T.shape == (4, 4):
        return T
    e = np.zeros(6)
    if T.size == 3:
        e[[0, 1, 3]] = T.ravel()
    elif T.size == 6:
        e[:] = T.ravel()
    else:
        raise ValueError(f"object pose: expected [x, y, yaw], [x, y, z, yaw, pitch, roll] or a (4, 4) "
                         f"transform; got {T.size} values")
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("ZYX", e[3:]).as_matrix()
    out[:3, 3] = e[:3]
    return out


def surface_coordinates(system: System, object_pose) -> np.ndarray:
    """r = [Phi; r_p] (k,) of ``object.constraint`` at an object pose (see
    :func:`_object_transform` for the forms of `object_pose`; 002 eq. 12)."""
    from ..model import surface_function

    T = _object_transform(object_pose)
    return np.asarray(surface_function(system)(T[:3, 3], T[:3, :3].ravel(order="F")), float).ravel()


def surface_value(system: System, object_pose) -> float:
    """Phi of ``object.constraint`` at an object pose: 0 on the surface."""
    return float(surface_coordinates(system, object_pose)[0])


def check_on_surface(system: System, object_pose, where: str = "simulate.object_pose") -> float:
    """Refuse a start pose off the surface: ValueError naming `where` unless |Phi| <
    :data:`SURFACE_TOLERANCE` (002, eq. 10: the object starts in contact, Phi = 0).

    Parameters
    ----------
    system : System
        With ``object.constraint``.
    object_pose : ndarray (3,), (6,) or (4, 4)
        Planar [x, y, yaw], ZYX [x, y, z, yaw, pitch, roll] (m, rad), or the object frame.
    where : str
        The key the message names.

    Returns
    -------
    float
        Phi at the pose.
    """
    c = system.object.constraint if system.object is not None else None
    if c is None:
        raise ValueError("check_on_surface: the system has no object.constraint")
    phi = surface_value(system, object_pose)
    if not abs(phi) < SURFACE_TOLERANCE:
        raise ValueError(f"{where}: expected an object pose on the surface {c.surface} = 0 "
                         f"(|Phi| < {SURFACE_TOLERANCE:g}); got Phi = {phi:.6g} at "
                         f"{np.array2string(np.asarray(object_pose, float).ravel(), precision=6)}")
    return phi


def _surface_kinematics(system: System):
    """CasADi Function ``(p, R, V) -> (r, r_dot, J_s, gamma)`` of the free flyer's pose (origin
    p (3,), rotation R (9,) column-major) and local twist V = [v; w] (6,) (Pinocchio's free
    flyer: v = R' p', [w]x = R' R'): r = [Phi; r_p] (k,) (:func:`mac.model.surface_function`),
    r' (k,), and for Phi alone its row J_s = dPhi'/dV (1, 6) and drift gamma, so that
    ``Phi'' = J_s V' + gamma`` (002, eq. 10-11: the constraint differentiated twice)."""
    import casadi as ca

    from ..model import _skew, surface_function

    rho = surface_function(system)
    p, Rv, V = ca.SX.sym("p", 3), ca.SX.sym("R", 9), ca.SX.sym("V", 6)
    R = ca.reshape(Rv, 3, 3)
    z = ca.vertcat(p, Rv)
    # p' = R v, R' = R [w]x: the pose's rate from the local twist
    zdot = ca.vertcat(ca.mtimes(R, V[:3]), ca.vec(ca.mtimes(R, _skew(V[3:]))))
    r = rho(p, Rv)
    rdot = ca.jtimes(r, z, zdot)                  # dr/dt = dr/dp R v + dr/dR : R [w]x
    phid = rdot[0]
    J_s = ca.jacobian(phid, V)                    # Phi' = J_s V (linear in V)
    gamma = ca.jtimes(phid, z, zdot)              # Phi'' at V' = 0
    return ca.Function("surface_kinematics", [p, Rv, V], [r, rdot, J_s, gamma],
                       ["p", "R", "V"], ["r", "r_dot", "J_s", "gamma"])


@dataclasses.dataclass
class SurfaceSolution:
    """One solve of :class:`SurfacePlant`'s constraint dynamics at (x, v, tau).

    Attributes
    ----------
    a : ndarray (nv,)          the plant's accelerations (arms' joints, then the free flyer's
                               local [v'; w'])
    lambda_c : ndarray (6 m,)  the grasps' multipliers, Pinocchio's layout and sign
    normal_force : float       f_n, N: the force the object exerts on the surface along
                               +grad Phi (the surface's reaction is -f_n grad Phi)
    phi, phi_dot : float       the surface function and its rate
    """
    a: np.ndarray
    lambda_c: np.ndarray
    normal_force: float
    phi: float
    phi_dot: float


class SurfacePlant(ClosedChainPlant):
    """:class:`ClosedChainPlant` with its object on a rigid, frictionless, bilateral surface
    Phi(p, R) = 0 (``object.constraint``; 002, eq. 10-11; 003, eq. 7).

    Pinocchio's constraint models hold frames together; an arbitrary Phi is none of them, so
    the plant solves the KKT system itself::

        [ M   J' ] [  a      ]   [ tau - nle ]
        [ J   0  ] [ -lambda ] = [ gamma*    ]        J = [J_g; J_s]

    M (``crba``, armature included) and nle (``nonLinearEffects``) are Pinocchio's; J_g are
    the grasps' rows exactly as ``constraintDynamics`` uses them (``getConstraintsJacobian``
    after a ``constraintDynamics`` call, which also places the constraint frames), and their
    right-hand side gamma*_g = J_g a_g with a_g that call's accelerations: Pinocchio's own
    constraint acceleration, J_g a + drift = -Kp e - Kd e' (Baumgarte, the parent's gains;
    independent of tau, and exact to the proximal solver's 1e-11).
    The surface row J_s = dPhi'/dV on the free flyer's local twist V = [v; w] (CasADi, from
    :func:`mac.model.surface_function`: Phi' = dPhi/dp R v + dPhi/dR : R [w]x) with
    gamma*_s = -gamma_s - Kp Phi - Kd Phi' (the same gains).  The whole KKT matrix is solved
    in least squares (rcond 1e-11): planar arms' out-of-plane grasp rows are dependent (both
    grasps fix the object's z, roll and pitch), and there the grasps' multipliers are the
    minimum-norm ones (their sum is exact; contact_wrenches's in-plane components are
    unique); a hinge's dependent row the same.

    The surface's multiplier is -f_n: the generalized force on the object is
    ``J_s' lambda_s = -f_n J_s'`` (002, eq. 11: F_c = -J_c' f_n), f_n > 0 when the object
    presses along +grad Phi.

    The object's true mass and inertia: ``simulate.plant.object`` (System.simulation.
    plant_object) when the system has one and `plant_object` is True, absolute (not scaled by
    `perturbation`; its centre of mass the model's); ``params["object"]`` overrides it where it
    gives a field.  The state layout, ``joints``, ``measure``, ``drift`` are the parent's.

    Parameters
    ----------
    system : System
        With ``object.constraint``.
    perturbation : float
        Masses and inertias of the arms and (without a plant object) the object x (1 + p).
    baumgarte : (float, float)
        Position and velocity gains of the constraints' stabilization (1/s^2, 1/s).
    params : dict or None
        :func:`make_plant`'s per-link parameters.
    plant_object : bool
        Use ``simulate.plant.object``; False: the controller's object (``object.mass`` /
        ``inertia``), e.g. to check the model against the plant exactly.
    """

    def __init__(self, system: System, perturbation: float = 0.0,
                 baumgarte: tuple[float, float] = (400.0, 40.0), params=None, *,
                 plant_object: bool = True) -> None:
        if system.object is None or system.object.constraint is None:
            raise ValueError("SurfacePlant: the system has no object.constraint")
        true = system.simulation.plant_object if plant_object and system.simulation is not None else None
        if true is not None:
            given = {k: val for k, val in zip(("mass", "inertia"), true) if val is not None}
            params = dict(params or {})
            params["object"] = {**given, **params.get("object", {})}
        super().__init__(system, perturbation, baumgarte, params)
        self._kin = _surface_kinematics(system)

    def _object_state(self, x: np.ndarray, v: np.ndarray):
        n = self.nth
        T = self.object_pose(x)
        return T.translation, T.rotation.ravel(order="F"), np.asarray(v[n:n + 6], dtype=float)

    def surface(self, x: np.ndarray) -> float:
        """Phi at configuration `x` (the drift off the surface; 0 on it)."""
        p, R, _ = self._object_state(x, np.zeros(self._nv))
        return float(self._kin(p, R, np.zeros(6))[0][0])

    def coordinates(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """r = [Phi; r_p] (k,) and r' (k,) of the plant's object (002, eq. 12-14)."""
        r, rdot, _, _ = self._kin(*self._object_state(x, v))
        return np.asarray(r, float).ravel(), np.asarray(rdot, float).ravel()

    def solve(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> SurfaceSolution:
        """The constraint dynamics at (x, v) under the joint torques `tau` (the controller's,
        N m / N: a hinge's entry dropped as the parent does), see the class."""
        if self.friction is not None:
            tau = tau - joint_friction(v[:self.nth], *self.friction)
        if len(tau) != self.nth:
            tau = np.asarray(tau)[self._act]
        model, data = self.model, self.data
        full = np.concatenate([np.asarray(tau, dtype=float), np.zeros(6)])
        # the grasps alone: places the constraint frames, and its accelerations satisfy
        # Pinocchio's grasp rows J_g a = -drift - Kp e - Kd e' (independent of tau)
        a_g = pin.constraintDynamics(model, data, x, v, full, self.cmodels, self.cdatas, self.prox).copy()
        J_g = pin.getConstraintsJacobian(model, data, self.cmodels, self.cdatas)
        rhs_g = J_g @ a_g
        p, R, V = self._object_state(x, v)
        r, rdot, J_s, gamma = self._kin(p, R, V)
        phi, phid = float(r[0]), float(rdot[0])
        kp, kd = self.baumgarte
        J = np.vstack([J_g, np.zeros((1, self._nv))])
        J[-1, self.nth:self.nth + 6] = np.asarray(J_s, float).ravel()
        rhs = np.concatenate([rhs_g, [-float(gamma) - kp * phi - kd * phid]])   # Phi'' = -Kp Phi - Kd Phi'
        M = pin.crba(model, data, x)
        M = np.triu(M) + np.triu(M, 1).T
        nle = pin.nonLinearEffects(model, data, x, v)
        n, k = M.shape[0], J.shape[0]
        # the whole KKT matrix (cond ~ 1e2..1e3), not its Schur complement J M^-1 J': M's
        # condition (1e5 for a PUMA 560's wrist) would cost 1e-9 in a; least squares for the
        # dependent grasp rows (a unique, their multipliers the minimum-norm ones)
        K = np.block([[M, -J.T], [J, np.zeros((k, k))]])
        sol = np.linalg.lstsq(K, np.concatenate([full - nle, rhs]), rcond=1e-11)[0]
        a, lam = sol[:n], sol[n:]                # M a + nle = tau + J' lambda
        return SurfaceSolution(a=a, lambda_c=lam[:-1], normal_force=-float(lam[-1]), phi=phi, phi_dot=phid)

    def acceleration(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The plant's accelerations (nv,) under joint torques `tau` (:meth:`solve`)."""
        return self.solve(x, v, tau).a

    def normal_force(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> float:
        """f_n, N: the force the object exerts on the surface along +grad Phi (002, eq. 11)."""
        return self.solve(x, v, tau).normal_force

    def contact_wrenches(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Wrench each arm exerts on the object at its tip, world axes [f; m], stacked (6 m),
        with the surface's reaction in the balance (the parent's layout and sign)."""
        return self._tip_wrenches(self.solve(x, v, tau).lambda_c)

    def object_acceleration(self, x: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The model's nu' (k,) from the plant's state and accelerations: the object origin's
        acceleration and the angular acceleration, world axes (planar: x, y, w_z rows);
        d/dt (R v) = R (v' + w x v), d/dt (R w) = R w'."""
        n = self.nth
        R = self.object_pose(x).rotation
        vl, wl = v[n:n + 3], v[n + 3:n + 6]
        out = np.concatenate([R @ (a[n:n + 3] + np.cross(wl, vl)), R @ a[n + 3:n + 6]])
        return out[[0, 1, 5]] if self.planar else out

    def initial(self, theta: np.ndarray, theta_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The parent's closed configuration, refused off the surface (:func:`check_on_surface`)."""
        x, v = super().initial(theta, theta_d)
        T = self.object_pose(x)
        check_on_surface(self.system, T.homogeneous, "simulate.object_pose (the object pose of the start joints q0)")
        return x, v

    # the general interface's records
    def normal_force_state(self, s: np.ndarray, u: np.ndarray) -> float:
        c, v, _ = self._split(s)
        return self.normal_force(c, v, self.joint_torque(s, u))

    def surface_state(self, s: np.ndarray) -> float:
        return self.surface(self._split(s)[0])

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """Recorded per tick: ``normal_force`` f_n (N), ``phi`` (the drift off the surface)
        and ``r``, ``r_dot``: the plant object's r = [Phi; r_p] and its rate."""
        c, v, _ = self._split(s)
        r, rd = self.coordinates(c, v)
        return {"normal_force": np.array([self.normal_force(c, v, self.joint_torque(s, u))]),
                "phi": np.array([r[0]]), "r": r, "r_dot": rd}


def make_plant(system: System, perturbation: float = 0.0, params=None, contact=None,
               torque_scale: float = 1.0):
    """The plant of `system`: by :func:`mac.laws.actuation` and whether the arms hold an object.

    `perturbation` scales the links' (and the object's) masses and inertias by 1 + p;
    `params` then sets the actual values where it gives them (:func:`nominal_params`'s layout:
    ``{arm: {"mass": (n,), "com": (n, 3), "inertia": (n, 3, 3)}, "object": {"mass", "com",
    "inertia"}}``, absolute, the model's link frames; absent keys keep the model's value);
    `contact`: keyword arguments of :class:`ContactPlant` (``environment``, ``sensor_noise``,
    ``sensor_bias``, ``seed``) for a system with an environment or sensors; `torque_scale`:
    the actuators' gain of a torque-driven free arm's :class:`Plant` (ValueError elsewhere).
    An object on a surface (``object.constraint``) gets :class:`SurfacePlant` (its object
    ``simulate.plant.object`` where the file gives one)."""
    from ..laws import actuation, formulation

    act = actuation(system)
    closed = formulation(system).holds_object
    if torque_scale != 1.0:
        if closed or act != "torque" or system.environment or system.sensors or contact:
            raise ValueError("torque_scale: an actuator gain is simulated for torque-driven free "
                             "arms without contact (Plant) only")
        return Plant(system, perturbation, params, torque_scale)
    if closed:
        if act == "voltage":
            raise ValueError("a closed chain of voltage-driven arms has no plant yet (the motor "
                             "plant is for free arms)")
        if system.object.constraint is not None:  # the object on a surface (002, 003)
            if act != "torque":
                raise ValueError("an object on a surface (object.constraint) has a plant for "
                                 "torque-driven rigid arms only (SurfacePlant)")
            return SurfacePlant(system, perturbation, params=params)
        return (FlexibleClosedChainPlant if act == "flexible" else ClosedChainPlant)(system, perturbation,
                                                                                    params=params)
    if params and "object" in params:
        raise ValueError("params: 'object' is for a closed chain; these arms hold no object")
    if act == "torque" and (system.environment or system.sensors):
        contact = dict(contact or {})
        if contact.get("box") is not None:
            return BoxPlant(system, perturbation, params, **contact)
        contact.pop("box", None)
        return ContactPlant(system, perturbation, params, **contact)
    if contact:
        raise ValueError("contact options (environment, sensor_noise, ...) need a system with "
                         "environment or sensors")
    return {"torque": Plant, "voltage": MotorPlant, "flexible": FlexiblePlant}[act](system, perturbation, params)
