"""``formulation: task_space`` with ``task.force``: hybrid position/force outputs (001, eq.
17-19; for several arms each with its own sensor, 000 sec. 4, eq. 20-25).

The arm's dynamics with the environment's wrench F (measured at the wrist) are
``M qdd + C qd + g = tau + J_s' F`` (001, eq. 17, F here the wrench *on* the arm).  The
output mixes pose and force, ``y = W_p p(q) + W_F F`` (eq. 18): a force axis c takes the
place of its position and is the spring force of the contact model, ``y_c = n_c k d(q)``
with the penetration ``d = (point - p_tip) . n``.  That output has relative degree 2 in
(q, qd) like the pose, so the engine linearizes and decouples the mixed output as any other
(eq. 19), after the preliminary feedback ``tau = M w + C qd + g - J_s' F_meas`` that cancels
the measured wrench.

The measurement enters twice, as the papers have it: in ``J_s' F`` above and in the force
error.  The force channel's first linearizing coordinate is the *measured* spring force
``n_c (F_meas . n - b d')`` (the damper's share removed with the model's d') while the
sensor reads contact (normal force above ``contact_threshold``), else the model's
``n_c k min(d, 0)`` (approach: the distance to the surface times k, status NO_CONTACT); its
rate is the model's ``n_c k d'``.  With the measured force in the proportional term a
stiffness error moves the channel's poles (by sqrt(k_true / k)) but leaves no steady-state
force error; a wrong arm model or a sensor bias does, amplified by the stiff contact, which
``controller.force_integral`` removes (docs/laws/hybrid.md, "Integral action").

On a curved surface (``environment[].surface.expression``, :func:`curved_contact`) d and n are
Phi's at the tip, d = -Phi / |grad Phi| and n = grad Phi / |grad Phi|, and the force row is the
normal force ``k d(q)`` (docs/laws/hybrid.md, "Curved surfaces").

Beyond the selection, ``task.weights`` makes a row 000 eq. 21's ``W_p p_c + W_F F_c``
(diagonal), and ``task.frame.fixed_to: tool`` turns the force and moment axes with the tip,
``e_c(q) = R_tip R_F e_c``; both rows stay smooth in q (relative degree 2) and are
differentiated by CasADi, their first coordinate the pose share plus W_F times the measured
wrench (docs/laws/hybrid.md, "Tool frame", "Weights").

Without a wrist sensor (``environment[].force_from: joint_torques``) the measured wrench is
estimated from the joint torques the contact causes, ``F = (J J')^-1 J tau_s`` at the tip
origin (001, after eq. 17; :func:`wrench_from_joint_torques`), and used as a tip sensor's.
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ...describe import Contact, Sensor, System, plausible_wrench
from ...linearize import linearize, mechanical_system
from ...model import Model
from ...schema import FORCE_AXES, MOMENT_AXES
from ..base import ControlLaw, sample_states
from ..task_space.law import input_map

__all__ = ["build", "contact_geometry", "curved_contact", "face_moment", "joint_torque_arms", "meas_layout",
           "measured_wrenches", "model_wrench", "sensor_offset", "surface", "wrench_from_joint_torques"]

#: the row of y = [x, y, z, yaw, pitch, roll] a moment axis takes: mz yaw, my pitch, mx roll
MOMENT_ROW = {"mz": 3, "my": 4, "mx": 5}


def face_moment(R, n, kr):
    """The moment (world axes, about the tip origin, N m) a plane of springs exerts on a flat
    face tilted on it (``environment[].face``), SX or ndarray (3,).

    With u = -R' n the plane's inward normal in tip coordinates ((0, 0, 1) when flush), springs
    k / (a b) per unit area over the a x b face give, integrated over it,
    ``m_tip = [-k_rx u_z u_y, k_ry u_z u_x, (k_rx - k_ry) u_x u_y]``, k_rx = k b^2 / 12 and
    k_ry = k a^2 / 12 (the face's second moments of area over its area, times k), and
    ``m = R m_tip`` (exact while the whole face is in the surface)."""
    krx, kry = kr
    if isinstance(R, ca.SX):
        u = -ca.mtimes(R.T, n)
        return ca.mtimes(R, ca.vertcat(-krx * u[2] * u[1], kry * u[2] * u[0], (krx - kry) * u[0] * u[1]))
    u = -(np.asarray(R).T @ np.asarray(n))
    return np.asarray(R) @ np.array([-krx * u[2] * u[1], kry * u[2] * u[0], (krx - kry) * u[0] * u[1]])


def sensor_offset(system: System, arm: str) -> np.ndarray:
    """The sensor frame of `arm` in its tip frame (4, 4): constant, both on the last link."""
    a = next(x for x in system.arms if x.name == arm)
    return np.linalg.solve(a.tip, system.sensor(arm).placement)


def contact_geometry(ct: Contact, p, v, a0):
    """Penetration d = (point - p) . n of a fixed plane, its rate and its acceleration at
    qdd = 0 (SX or ndarray), from the tip position p, velocity v and classical acceleration a0."""
    n = ca.DM(ct.normal)
    return ca.dot(ca.DM(ct.point) - p, n), -ca.dot(n, v), -ca.dot(n, a0)


def curved_contact(ct: Contact, p):
    """Penetration and unit normal of a curved surface (``environment[].surface.expression``)
    at the tip position p (SX (3,)): d = -Phi / |grad Phi| and n = grad Phi / |grad Phi|,
    Phi's first-order distance and its normal at the tip (a plane's (point - p) . n and n
    when Phi is a plane's n . (p - point); exact where Phi is a distance).  The plant
    (:class:`mac.harness.plants.ContactPlant`) evaluates the same two from the same Phi."""
    from ...describe.contact import CURVED_NAMES
    from ...describe.expressions import parse_expression
    from ...model import sympy_to_casadi

    P = ca.SX.sym("p", 3)
    phi = sympy_to_casadi(parse_expression(ct.expression, CURVED_NAMES), dict(zip(CURVED_NAMES, ca.vertsplit(P))))
    g = ca.gradient(phi, P)
    ng = ca.norm_2(g)
    f = ca.Function("curved", [P], [-phi / ng, g / ng])
    d, n = f(p)
    return d, n


def surface(model: Model, ct: Contact):
    """The plane of `ct` in the world: point and unit normal (SX in the holder's q where it
    is ``held_by`` another arm's tip, else constants)."""
    if ct.held_by is None:
        return ca.DM(ct.point), ca.DM(ct.normal)
    h = next(a for a in model.arms if a.arm.name == ct.held_by)
    R, p = h.pose[:3, :3], h.pose[:3, 3]
    return p + ca.mtimes(R, ca.DM(ct.point)), ca.mtimes(R, ca.DM(ct.normal))


def _arm_model(model: Model, name: str):
    return next(a for a in model.arms if a.arm.name == name)


def _wrench_torque(arm_model, W, point):
    """J' W: the joint torques of the wrench W = [f, m] (world axes, about `point`) on the
    arm's last link: J_point = [J_v - [r]x J_w; J_w], r = point - p_tip, so
    J_point' W = J_v' f + J_w' (m + r x f)."""
    J = arm_model.J
    r = point - arm_model.pose[:3, 3]
    f, m = W[:3], W[3:]
    return ca.mtimes(J[:3, :].T, f) + ca.mtimes(J[3:, :].T, m + ca.cross(r, f))


def _sensor_origin(system: System, arm_model):
    R, p = arm_model.pose[:3, :3], arm_model.pose[:3, 3]
    return p + ca.mtimes(R, ca.DM(sensor_offset(system, arm_model.arm.name)[:3, 3]))


def joint_torque_arms(system: System) -> list[str]:
    """The arms whose wrench is estimated from joint torques (``environment[].force_from:
    joint_torques``), in environment order: their tau_s follow the sensors' wrenches in meas."""
    return [c.arm for c in system.environment if c.joint_torques]


def meas_layout(system: System) -> dict[str, tuple[int, int]]:
    """Where each arm's measurement is in meas: ``{arm: (start, size)}``, the wrist sensors'
    wrenches first (6 each, file order), then each joint-torque arm's tau_s (its nq values,
    environment order)."""
    out, at = {}, 0
    for sn in system.sensors:
        out[sn.arm], at = (at, 6), at + 6
    nq = {a.name: a.nq for a in system.arms}
    for arm in joint_torque_arms(system):
        out[arm], at = (at, nq[arm]), at + nq[arm]
    return out


def wrench_from_joint_torques(J, tau_s):
    """The contact wrench at the tip origin (world axes, [f, m], N and N m) from the joint
    torques it causes, tau_s = J' F (001 eq. 17): F = (J J')^-1 J tau_s (the force estimate of
    001 from joint torque sensing), SX or ndarray (6,).

    J is the tip's (6, n) Jacobian [J_v; J_w], world axes, of full row rank (n >= 6).  For
    n = 6 this is J'^-1 tau_s, solved as such (J' rather than J J', whose condition number is
    squared); for a redundant arm, n > 6, it is the pseudo-inverse's transpose J^+' tau_s, the
    least-squares wrench, exact when tau_s is J' F (tau_s in J's row space)."""
    if isinstance(J, (ca.SX, ca.MX, ca.DM)):
        if J.shape[1] == 6:
            return ca.solve(J.T, tau_s)
        return ca.solve(ca.mtimes(J, J.T), ca.mtimes(J, tau_s))
    J, tau_s = np.asarray(J, float), np.asarray(tau_s, float)
    if J.shape[1] == 6:
        return np.linalg.solve(J.T, tau_s)
    return np.linalg.solve(J @ J.T, J @ tau_s)


def measured_wrenches(system: System, model: Model, meas) -> dict[str, tuple]:
    """Per measured arm, the wrench on it the law uses, SX (6,) [f, m] world axes, and the point
    it is taken about (SX (3,)): a wrist sensor's reading at its frame's origin, or the estimate
    from the joint torques, F = (J J')^-1 J tau_s at the tip origin (:func:`wrench_from_joint_torques`)."""
    out = {}
    for arm, (i0, n) in meas_layout(system).items():
        am = _arm_model(model, arm)
        if system.sensor(arm) is not None:
            out[arm] = (meas[i0:i0 + 6], _sensor_origin(system, am))
        else:
            out[arm] = (wrench_from_joint_torques(ca.SX(am.J), meas[i0:i0 + n]), am.pose[:3, 3])
    return out


def model_wrench(system: System, model: Model):
    """What every sensor would read under the controller's contact model, SX (NMEAS,) in
    (q, qd): the wrench ``n max(0, k d + b d')`` while d > 0, at the sensor origin (the contact
    at the tip origin), zero for a sensor's arm without an environment; for a joint-torque arm
    (``force_from: joint_torques``) the joint torques of that wrench at the tip, J' F.  The
    fallback of a non-finite measurement and the meas of ``feedback_x``."""
    s, out = model.sym, []
    for arm in meas_layout(system):
        am = _arm_model(model, arm)
        ct = system.contact(arm)
        if ct is None:
            out.append(ca.SX.zeros(6))
            continue
        p = am.pose[:3, 3]
        if ct.expression is None:
            P, n = surface(model, ct)
            d = ca.dot(P - p, n)
        else:
            d, n = curved_contact(ct, p)
        dd = ca.jtimes(d, s.q, s.qd)  # the relative rate (a plane on another arm moves)
        f = ca.if_else(d > 0, ca.fmax(0, ct.stiffness * d + ct.damping * dd), 0) * n
        sensor = system.sensor(arm) is not None
        m = ca.cross(p - _sensor_origin(system, am), f) if sensor else ca.SX.zeros(3)
        if ct.face is not None:  # the face's tilt moment, while its centre is in the surface
            m = m + ca.if_else(d > 0, 1, 0) * face_moment(am.pose[:3, :3], n, ct.rotational_stiffness)
        # a joint-torque arm reads tau_s = J' F of the wrench at its tip origin (001 eq. 17)
        out.append(ca.vertcat(f, m) if sensor else ca.mtimes(ca.SX(am.J).T, ca.vertcat(f, m)))
    return ca.vertcat(*out)


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """Linearize the arms' mixed pose/force outputs; the feedback in (q, qd) and meas."""
    s = model.sym
    layout = meas_layout(system)
    meas = ca.SX.sym("meas", sum(n for _, n in layout.values()))
    # each measured arm's wrench: a wrist sensor's, or estimated from tau_s (001 eq. 17-19)
    measured = measured_wrenches(system, model, meas)
    ys, Jys, drs, yds, force_z, flags, coupled, scale, own = [], [], [], [], {}, [], {}, {}, {}
    row0 = 0
    for am in model.arms:
        y, Jy, dr, yd = [ca.SX(e) for e in (am.y, am.Jy, am.Jy_drift, am.ydot)]
        ax = system.task.force_axis(am.arm.name)
        if ax is not None:
            c, ct = FORCE_AXES.index(ax), system.contact(am.arm.name)
            k = ct.stiffness
            W_meas = measured[am.arm.name][0]
            # n_c: the normal's component along the force axis, the task frame's axis c
            # (000 sec. 4; the world's without task.frame)
            e_c = system.task.axis(c)
            wp, wf = system.task.weight(ax)
            plain = (wp, wf) == (0.0, 1.0) and not system.task.on_tool
            if ct.expression is not None:
                # a curved surface: the row is the normal force k d(q), d = -Phi / |grad Phi|
                # at the tip, whatever axis it replaces (the normal turns along the surface;
                # its component n_c would scale the force by the path), relative degree 2
                # like the pose (001, eq. 18)
                d, n = curved_contact(ct, am.pose[:3, 3])
                nc = 1.0
                yc = k * d
                Jrow = ca.jacobian(yc, s.q)
                ycd = ca.mtimes(Jrow, s.qd)
                own[row0 + c] = (yc, Jrow, ycd, ca.jtimes(ycd, s.q, s.qd))
                y[c] = yc
                dd = ycd / k
            elif not plain:
                # 000 eq. 21's row W_p p_c + W_F F_c, F_c = (e_c . n) k d with e_c(q) turning with
                # the tip on a tool frame: a smooth function of q, relative degree 2 like the
                # pose, differentiated by CasADi (in every arm's q where the plane is held)
                P, n = surface(model, ct)
                d = ca.dot(P - am.pose[:3, 3], n)
                e = system.task.axis_at(c, am.pose[:3, :3])
                nc = ca.dot(e if isinstance(e, ca.SX) else ca.DM(e), n)
                yc = wp * y[c] + wf * k * nc * d
                Jrow = ca.jacobian(yc, s.q)
                ycd = ca.mtimes(Jrow, s.qd)
                (coupled if ct.held_by is not None else own)[row0 + c] = (yc, Jrow, ycd, ca.jtimes(ycd, s.q, s.qd))
                dd = ca.jtimes(d, s.q, s.qd)
                fn = ca.dot(n, W_meas[:3])
                touching = fn > ct.contact_threshold
                # the pose share from the model, the force share measured in contact (as below)
                force_z[row0 + c] = wp * y[c] + wf * nc * ca.if_else(touching, fn - ct.damping * dd,
                                                                    k * ca.fmin(d, 0))
                y[c] = yc
                flags.append(touching)
                # |n_c| <= 1 as the tool turns; a fixed plane's is a constant
                nc0 = 1.0 if (system.task.on_tool or ct.held_by is not None) else abs(float(e_c @ ct.normal))
                scale[row0 + c] = 1.0 / (abs(wp) + abs(wf) * k * nc0)
            elif ct.held_by is None:
                d, dd, dd0 = contact_geometry(ct, am.pose[:3, 3], am.twist[:3], am.J_drift[:3])
                nc = float(ct.normal[c]) if system.task.frame is None else float(e_c @ ct.normal)
                g = k * nc
                # y_c = n_c k d(q): relative degree 2, A row -n_c k n' J_v (001, eq. 18)
                y[c], Jy[c, :], dr[c], yd[c] = g * d, -g * ca.mtimes(ca.DM(ct.normal).T, am.J[:3, :]), g * dd0, g * dd
                n = ca.DM(ct.normal)
            else:
                # a face of what another arm holds: d and n move with it, so the row has both
                # arms' columns (the arms are linearized as one system, 000 sec. 4)
                P, n = surface(model, ct)
                d = ca.dot(P - am.pose[:3, 3], n)
                nc = n[c] if system.task.frame is None else ca.dot(ca.DM(e_c), n)
                yc = k * nc * d
                Jrow = ca.jacobian(yc, s.q)
                ycd = ca.mtimes(Jrow, s.qd)
                coupled[row0 + c] = (yc, Jrow, ycd, ca.jtimes(ycd, s.q, s.qd))
                y[c] = yc
                dd = ca.jtimes(d, s.q, s.qd)
            if plain:
                fn = ca.dot(n, W_meas[:3])
                touching = fn > ct.contact_threshold
                # the measured spring force while in contact, else the model's distance times k
                force_z[row0 + c] = nc * ca.if_else(touching, fn - ct.damping * dd, k * ca.fmin(d, 0))
                flags.append(touching)
                scale[row0 + c] = 1.0 / (k * (nc if ct.held_by is None else 1.0))  # (nc = 1: curved)
        for ax in system.task.wrench_axes(am.arm.name):
            if ax not in MOMENT_AXES:
                continue
            # a moment row: e . m(q) of the face contact, relative degree 2 like the pose
            # (000 eq. 21's W_F row), in the place of the angle about its axis
            j, ct = MOMENT_ROW[ax], system.contact(am.arm.name)
            W_meas, origin = measured[am.arm.name]
            wp, wf = system.task.weight(ax)
            plain = (wp, wf) == (0.0, 1.0)
            e = system.task.axis_at(MOMENT_AXES.index(ax), am.pose[:3, :3])  # turns with a tool frame
            e = e if isinstance(e, ca.SX) else ca.DM(e)
            n = ca.DM(ct.normal)
            ym_f = ca.dot(e, face_moment(am.pose[:3, :3], n, ct.rotational_stiffness))
            yp = y[j]  # the angle the moment takes the place of (000 eq. 21's W_p share)
            ym = ym_f if plain else wp * yp + wf * ym_f
            Jrow = ca.jacobian(ym, s.q)
            ymd = ca.mtimes(Jrow, s.qd)
            own[row0 + j] = (ym, Jrow, ymd, ca.jtimes(ymd, s.q, s.qd))
            y[j] = ym
            f_s, m_s = W_meas[:3], W_meas[3:]
            m_tip = m_s - ca.cross(am.pose[:3, 3] - origin, f_s)  # the sensor's moment at the tip
            touching = ca.dot(n, f_s) > ct.contact_threshold
            # the measured moment while in contact (the face has no rotational damper), else the model's
            if plain:
                force_z[row0 + j] = ca.if_else(touching, ca.dot(e, m_tip), ym)
                scale[row0 + j] = 1.0 / max(ct.rotational_stiffness)
            else:
                force_z[row0 + j] = wp * yp + wf * ca.if_else(touching, ca.dot(e, m_tip), ym_f)
                scale[row0 + j] = 1.0 / (abs(wp) + abs(wf) * max(ct.rotational_stiffness))
            flags.append(touching)
        ys.append(y), Jys.append(Jy), drs.append(dr), yds.append(yd)
        row0 += int(y.numel())
    y_h, Jy_h, dr_h, yd_h = ca.vertcat(*ys), ca.diagcat(*Jys), ca.vertcat(*drs), ca.vertcat(*yds)
    for row, (yc, Jrow, ycd, ycdd) in {**coupled, **own}.items():
        y_h[row], Jy_h[row, :], yd_h[row], dr_h[row] = yc, Jrow, ycd, ycdd
    _check_curved(system, model, own)
    H = None
    if model.ny < model.nq:
        H = -float(system.controller.options.null_damping) * s.qd
    aff = mechanical_system(s.q, s.qd, s.M, s.bias, y_h, Jy=Jy_h, Jy_drift=dr_h, ydot=yd_h, null=H)
    lin = linearize(aff, sample_states(system), warn=warn)
    if any(r != 2 for r in lin.r):
        raise ValueError(f"hybrid outputs of relative degree {lin.r}; expected 2 everywhere")
    z = [lin.T[i] for i in range(int(lin.T.numel()))]
    for row, zf in force_z.items():
        z[2 * row] = zf  # r = 2 everywhere: output i's z is (z[2i], z[2i + 1])
    # J' F_meas per arm, computed once by lin and handed to the input map as aux: each
    # sensor's wrench on its own arm, and its reaction on the arm holding the surface
    ext = [ca.SX.zeros(a.arm.nq) for a in model.arms]
    names = [a.arm.name for a in model.arms]
    for arm, (W, origin) in measured.items():
        am = _arm_model(model, arm)
        # (a joint-torque arm: J' F_hat = J' J'^-1 tau_s, tau_s itself for n = 6, its part in
        # J's row space for n > 6)
        ext[names.index(arm)] += _wrench_torque(am, W, origin)
        ct = system.contact(arm)
        if ct is not None and ct.held_by is not None:
            ext[names.index(ct.held_by)] -= _wrench_torque(_arm_model(model, ct.held_by), W, origin)
    U, w, cs = input_map(system, model)
    groups, limits = _meas_limits(system)
    ext_sym = ca.SX.sym("ext", model.nq)
    # force rows in penetration units (the positions' scale) for the decoupling solve
    rows = np.ones(int(lin.A.shape[0]))
    for row, v in scale.items():
        rows[row] = v
    S = ca.diag(ca.DM(rows))
    return ControlLaw(s.q, s.qd, ca.mtimes(S, lin.A), ca.mtimes(S, lin.b), ca.vertcat(*z), lin,
                      U=U - ext_sym, w=w, H=H, row_scale=rows if scale else None,
                      aux=ca.vertcat(cs, ext_sym),
                      aux_val=ca.vertcat(ca.cos(s.q), ca.sin(s.q), *ext),
                      meas=meas, wrench=model_wrench(system, model),
                      contact=ca.vertcat(*flags) if flags else None, coupled=bool(coupled),
                      integral_rows=sorted(force_z) if system.controller.options.force_integral else [],
                      output_doc=_output_doc(system), meas_doc=_meas_doc(system),
                      meas_groups=groups, meas_max=limits)


def _check_curved(system: System, model: Model, rows: dict) -> None:
    """A curved surface's force row, its rate and drift real and finite at the compile-time
    sample states (the engine's rank test evaluates them there): else a one-line DescribeError
    at ``environment[i].surface.expression`` (a cap written sqrt(R**2 - x**2 - y**2) is not
    real where the tip leaves it; a sphere's distance sqrt(x**2 + y**2 + z**2) - R is)."""
    from ...errors import DescribeError

    s = model.sym
    row0 = 0
    for am in model.arms:
        ax, ct = system.task.force_axis(am.arm.name), system.contact(am.arm.name)
        if ax is not None and ct is not None and ct.expression is not None:
            f = ca.Function("row", [s.q, s.qd], list(rows[row0 + FORCE_AXES.index(ax)]))
            for x in sample_states(system):
                vals = [np.asarray(v, float) for v in f(x[:model.nq], x[model.nq:])]
                if not all(np.isfinite(v).all() for v in vals):
                    j = system.environment.index(ct)
                    q = ", ".join(f"{v:.3g}" for v in x[:model.nq])
                    raise DescribeError(system.path or "<memory>", f"environment[{j}].surface.expression",
                                        f"expected Phi real and finite with its first three derivatives wherever "
                                        f"the tip can be (checked at random joint states within the limits); "
                                        f"'{ct.expression[:40]}' is not at q = [{q}] (write a distance, e.g. "
                                        "sqrt(x**2 + y**2 + z**2) - R, not a cap z - sqrt(R**2 - x**2 - y**2))")
        row0 += int(ca.SX(am.y).numel())


def _output_doc(system: System) -> str:
    o = system.task.orientation
    names = {"zyx": ["x", "y", "z", "yaw", "pitch", "roll"], "none": ["x", "y", "z"],
             "planar": ["x", "y", "yaw"]}[o]
    per = []
    w = dict((x, (p, f)) for x, p, f in system.task.weights)
    for a in system.arms:
        ns = list(names)
        ax = system.task.force_axis(a.name)
        if ax is not None:
            c = FORCE_AXES.index(ax)
            ct = system.contact(a.name)
            ns[c] = (f"{w[ax][0]:.6g} {ns[c]} + {w[ax][1]:.6g} f{ax} (task.weights)" if ax in w else
                     f"f{ax} (N, the contact's spring force)" if ct is None or ct.expression is None
                     else "f_n (N, the curved surface's normal spring force k d)")
        for m in system.task.wrench_axes(a.name):
            if m in MOMENT_ROW:
                j = MOMENT_ROW[m]
                ns[j] = (f"{m} (N m, the face's moment)" if m not in w else
                         f"{w[m][0]:.6g} {ns[j]} + {w[m][1]:.6g} {m} (task.weights)")
        per.append(", ".join(ns))
    same = all(p == per[0] for p in per)
    return ("per arm in file order: " + per[0] if same else
            "; ".join(f"{a.name}: {p}" for a, p in zip(system.arms, per))) + "; m and rad otherwise" + \
        ("" if system.task.frame is None else
         "; the world pose of task.frame on the tool, force and moment axes the tool frame's" if system.task.on_tool
         else "; positions, angles and force axes in task.frame")


def _meas_doc(system: System) -> str:
    who = ", ".join(f"{s.arm} at {s.frame}" for s in system.sensors)
    jt = joint_torque_arms(system)
    tail = "" if not jt else (
        f"; then per joint-torque arm ({', '.join(jt)}): tau_s, each joint's torque due to the contact, "
        "J' F (N m, N)")
    if not system.sensors:
        return tail[len("; then "):]
    return (f"per sensor ({who}): [fx, fy, fz, mx, my, mz], the wrench the environment exerts on "
            "the arm at the sensor frame's origin, world axes (N, N m)") + tail


def _meas_limits(system: System) -> tuple[tuple[int, ...], tuple[float, ...]] | tuple[None, None]:
    """With joint-torque arms: the sizes of meas's groups (6 per sensor, nq per joint-torque arm:
    the runtime replaces a group by the model's as a whole) and each value's plausible range;
    a joint torque's is the arm's plausible force times 1 m (``sensors[].max_moment``'s default,
    a reach of at most 1 m), N m.  (None, None) without: the emitter's 6 per sensor."""
    jt = joint_torque_arms(system)
    if not jt:
        return None, None
    groups, limits = [], []
    for arm, (_, n) in meas_layout(system).items():
        sn = system.sensor(arm)
        if sn is not None:
            f, m = plausible_wrench(system, sn)
            limits += [f] * 3 + [m] * 3
        else:
            limits += [plausible_wrench(system, Sensor(arm=arm, frame="tip", placement=np.eye(4)))[1]] * n
        groups.append(n)
    return tuple(groups), tuple(float(v) for v in limits)
