"""``environment[].face``: a flat tool face on a plane (a compliant face contact) and the moment
outputs mx, my, mz of ``task.force`` in a task frame (000 sec. 4, eq. 20-25),
examples/ur5_face.yaml (a UR5 holding both tilt moments at 0 on a table tilted 0.2 rad): the
plant's moment against the springs integrated over the face, the refusals, and the law's
exactness on its contact plant (compiles C)."""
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


def test_the_mujoco_plant_and_the_compiled_loop_say_they_have_no_face_yet(built):
    """The face contact is the Pinocchio ContactPlant's only: the MuJoCo plant refuses it by
    name and the compiled loop names why it falls back to the Python loop."""
    pytest.importorskip("mujoco")
    from mac.harness.fastsim import fallback_reason
    from mac.harness.mujoco_plant import MujocoPlant
    s, ctrl = built
    with pytest.raises(ValueError, match="face contact"):
        MujocoPlant(s)
    assert "task frame" in fallback_reason(ctrl, s)
    doc = _doc()
    doc.pop("task")
    doc["task"] = {"orientation": "zyx", "force": ["z"]}
    assert "face contact" in fallback_reason(ctrl, _system(doc))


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
