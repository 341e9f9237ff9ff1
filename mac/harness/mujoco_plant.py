"""A second plant from another engine: the arms of a system in MuJoCo, with soft contact on
the environment's planes and wrist force-torque sensors.

The controller of :mod:`mac.laws.hybrid` is derived from a spring-damper contact and checked
against :class:`mac.harness.plants.ContactPlant`, which has the same model.  Here the arms are
a MuJoCo model built from the same description (bodies, hinges or slides, inertias,
armature, gravity: no Pinocchio anywhere), the contact is MuJoCo's constraint solver on a
small sphere at the tip frame's origin against a plane, and the sensor is MuJoCo's own
``force``/``torque`` pair at a site of the sensor frame.  An arm without a wrist sensor whose
controller estimates the wrench from joint torques (``environment[].force_from: joint_torques``)
reads MuJoCo's constraint torques on its joints, ``qfrc_constraint`` (J_c' f_c of the contact).

Soft contact calibration (MuJoCo's "Solver parameters" reference: with ``solref = (-s0,
-s1)`` and constant impedance d, a contact row gives ``f = K pen + B pen' + M pen''`` while
f > 0, ``K = s0 / ((1 - d) A)``, ``B = s1 / ((1 - d) A)``, ``M = d / ((1 - d) A)``, A the row's
``efc_diagA``): the plant takes d = 0.001 (``solimp = (d, d, ...)``: M A = d / (1 - d), an added
inertance of 0.1 % of the tip's effective mass), reads A once with the sphere in the plane, and sets s0, s1 for
the environment's k and b.  The sphere of radius rho sits at the tip origin and its plane is
moved back by rho along the normal, so the penetration is the law's d = (point - p_tip) . n.
Frictionless (``condim = 1``), as the law's model.

A face contact (``environment[].face``, a x b) is four such spheres on the face, at its 2 x 2
Gauss-Legendre points ``(+-a / (2 sqrt 3), +-b / (2 sqrt 3), 0)`` of the tip frame, each
with its own contact pair on the plane (``<pair>``, calibrated as above to k / 4 and b / 4),
so that MuJoCo's contact solver, not mac's formula, makes the face's force and moment.  The
quadrature is exact for the Winkler bed's integrand (degree 2 in the face's coordinates):
while all four spheres are in the surface their springs sum to ``n k d`` of the centre and
to the tilt moment ``R m_t(u)`` of :func:`mac.laws.hybrid.law.face_moment` (k_rx = k b^2 / 12,
k_ry = k a^2 / 12).  What MuJoCo adds: each row's inertance (above), the dampers' moment
(b / 4 at each point: a rotational damper b a^2 / 12, b b^2 / 12 the model does not have)
and each sphere's own unilateral clipping (a point that lifts off pulls nothing, where the
model's springs would hold the whole face).

A curved surface (``environment[].surface.expression``) has no MuJoCo geometry (MuJoCo
collides primitives and meshes, not an expression): its force ``n max(0, k d + b d')``, with
d, n, d' from Phi at MuJoCo's tip position and velocity, is applied each step as
``xfrc_applied`` on the arm's sensor body (:meth:`MujocoPlant.apply_contact`), so that the
arm's dynamics and the sensor reading stay MuJoCo's; the force is held over the step.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from ..describe import System, urdf_chain_model
from ..model import force_layout, output_layout
from ..schema import FORCE_AXES, MOMENT_AXES
from .loop import SimResult, output_names, tick_schedule, wrap_angles
from .plants import contact_overrides, face_moment_and_rate
from .plants.contact import CurvedSurface
from .reference import euler_zyx_rate_matrix

__all__ = ["MujocoPlant", "simulate_mujoco", "run_scenario_mujoco", "unsupported", "face_points", "IMPEDANCE",
           "SPHERE"]

#: the contact's constant impedance d (solimp = d, d, ...): small, so that the row is a
#: spring-damper with little added inertance
IMPEDANCE = 0.001
#: radius of the tip's contact sphere, m
SPHERE = 0.002


def _f(x) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(x))


def face_points(size) -> np.ndarray:
    """The 2 x 2 Gauss-Legendre points of an a x b face in the tip frame (4, 3), m: the centres of
    the MuJoCo face's spheres, each carrying a quarter of the face (weights 1 on [-1, 1]^2)."""
    a, b = (float(v) for v in size)
    g = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    return np.array([[x * a / 2, y * b / 2, 0.0] for x in g for y in g])


def _pose(T: np.ndarray) -> str:
    q = Rotation.from_matrix(T[:3, :3]).as_quat()  # x, y, z, w
    return f'pos="{_f(T[:3, 3])}" quat="{_f([q[3], q[0], q[1], q[2]])}"'


def _arm_xml(system: System, i: int) -> str:
    """The bodies of arm i: one per joint (its frame the joint frame), the sensor frame as a
    massless child of the last, holding the F/T site and the contact sphere at the tip.  An
    MJCF arm is a frame (``a{i}mount``, the file's world in the plant's) its file is attached
    to (:func:`_attach_mjcf`), the sensor body added there."""
    a = system.arms[i]
    if a.mjcf is not None:
        return f'<frame name="a{i}mount"/>'
    open_, close = [], []
    for j, jt in enumerate(a.joints):
        inertia = np.asarray(jt.inertia, float)
        full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        kind = "hinge" if jt.kind == "revolute" else "slide"
        open_.append(f'<body name="a{i}b{j}" {_pose(np.asarray(jt.placement))}>'
                     f'<joint name="a{i}j{j}" type="{kind}" axis="{_f(jt.axis)}" armature="{float(jt.armature)!r}" '
                     f'limited="false" damping="0"/>'
                     f'<inertial pos="{_f(jt.com)}" mass="{max(float(jt.mass), 1e-9)!r}" fullinertia="{_f(full)}"/>')
        close.append("</body>")
    return "".join(open_) + _sensor_xml(system, i) + "".join(close)


def _sensor_xml(system: System, i: int, last: np.ndarray | None = None) -> str:
    """Arm i's sensor body, placed in the last joint frame (or, `last` given, in the body
    whose frame is `last` in the last joint frame)."""
    a = system.arms[i]
    sn = system.sensor(a.name)
    S = np.asarray(sn.placement if sn is not None else a.tip, float)
    tip = np.linalg.solve(S, np.asarray(a.tip, float))  # the tip in the sensor frame
    ct = system.contact(a.name)
    if ct is not None and ct.expression is not None:
        ct = None  # a curved surface: no geometry, its force is applied on the sensor body
    sphere = (f'<geom name="a{i}sphere" type="sphere" size="{SPHERE!r}" pos="{_f(tip[:3, 3])}" condim="1" '
              f'contype="{1 << i}" conaffinity="0" density="0" solimp="{IMPEDANCE!r} {IMPEDANCE!r} 0.001 0.5 2"/>'
              if ct is not None and ct.face is None else "")
    if ct is not None and ct.face is not None:  # the face's spheres: they collide through their pairs only
        sphere = "".join(f'<geom name="a{i}face{j}" type="sphere" size="{SPHERE!r}" pos="{_f(tip[:3, :3] @ r + tip[:3, 3])}" '
                         'condim="1" contype="0" conaffinity="0" density="0"/>' for j, r in enumerate(face_points(ct.face)))
    at = S if last is None else np.linalg.solve(last, S)
    return (f'<body name="a{i}sensor" {_pose(at)}><site name="a{i}ft"/>{sphere}'
            f'<site name="a{i}tip" {_pose(tip)}/>'
            "</body>")


def _attach_mjcf(mujoco, spec, system: System, i: int) -> list[str]:
    """Attach MJCF arm i's own file to the plant's `spec` at its frame ``a{i}mount`` (the
    file's world at base * root^-1 of the plant's world, as :class:`PinocchioArm` places it),
    as MuJoCo reads it: its bodies, inertias, joints and armature.  Left out: its actuators
    (the controller's torques are applied as generalized forces), sensors, keyframes,
    tendons, equalities and contact pairs; its geoms do not collide (the environment is
    mac's, touched at the tip's spheres, as for any arm); the joints off the root -> tip chain
    are removed (their bodies welded at q = 0, as mac's reduced model holds them); the chain's
    joints are unlimited, as every arm's in this plant.  Returns the chain's joint names in
    the compiled model, root first."""
    a = system.arms[i]

    def fail(key, msg):
        return ValueError(f"{a.mjcf}: {key}: {msg}")

    model, _, root_M = urdf_chain_model(a.mjcf, a.urdf_tip, a.urdf_root, fail, "mjcf")
    chain = [model.names[j] for j in range(1, model.njoints)]
    child = mujoco.MjSpec.from_file(str(a.mjcf))
    for group in (child.actuators, child.sensors, child.keys, child.tendons, child.equalities, child.pairs):
        for el in list(group):
            child.delete(el)
    for j in list(child.joints):
        if j.name in chain:
            j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        else:
            child.delete(j)
    for g in child.geoms:
        g.contype, g.conaffinity = 0, 0
    last = child.joint(chain[-1]).parent.name  # the body of the last joint
    frame = spec.frame(f"a{i}mount")
    T = np.asarray(a.base, float) @ np.linalg.inv(root_M.homogeneous)
    q = Rotation.from_matrix(T[:3, :3]).as_quat()
    frame.pos, frame.quat = T[:3, 3], [q[3], q[0], q[1], q[2]]
    for k in ("timestep", "integrator", "gravity"):  # the plant's, not the file's (attach keeps the plant's)
        setattr(child.option, k, getattr(spec.option, k))
    prefix = f"a{i}/"
    spec.attach(child, prefix=prefix, frame=frame)
    body = model.frames[model.getFrameId(last, pin.FrameType.BODY)].placement.homogeneous
    sensor = mujoco.MjSpec.from_string(f"<mujoco><worldbody>{_sensor_xml(system, i, body)}</worldbody></mujoco>")
    spec.body(prefix + last).add_frame().attach_body(sensor.body(f"a{i}sensor"), "mac:", "")
    for el in (*spec.bodies, *spec.sites, *spec.geoms):  # the sensor's names, as for any arm
        if el.name.startswith("mac:"):
            el.name = el.name[len("mac:"):]
    return [prefix + n for n in chain]


class MujocoPlant:
    """The arms of `system` in MuJoCo, torque-driven, with the planes of ``environment:``.

    Parameters
    ----------
    system : System
        Free arms, torque input (the hybrid law's systems and plain task-space ones).
    dt : float
        MuJoCo's step (RK4), s.
    environment : mapping or None
        The plant's actual contact per arm, ``{arm: {"stiffness", "damping"}}`` (absent: the
        file's).
    """

    def __init__(self, system: System, dt: float = 1e-3, environment=None) -> None:
        import mujoco  # MuJoCo (~0.1 s), an optional dependency: only for a MuJoCo plant

        self.mj, self.system = mujoco, system
        for c in system.environment:
            if c.held_by is not None:
                raise ValueError(f"environment: arm '{c.arm}' touches a surface held by arm '{c.held_by}'; the MuJoCo "
                                 "plant has fixed planes only (use mac.harness.plants.ContactPlant)")
            if c.joint_torques and c.expression is not None:
                # a curved surface's force is applied (xfrc_applied), not a constraint: it is not
                # in qfrc_constraint, the joint torques this plant reads
                raise ValueError(f"environment: arm '{c.arm}' reads joint torques on a curved surface; the MuJoCo "
                                 "plant applies that force outside its constraints (use mac.harness.plants.ContactPlant)")
        arms = "".join(_arm_xml(system, i) for i in range(len(system.arms)))
        planes = "".join(
            f'<geom name="plane{i}" type="plane" size="0 0 1" pos="{_f(np.asarray(c.point) - SPHERE * c.normal)}" '
            f'zaxis="{_f(c.normal)}" condim="1" contype="0" conaffinity="{1 << i}" '
            f'solimp="{IMPEDANCE!r} {IMPEDANCE!r} 0.001 0.5 2"/>'
            for i, a in enumerate(system.arms) if (c := system.contact(a.name)) is not None and c.expression is None)
        # the joint-torque arms (force_from: joint_torques), in environment order as meas has them
        self._jt = [next(i for i, a in enumerate(system.arms) if a.name == c.arm)
                    for c in system.environment if c.joint_torques]
        solimp = f'{IMPEDANCE!r} {IMPEDANCE!r} 0.001 0.5 2'
        pairs = "".join(f'<pair name="a{i}pair{j}" geom1="plane{i}" geom2="a{i}face{j}" condim="1" solimp="{solimp}"/>'
                        for i, a in enumerate(system.arms)
                        if (c := system.contact(a.name)) is not None and c.face is not None for j in range(4))
        sensors = "".join(f'<force name="f{i}" site="a{i}ft"/><torque name="m{i}" site="a{i}ft"/>'
                          for i, a in enumerate(system.arms) if system.sensor(a.name) is not None)
        xml = (f'<mujoco model="{system.name}"><compiler angle="radian" autolimits="false"/>'
               f'<option timestep="{dt!r}" integrator="RK4" gravity="{_f(system.gravity)}"/>'
               f"<worldbody>{planes}{arms}</worldbody>{f'<contact>{pairs}</contact>' if pairs else ''}"
               f"<sensor>{sensors}</sensor></mujoco>")
        # per arm its curved surface (environment[].surface.expression) or None
        self.curved = [None if (c := system.contact(a.name)) is None or c.expression is None else
                       CurvedSurface(c.expression) for a in system.arms]
        spec = mujoco.MjSpec.from_string(xml)
        chains = {i: _attach_mjcf(mujoco, spec, system, i) for i, a in enumerate(system.arms) if a.mjcf is not None}
        self.model = spec.compile()
        for i, names in chains.items():  # the dofs in the system's order, arm by arm
            at = sum(a.nq for a in system.arms[:i])
            got = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, int(self.model.dof_jntid[at + k]))
                   for k in range(len(names))]
            if got != names:
                raise RuntimeError(f"arm '{system.arms[i].name}': MuJoCo ordered its joints {got}, expected {names}")
        self.data = mujoco.MjData(self.model)
        self.nq = self.model.nv
        at = np.cumsum([0] + [a.nq for a in system.arms])
        self._dofs = [slice(int(at[i]), int(at[i + 1])) for i in range(len(system.arms))]
        self.nmeas = 6 * len(system.sensors) + sum(system.arms[i].nq for i in self._jt)
        self._calibrate(environment or {})

    def _calibrate(self, environment) -> None:
        """solref of every contact pair for the environment's k, b (see the module docstring):
        a point's sphere takes k and b, each of a face's four spheres k / 4 and b / 4 (its
        explicit pair's solref)."""
        mj, m, d = self.mj, self.model, self.data
        self.stiffness, self.damping, self.face_kr = {}, {}, {}
        overrides = contact_overrides(self.system, environment, ("stiffness", "damping"))
        for i, a in enumerate(self.system.arms):
            ct = self.system.contact(a.name)
            if ct is None:
                continue
            o = overrides.get(a.name, {})
            k, b = float(o.get("stiffness", ct.stiffness)), float(o.get("damping", ct.damping))
            self.stiffness[i] = k
            self.damping[i] = b
            if self.curved[i] is not None:  # no MuJoCo contact: apply_contact's force
                continue
            gp = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, f"plane{i}")
            if ct.face is None:
                spheres, share = [(mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, f"a{i}sphere"), None)], 1.0
            else:  # a quarter of the face per Gauss point (weights 1 of 4 on [-1, 1]^2)
                spheres = [(mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, f"a{i}face{j}"),
                            mj.mj_name2id(m, mj.mjtObj.mjOBJ_PAIR, f"a{i}pair{j}")) for j in range(4)]
                share = 0.25
                self.face_kr[i] = (k * ct.face[1] ** 2 / 12.0, k * ct.face[0] ** 2 / 12.0)
            saved = m.geom_pos[gp].copy()
            for gs, pair in spheres:
                # A of the row, with the plane moved into the sphere at qpos0 (A is frozen there)
                mj.mj_resetData(m, d)
                mj.mj_forward(m, d)
                centre = d.geom_xpos[gs].copy()
                m.geom_pos[gp] = centre + 0.5 * SPHERE * np.asarray(ct.normal)
                mj.mj_forward(m, d)
                rows = [r for r in range(d.nefc) if d.efc_id[r] < d.ncon and gs in d.contact[d.efc_id[r]].geom]
                if not rows:
                    raise RuntimeError(f"MuJoCo made no contact row for arm '{a.name}' while calibrating")
                A = float(d.efc_diagA[rows[0]])
                m.geom_pos[gp] = saved
                ref = [-share * k * (1 - IMPEDANCE) * A, -share * b * (1 - IMPEDANCE) * A]
                if pair is None:
                    for g in (gp, gs):
                        m.geom_solref[g] = ref
                else:
                    m.pair_solref[pair] = ref
        mj.mj_resetData(m, d)

    def apply_contact(self) -> None:
        """The curved surfaces' forces at the present state, as ``xfrc_applied`` on each arm's
        sensor body: ``f = n max(0, k d + b d')`` while d > 0 at the tip site's origin, with d,
        n and d' from Phi (:class:`mac.harness.plants.CurvedSurface`) at MuJoCo's tip position
        and velocity (after ``mj_forward``), the torque of f about the body's centre of mass
        (where MuJoCo applies xfrc_applied).  MuJoCo holds it over the step (RK4's four stages
        see the same force): a zero-order hold of the contact at dt, so take dt small."""
        if not any(c is not None for c in self.curved):
            return
        mj, m, d = self.mj, self.model, self.data
        mj.mj_forward(m, d)
        for i, ((p, _, tw), cs) in enumerate(zip(self.tips(), self.curved)):
            if cs is None:
                continue
            dist, n, rate, _ = cs(p, tw[:3])
            fn = max(0.0, self.stiffness[i] * dist + self.damping[i] * rate) if dist > 0 else 0.0
            f = fn * n
            bid = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, f"a{i}sensor")
            d.xfrc_applied[bid] = np.r_[f, np.cross(p - d.xipos[bid], f)]

    def reset(self, q0, qd0) -> None:
        self.mj.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q0
        self.data.qvel[:] = qd0
        self.mj.mj_forward(self.model, self.data)

    def state(self) -> np.ndarray:
        return np.r_[self.data.qpos, self.data.qvel]

    def sensors(self) -> np.ndarray:
        """The wrist sensors (nmeas,) as the law reads them: the environment's wrench on the arm,
        world axes (MuJoCo's sensor gives the parent's wrench on the sensor body in the site
        frame: the environment's on it is its negative, the body being massless)."""
        out, d, mj = [], self.data, self.mj
        for i, a in enumerate(self.system.arms):
            if self.system.sensor(a.name) is None:
                continue
            sid = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_SITE, f"a{i}ft")
            R = d.site_xmat[sid].reshape(3, 3)
            out += [-R @ d.sensor(f"f{i}").data, -R @ d.sensor(f"m{i}").data]
        # then each joint-torque arm's tau_s: the contact's joint torques, MuJoCo's constraint
        # force on the arm's joints (its only constraint: the joints are unlimited), J_efc' f_efc
        out += [d.qfrc_constraint[self._dofs[i]].copy() for i in self._jt]
        return np.concatenate(out) if out else np.zeros(0)

    def contact_wrench(self) -> np.ndarray:
        """Each joint-torque arm's contact wrench at its tip origin, world axes, [f, m] (6 per
        arm, environment order): MuJoCo's contact forces on its sphere (``mj_contactForce``, in
        the contact frame, whose normal points from geom1 to geom2), moved to the tip origin --
        the wrench its controller estimates from :meth:`sensors`' joint torques."""
        mj, m, d, out = self.mj, self.model, self.data, []
        tips = self.tips()
        for i in self._jt:
            # the point's sphere, or a face's four (a{i}face0..3), summed about the tip origin
            names = [f"a{i}sphere"] if self.system.contact(self.system.arms[i].name).face is None else \
                [f"a{i}face{j}" for j in range(4)]
            spheres = {mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, n) for n in names}
            W, r6 = np.zeros(6), np.zeros(6)
            for c in range(d.ncon):
                con = d.contact[c]
                gs = con.geom2 if con.geom2 in spheres else con.geom1
                if gs not in spheres:
                    continue
                mj.mj_contactForce(m, d, c, r6)
                f = con.frame.reshape(3, 3).T @ r6[:3] * (1.0 if con.geom2 == gs else -1.0)  # on the sphere
                W[:3] += f
                W[3:] += np.cross(con.pos - tips[i][0], f)
            out.append(W)
        return np.concatenate(out) if out else np.zeros(0)

    def tips(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per arm: the tip's position, rotation and twist [v; w] (world), from MuJoCo."""
        mj, m, d = self.mj, self.model, self.data
        out = []
        for i in range(len(self.system.arms)):
            sid = mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, f"a{i}tip")
            v = np.zeros(6)
            mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_SITE, sid, v, 0)  # [w; v], world axes
            out.append((d.site_xpos[sid].copy(), d.site_xmat[sid].reshape(3, 3).copy(), np.r_[v[3:], v[:3]]))
        return out

    def output(self) -> tuple[np.ndarray, np.ndarray]:
        """y and y' as the law defines them (the force rows n_c k d and n_c k d', k the
        plant's; a face's moment rows e . m and e . m' of its spring model with the plant's k,
        whatever d, as :meth:`ContactPlant.measure`), from MuJoCo's kinematics."""
        o = self.system.task.orientation
        ys, yds = [], []
        F = self.system.task.frame
        for i, (a, (p, R, tw)) in enumerate(zip(self.system.arms, self.tips())):
            ax = self.system.task.force_axis(a.name)
            c = None if ax is None else FORCE_AXES.index(ax)
            pw, Rw, tww = p, R, tw
            tool = self.system.task.on_tool
            if tool:  # the world pose T F of the frame the tip carries, its origin's twist
                r = R @ np.asarray(F)[:3, 3]
                p, R, tw = p + r, R @ np.asarray(F)[:3, :3], np.r_[tw[:3] + np.cross(tw[3:], r), tw[3:]]
            elif F is not None:  # the pose in task.frame: F^-1 T, the twist rotated by R_F'
                Rt = np.asarray(F)[:3, :3]
                p, R, tw = Rt.T @ (p - np.asarray(F)[:3, 3]), Rt.T @ R, np.r_[Rt.T @ tw[:3], Rt.T @ tw[3:]]
            e = Rotation.from_matrix(R).as_euler("ZYX")
            y = {"zyx": np.r_[p, e], "none": p.copy(), "planar": np.r_[p[:2], e[0]]}[o]
            if o == "none":
                yd = tw[:3].copy()
            else:
                er = np.linalg.solve(euler_zyx_rate_matrix(e), tw[3:])
                yd = np.r_[tw[:2], er[0]] if o == "planar" else np.r_[tw[:3], er]
            if c is not None and self.curved[i] is not None:  # the normal force k d, its rate k d'
                dist, _, rate, _ = self.curved[i](pw, tww[:3])
                y[c], yd[c] = self.stiffness[i] * dist, self.stiffness[i] * rate
            elif c is not None:
                ct = self.system.contact(a.name)
                k, n = self.stiffness[i], ct.normal
                # the force axis: the frame's, turning with the tip on the tool (e' = w x e)
                e = self.system.task.axis_at(c, Rw) if F is not None else np.eye(3)[:, c]
                nc, ndc = float(e @ n), (float(np.cross(tww[3:], e) @ n) if tool else 0.0)
                d, dd = float((ct.point - pw) @ n), -float(n @ tww[:3])
                wp, wf = self.system.task.weight(ax)  # 000 eq. 21: W_p p_c + W_F F_c
                y[c] = wp * y[c] + wf * k * nc * d
                yd[c] = wp * yd[c] + wf * k * (ndc * d + nc * dd)
            for ax in self.system.task.wrench_axes(a.name):
                if ax in MOMENT_AXES:  # a moment row: e . m of the face's model, whatever d
                    ct = self.system.contact(a.name)
                    m, md = face_moment_and_rate(Rw, tww[3:], np.asarray(ct.normal, float), self.face_kr[i])
                    j = MOMENT_AXES.index(ax)
                    # the moment axis: the frame's, turning with the tip on the tool (e' = w x e)
                    e = self.system.task.axis_at(j, Rw) if F is not None else np.eye(3)[:, j]
                    ed = np.cross(tww[3:], e) if tool else np.zeros(3)
                    wp, wf = self.system.task.weight(ax)  # 000 eq. 21: W_p angle + W_F moment
                    row = {"mz": 3, "my": 4, "mx": 5}[ax]
                    y[row], yd[row] = wp * y[row] + wf * (e @ m), wp * yd[row] + wf * (ed @ m + e @ md)
            ys.append(y), yds.append(yd)
        return np.concatenate(ys), np.concatenate(yds)


def simulate_mujoco(controller, system: System, reference, q0: Sequence[float], qd0=None, *,
                    duration: float = 2.0, dt: float = 1e-3, rate: float = 1000.0,
                    environment=None) -> SimResult:
    """Run `controller` on :class:`MujocoPlant` (RK4 at `dt`, the controller at `rate` Hz with a
    zero-order hold; ``step_x(t, x, ref, meas)`` with MuJoCo's sensor readings), recorded as
    :func:`mac.harness.simulate.simulate` records (the force rows of y: n_c k d with the
    plant's k; ``wrench``: the sensors' readings)."""
    plant = MujocoPlant(system, dt, environment)
    rmax = max(controller.relative_degree)
    sub, steps = tick_schedule(rate, dt, duration)
    plant.reset(np.asarray(q0, float), np.zeros(len(q0)) if qd0 is None else np.asarray(qd0, float))
    controller.reset()
    mask, positions = output_layout(system)
    rows = {k: [] for k in ("t", "q", "qd", "tau", "e", "ed", "status", "y", "yd", "x", "u", "wrench")}
    if plant._jt:
        rows["contact_wrench"] = []
    u = None
    for k in range(steps + 1):
        t = k * dt
        plant.apply_contact()  # a curved surface's force at this state (none for planes)
        if k % sub == 0:
            plant.mj.mj_forward(plant.model, plant.data)  # sensors at this state
            ref_rows = reference(t)
            ref = np.array([np.asarray(r, float) for r in ref_rows[:rmax + 1]]).T
            x, meas = plant.state(), plant.sensors()
            u = controller.step_x(t, x, ref, meas) if controller.nmeas else controller.step_x(t, x, ref)
            y, ydot = plant.output()
            for key, v in (("t", t), ("q", x[:plant.nq]), ("qd", x[plant.nq:]), ("tau", u), ("u", u),
                           ("x", x), ("y", y), ("yd", ref[:, 0]), ("e", wrap_angles(y - ref[:, 0], mask)),
                           ("ed", ydot - ref[:, 1]), ("status", controller.last_status), ("wrench", meas)):
                rows[key].append(np.array(v, dtype=float) if key not in ("t", "status") else v)
            if plant._jt:
                rows["contact_wrench"].append(plant.contact_wrench())
        if k == steps:
            break
        plant.data.qfrc_applied[:] = u
        plant.mj.mj_step(plant.model, plant.data)
    joints = [(a, jt) for a in system.arms for jt in a.joints]
    return SimResult(**{k: np.array(v) for k, v in rows.items()}, drift=np.zeros(len(rows["t"])),
                     internal=np.zeros((len(rows["t"]), 0)), position_rows=positions, angles=mask,
                     names=tuple(output_names(system)), joint_names=tuple(jt.name for _, jt in joints),
                     revolute=np.array([jt.kind == "revolute" for _, jt in joints]), actuation="torque",
                     state_names=tuple(controller.state_names), force_rows=force_layout(system))


def unsupported(system: System) -> tuple[str, str] | None:
    """Why :class:`MujocoPlant` cannot run `system`'s ``simulate:`` block, as (key, expected),
    or None: it has torque-driven free arms on fixed planes, without the Pinocchio plant's
    link errors, reading model, actuator gain or continuous control."""
    from ..laws import actuation, formulation

    if formulation(system).holds_object:
        return "object", "free arms (the MuJoCo plant has no held object or closed chain)"
    if actuation(system) != "torque":
        return "controller.formulation", "a torque-driven law (the MuJoCo plant has no motors or elastic joints)"
    for i, c in enumerate(system.environment):
        if c.held_by is not None:
            return f"environment[{i}].surface.held_by", "a fixed plane (the MuJoCo plant has no moving surface)"
        if c.expression is not None and c.joint_torques:
            return (f"environment[{i}].force_from", "sensor on a curved surface (the MuJoCo plant applies its "
                    "force outside its constraints, so the joints' constraint torques do not carry it)")
    sim = system.simulation
    if sim is not None:
        if sim.perturbation:
            return "simulate.perturbation", "0 (the MuJoCo plant's links are the description's)"
        if sim.measurement is not None:
            return "simulate.measurement", "none (the MuJoCo plant reads the state exactly)"
        if sim.torque_scale != 1.0:
            return "simulate.torque_scale", "1 (the MuJoCo plant's actuators are exact)"
        if sim.rate is None:
            return "simulate.rate", "a control rate in Hz (the MuJoCo plant steps with the controller held)"
    return None


def run_scenario_mujoco(controller, system: System) -> SimResult:
    """The ``simulate:`` block of `system` on :class:`MujocoPlant` (``mac simulate --plant
    mujoco``): its start, reference, duration, step (MuJoCo's RK4 dt) and rate, as
    :func:`mac.harness.simulate.run_scenario` runs it on Pinocchio; the block must pass
    :func:`unsupported` (ValueError otherwise)."""
    from .lawharness import harness_of
    from .simulate import check_planned_end, scenario_reference
    from ..laws import law_of

    why = unsupported(system)
    if why is not None:
        raise ValueError(f"{why[0]}: expected {why[1]}")
    sim = system.simulation
    q0 = harness_of(law_of(system)).start_joints(system, sim)
    ref = scenario_reference(system, q0, max(getattr(controller, "relative_degree", None) or (2,)))
    check_planned_end(system, ref)
    r = simulate_mujoco(controller, system, ref, q0, sim.qd0, duration=sim.duration, dt=sim.dt, rate=sim.rate)
    r.window = sim.window
    return r
