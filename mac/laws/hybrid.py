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
force error, so no integral action is needed against it (README, "Force control").
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ..describe import Contact, System
from ..linearize import linearize, mechanical_system
from ..model import Model
from ..schema import FORCE_AXES
from .base import ControlLaw, sample_states
from .task_space import input_map

__all__ = ["build", "contact_geometry", "force_rows", "sensor_offset"]


def force_rows(system: System) -> list[int]:
    """Indices in y of every force output (one per arm, in arm order; empty without
    ``task.force``)."""
    if not system.task.force:
        return []
    per = {"zyx": 6, "none": 3, "planar": 3}[system.task.orientation]
    c = FORCE_AXES.index(system.task.force[0])
    return [i * per + c for i in range(len(system.arms))]


def sensor_offset(system: System, arm: str) -> np.ndarray:
    """The sensor frame of `arm` in its tip frame (4, 4): constant, both on the last link."""
    a = next(x for x in system.arms if x.name == arm)
    return np.linalg.solve(a.tip, system.sensor(arm).placement)


def contact_geometry(ct: Contact, p, v, a0):
    """Penetration d = (point - p) . n, its rate and its acceleration at qdd = 0 (SX or
    ndarray), from the tip position p, velocity v and classical acceleration a0."""
    n = ca.DM(ct.normal)
    return ca.dot(ca.DM(ct.point) - p, n), -ca.dot(n, v), -ca.dot(n, a0)


def _sensor_wrench_torque(system: System, arm_model, meas_arm):
    """J_s' F: the joint torques of the wrench F = [f, m] (world axes, at the sensor origin)."""
    R, J = arm_model.pose[:3, :3], arm_model.J
    r = ca.mtimes(R, ca.DM(sensor_offset(system, arm_model.arm.name)[:3, 3]))  # p_s - p_tip
    f, m = meas_arm[:3], meas_arm[3:]
    # J_s = [J_v - [r]x J_w; J_w]: J_s' F = J_v' f + J_w' (m + r x f)
    return ca.mtimes(J[:3, :].T, f) + ca.mtimes(J[3:, :].T, m + ca.cross(r, f))


def model_wrench(system: System, model: Model):
    """The wrench every sensor would read under the controller's contact model, SX (NMEAS,)
    in (q, qd): ``n max(0, k d + b d')`` while d > 0, at the sensor origin (the contact at
    the tip origin), zero for a sensor's arm without an environment.  The fallback of a
    non-finite measurement and the meas of ``feedback_x``."""
    out = []
    for sn in system.sensors:
        am = next(a for a in model.arms if a.arm.name == sn.arm)
        ct = system.contact(sn.arm)
        if ct is None:
            out.append(ca.SX.zeros(6))
            continue
        p, v = am.pose[:3, 3], am.twist[:3]
        d, dd, _ = contact_geometry(ct, p, v, am.J_drift[:3])
        fn = ca.if_else(d > 0, ca.fmax(0, ct.stiffness * d + ct.damping * dd), 0)
        f = fn * ca.DM(ct.normal)
        r = ca.mtimes(am.pose[:3, :3], ca.DM(sensor_offset(system, sn.arm)[:3, 3]))
        out.append(ca.vertcat(f, ca.cross(-r, f)))  # moment about the sensor origin: (p_tip - p_s) x f
    return ca.vertcat(*out)


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """Linearize the arms' mixed pose/force outputs; the feedback in (q, qd) and meas."""
    s = model.sym
    nm = 6 * len(system.sensors)
    meas = ca.SX.sym("meas", nm)
    c = FORCE_AXES.index(system.task.force[0]) if system.task.force else None
    ys, Jys, drs, yds, force_z, flags = [], [], [], [], {}, []
    row0 = 0
    for am in model.arms:
        y, Jy, dr, yd = [ca.SX(e) for e in (am.y, am.Jy, am.Jy_drift, am.ydot)]
        ct = system.contact(am.arm.name)
        if c is not None:
            k, n = ct.stiffness, ct.normal
            d, dd, dd0 = contact_geometry(ct, am.pose[:3, 3], am.twist[:3], am.J_drift[:3])
            g = k * float(n[c])
            # y_c = n_c k d(q): relative degree 2, A row n_c k dd'/dqd = -n_c k n' J_v (001, eq. 18)
            y[c], Jy[c, :], dr[c], yd[c] = g * d, -g * ca.mtimes(ca.DM(n).T, am.J[:3, :]), g * dd0, g * dd
            si = system.sensors.index(system.sensor(am.arm.name))
            fn = ca.dot(ca.DM(n), meas[6 * si:6 * si + 3])
            touching = fn > ct.contact_threshold
            # the measured spring force while in contact, else the model's distance times k
            force_z[row0 + c] = float(n[c]) * ca.if_else(touching, fn - ct.damping * dd, k * ca.fmin(d, 0))
            flags.append(touching)
        ys.append(y), Jys.append(Jy), drs.append(dr), yds.append(yd)
        row0 += int(y.numel())
    y_h, Jy_h = ca.vertcat(*ys), ca.diagcat(*Jys)
    H = None
    if model.ny < model.nq:
        H = -float(system.controller.options.null_damping) * s.qd
    aff = mechanical_system(s.q, s.qd, s.M, s.bias, y_h, Jy=Jy_h, Jy_drift=ca.vertcat(*drs),
                            ydot=ca.vertcat(*yds), null=H)
    lin = linearize(aff, sample_states(system), warn=warn)
    if any(r != 2 for r in lin.r):
        raise ValueError(f"hybrid outputs of relative degree {lin.r}; expected 2 everywhere")
    z = [lin.T[i] for i in range(int(lin.T.numel()))]
    for row, zf in force_z.items():
        z[2 * row] = zf  # r = 2 everywhere: output i's z is (z[2i], z[2i + 1])
    # J_s' F_meas per arm is computed once by lin and handed to the input map as aux
    ext = []
    for am in model.arms:
        sn = system.sensor(am.arm.name)
        if sn is None:
            ext.append(ca.SX.zeros(am.arm.nq))
        else:
            si = system.sensors.index(sn)
            ext.append(_sensor_wrench_torque(system, am, meas[6 * si:6 * si + 6]))
    U, w, cs = input_map(system, model)
    ext_sym = ca.SX.sym("ext", model.nq)
    # force rows in penetration units (the positions' scale) for the decoupling solve
    scale = np.ones(int(lin.A.shape[0]))
    for row in force_z:
        ct = system.contact(system.arms[row // (len(scale) // len(system.arms))].name)
        scale[row] = 1.0 / (ct.stiffness * float(ct.normal[c]))
    S = ca.diag(ca.DM(scale))
    return ControlLaw(s.q, s.qd, ca.mtimes(S, lin.A), ca.mtimes(S, lin.b), ca.vertcat(*z), lin,
                      U=U - ext_sym, w=w, H=H, row_scale=scale if force_z else None,
                      aux=ca.vertcat(cs, ext_sym),
                      aux_val=ca.vertcat(ca.cos(s.q), ca.sin(s.q), *ext),
                      meas=meas, wrench=model_wrench(system, model),
                      contact=ca.vertcat(*flags) if flags else None,
                      output_doc=_output_doc(system), meas_doc=_meas_doc(system))


def _output_doc(system: System) -> str:
    o = system.task.orientation
    names = {"zyx": ["x", "y", "z", "yaw", "pitch", "roll"], "none": ["x", "y", "z"],
             "planar": ["x", "y", "yaw"]}[o]
    if system.task.force:
        c = FORCE_AXES.index(system.task.force[0])
        names[c] = f"f{names[c]} (N, the contact's spring force)"
    return "per arm in file order: " + ", ".join(names) + "; m and rad otherwise"


def _meas_doc(system: System) -> str:
    who = ", ".join(f"{s.arm} at {s.frame}" for s in system.sensors)
    return (f"per sensor ({who}): [fx, fy, fz, mx, my, mz], the wrench the environment exerts on "
            "the arm at the sensor frame's origin, world axes (N, N m)")
