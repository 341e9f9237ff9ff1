"""Free, torque-driven arms touching the planes of ``environment:``: :class:`ContactPlant`.

Unilateral, frictionless penalty contact ``f = n max(0, k d + b d')`` at each arm's tip, the
environment's wrench on the arm ``M qdd + C qd + g = tau - tau_f + J' f`` (001, eq. 17), and
the wrist sensors' readings ``[f, (p_tip - p_s) x f]`` with a bias and white noise when asked,
and an arm's joint torques due to its contact, ``tau_s = J' F``, where it has no wrist sensor
(``environment[].force_from: joint_torques``).
A curved surface (``environment[].surface.expression``) takes d = -Phi / |grad Phi| and
n = grad Phi / |grad Phi| at the tip (:class:`CurvedSurface`) in the place of the plane's.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ...schema import FORCE_AXES, MOMENT_AXES
from .rigid import Plant

if TYPE_CHECKING:
    from ...describe import System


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


def curved_derivatives(expression: str) -> tuple[list, object, list, list]:
    """SymPy's (x, y, z symbols, Phi, grad Phi (3,), Hessian (3 x 3 rows)) of a curved surface's
    ``environment[].surface.expression``: what :class:`CurvedSurface` lambdifies and the
    compiled loop prints as C (:func:`mac.harness.fastsim._curved_library`)."""
    import sympy as sp  # SymPy's import (about a second): only for a curved surface

    from ...describe.contact import CURVED_NAMES
    from ...describe.expressions import parse_expression

    syms = [sp.Symbol(n, real=True) for n in CURVED_NAMES]
    phi = parse_expression(expression, CURVED_NAMES)
    grad = [sp.diff(phi, v) for v in syms]
    return syms, phi, grad, [[sp.diff(g, v) for v in syms] for g in grad]


class CurvedSurface:
    """A curved surface Phi(x, y, z) = 0 (``environment[].surface.expression``), Phi > 0 in
    free space, in numpy: at a point p the first-order penetration d = -Phi / |grad Phi|, the
    unit normal n = grad Phi / |grad Phi| and the gradient of d,
    ``grad d = -n + Phi H grad Phi / |grad Phi|^3`` (H Phi's Hessian), so that d' = grad d . v.
    Phi, grad Phi and H are SymPy's derivatives of the system file's expression, lambdified."""

    def __init__(self, expression: str) -> None:
        import sympy as sp

        syms, phi, grad, hess = curved_derivatives(expression)
        self.expression = expression
        self._f = sp.lambdify([syms], [phi, grad, hess], modules="numpy")

    def __call__(self, p: np.ndarray, v: np.ndarray | None = None):
        """(d (m), n (3,), d' (m/s; 0 without v), grad d (3,)) at the point p (3,) moving at v."""
        phi, g, H = self._f(np.asarray(p, float))
        phi, g, H = float(phi), np.asarray(g, float).reshape(3), np.asarray(H, float).reshape(3, 3)
        ng = float(np.linalg.norm(g))
        n = g / ng
        grad_d = -n + phi * (H @ g) / ng ** 3
        return -phi / ng, n, (0.0 if v is None else float(grad_d @ np.asarray(v, float))), grad_d


def face_moment_and_rate(R: np.ndarray, w: np.ndarray, n: np.ndarray, kr) -> tuple[np.ndarray, np.ndarray]:
    """A flat face's tilt moment on the arm and its rate, world axes, about the tip origin (N m,
    N m/s), a fixed plane: ``m = R m_t(u)``, u = -R' n, ``m_t = [-k_rx u_z u_y, k_ry u_z u_x,
    (k_rx - k_ry) u_x u_y]`` (:func:`mac.laws.hybrid.law.face_moment`).

    Parameters
    ----------
    R : (3, 3)
        The tip's rotation, world.
    w : (3,)
        Its angular velocity, world, rad/s.
    n : (3,)
        The plane's unit normal, world.
    kr : (k_rx, k_ry)
        The face's tilt stiffnesses, N m/rad.
    """
    krx, kry = kr
    u = -(R.T @ n)
    ud = R.T @ np.cross(w, n)  # (R' = -R' [w]x: u' = R' (w x n), the plane fixed)
    mt = np.array([-krx * u[2] * u[1], kry * u[2] * u[0], (krx - kry) * u[0] * u[1]])
    mtd = np.array([-krx * (ud[2] * u[1] + u[2] * ud[1]), kry * (ud[2] * u[0] + u[2] * ud[0]),
                    (krx - kry) * (ud[0] * u[1] + u[0] * ud[1])])
    m = R @ mt
    return m, np.cross(w, m) + R @ mtd


class ContactPlant(Plant):
    """Free, torque-driven arms touching the planes of ``environment:``, with wrist sensors.

    Each plane pushes on its arm's tip frame origin with ``f = n max(0, k d + b d')`` while
    the penetration ``d = (point - p_tip) . n`` is positive, nothing otherwise (unilateral,
    frictionless: contact is made and lost during a run); ``M qdd + C qd + g = tau - tau_f +
    J' f`` (Pinocchio's ``aba`` with the joint torques of f from its frame Jacobian).  A
    sensor reads ``[f, (p_tip - p_s) x f]`` at its frame's origin, world axes, plus a bias and
    white noise when asked; after the sensors, each arm with ``force_from: joint_torques`` reads
    its joint torques due to the contact, ``tau_s = J' F`` (F at the tip origin, with the face's
    moment), with the same bias and noise per value (N m).

    Parameters
    ----------
    system, perturbation, params
        As :class:`Plant`.
    environment : mapping or None
        The plant's actual contact per arm, ``{arm: {"stiffness", "damping", "point",
        "normal"}}`` (absent keys: the file's), so that the controller's model can be wrong; on a
        curved surface stiffness and damping only (ValueError for point or normal).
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
            if ct.expression is not None and ({"point", "normal"} & set(o)):
                raise ValueError(f"environment[{a.name!r}]: point and normal apply to a plane; arm "
                                 f"{a.name!r} touches a curved surface (expected stiffness, damping)")
            n = np.asarray(o.get("normal", ct.normal), float)
            self.contacts.append((float(o.get("stiffness", ct.stiffness)), float(o.get("damping", ct.damping)),
                                  np.asarray(o.get("point", ct.point), float), n / np.linalg.norm(n),
                                  None if ct.held_by is None else names.index(ct.held_by)))
        # per arm the curved surface (environment[].surface.expression) or None
        self._curved = [None if (ct := system.contact(a.name)) is None or ct.expression is None else
                        CurvedSurface(ct.expression) for a in system.arms]
        # per arm the face's tilt stiffness (k_rx, k_ry), N m/rad, with the plant's k, or None
        self._face_kr = [None if (ct := system.contact(a.name)) is None or ct.face is None else
                      (c[0] * ct.face[1] ** 2 / 12.0, c[0] * ct.face[0] ** 2 / 12.0)
                      for a, c in zip(system.arms, self.contacts)]
        self.sensor_arms = [names.index(sn.arm) for sn in system.sensors]
        self.sensor_frames = []
        for sn in system.sensors:
            pa = self.arms[names.index(sn.arm)]
            joint = pa.model.frames[pa.tool_frame].parentJoint
            self.sensor_frames.append(pa.model.addFrame(pin.Frame(
                "mac_sensor", joint, pin.SE3(sn.placement), pin.FrameType.OP_FRAME)))
            pa.data = pa.model.createData()
        # arms without a wrist sensor whose controller reads tau_s = J' F instead
        # (environment[].force_from: joint_torques), after the sensors, in environment order
        self.torque_arms = [names.index(c.arm) for c in system.environment if c.joint_torques]
        self.ntorque = sum(self.arms[i].model.nv for i in self.torque_arms)
        self.nmeas = 6 * len(system.sensors) + self.ntorque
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
        p, _, v, _, J = self._tip(i, q, qd)
        if self._curved[i] is not None:  # n and d from Phi at the tip (CurvedSurface)
            d, n, dd, _ = self._curved[i](p, v)
        else:
            P, n, Pd, nd = self._plane(i, q, qd)
            d = float((P - p) @ n)
            dd = float((Pd - v) @ n + (P - p) @ nd)
        fn = max(0.0, k * d + b * dd) if d > 0 else 0.0
        f = fn * n + (self._tangential(i, p, v, n) if d > 0 else 0.0)
        return f, k * max(d, 0.0), p, J, d, dd

    def face_moment(self, i: int, q: np.ndarray, qd: np.ndarray, *, always: bool = False):
        """Arm i's face moment on the arm (world, about the tip origin, N m) and its rate: the
        plane's springs over the tilted face, ``R m_tip(u)``, u = -R' n (see
        :func:`mac.laws.hybrid.law.face_moment`), while the face's centre is in the surface
        (`always`: whatever d, the quantity the moment rows track).  None without a face."""
        kr = self._face_kr[i] if i < len(self._face_kr) else None
        if kr is None:
            return None
        _, n, _, _ = self._plane(i, q, qd)
        p, R, v, w, _ = self._tip(i, q, qd)
        P = self.contacts[i][2]
        if not always and float((P - p) @ n) <= 0:
            return np.zeros(3), np.zeros(3)
        return face_moment_and_rate(R, w, n, kr)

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
            fm = self.face_moment(i, q, qd)
            if fm is not None:
                tau[sl] += J[3:].T @ fm[0]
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
            fm = self.face_moment(i, q, qd)
            if fm is not None:
                out[6 * j + 3:6 * j + 6] += fm[0]
        at = 6 * len(self.sensor_arms)
        for i in self.torque_arms:
            n = self.slices[i].stop - self.slices[i].start
            out[at:at + n] = self.contact_torque(i, q, qd)
            at += n
        return out

    def contact_wrench(self, i: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The contact's wrench on arm i at its tip origin, world axes (6,) [f, m] (N, N m):
        the plane's force and, with a face, its tilt moment (zero off the surface)."""
        c = self.contact_force(i, q, qd)
        if c is None:
            return np.zeros(6)
        fm = self.face_moment(i, q, qd)
        return np.concatenate([c[0], np.zeros(3) if fm is None else fm[0]])

    def extras(self, s: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """Recorded per tick with joint-torque arms: ``contact_wrench``, each such arm's true
        contact wrench at its tip origin (6 per arm, environment order), what the controller
        estimates from tau_s; nothing more otherwise."""
        if not self.torque_arms:
            return super().extras(s, u)
        q, qd = self.links(s)
        return {"contact_wrench": np.concatenate([self.contact_wrench(i, q, qd) for i in self.torque_arms])}

    def contact_torque(self, i: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """What arm i's joint torque sensors read of its contact (n,): tau_s = J' F, F the
        :meth:`contact_wrench` and J the tip's frame Jacobian (world axes), the same joint
        torques :meth:`acceleration` applies (001 eq. 17; ``force_from: joint_torques``)."""
        c = self.contact_force(i, q, qd)
        if c is None:
            return np.zeros(self.slices[i].stop - self.slices[i].start)
        return c[3].T @ self.contact_wrench(i, q, qd)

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
        """The task output (in ``task.frame`` where given), the force rows ``n_c k d`` (N) with the plant's k and its rate: the
        spring force while the tip is in the surface (d > 0), k times the (negative) height
        above it otherwise, the quantity the force channel tracks (:mod:`mac.laws.hybrid`)."""
        y, yd = super().measure(x, v)
        per = len(y) // len(self.system.arms)
        task = self.system.task

        def axis(i: int, c: int):
            """Task axis c in the world and its rate: constant, or R_tip R_F e_c turning with
            the tip at the plant's w on a tool frame (task.frame.fixed_to: tool)."""
            if not task.on_tool:
                return task.axis(c), np.zeros(3)
            _, R, _, w, _ = self._tip(i, x, v)
            e = R @ task.axis(c)
            return e, np.cross(w, e)

        for i, a in enumerate(self.system.arms):
            ax = task.force_axis(a.name)
            if ax is None:
                continue
            c, k = FORCE_AXES.index(ax), self.contacts[i][0]  # (a face: the normal force as a point's)
            d, dd = self.contact_force(i, x, v)[4:]
            if self._curved[i] is not None:  # a curved surface's row: the normal force k d
                y[i * per + c], yd[i * per + c] = k * d, k * dd
                continue
            _, n, _, nd = self._plane(i, x, v)
            # the normal's component along the force axis: the task frame's axis c (task.frame)
            e, ed = axis(i, c)
            nc, ndc = (n[c], nd[c]) if task.frame is None else (e @ n, ed @ n + e @ nd)
            wp, wf = task.weight(ax)  # 000 eq. 21: W_p p_c + W_F F_c
            row = i * per + c
            y[row] = wp * y[row] + wf * nc * k * d
            yd[row] = wp * yd[row] + wf * k * (ndc * d + nc * dd)
        for i, a in enumerate(self.system.arms):
            for ax in task.wrench_axes(a.name):
                if ax not in MOMENT_AXES:
                    continue
                # a moment row: e . m of the face, whatever d (the quantity the law tracks)
                m, md = self.face_moment(i, x, v, always=True)
                e, ed = axis(i, MOMENT_AXES.index(ax))
                wp, wf = task.weight(ax)
                row = i * per + {"mz": 3, "my": 4, "mx": 5}[ax]
                y[row], yd[row] = wp * y[row] + wf * (e @ m), wp * yd[row] + wf * (ed @ m + e @ md)
        return y, yd
