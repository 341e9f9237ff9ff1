"""The held object on a rigid surface Phi = 0 (002, eq. 10-14; 003, eq. 7): :class:`SurfacePlant`.

:class:`~mac.harness.plants.closed_chain.ClosedChainPlant` with one more, bilateral and
frictionless constraint on the object, the KKT system solved here (Pinocchio's grasps beside the
surface row, 002 eq. 10-11), and the surface's coordinates r = [Phi; r_p] of an object pose
(:func:`surface_coordinates`, 002 eq. 12) with the check that a run starts on the surface
(:func:`check_on_surface`).
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import pinocchio as pin

from ...model import _object_transform, _skew, surface_coordinates, surface_function
from .closed_chain import ClosedChainPlant
from .params import joint_friction

if TYPE_CHECKING:
    from ...describe import System


#: the largest |Phi| (m, or the surface expression's unit) a start pose may have
SURFACE_TOLERANCE = 1e-9


def surface_value(system: System, object_pose) -> float:
    """Phi of ``object.constraint`` at an object pose: 0 on the surface; with k > 1
    constraints the Phi_i of largest magnitude (every one is 0 on the surfaces)."""
    phi = np.asarray(surface_coordinates(system, object_pose), float).ravel()[:system.object.constraint.k]
    return float(phi[np.argmax(np.abs(phi))])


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
        raise ValueError(f"{where}: expected an object pose on the surface {' = 0, '.join(c.surfaces)} = 0 "
                         f"(|Phi| < {SURFACE_TOLERANCE:g}); got Phi = {phi:.6g} at "
                         f"{np.array2string(np.asarray(object_pose, float).ravel(), precision=6)}")
    return phi


def _surface_kinematics(system: System):
    """CasADi Function ``(p, R, V) -> (r, r_dot, J_s, gamma)`` of the free flyer's pose (origin
    p (3,), rotation R (9,) column-major) and local twist V = [v; w] (6,) (Pinocchio's free
    flyer: v = R' p', [w]x = R' R'): r = [Phi; r_p] (k,) (:func:`mac.model.surface_function`),
    r' (k,), and for Phi alone its row J_s = dPhi'/dV (nc, 6) and drift gamma (nc,), so that
    ``Phi'' = J_s V' + gamma`` (002, eq. 10-11: the constraint differentiated twice; nc rows with
    ``object.constraint.surfaces``)."""
    c = system.object.constraint
    nc = c.k
    rho = surface_function(system, with_time=c.timed)
    p, Rv, V = ca.SX.sym("p", 3), ca.SX.sym("R", 9), ca.SX.sym("V", 6)
    R = ca.reshape(Rv, 3, 3)
    z = ca.vertcat(p, Rv)
    # p' = R v, R' = R [w]x: the pose's rate from the local twist
    zdot = ca.vertcat(ca.mtimes(R, V[:3]), ca.vec(ca.mtimes(R, _skew(V[3:]))))
    if c.timed:
        # a moving surface Phi(p, t): the partial rates in t join the pose's
        t = ca.SX.sym("t")
        r = rho(p, Rv, t)
        rdot = ca.jtimes(r, z, zdot) + ca.jacobian(r, t)
        phid = rdot[:nc]
        J_s = ca.jacobian(phid, V)
        gamma = ca.jtimes(phid, z, zdot) + ca.jacobian(phid, t)
        return ca.Function("surface_kinematics", [p, Rv, V, t], [r, rdot, J_s, gamma],
                           ["p", "R", "V", "t"], ["r", "r_dot", "J_s", "gamma"])
    r = rho(p, Rv)
    rdot = ca.jtimes(r, z, zdot)                  # dr/dt = dr/dp R v + dr/dR : R [w]x
    phid = rdot[:nc]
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
                               +grad Phi (the surface's reaction is -f_n grad Phi); with k > 1
                               constraints the first one's
    phi, phi_dot : float       the surface function and its rate (the first constraint's)
    normal_forces : ndarray (nc,)  f_n1 ... f_nk, each along +grad Phi_i (N)
    phis, phi_dots : ndarray (nc,) every constraint's Phi_i and Phi_i'
    """
    a: np.ndarray
    lambda_c: np.ndarray
    normal_force: float
    phi: float
    phi_dot: float
    normal_forces: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    phis: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    phi_dots: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))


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
        self.nconstraints = system.object.constraint.k  # k of 002 eq. 10: Phi in R^k
        self.timed = system.object.constraint.timed
        #: the time (s) a moving surface Phi(p, t) is at; the loop sets it before each evaluation
        self.time = 0.0

    def _kinematics(self, p, R, V):
        return self._kin(p, R, V, self.time) if self.timed else self._kin(p, R, V)

    def _object_state(self, x: np.ndarray, v: np.ndarray):
        n = self.nth
        T = self.object_pose(x)
        return T.translation, T.rotation.ravel(order="F"), np.asarray(v[n:n + 6], dtype=float)

    def surface(self, x: np.ndarray) -> float:
        """Phi at configuration `x` (the drift off the surface; 0 on it); with k > 1
        constraints the largest |Phi_i|."""
        p, R, _ = self._object_state(x, np.zeros(self._nv))
        phi = np.asarray(self._kinematics(p, R, np.zeros(6))[0], float).ravel()[:self.nconstraints]
        return float(phi[0]) if len(phi) == 1 else float(np.abs(phi).max())

    def coordinates(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """r = [Phi; r_p] (k,) and r' (k,) of the plant's object (002, eq. 12-14)."""
        r, rdot, _, _ = self._kinematics(*self._object_state(x, v))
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
        r, rdot, J_s, gamma = self._kinematics(p, R, V)
        nc = self.nconstraints
        phi, phid = np.asarray(r, float).ravel()[:nc], np.asarray(rdot, float).ravel()[:nc]
        kp, kd = self.baumgarte
        J = np.vstack([J_g, np.zeros((nc, self._nv))])
        J[-nc:, self.nth:self.nth + 6] = np.asarray(J_s, float).reshape(nc, 6)
        gam = np.asarray(gamma, float).ravel()
        rhs = np.concatenate([rhs_g, -gam - kp * phi - kd * phid])   # Phi'' = -Kp Phi - Kd Phi'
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
        f = -lam[-nc:]
        return SurfaceSolution(a=a, lambda_c=lam[:-nc], normal_force=float(f[0]), phi=float(phi[0]),
                               phi_dot=float(phid[0]), normal_forces=f, phis=phi, phi_dots=phid)

    def acceleration(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The plant's accelerations (nv,) under joint torques `tau` (:meth:`solve`)."""
        return self.solve(x, v, tau).a

    def normal_force(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> float:
        """f_n, N: the force the object exerts on the surface along +grad Phi (002, eq. 11)."""
        return self.solve(x, v, tau).normal_force

    def normal_forces(self, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """f_n1 ... f_nk (nc,), N: the force the object exerts on each constraint along +grad
        Phi_i (002, eq. 11 with Phi in R^k)."""
        return self.solve(x, v, tau).normal_forces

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
        if self.timed:  # a moving surface: where it is at the plant's time
            phi = self.surface(x)
            if not abs(phi) < SURFACE_TOLERANCE:
                raise ValueError(f"simulate.object_pose (the object pose of the start joints q0): expected an "
                                 f"object pose on the surface {self.system.object.constraint.surface} = 0 at "
                                 f"t = {self.time:g} s (|Phi| < {SURFACE_TOLERANCE:g}); got Phi = {phi:.6g}")
            return x, v
        check_on_surface(self.system, T.homogeneous, "simulate.object_pose (the object pose of the start joints q0)")
        return x, v

    # the general interface's records
    def normal_force_state(self, s: np.ndarray, u: np.ndarray) -> float:
        c, v, _ = self._split(s)
        return self.normal_force(c, v, self.joint_torque(s, u))

    def normal_forces_state(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """:meth:`normal_forces` at the general interface's state (the controller's meas)."""
        c, v, _ = self._split(s)
        return self.normal_forces(c, v, self.joint_torque(s, u))

    def surface_state(self, s: np.ndarray) -> float:
        return self.surface(self._split(s)[0])

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """Recorded per tick: ``normal_force`` f_n (N; (nc,) with k > 1 constraints), ``phi``
        (the drift off the surface, (nc,)) and ``r``, ``r_dot``: the plant object's r = [Phi;
        r_p] and its rate."""
        c, v, _ = self._split(s)
        r, rd = self.coordinates(c, v)
        nc = self.nconstraints
        return {"normal_force": np.atleast_1d(self.normal_forces(c, v, self.joint_torque(s, u))),
                "phi": np.array(r[:nc]), "r": r, "r_dot": rd}
