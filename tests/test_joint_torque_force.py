"""The contact wrench from joint torques instead of a wrist sensor (``environment[].force_from:
joint_torques``; 001 eq. 17-19, F = (J J')^-1 J tau_s): the keys and their refusals, the
plant's tau_s against Pinocchio's inverse dynamics, the runtime's estimate against the plant's
contact wrench, its sensor groups' checks, and the closed loop against the wrist sensor's."""
from __future__ import annotations

import copy

import casadi as ca
import numpy as np
import pytest
import yaml

import mac
from mac.describe import DescribeError, system_from_dict
from mac.design import QuinticMove
from mac.harness.plants import make_plant
from mac.harness.simulate import simulate

from conftest import EXAMPLES

pin = pytest.importorskip("pinocchio")

UR5_DOWN = np.array([0, -1.57, 1.57, -1.57, -1.57, 0])         # tool0 pointing down
PANDA_Q0 = np.array([0.1, -0.3, 0.1, -2.4, 0.1, 2.1, 0.7])     # the hand pointing down
EPS = np.finfo(float).eps


def _doc(arm: str, force_from: str, depth: float = 0.5e-3) -> tuple[dict, np.ndarray]:
    """examples/ur5_hybrid.yaml (a UR5, or the Panda of examples/panda.yaml: 7 joints), its table
    through the tip at q0 pushed `depth` m in, with a wrist sensor at the tip (`force_from`
    sensor) or none and the wrench from the joint torques (joint_torques)."""
    doc = yaml.safe_load((EXAMPLES / "ur5_hybrid.yaml").read_text())
    doc.pop("simulate")
    q0 = UR5_DOWN
    if arm == "panda":
        doc["arms"] = yaml.safe_load((EXAMPLES / "panda.yaml").read_text())["arms"]
        doc["controller"]["null_damping"] = 10.0
        q0 = PANDA_Q0
    doc["sensors"][0]["frame"] = "tip"  # the estimate's point: the same wrench, read at the same place
    plain = copy.deepcopy(doc)
    plain.pop("environment"), plain.pop("sensors"), plain["task"].pop("force")
    plain["name"] = "plain"
    p = mac.build_model(system_from_dict(plain, EXAMPLES / "plain.yaml")).tip_pose(q0)[:3, 3]
    doc["environment"][0]["surface"] = {"point": (p + [0, 0, depth]).tolist(), "normal": [0, 0, 1]}
    if force_from == "joint_torques":
        doc.pop("sensors")
        doc["environment"][0]["force_from"] = "joint_torques"
    doc["name"] = f"jt_{arm}_{force_from}"
    return doc, q0


def _system(doc: dict):
    return system_from_dict(copy.deepcopy(doc), EXAMPLES / f"{doc['name']}.yaml")


def _jacobian(plant, q: np.ndarray) -> np.ndarray:
    """The tip's (6, n) Jacobian [J_v; J_w], world axes, from Pinocchio (independent of mac's)."""
    a = plant.arms[0]
    pq = a.pin_q(q)
    J = pin.computeFrameJacobian(a.model, a.data, pq, a.tool_frame, pin.LOCAL_WORLD_ALIGNED)
    Rw = a.world.rotation
    return np.vstack([Rw @ J[:3], Rw @ J[3:]])


# ----------------------------------------------------------------------------- the file

def test_the_key_and_its_meas_layout():
    """force_from: joint_torques: no sensor, meas is the 6 (UR5) or 7 (Panda) tau_s; the key's
    default (sensor) leaves the digest of the example with a sensor as it was."""
    from mac.laws.hybrid.law import meas_layout
    for arm, n in (("ur5", 6), ("panda", 7)):
        s = _system(_doc(arm, "joint_torques")[0])
        assert s.contact("arm").joint_torques and not s.sensors
        assert meas_layout(s) == {"arm": (0, n)}
    doc = yaml.safe_load((EXAMPLES / "ur5_hybrid.yaml").read_text())
    base = system_from_dict(copy.deepcopy(doc), EXAMPLES / "ur5_hybrid.yaml").digest
    doc["environment"][0]["force_from"] = "sensor"
    assert system_from_dict(doc, EXAMPLES / "ur5_hybrid.yaml").digest == base


def _planar_jt(d):
    d.clear()
    d.update({"name": "p", "task": {"orientation": "planar", "force": ["y"]},
              "arms": [{"name": "arm", "dh": "planar3"}],
              "environment": [{"arm": "arm", "surface": {"point": [0, 1.6, 0], "normal": [0, 1, 0]},
                               "stiffness": 2e4, "force_from": "joint_torques"}]})


def _lf_jt(d):
    d.clear()
    d.update({"name": "lf", "task": {"orientation": "zyx", "force": {"right": ["z"]}},
              "controller": {"formulation": "leader_follower", "leader": "left"},
              "arms": [{"name": n, "urdf": "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf",
                        "tip": "tool0", "base": {"xyz": [0, y, 0]}} for n, y in (("left", -0.5), ("right", 0.5))],
              "environment": [{"arm": "right", "surface": {"point": [0.5, 0.5, 0.4], "normal": [0, 0, 1]},
                               "stiffness": 2e4, "force_from": "joint_torques"}]})


def _holder(d):
    # arm2 presses on a face of what the joint-torque arm holds: its torques carry the reaction too
    d["arms"].append({"name": "arm2", "urdf": d["arms"][0]["urdf"], "tip": "tool0", "base": {"xyz": [0, 1.0, 0]}})
    d["environment"].append({"arm": "arm2", "surface": {"point": [0, 0, 0.05], "normal": [0, 0, 1],
                                                        "held_by": "arm"}, "stiffness": 2e4})
    d["sensors"] = [{"arm": "arm2", "frame": "tool0"}]


@pytest.mark.parametrize("change, key, words", [
    (lambda d: d["environment"][0].update(force_from="torque"), "environment[0].force_from",
     "expected one of sensor, joint_torques"),
    (lambda d: d.update(sensors=[{"arm": "arm", "frame": "tool0"}]), "environment[0].force_from",
     "also has sensors[0]"),
    (lambda d: d["environment"][0].update(force_from="sensor"), "sensors", "missing a sensor on arm 'arm'"),
    (lambda d: d.pop("environment"), "environment", "missing an entry for arm 'arm'"),
    (_planar_jt, "environment[0].force_from", "6 or more joints"),
    (_lf_jt, "environment[0].force_from", "pairs its arms"),
    (_holder, "environment[0].force_from", "holds the surface of environment[1]"),
    (lambda d: d.update(simulate={"rate": 1000.0, "measurement": {"noise": {"joint_torque": 0.01}}},
                        environment=[dict(d["environment"][0], force_from="sensor")],
                        sensors=[{"arm": "arm", "frame": "tool0"}]),
     "simulate.measurement.noise.joint_torque", "no joint_torque reading"),
])
def test_bad_joint_torque_keys_are_refused_by_name(change, key, words):
    doc = yaml.safe_load((EXAMPLES / "ur5_hybrid_joint_torques.yaml").read_text())
    doc.pop("simulate")
    change(doc)
    with pytest.raises(DescribeError) as err:
        system_from_dict(doc, EXAMPLES / "bad.yaml")
    assert err.value.key == key, err.value
    assert words in err.value.expected, err.value


def test_the_cli_refuses_a_bad_force_from_in_one_line(tmp_path):
    import subprocess
    import sys
    doc = yaml.safe_load((EXAMPLES / "ur5_hybrid_joint_torques.yaml").read_text())
    doc["environment"][0]["force_from"] = "wrist"
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(doc))
    p = subprocess.run([sys.executable, "-m", "mac", "compile", str(f), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "environment[0].force_from" in lines[0] and "Traceback" not in p.stderr


# ----------------------------------------------------------------------------- the plant

@pytest.mark.parametrize("arm", ["ur5", "panda"])
def test_the_plant_reads_the_joint_torques_its_dynamics_apply(arm):
    """tau_s is what joint torque sensors read of the contact less the arm's own dynamics:
    rnea(q, qd, qdd) - tau with qdd the plant's forward dynamics under tau (Pinocchio), and
    J' F of its contact wrench; at states pressing into the table."""
    doc, q0 = _doc(arm, "joint_torques", depth=2e-3)
    s = _system(doc)
    plant = make_plant(s)
    a = plant.arms[0]
    rng = np.random.default_rng(5)
    for _ in range(4):
        q = q0 + rng.uniform(-5e-4, 5e-4, q0.size)
        qd = rng.uniform(-0.01, 0.01, q0.size)
        tau = rng.uniform(-5, 5, q0.size)
        tau_s = plant.wrench(q, qd)
        F = plant.contact_wrench(0, q, qd)
        assert F[2] > 5.0                                   # it presses
        qdd = plant.acceleration(q, qd, tau)
        rnea = pin.rnea(a.model, a.data, a.pin_q(q), qd, qdd) - tau
        # the two sides agree to the round-off of M qdd (|M| |qdd| eps, qdd up to 1e3 rad/s^2
        # at a 20 kN/m contact: 1e-10 N m)
        assert np.allclose(tau_s, rnea, rtol=0, atol=1e-9), tau_s - rnea
        assert np.allclose(tau_s, _jacobian(plant, q).T @ F, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- the runtime

@pytest.fixture(scope="module")
def built(tmp_path_factory):
    cache = {}

    def get(arm, force_from):
        key = (arm, force_from)
        if key not in cache:
            doc, q0 = _doc(arm, force_from)
            s = _system(doc)
            cache[key] = (s, mac.compile(s, tmp_path_factory.mktemp(doc["name"]), log=lambda m: None), q0)
        return cache[key]
    return get


def _press(ctrl, s, q0, duration=1.5):
    """Press from about 10 N to 15 N and slide 5 cm along y (0.2 s to 1.2 s), 1 kHz."""
    y0 = make_plant(s).measure(q0, np.zeros(q0.size))[0]
    y0[2] = 15.0
    y1 = y0.copy()
    y1[1] += 0.05
    return simulate(ctrl, s, QuinticMove(y0, y1, 0.2, 1.2), q0, duration=duration, dt=1e-3, rate=1000.0)


def _estimate_bound(plant, r, power: int) -> np.ndarray:
    """Per sample, a bound on |F_hat - F| (N, N m) from round-off: the solve of J' F = tau_s is
    backward stable, so its relative error is at most about n kappa(J) eps (kappa^2 for the
    normal equations J J' of a redundant arm, `power` 2); the reading tau_s = J' F carries n eps
    of its own and mac's J differs from Pinocchio's by a few eps, a factor 4 over both."""
    out = []
    for q, F in zip(r.q, r.contact_wrench):
        J = _jacobian(plant, q)
        out.append(4 * J.shape[1] * np.linalg.cond(J) ** power * EPS * np.linalg.norm(F))
    return np.array(out)


@pytest.mark.parametrize("arm, power", [("ur5", 1), ("panda", 2)])
def test_the_estimate_is_the_plants_contact_wrench(built, arm, power):
    """Along a nominal run (the tip pressing 10 to 15 N and sliding), the law's estimate
    F_hat = (J J')^-1 J tau_s (mac.laws.hybrid.law, in the generated lin) from the plant's tau_s
    equals the plant's contact wrench at the tip (Pinocchio) to round-off, every component."""
    from mac.laws.hybrid.law import measured_wrenches
    s, ctrl, q0 = built(arm, "joint_torques")
    r = _press(ctrl, s, q0, duration=0.6)
    model = mac.build_model(s)
    meas = ca.SX.sym("meas", r.wrench.shape[1])
    f = ca.Function("F_hat", [model.sym.q, meas], [measured_wrenches(s, model, meas)["arm"][0]])
    est = np.array([np.asarray(f(q, m)).ravel() for q, m in zip(r.q, r.wrench)])
    off = np.linalg.norm(est - r.contact_wrench, axis=1)
    bound = _estimate_bound(make_plant(s), r, power)
    assert r.contact_wrench[:, 2].min() > 9.0                   # pressing throughout
    assert np.all(off <= bound), (off.max(), bound.min())


@pytest.mark.parametrize("arm", ["ur5", "panda"])
def test_the_step_with_joint_torques_is_the_step_with_the_sensor(built, arm):
    """At states in contact, the step reading tau_s = J' F commands the torque the wrist
    sensor's step commands reading F at the tip: the runtime's estimate, in C, is the wrench."""
    sj, cj, q0 = built(arm, "joint_torques")
    ss, cs, _ = built(arm, "sensor")
    plant = make_plant(sj)
    rng = np.random.default_rng(2)
    n = q0.size
    for _ in range(4):
        q, qd = q0 + rng.uniform(-1e-4, 1e-4, n), rng.uniform(-0.02, 0.02, n)
        x = np.r_[q, qd]
        y0 = plant.measure(q, qd)[0]
        ref = np.c_[y0 + rng.uniform(-0.01, 0.01, 6), rng.uniform(-0.1, 0.1, 6), np.zeros(6)]
        uj = cj.step_x(0.0, x, ref, plant.wrench(q, qd))
        us = cs.step_x(0.0, x, ref, plant.contact_wrench(0, q, qd))
        assert cj.last_status == cs.last_status == 0
        # the wrench differs by the estimate's round-off (n kappa^p eps |F|, about 1e-12 N), which
        # the force channel's gains (k1 + K1 ~ 1e4 /s^2 over n_c k) and M A^-1 (~10 kg) turn into
        # at most ~1e-9 N m; the rest of the two lin functions rounds alike to 1e-12 of |u|
        assert np.allclose(uj, us, rtol=1e-10, atol=1e-8), uj - us


def test_a_bad_joint_torque_reads_the_contact_model(built):
    """The Panda's 7 tau_s are one group of csrc/mac_meas_groups.inc: a NaN in the last one
    reads the contact model's J' F instead (NONFINITE_INPUT, 2), a 1e7 N m spike too
    (IMPLAUSIBLE_INPUT, 256), and the torque is the one for the exact reading (model = plant)."""
    s, ctrl, q0 = built("panda", "joint_torques")
    plant = make_plant(s)
    qd = np.linspace(-0.01, 0.01, 7)
    x = np.r_[q0, qd]
    y0 = plant.measure(q0, qd)[0]
    ref = np.c_[y0 + 0.005, np.zeros(6), np.zeros(6)]
    good = ctrl.step_x(0.0, x, ref, plant.wrench(q0, qd))
    assert ctrl.last_status == 0
    for value, status in ((np.nan, 2), (1e7, 256)):
        bad = plant.wrench(q0, qd)
        bad[6] = value
        u = ctrl.step_x(0.0, x, ref, bad)
        assert ctrl.last_status == status
        assert np.allclose(u, good, rtol=1e-10, atol=1e-10)


def test_the_header_says_what_meas_holds(tmp_path):
    s = _system(_doc("panda", "joint_torques")[0])
    mac.compile(s, tmp_path, log=lambda m: None, build=False)
    h = (tmp_path / "c" / f"{s.name}.h").read_text()
    assert f"#define {s.name.upper()}_NMEAS 7  /* sensor values: per joint-torque arm (arm): tau_s" in h
    cfg = (tmp_path / "c" / f"{s.name}_config.h").read_text()
    assert "#define MAC_NMEAS_GROUPS 1\n" in cfg and "mac_meas_start[2] = {\n  0, 7\n};" in cfg


# ----------------------------------------------------------------------------- closed loop

@pytest.mark.slow
@pytest.mark.parametrize("arm", ["ur5", "panda"])
def test_the_closed_loop_with_joint_torques_is_the_wrist_sensors(built, arm):
    """The press and slide at 1 kHz with the wrench from joint torques and with a wrist sensor
    at the tip: the errors of all six outputs agree to round-off.

    Bound: the two loops differ by (a) the rounding of their different lin code, at most one
    eps per tick of states up to pi (pose) or of k x 1 m (force), N eps pi and N eps k over N
    ticks (tests/test_hybrid.py's bound), and (b) the estimate's error dF each tick
    (_estimate_bound), which the loop turns into a force error of at most (1 + k / (m_eff k1))
    dF: dF enters the force coordinate once and, through J' dF, acts as an external force on the
    tip, which the stiff contact maps to k / (m_eff k1) of itself (the channel is critically
    damped or overdamped, so its impulse response is nonnegative and the peak gain the static
    one; k1 = omega_n^2 the gain without LQ, which only stiffens it)."""
    sj, cj, q0 = built(arm, "joint_torques")
    ss, cs, _ = built(arm, "sensor")
    rj, rs = _press(cj, sj, q0), _press(cs, ss, q0)
    assert set(rj.status.tolist()) == set(rs.status.tolist()) == {0}
    plant = make_plant(sj)
    a = plant.arms[0]
    M = pin.crba(a.model, a.data, a.pin_q(q0))
    Jv = _jacobian(plant, q0)[:3]
    m_eff = 1.0 / (Jv[2] @ np.linalg.solve(M, Jv[2]))      # the tip's mass along the normal
    k, k1 = sj.contact("arm").stiffness, 10.0 ** 2
    dF = _estimate_bound(plant, rj, 2 if arm == "panda" else 1).max()
    N = rj.t.size
    off = np.abs(rj.e - rs.e).max(axis=0)
    bound = np.full(6, N * EPS * np.pi)
    bound[2] = N * EPS * k * 1.0 + (1 + k / (m_eff * k1)) * dF
    assert np.all(off <= bound), (off, bound)


# ----------------------------------------------------------------------------- MuJoCo

@pytest.mark.slow
@pytest.mark.parametrize("example", ["ur5_hybrid_joint_torques", "ur5_face"])
def test_the_estimate_on_mujoco_is_mujocos_contact_force(tmp_path, example):
    """examples/ur5_hybrid_joint_torques.yaml, and ur5_face.yaml with its sensor replaced by
    joint torques (the face's four spheres: force and tilt moments), on MuJoCo's arm and soft
    contact: the controller reads MuJoCo's constraint torques on the joints (qfrc_constraint,
    J_c' f_c), and its estimate equals MuJoCo's own contact wrench at the tip (mj_contactForce
    of every sphere moved to the tip origin) to the round-off bound of _estimate_bound (kappa(J)
    from Pinocchio at each sample)."""
    pytest.importorskip("mujoco")
    from mac.harness.mujoco_plant import simulate_mujoco
    from mac.harness.simulate import scenario_reference
    from mac.laws.hybrid.law import measured_wrenches

    doc = yaml.safe_load((EXAMPLES / f"{example}.yaml").read_text())
    if "sensors" in doc:
        doc.pop("sensors")
        doc["environment"][0]["force_from"] = "joint_torques"
    doc["name"] = f"{example}_jt"
    s = system_from_dict(doc, EXAMPLES / f"{doc['name']}.yaml")
    ctrl = mac.compile(s, tmp_path, log=lambda m: None)
    q0 = s.simulation.q0
    r = simulate_mujoco(ctrl, s, scenario_reference(s, q0), q0, duration=1.0)
    assert set(r.status.tolist()) == {0} and r.contact_wrench[:, 2].min() > 9.0
    model = mac.build_model(s)
    meas = ca.SX.sym("meas", 6)
    f = ca.Function("F_hat", [model.sym.q, meas], [measured_wrenches(s, model, meas)["arm"][0]])
    est = np.array([np.asarray(f(q, m)).ravel() for q, m in zip(r.q, r.wrench)])
    off = np.linalg.norm(est - r.contact_wrench, axis=1)
    assert np.all(off <= _estimate_bound(make_plant(s), r, 1)), off.max()


# ----------------------------------------------------------------------------- noise

def test_joint_torque_readings_carry_their_own_noise():
    """simulate.measurement.noise.joint_torque on the tau_s values behind a sensor's wrench:
    per value the sample standard deviation over N readings is the key's within 5 of its own
    standard errors (sd / sqrt(2 N) for Gaussian noise), the wrench's wrench/moment noise on
    the first six."""
    from mac.describe import Measurement
    from mac.harness.loop import sensor_readings
    m = Measurement(noise={"wrench": 0.1, "moment": 0.01, "joint_torque": 0.02}, seed=3)
    read = sensor_readings(m, moments=True, torques=7)
    N = 20000
    x = np.array([read(np.zeros(13)) for _ in range(N)])
    sd = np.r_[[0.1] * 3, [0.01] * 3, [0.02] * 7]
    assert np.all(np.abs(x.std(axis=0) - sd) < 5 * sd / np.sqrt(2 * N)), x.std(axis=0)


@pytest.mark.slow
def test_the_grouped_sensor_reader_fuzzed_under_sanitizers(tmp_path):
    """csrc/mac_meas_groups.inc under random, extreme and non-finite states, references and
    meas (csrc/mac_fuzz.c with ASan and UBSan; the Panda's seven tau_s, one group): the torque
    and every status stay as the rigid laws' checks demand."""
    from test_firmware import fuzz_clean

    fuzz_clean(_system(_doc("panda", "joint_torques")[0]), tmp_path)


def _sensor_and_joint_torque_runs(example: str, tmp_path):
    """`example` compiled twice, with its wrist sensor and with the wrench from joint torques
    (the sensor removed, ``force_from: joint_torques``), each run 1 s at 1 kHz on the contact
    plant: (the joint-torque system, its SimResult, the sensor's SimResult)."""
    from mac.harness.simulate import scenario_reference
    doc = yaml.safe_load((EXAMPLES / f"{example}.yaml").read_text())
    runs = {}
    for ff in ("sensor", "joint_torques"):
        d = copy.deepcopy(doc)
        d["name"] = f"{example}_{ff}"
        if ff == "joint_torques":
            d.pop("sensors")
            d["environment"][0]["force_from"] = "joint_torques"
        s = system_from_dict(d, EXAMPLES / f"{d['name']}.yaml")
        ctrl = mac.compile(s, tmp_path / ff, log=lambda m: None)
        q0 = s.simulation.q0
        runs[ff] = (s, simulate(ctrl, s, scenario_reference(s, q0), q0, duration=1.0, dt=1e-3, rate=1000.0))
    return runs["joint_torques"][0], runs["joint_torques"][1], runs["sensor"][1]


@pytest.mark.slow
def test_a_face_in_a_task_frame_from_joint_torques_is_the_wrist_sensors(tmp_path):
    """examples/ur5_face.yaml (a 5 x 5 cm face on a table tilted 0.2 rad, outputs x, y, fz, yaw,
    my, mx in the table's frame) with its wrist sensor at tool0 and with the wrench from joint
    torques instead: over 1 s at 1 kHz the six errors agree to round-off, the moments too.

    Bound as in the point contact's test, per row: N eps pi for the pose, N eps k (1 m) + (1 +
    k / (m_eff k1)) dF for the force and N eps k_r pi + (1 + k_r / (I_eff k1)) dF for a moment,
    m_eff and I_eff the tip's mass along the normal and inertia about the moment's axis (from
    Pinocchio's M and J at q0): dF enters the moment's coordinate once, and through J' dF acts
    on the face, whose tilt springs k_r turn it into a moment."""
    s, rj, rs = _sensor_and_joint_torque_runs("ur5_face", tmp_path)
    q0 = s.simulation.q0
    assert set(rj.status.tolist()) == set(rs.status.tolist()) == {0}
    plant = make_plant(s)
    a = plant.arms[0]
    M = pin.crba(a.model, a.data, a.pin_q(q0))
    J = _jacobian(plant, q0)
    ct = s.contact("arm")
    eff = lambda row: 1.0 / (row @ np.linalg.solve(M, row))
    k, kr, k1 = ct.stiffness, max(ct.rotational_stiffness), 10.0 ** 2
    dF = _estimate_bound(plant, rj, 1).max()
    N = rj.t.size
    bound = np.full(6, N * EPS * np.pi)                       # x, y, yaw: the pose
    bound[2] = N * EPS * k + (1 + k / (eff(ct.normal @ J[:3]) * k1)) * dF
    R_F = np.asarray(s.task.frame)[:3, :3]
    for row, axis in ((4, 1), (5, 0)):                          # my about F's y, mx about F's x
        bound[row] = N * EPS * kr * np.pi + (1 + kr / (eff(R_F[:, axis] @ J[3:]) * k1)) * dF
    off = np.abs(rj.e - rs.e).max(axis=0)
    assert np.all(off <= bound), (off, bound)


@pytest.mark.slow
@pytest.mark.parametrize("example, power", [("ur5_tool_frame", 1), ("panda_curved", 2)])
def test_a_tool_frame_and_a_curved_surface_from_joint_torques_are_the_wrist_sensors(tmp_path, example, power):
    """The tool frame (pressing along the tool's turning axis) and the Panda on a sphere (7
    joints: J^+' tau_s) with the wrench from joint torques against their wrist sensors: over 1 s
    at 1 kHz the six errors agree to round-off.  Bound as above, with the tip's smallest
    effective mass over all directions, 1 / lambda_max(J_v M^-1 J_v') (the normal turns on the
    sphere and with the tool), so k / (m_min k1) bounds the amplification of J' dF."""
    s, rj, rs = _sensor_and_joint_torque_runs(example, tmp_path)
    q0 = s.simulation.q0
    assert set(rj.status.tolist()) == set(rs.status.tolist()) == {0}
    plant = make_plant(s)
    a = plant.arms[0]
    Jv = _jacobian(plant, q0)[:3]
    m_min = 1.0 / np.linalg.eigvalsh(Jv @ np.linalg.solve(pin.crba(a.model, a.data, a.pin_q(q0)), Jv.T)).max()
    k, k1 = s.contact("arm").stiffness, 10.0 ** 2
    dF = _estimate_bound(plant, rj, power).max()
    N = rj.t.size
    bound = np.full(6, N * EPS * np.pi)
    bound[2] = N * EPS * k + (1 + k / (m_min * k1)) * dF
    off = np.abs(rj.e - rs.e).max(axis=0)
    assert np.all(off <= bound), (off, bound)
