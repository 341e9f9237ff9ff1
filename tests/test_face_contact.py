"""``environment[].face``: a flat tool face on a plane (a compliant face contact) and the moment
outputs mx, my, mz of ``task.force`` in a task frame (000 sec. 4, eq. 20-25),
examples/ur5_face.yaml (a UR5 holding both tilt moments at 0 on a table tilted 0.2 rad): the
plant's moment against the springs integrated over the face, the refusals, the law's
exactness on its contact plant (compiles C), MuJoCo's face (four spheres at the Gauss points,
MuJoCo's own contact solver) against it at fixed poses and in the closed loop, and
``mac simulate --plant mujoco``'s refusals."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

import mac
from mac.describe import DescribeError, system_from_dict
from mac.design import QuinticMove
from mac.harness.plants import make_plant
from mac.harness.simulate import simulate

from conftest import EXAMPLES
from ref_zoh import error_system
from rk4_order import rk4_response

pytest.importorskip("pinocchio")

K = 20000.0    # N/m: the table in the example
A = 0.05       # m: the face's sides
KR = K * A * A / 12.0   # N m/rad: its tilt stiffness about either axis


def _doc(name: str = "ur5_face") -> dict:
    doc = yaml.safe_load((EXAMPLES / f"{name}.yaml").read_text())
    doc.pop("simulate", None)
    return doc


def _system(doc: dict, name: str = "face"):
    doc = copy.deepcopy(doc)
    doc["name"] = name
    return system_from_dict(doc, EXAMPLES / f"{name}.yaml")


def _q0():
    return np.asarray(mac.load_system(EXAMPLES / "ur5_face.yaml").simulation.q0, float)


def test_the_face_is_read_and_its_tilt_stiffness_is_k_a2_over_12():
    s = _system(_doc())
    ct = s.contact("arm")
    assert ct.face == (A, A)
    assert np.allclose(ct.rotational_stiffness, (KR, KR), rtol=1e-15)
    assert s.task.wrench_axes("arm") == ("z", "mx", "my")


def test_the_plants_moment_is_the_springs_integrated_over_the_face():
    """ContactPlant's face moment and force against springs k / (a b) per unit area over the a x
    b face (b = 0.04 m here, so the two tilt stiffnesses differ), each pushing along n by its
    own penetration (P - (p + R r)) . n, summed by 2 x 2-point Gauss-Legendre quadrature (exact:
    the integrand is of degree 2 in the face's coordinates), at tilts below 1 mrad with the
    whole face in the surface.  Agreement to round-off: terms of at most k_r (1 rad) summed a
    few times, 1e-12 k_r."""
    doc = _doc()
    doc["environment"][0]["face"] = {"size": [0.05, 0.04]}
    doc["environment"][0]["damping"] = 0.0
    s = _system(doc)
    plant = make_plant(s)
    P, n = s.contact("arm").point, s.contact("arm").normal
    g = np.array([-1.0, 1.0]) / np.sqrt(3.0)  # the Gauss points on [-1, 1], weights 1
    rng = np.random.default_rng(3)
    for dq in [np.zeros(6)] + [rng.uniform(-3e-4, 3e-4, 6) for _ in range(4)]:
        q = _q0() + dq
        p, R, _, _, _ = plant._tip(0, q, np.zeros(6))
        a, b = 0.05, 0.04
        m, f = np.zeros(3), np.zeros(3)
        for x in g * a / 2:
            for y in g * b / 2:
                rho = R @ np.array([x, y, 0.0])
                delta = (P - (p + rho)) @ n
                assert delta > 0                       # the whole face is in the surface
                df = (K / (a * b)) * delta * n * (a * b / 4)   # weight: the quarter face
                f += df
                m += np.cross(rho, df)
        got, _ = plant.face_moment(0, q, np.zeros(6))
        assert np.abs(got - m).max() < 1e-12 * KR, (got, m)
        assert np.abs(m).max() > 1e-5 or not dq.any()   # (a tilt the test can see)
        fc = plant.contact_force(0, q, np.zeros(6))[0]
        assert np.abs(fc - f).max() < 1e-9                 # the normal force is k d n, as a point's
        # and the sensor reads both, the moment at its origin (tool0 is the tip here)
        w = plant.wrench(q, np.zeros(6))
        assert np.abs(w[3:] - m).max() < 1e-12 * KR


@pytest.mark.parametrize("change, key, words", [
    (lambda d: d["environment"][0].pop("face"), "task.force[1]", "no moment"),
    (lambda d: d["task"].update(orientation="none"), "task.force[1]", "expected task.orientation zyx"),
    (lambda d: d["task"].update(force=["z", "x", "mx"]), "task.force", "at most one force axis"),
    (lambda d: d["task"].update(force=["z", "mx", "mx"]), "task.force[2]", "listed twice"),
    (lambda d: d["environment"][0].update(face={"size": [0.05]}), "environment[0].face.size", ""),
    (lambda d: d["environment"][0].update(face={}), "environment[0].face.size", "missing required key"),
])
def test_bad_face_keys_are_refused_by_name(change, key, words):
    doc = _doc()
    change(doc)
    with pytest.raises(DescribeError) as err:
        _system(doc)
    assert err.value.key == key, err.value
    assert words in err.value.expected, err.value
    assert "\n" not in str(err.value)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    doc = _doc()
    doc["controller"]["lq"] = None
    s = _system(doc, "ur5_face_nolq")
    return s, mac.compile(s, tmp_path_factory.mktemp("face"), log=lambda m: None)


@pytest.mark.exactness("hybrid")
def test_force_moment_and_pose_errors_follow_the_designed_response(built):
    """Exact plant and stiffness, the controller at every RK4 stage, the face flush and 0.5 mm
    in from the start: x, y (in the table), fz (along its normal), yaw (about it) and the two
    tilt moments my, mx follow e'' + k2 e' + k1 e = 0 from their offsets as RK4 at 1 ms
    integrates it (:func:`rk4_response`).  What is left is round-off, one rounding per step of
    states up to pi over N = 1000 steps: N eps pi / |e0| for the pose, N eps k (1 m) / |e0| for
    the force k d, and N eps pi k_r / |e0| for a moment k_r tilt."""
    s, ctrl = built
    plant = make_plant(s)
    q0 = _q0()
    y0 = plant.measure(q0, np.zeros(6))[0]
    assert 9.9 < y0[2] < 10.1 and np.abs(y0[4:]).max() < 1e-10   # 10 N, flush: no moment
    delta = np.array([0.01, -0.008, 3.0, 0.02, 0.05, -0.05])     # m, N, rad, N m
    yd = y0 + delta
    r = simulate(ctrl, s, QuinticMove(yd, yd, 0, 1), q0, duration=1.0, dt=1e-3, rate=None)
    rk4 = np.array([rk4_response(error_system(s), [-d, 0.0], 1e-3, r.t) for d in delta]).T
    off = np.abs(r.e - rk4).max(axis=0) / np.abs(delta)
    scale = np.array([np.pi, np.pi, K, np.pi, np.pi * KR, np.pi * KR])
    bound = 1000 * np.finfo(float).eps * scale / np.abs(delta)
    assert np.all(off < bound), (off, bound)
    assert set(r.status.tolist()) == {0}
    assert r.wrench[:, :3].dot(s.contact("arm").normal).min() > 1.0


def test_the_controllers_contact_model_is_the_plants_face(built):
    """A NaN sensor value makes the step read the controller's contact model (force and the
    face's tilt moment, :func:`mac.laws.hybrid.law.model_wrench`, in C) at that state: with the
    face tilted by a few mrad its torque equals the one for the Pinocchio plant's own reading
    (:class:`ContactPlant`'s moment, checked against the springs' integral above), to the
    round-off of the step (1e-10 N m on torques of about 10 N m); and the sensor reads the
    tilt's moment (about k_r times the tilt, 1e-2 N m here), so the check sees it."""
    s, ctrl = built
    plant = make_plant(s)
    q = _q0() + np.array([0.0, 0.0, 0.0, 2e-3, -3e-3, 1e-3])
    qd = np.array([0.01, -0.02, 0.03, 0.0, 0.01, -0.01])
    x = np.r_[q, qd]
    y0 = plant.measure(q, qd)[0]
    ref = np.c_[y0 + 0.01, np.zeros(6), np.zeros(6)]
    w = plant.wrench(q, qd)
    assert np.abs(w[3:]).max() > 5e-3                    # the face's moment is there
    good = ctrl.step_x(0.0, x, ref, w)
    assert ctrl.last_status == 0
    bad = w.copy()
    bad[4] = np.nan
    u = ctrl.step_x(0.0, x, ref, bad)
    assert ctrl.last_status == 2
    assert np.allclose(u, good, rtol=1e-10, atol=1e-10)


def _mass_matrix_inverse(plant, q, qd):
    """M(q)^-1 (n, n) of a plant, from its own forward dynamics (affine in tau)."""
    a0 = plant.acceleration(q, qd, np.zeros(len(q)))
    return np.array([plant.acceleration(q, qd, e) - a0 for e in np.eye(len(q))]).T


@pytest.mark.parametrize("moving", [False, True])
def test_mujocos_face_is_the_springs_at_fixed_poses(moving):
    """MuJoCo's face (four spheres at the 2 x 2 Gauss points, each its own pair on the plane,
    MuJoCo's contact solver) against the springs: at rest (`moving` False) the reference is
    the Pinocchio ContactPlant's wrench (force n k d, the tilt's moment R m_t(u)); moving, a
    numpy writing of four spring-dampers k / 4, b / 4 at the Gauss points (MuJoCo's dampers
    also resist the tilt's rate, a rotational damper the model has not: the plant's wrench
    is then off by about b a^2 / 12 times the tilt rate, checked to be seen).  Face a x b =
    5 x 4 cm (k_rx != k_ry), tilts below 1 mrad, the whole face in the surface.

    Tolerance, from MuJoCo's soft contact: each row gives f = K pen + B pen' + pen'' / R
    (pen'' the row's acceleration J_j qacc: MuJoCo's constraint acceleration leaves out J_j' qd),
    R = (1 - d) / d A, d = 0.001), so the torques applied here are those under which the
    reference wrench leaves the arm unaccelerated (h = tau + J' w_ref, qacc = 0): the exact
    solution of MuJoCo's problem is then the reference itself, and what is left is the Newton
    solver's stop (mjOption.tolerance 1e-8, relative) and round-off: 1e-8 |f| in the force, 1e-8 |f| |rho|
    (|rho| < 3 cm, the points' lever) in the moment."""
    mujoco = pytest.importorskip("mujoco")
    from mac.harness.mujoco_plant import MujocoPlant, face_points
    doc = _doc()
    a, b = 0.05, 0.04
    doc["environment"][0]["face"] = {"size": [a, b]}
    s = _system(doc)
    ct = s.contact("arm")
    P, n, k, c = ct.point, ct.normal, ct.stiffness, ct.damping
    plant, mj = make_plant(s), MujocoPlant(s)
    rng = np.random.default_rng(5)
    for dq in [np.zeros(6)] + [rng.uniform(-3e-4, 3e-4, 6) for _ in range(3)]:
        q = _q0() + dq
        p, R, _, _, J = plant._tip(0, q, np.zeros(6))
        qd = np.linalg.solve(J, np.r_[1e-3 * rng.standard_normal(3), 2e-3 * rng.standard_normal(3)]) \
            if moving else np.zeros(6)
        p, R, v, w, J = plant._tip(0, q, qd)
        # the reference wrench on the arm at the tip origin (world): the four spring-dampers
        f, m = np.zeros(3), np.zeros(3)
        for r in face_points((a, b)):
            rho = R @ r
            delta = (P - (p + rho)) @ n
            ddelta = -(v + np.cross(w, rho)) @ n
            assert delta > 0
            fj = (k / 4 * delta + c / 4 * ddelta) * n
            f, m = f + fj, m + np.cross(rho, fj)
        if not moving:
            want = plant.wrench(q, qd)   # the Pinocchio plant's face (tool0 is the sensor and the tip)
            assert np.abs(want - np.r_[f, m]).max() < 1e-12 * max(KR, 1.0)
        else:  # the model's wrench differs by the dampers' moment, which MuJoCo must show
            assert np.abs(plant.wrench(q, qd)[3:] - m).max() > 1e-7
        Minv = _mass_matrix_inverse(plant, q, qd)
        w_plant = plant.wrench(q, qd)
        # plant.acceleration(q, qd, tau) = Minv (tau + J' w_plant - h): tau for qdd = 0 under w_ref
        tau = -np.linalg.solve(Minv, plant.acceleration(q, qd, np.zeros(6))) - J.T @ (np.r_[f, m] - w_plant)
        mj.reset(q, qd)
        mj.data.qfrc_applied[:] = tau
        mujoco.mj_forward(mj.model, mj.data)
        assert mj.data.ncon == 4
        got = mj.sensors()
        assert np.abs(got[:3] - f).max() < 1e-8 * np.linalg.norm(f), (got[:3] - f)
        assert np.abs(got[3:] - m).max() < 1e-8 * np.linalg.norm(f) * 0.03, (got[3:] - m)


def test_the_face_on_mujoco_closed_loop(built):
    """The first second of the example (no LQ) on MuJoCo's arm, face and sensor against the
    Pinocchio ContactPlant: status 0, and every output within a bound from MuJoCo's contact
    model.  At t = 0 the harness reads MuJoCo's sensor before any torque is applied, so the
    row's inertance (pen'' / R, the arm falling) makes that one reading off by W0 (about
    0.1 N), and the law's J_s' F_meas passes it to the joints for one tick: an impulse W0 dt
    giving y' a step Jy M^-1 J' W0 dt, from which each decoupled channel (s^2 + 2 wn s + wn^2,
    critically damped) peaks at |y'_0| / (wn e).  Added to that: afterwards the rows'
    inertance sum_j pen_j'' / R_j (pen'' bounded by the Pinocchio run's d'') and the
    dampers' moment (b a^2 / 12 times the run's tilt rate), a persistent wrench whose effect
    on a channel is at most |Jy M^-1 J' delta| / wn^2 (the integral of t e^(-wn t)) plus,
    in a force or moment row, its own size (the reading's error, tracked); and round-off,
    N eps of each row's scale (N = 1000 steps).  Jy is the Pinocchio plant's output Jacobian
    (central differences of its measure, 1e-7 rad: error 1e-7 relative, below the margin)."""
    mujoco = pytest.importorskip("mujoco")
    from mac.harness.mujoco_plant import IMPEDANCE, MujocoPlant, simulate_mujoco
    from mac.harness.simulate import scenario_reference
    s, ctrl = built
    s0 = mac.load_system(EXAMPLES / "ur5_face.yaml")
    q0, ref = _q0(), scenario_reference(s0, _q0())
    dt, wn, T = 1e-3, 10.0, 1.0
    mj = simulate_mujoco(ctrl, s, ref, q0, duration=T, dt=dt)
    pn = simulate(ctrl, s, ref, q0, duration=T, dt=dt, rate=1000.0)
    assert set(mj.status.tolist()) == {0}
    plant = make_plant(s)
    zero = np.zeros(6)
    h = 1e-7
    Jy = np.array([(plant.measure(q0 + h * e, zero)[0] - plant.measure(q0 - h * e, zero)[0]) / (2 * h)
                   for e in np.eye(6)]).T
    J = plant._tip(0, q0, zero)[4]
    G = Jy @ _mass_matrix_inverse(plant, q0, zero) @ J.T   # y'' per unit wrench at the tip
    W0 = mj.wrench[0] - pn.wrench[0]
    pulse = np.abs(G @ W0) * dt / (wn * np.e)
    # the persistent remainder: MuJoCo's rows' 1 / R (from its calibrated solref: R = (1 - d) / d
    # A, solref0 = -(k / 4) (1 - d) A) times the Pinocchio run's largest d''; the dampers' moment
    ct = s.contact("arm")
    diag_a = -mj_solref0(MujocoPlant(s)) / (ct.stiffness / 4 * (1 - IMPEDANCE))
    inertance = 4 * IMPEDANCE / ((1 - IMPEDANCE) * diag_a)
    d2 = np.abs(np.diff(pn.y[:, 2], 2)).max() / dt ** 2 / ct.stiffness
    tilt_rate = np.abs(np.diff(pn.y[:, 4:], axis=0)).max() / dt / KR
    delta = np.r_[inertance * d2 * ct.normal, ct.damping * A * A / 12 * tilt_rate * np.ones(3)]
    rest = np.abs(G) @ np.abs(delta) / wn ** 2 + np.r_[0, 0, np.abs(delta[:3]).sum(), 0, delta[3:5]]
    scale = np.array([np.pi, np.pi, ct.stiffness, np.pi, np.pi * KR, np.pi * KR])
    bound = pulse + rest + 1000 * np.finfo(float).eps * scale
    diff = np.abs(mj.y - pn.y).max(axis=0)
    assert np.all(diff < bound), (diff, bound)
    assert pulse[2] > 1e-3 and pulse[4] > 1e-6   # (the bound is not vacuous: MuJoCo's start is seen)


def mj_solref0(plant) -> float:
    """The first pair's solref[0] of a MuJoCo face (all four are calibrated alike)."""
    return float(plant.model.pair_solref[0][0])


def test_the_compiled_loop_takes_the_face_and_the_frame(built):
    """The compiled loop has the face and the task frame (their equality with the Python loop:
    tests/test_fastsim_readings.py): no reason to fall back."""
    from mac.harness.fastsim import fallback_reason
    s, ctrl = built
    assert fallback_reason(ctrl, s) is None


def test_a_moment_of_a_leader_follower_pair_is_refused():
    """The pair's law reads force axes only: a moment there is refused by name, not ignored."""
    doc = yaml.safe_load((EXAMPLES / "two_ur5_lf_push.yaml").read_text())
    doc.pop("simulate", None)
    e = doc["environment"][0]
    e["surface"], e["face"] = {"point": [0, 0, 0.5], "normal": [0, 1, 0]}, {"size": [0.05, 0.05]}
    doc["task"]["force"] = {"right": ["y", "mx"]}
    with pytest.raises(DescribeError) as err:
        _system(doc, "lf")
    assert err.value.key == "task.force.right[1]" and "pairs its arms" in err.value.expected, err.value


@pytest.mark.parametrize("name, extra, key", [
    ("ur5_face.yaml", ["--table"], "--table"),
    ("ur5_face.yaml", ["--perturbation", "0.1"], "--perturbation"),
    ("ur5_face.yaml", ["--loop", "compiled"], "--loop"),
    ("two_ur5_coworker.yaml", [], "environment[0].surface.held_by"),
    ("ur5_voltage.yaml", [], "controller.formulation"),
    ("two_ur5.yaml", [], "object"),
])
def test_mac_simulate_plant_mujoco_refuses_what_it_cannot_run(name, extra, key, tmp_path, capsys):
    """`mac simulate --plant mujoco` refuses, in one line naming the key and before compiling
    anything, what the MuJoCo plant does not have (exit 2)."""
    pytest.importorskip("mujoco")
    from mac.cli import main
    rc = main(["simulate", str(EXAMPLES / name), "--plant", "mujoco", "-o", str(tmp_path / "o"), *extra])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert key in err and "\n" not in err and name in err, err
    assert not (tmp_path / "o").exists()


def test_mac_simulate_plant_mujoco_runs_the_face(tmp_path, capsys):
    """`mac simulate --plant mujoco` on the example cut to its first 0.3 s: exit 0, the run
    on MuJoCo's plant said in the report, and its errors those of :func:`simulate_mujoco` on
    the same block (the CLI adds nothing to the run: equal to the printed digits)."""
    pytest.importorskip("mujoco")
    from mac.cli import main
    from mac.harness.mujoco_plant import simulate_mujoco
    from mac.harness.simulate import scenario_reference
    doc = yaml.safe_load((EXAMPLES / "ur5_face.yaml").read_text())
    doc["simulate"]["duration"] = 0.3
    doc["simulate"]["move_time"] = [0.1, 0.25]
    path = tmp_path / "ur5_face.yaml"
    path.write_text(yaml.safe_dump(doc))
    rc = main(["simulate", str(path), "--plant", "mujoco", "-o", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "MuJoCo's plant" in out and "loop: Python on MuJoCo" in out
    s = mac.load_system(path)
    ctrl = mac.load(tmp_path / "out")
    r = simulate_mujoco(ctrl, s, scenario_reference(s, _q0()), _q0(), duration=0.3)
    assert f"max force error {r.max_force_error():.3g} N" in out, out
    assert f"max position error {1e3 * r.max_position_error():.3g} mm" in out, out
