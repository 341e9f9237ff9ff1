"""`mac verify`: compare every model quantity with Pinocchio at random states."""
from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from ..describe import System
from ..model import (Model, closure, constrained_model, joint_bounds, output_layout, pose_transform,
                     surface_function)
from .reference import PinocchioSystem

__all__ = ["VerifyReport", "project_to_surface", "random_states", "surface_dynamics", "surface_model_function", "surface_samples",
           "verify_model", "verify_surface"]

TOLERANCE = 1e-9  # relative, per the verification standard (docs/verification.md)


def random_states(system: System, n: int, seed: int = 0, speed: float = 2.0):
    """Yield `n` random (q, qd): q uniform within the joint limits where they are finite
    (else +-pi rad, +-0.5 m), qd uniform in +-`speed`.  Avoids the ZYX gimbal lock
    (|cos pitch| < 0.02), where Euler-angle rates are ill-conditioned in any implementation."""
    rng = np.random.default_rng(seed)
    lo, hi = joint_bounds(system)
    ref = PinocchioSystem(system) if system.task.orientation != "none" else None
    made = rejected = 0
    while made < n:
        q = rng.uniform(lo, hi)
        frames = ([ref._object(q)[1][:3, :3]] if ref._holds_object()
                  else [a.tip_pose(q[s])[:3, :3] for a, s in zip(ref.arms, ref.slices)]) if ref else []
        if any(abs(np.cos(np.arcsin(np.clip(-R[2, 0], -1, 1)))) < 0.02 for R in frames):
            rejected += 1
            if rejected > 100 * n + 1000:
                raise ValueError("the tip's ZYX pitch is at +-90 deg at almost every joint state "
                                 "(gimbal lock): rotate the tool frame or use "
                                 "task.orientation none/planar")
            continue
        made += 1
        yield q, rng.uniform(-speed, speed, q.size)


@dataclass
class VerifyReport:
    """Largest absolute and relative error per quantity over the sampled states."""
    states: int
    abs_err: dict[str, float] = field(default_factory=dict)
    rel_err: dict[str, float] = field(default_factory=dict)
    tolerance: float = TOLERANCE

    def add(self, name: str, mine: np.ndarray, ref: np.ndarray, angles: slice | None = None) -> None:
        d = np.asarray(mine, dtype=float) - np.asarray(ref, dtype=float)
        if angles is not None:  # angles compare modulo 2 pi
            d = np.array(d)
            d[angles] = (d[angles] + np.pi) % (2 * np.pi) - np.pi
        a = float(np.max(np.abs(d)))
        r = a / max(float(np.max(np.abs(ref))), 1e-12)
        self.abs_err[name] = max(self.abs_err.get(name, 0.0), a)
        self.rel_err[name] = max(self.rel_err.get(name, 0.0), r)

    @property
    def ok(self) -> bool:
        return all(r <= self.tolerance for r in self.rel_err.values())

    def table(self) -> str:
        lines = [f"{'quantity':<18}{'max abs error':>16}{'max rel error':>16}",
                 "-" * 50]
        for k in self.abs_err:
            flag = "" if self.rel_err[k] <= self.tolerance else "   FAIL"
            lines.append(f"{k:<18}{self.abs_err[k]:>16.3e}{self.rel_err[k]:>16.3e}{flag}")
        lines.append(f"{self.states} random states; tolerance {self.tolerance:g} relative: "
                     + ("ok" if self.ok else "FAILED"))
        return "\n".join(lines)


def verify_model(model: Model, n: int = 200, seed: int = 0) -> VerifyReport:
    """Compare M, bias, G, tip poses, y, dy/dq, dJy/dt qd and the geometric Jacobians of
    `model` with Pinocchio at `n` random states."""
    system = model.system
    ref = PinocchioSystem(system)
    rep = VerifyReport(states=n)
    ang = output_layout(system)[0]
    for q, qd in random_states(system, n, seed):
        rep.add("mass_matrix", model.mass_matrix(q), ref.mass_matrix(q))
        rep.add("bias", model.bias(q, qd), ref.bias(q, qd))
        rep.add("gravity", model.gravity(q), ref.gravity(q))
        rep.add("output", model.output(q), ref.output(q), angles=ang)
        Jy, dJy = ref.output_jacobian_and_drift(q, qd)
        rep.add("output_jacobian", model.output_jacobian(q), Jy)
        rep.add("output_drift", model.output_drift(q, qd), dJy)
        for arm, pa, s in zip(system.arms, ref.arms, ref.slices):
            rep.add("tip_pose", model.tip_pose(q, arm.name), pa.tip_pose(q[s]))
            J, dJ = model.jacobian(q, qd, arm.name)
            Jr, dJr = pa.jacobian(q[s], qd[s])
            rep.add("jacobian", J, Jr)
            rep.add("jacobian_drift", dJ, dJr)
    return rep


def float_torque_error(system: System, states: int = 100, seed: int = 0) -> tuple[float, int]:
    """Largest relative torque difference of the float build against the double build.

    Both are compiled into temporary folders and stepped at the same random states with
    the reference 1 cm / 10 mrad off the current output.  Returns (error, states used): states
    where either build reports a singular A(x) are skipped (the float build's threshold is
    higher on purpose, so near a singularity it damps where the double build does not).
    """
    # mac.compiler loads python-control and matplotlib (~0.6 s): not by import mac.harness
    from ..compiler import compile

    with tempfile.TemporaryDirectory() as tmp:
        mk = lambda real: dataclasses.replace(system, codegen=dataclasses.replace(system.codegen, real=real))
        cf = compile(mk("float"), Path(tmp) / "f", log=lambda m: None)
        cd = compile(mk("double"), Path(tmp) / "d", log=lambda m: None)
        worst, used = 0.0, 0
        for q, qd in random_states(system, states, seed, speed=1.0):
            yd = cd.output(q) + 0.01
            zero = np.zeros(cd.ny)
            td = cd.step(0.0, q, qd, yd, zero, zero)
            tf = cf.step(0.0, q, qd, yd, zero, zero)
            if (cd.last_status | cf.last_status) & cd.status_codes["SINGULAR"]:
                continue
            worst = max(worst, float(np.abs(tf - td).max() / max(np.abs(td).max(), 1e-12)))
            used += 1
    if used == 0:
        raise RuntimeError(f"the float build was compared at no state: one of the builds is singular "
                           f"at all {states} sample states")
    return worst, used


# ----------------------------------------------------------------------------- constrained object

def surface_model_function(system: System, model: Model):
    """CasADi Function of (theta, theta_d) -> (D, E, B, J_phi, phi_drift, J_theta, dd0, Phi),
    the model side of :func:`surface_dynamics` (mac.model.constrained_model)."""
    cc = model.closed_chain
    cm = constrained_model(system, model)
    nc = system.object.constraint.k  # (k constraints: J_phi's nc rows, their drifts and values)
    out = [cc.D, cc.E, cc.B, cm.J_phi, cm.r_drift[:nc], ca.vertcat(*cc.J_theta), ca.vertcat(*cc.dd0), cm.rho[:nc]]
    if cm.t is not None:  # a surface that moves: checked where it is at the start, t = 0
        out = [ca.substitute(e, cm.t, ca.SX(0.0)) for e in out]
    return ca.Function("surface_model", [cc.theta, cc.theta_d], out)


def surface_dynamics(fn, theta: np.ndarray, theta_d: np.ndarray, tau: np.ndarray
                     ) -> tuple[np.ndarray, float, np.ndarray]:
    """The controller's reduced model on the surface: nu', f_n and theta'' under `tau`.

    With the surface's reaction -J_phi' f_n (002, eq. 11; mac.model.ConstrainedModel) the
    closed chain ``D nu' + E = B tau - J_phi' f_n`` and the constraint held twice
    differentiated, Phi'' = J_phi nu' + r_drift[0] = 0 (002, eq. 13-14), are one KKT system::

        [ D      J_phi' ] [ nu' ]   [ B tau - E   ]
        [ J_phi  0      ] [ f_n ] = [ -r_drift[0] ]

    Parameters
    ----------
    fn : casadi.Function
        :func:`surface_model_function` of the system.
    theta, theta_d : ndarray (nq,)
        Joint angles and rates of every arm (rad, rad/s; m, m/s), a closed state on the surface.
    tau : ndarray (nq,)
        Joint torques, N m (N).

    Returns
    -------
    nu_dot : ndarray (k,)
        Object acceleration [v_o'; w'] at its origin, world axes (planar: x, y, w_z), m/s^2, rad/s^2.
    f_n : float or ndarray (nc,)
        N, the force the object exerts on the surface along +grad Phi (with k > 1 constraints
        the k forces, each along +grad Phi_i: J_phi has k rows).
    theta_dd : ndarray (nq,)
        Joint accelerations J_theta nu' + dd0.
    """
    D, E, B, Jp, drift, Jth, dd0, _ = (np.asarray(v, float) for v in fn(theta, theta_d))
    k, nc = D.shape[0], Jp.shape[0]
    K = np.block([[D, Jp.T], [Jp, np.zeros((nc, nc))]])
    sol = np.linalg.solve(K, np.concatenate([B @ np.asarray(tau, float) - E.ravel(), -drift.ravel()]))
    nu_dot = sol[:k]
    return nu_dot, (float(sol[k]) if nc == 1 else sol[k:]), Jth @ nu_dot + dd0.ravel()


def project_to_surface(system: System, pose, iterations: int = 30, tol: float = 1e-14) -> np.ndarray:
    """The pose vector `pose` (planar [x, y, yaw] or [x, y, z, yaw, pitch, roll], m, rad) moved
    onto Phi = 0 by Newton steps along grad Phi in the pose coordinates,
    y <- y - Phi grad / |grad|^2 (k > 1 constraints: the minimum-norm step, y <- y - G^+ Phi
    with G the (k, ny) Jacobian).  ValueError when it does not reach |Phi| < `tol`."""
    y = np.array(pose, dtype=float).ravel()
    ys = ca.SX.sym("y", y.size)
    p, R = pose_transform(ys)
    nc = system.object.constraint.k
    if nc > 1:
        phis = surface_function(system)(p, ca.vec(R))[:nc]
        f = ca.Function("phi_jac", [ys], [phis, ca.jacobian(phis, ys)])
        for _ in range(iterations):
            v, G = (np.asarray(a, float) for a in f(y))
            v = v.ravel()
            if np.abs(v).max() < tol:
                return y
            y = y - np.linalg.lstsq(G, v, rcond=None)[0]
        raise ValueError(f"project_to_surface: max |Phi_i| = {np.abs(v).max():.3g} after {iterations} Newton "
                         f"steps from {pose}")
    phi = surface_function(system)(p, ca.vec(R))[0]
    f = ca.Function("phi_grad", [ys], [phi, ca.gradient(phi, ys)])
    for _ in range(iterations):
        v, g = (np.asarray(a, float).ravel() for a in f(y))
        if abs(v[0]) < tol:
            return y
        y = y - v[0] * g / max(float(g @ g), 1e-300)
    raise ValueError(f"project_to_surface: Phi = {v[0]:.3g} after {iterations} Newton steps from {pose}")


def surface_samples(model: Model, n: int = 20, seed: int = 0, *, spread: tuple[float, float] = (0.05, 0.1),
                    speed: float = 0.5, accel: float = 2.0):
    """Yield `n` random closed states on the surface with random torques, the model's and the
    plant's numbers side by side.

    Each sample: the start pose ``simulate.object_pose`` moved by up to +-spread (m, rad),
    projected onto Phi = 0 (:func:`project_to_surface`), closed by :func:`mac.model.closure`
    (its guess the closure of the start pose); nu random in +-`speed` less its component
    along J_phi (tangent: J_phi nu = 0) and theta_d = J_theta nu; the torques those of a random
    motion (nu'* in +-`accel` on the surface, f_n* of either sign and of the size of the
    gravity terms, a random internal loading: B tau = D nu'* + E + J_phi' f_n*).  The plant is
    :class:`mac.harness.plants.SurfacePlant` with the model's object (no ``simulate.plant.
    object``) and its Baumgarte gains off (on an exact state its terms vanish; the closure's
    1e-12 residual times Kp would show as noise): both sides must agree to round-off.

    Yields
    ------
    dict
        theta, theta_d, tau (nq,); nu_dot_model, nu_dot_plant (k,); f_n_model, f_n_plant
        (N); theta_dd_model, theta_dd_plant (the plant's joints); nu_dot_target, f_n_target
        (what the torques were made for); phi, drift (the plant state's Phi and grasp drift, m).
    """
    # the plant models: for the surface check only, not loaded by import mac.harness
    from .plants import SurfacePlant

    system = model.system
    sim = system.simulation
    if sim is None or sim.object_pose is None:
        raise ValueError("the surface check samples around simulate.object_pose: the system has none")
    fn = surface_model_function(system, model)
    # Baumgarte off: on an exact state its terms vanish, and the closure's 1e-12 m residual
    # times Kp = 400 1/s^2 would show as 1e-9 noise in f_n
    plant = SurfacePlant(system, plant_object=False, baumgarte=(0.0, 0.0))
    rng = np.random.default_rng(seed)
    y0 = np.asarray(sim.object_pose, float)
    ang = np.arange(y0.size) >= (2 if y0.size == 3 else 3)
    q_ref = closure(system, project_to_surface(system, y0), sim.q0, model=model)
    nth = plant.nth
    made = tries = 0
    while made < n:
        tries += 1
        if tries > 20 * n + 20:
            raise ValueError("the surface check found too few closable poses near simulate.object_pose")
        y = project_to_surface(system, y0 + rng.uniform(-1, 1, y0.size) * np.where(ang, spread[1], spread[0]))
        try:
            theta = closure(system, y, q_ref, model=model)
        except ValueError:
            continue
        Jth = np.asarray(fn(theta, np.zeros_like(theta))[5], float)
        if np.linalg.cond(Jth) > 1e6:  # near an arm's singularity
            continue
        Jp = np.asarray(fn(theta, np.zeros_like(theta))[3], float)
        nc = Jp.shape[0]
        jp = Jp.ravel() if nc == 1 else Jp
        nu = rng.uniform(-speed, speed, Jp.shape[1])
        if nc == 1:
            nu -= jp * (jp @ nu) / (jp @ jp)          # tangent to the surface: J_phi nu = 0
        else:  # tangent to every constraint: nu less its part in J_phi's row space
            nu -= Jp.T @ np.linalg.solve(Jp @ Jp.T, Jp @ nu)
        theta_d = Jth @ nu
        D, E, B, _, drift, _, _, _ = (np.asarray(v, float) for v in fn(theta, theta_d))
        # the torques of a random motion: nu'* on the surface (J_phi nu'* = -r_drift[0]), f_n* of
        # either sign, |f_n*| in [0.2, 2] x the gravity scale |E|max (away from 0, so that its
        # relative error means something), and a random internal loading in the null space of B
        acc = rng.uniform(-accel, accel, Jp.shape[1])
        scale = max(np.abs(E).max(), 1.0)
        if nc == 1:
            acc -= jp * (jp @ acc + drift.item()) / (jp @ jp)
            f_target = rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 2.0) * scale
            tau = np.linalg.lstsq(B, D @ acc + E.ravel() + jp * f_target, rcond=None)[0]
        else:
            acc -= Jp.T @ np.linalg.solve(Jp @ Jp.T, Jp @ acc + drift.ravel())
            f_target = rng.choice([-1.0, 1.0], nc) * rng.uniform(0.2, 2.0, nc) * scale
            tau = np.linalg.lstsq(B, D @ acc + E.ravel() + Jp.T @ f_target, rcond=None)[0]
        Nb = np.linalg.svd(B)[2][B.shape[0]:].T
        if Nb.size:
            tau = tau + Nb @ rng.uniform(-1, 1, Nb.shape[1]) * np.abs(tau).max() / np.sqrt(Nb.shape[1])
        nu_dot, f_n, thdd = surface_dynamics(fn, theta, theta_d, tau)
        x, _ = plant.initial(theta, np.zeros_like(theta))
        R = plant.object_pose(x).rotation
        tw = np.zeros(6)
        tw[_twist_rows(plant)] = nu
        v = np.concatenate([theta_d[plant._act], R.T @ tw[:3], R.T @ tw[3:]])
        sol = plant.solve(x, v, tau)
        made += 1
        yield {"theta": theta, "theta_d": theta_d, "tau": tau,
               "nu_dot_model": nu_dot, "nu_dot_plant": plant.object_acceleration(x, v, sol.a),
               "f_n_model": f_n, "f_n_plant": sol.normal_force if nc == 1 else sol.normal_forces,
               "theta_dd_model": thdd[plant._act], "theta_dd_plant": sol.a[:nth],
               "nu_dot_target": acc, "f_n_target": f_target,
               "phi": sol.phi if nc == 1 else float(np.abs(sol.phis).max()), "drift": plant.drift(x)}


def _twist_rows(plant) -> list[int]:
    """The rows of [v; w] the model's nu keeps (planar: x, y, w_z)."""
    return [0, 1, 5] if plant.planar else list(range(6))


def verify_surface(model: Model, n: int = 20, seed: int = 0) -> VerifyReport:
    """``mac verify`` for an object on a surface: the reduced model's nu', f_n and theta''
    (:func:`surface_dynamics`) against :class:`mac.harness.plants.SurfacePlant`'s constraint
    dynamics at `n` random closed states on the surface (:func:`surface_samples`)."""
    rep = VerifyReport(states=n)
    for s in surface_samples(model, n, seed):
        rep.add("surface nu'", s["nu_dot_model"], s["nu_dot_plant"])
        rep.add("surface f_n", s["f_n_model"], s["f_n_plant"])
        rep.add("surface theta''", s["theta_dd_model"], s["theta_dd_plant"])
    return rep
