"""``task.frame``: hybrid position/force outputs in a task frame fixed in the world (000 sec. 4,
eq. 20-25; 001 eq. 17-19), examples/ur5_task_frame.yaml (a UR5 on a table tilted 0.2 rad):
the keys and their refusals, the output against Pinocchio's kinematics written out in numpy,
and the law's exactness on its contact plant (compiles C)."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

import mac
from mac.describe import DescribeError, system_from_dict
from mac.design import QuinticMove
from mac.harness.plants import make_plant
from mac.harness.simulate import simulate

from conftest import EXAMPLES
from ref_zoh import error_system
from rk4_order import rk4_response

pin = pytest.importorskip("pinocchio")

UR5_DOWN = np.array([0, -1.57, 1.57, -1.57, -1.57, 0])          # tool0 pointing down
TILT = 0.2     # rad: the table's tilt about the world x axis in the example
K = 20000.0    # N/m: its stiffness


def _doc(name: str = "ur5_task_frame") -> dict:
    doc = yaml.safe_load((EXAMPLES / f"{name}.yaml").read_text())
    doc.pop("simulate", None)
    return doc


def _system(doc: dict, name: str = "tf"):
    doc = copy.deepcopy(doc)
    doc["name"] = name
    return system_from_dict(doc, EXAMPLES / f"{name}.yaml")


def _rx(a: float) -> np.ndarray:
    return Rotation.from_euler("x", a).as_matrix()


# ----------------------------------------------------------------------------- the file

def test_the_frame_is_read_as_a_placement_and_the_table_normal_is_its_z():
    s = _system(_doc())
    F = s.task.frame
    assert np.allclose(F[:3, :3], _rx(TILT), atol=1e-15)
    assert np.allclose(F[:3, 3], [0.48717, 0.10912, 0.43227], atol=0)
    # the example's table normal is the frame's z axis (to the 17 digits the file writes)
    assert np.allclose(s.contact("arm").normal, F[:3, 2], atol=1e-15)
    assert s.task.force == (("arm", "z"),) and s.task.wrench_axes("arm") == ("z",)


def test_files_without_a_frame_keep_their_digest_and_world_axes():
    """task.frame is left out of the digest while absent (the goldens stay valid); the force
    axis is then the world's."""
    s = mac.load_system(EXAMPLES / "ur5_hybrid.yaml")
    assert s.task.frame is None and np.array_equal(s.task.axis(2), [0, 0, 1])
    framed = _doc("ur5_hybrid")
    framed["task"]["frame"] = {"rpy": [0.1, 0, 0]}
    assert _system(framed, "ur5_hybrid").digest != _system(_doc("ur5_hybrid"), "ur5_hybrid").digest


def _planar_hybrid() -> dict:
    from mac import schema
    return {"name": "p", "task": {"orientation": "planar", "force": {"arm": ["y"]},
                                  "frame": {"rpy": [0, 0, 0.1]}},
            "arms": [{"name": "arm", "dh": "planar3"}],
            "environment": copy.deepcopy(schema.key("environment").example),
            "sensors": copy.deepcopy(schema.key("sensors").example)}


def _frame(doc: dict, **frame) -> dict:
    doc["task"]["frame"] = frame
    return doc


@pytest.mark.parametrize("make, key, words", [
    # no hybrid output: the frame would change nothing the law reads
    (lambda: _frame(_doc("ur5"), rpy=[0.1, 0, 0]), "task.frame", "applies to hybrid outputs only"),
    (lambda: _frame(_doc("two_ur5_lf_push"), rpy=[0.1, 0, 0]), "task.frame", "leader/follower pair"),
    (_planar_hybrid, "task.frame", "expected task.orientation zyx or none"),
    (lambda: _frame(_doc(), rpy=[0, 0, 0], zz=1), "task.frame.zz", ""),
    (lambda: _frame(_doc(), rpy=[0, 0]), "task.frame.rpy", ""),
    # the frame's z turned into the table (Ry(pi/2) e_z = e_x, n . e_x = 0)
    (lambda: _frame(_doc(), rpy=[0, float(np.pi / 2), 0]), "environment[0].surface.normal",
     "along the force axis z of task.frame"),
    (lambda: {**_doc(), "task": {"orientation": "zyx", "force": ["z", "z"]}}, "task.force[1]", "listed twice"),
    (lambda: {**_doc(), "task": {"orientation": "zyx", "force": ["z", "mx"]}}, "task.force[1]", "no moment"),
    (lambda: {**_doc(), "task": {"orientation": "zyx", "force": ["z", "x"]}}, "task.force", "proportional"),
    (lambda: {**_doc(), "task": {"orientation": "zyx", "force": ["fz"]}}, "task.force[0]", "mz"),
])
def test_bad_frame_and_axis_keys_are_refused_by_name(make, key, words):
    with pytest.raises(DescribeError) as err:
        _system(make())
    assert err.value.key == key, err.value
    assert words in err.value.expected, err.value
    assert "\n" not in str(err.value)


# ----------------------------------------------------------------------------- the output

def _framed_output(system, arm: "mac.harness.reference.PinocchioArm", q: np.ndarray) -> np.ndarray:
    """y of 000 sec. 4 in the task frame, written out: R_F' (p - o_F) and the ZYX angles of
    R_F' R from Pinocchio's tip placement; the force row is left at its position here."""
    T = arm.tip_pose(q)
    F = system.task.frame
    R = F[:3, :3].T @ T[:3, :3]
    return np.concatenate([F[:3, :3].T @ (T[:3, 3] - F[:3, 3]), Rotation.from_matrix(R).as_euler("ZYX")])


def test_the_pose_output_in_the_frame_is_pinocchios():
    """The model's pose rows, their Jacobian and drift against Pinocchio's forward kinematics
    transformed into the frame by numpy, differentiated by central differences.

    Tolerances: y is compared to round-off (values up to pi, 1e-12).  Jy by central
    differences with h = 1e-6: truncation h^2 / 6 |y'''| (|y'''| < 100 for the UR5 away from
    pitch +-pi/2) plus rounding 2 eps pi / (2 h) -- 2e-11 + 7e-10, so 1e-8.  The drift is the
    second derivative of y along q + t qd (qdd = 0), by the central second difference with
    h = 1e-4: truncation h^2 / 12 |y''''|, |y''''| <= (sum |qd_i|)^4 (< 81 with |qd_i| <=
    0.5) times the chain's fourth derivatives in q (O(1) for a 1 m arm away from pitch +-pi/2),
    plus rounding 4 eps pi / h^2 -- 7e-8 + 3e-7, so 3e-6."""
    from mac.harness.reference import PinocchioArm
    doc = _doc()
    s = _system(doc)
    model = mac.build_model(s)
    arm = PinocchioArm(s.arms[0], s.gravity)

    def diff(a, b):  # a - b, the angles' modulo 2 pi (the roll is near pi here)
        out = a - b
        out[3:] = np.angle(np.exp(1j * out[3:]))
        return out

    def y_at(q):
        return _framed_output(s, arm, q)

    rng = np.random.default_rng(4)
    for q in [UR5_DOWN] + [UR5_DOWN + rng.uniform(-0.5, 0.5, 6) for _ in range(3)]:
        qd = rng.uniform(-0.5, 0.5, 6)
        y = y_at(q)
        assert np.abs(diff(model.output(q), y)).max() < 1e-12
        h = 1e-6
        J = np.column_stack([diff(y_at(q + h * e), y_at(q - h * e)) / (2 * h) for e in np.eye(6)])
        assert np.abs(model.output_jacobian(q) - J).max() < 1e-8
        h = 1e-4
        d2 = (diff(y_at(q + h * qd), y) - diff(y, y_at(q - h * qd))) / h ** 2
        assert np.abs(model.output_drift(q, qd) - d2).max() < 3e-6


def test_an_identity_frame_is_the_world():
    """task.frame {} (the identity) gives the world's output exactly: R' = I R, p' = I (p - 0)."""
    s0 = mac.load_system(EXAMPLES / "ur5_hybrid.yaml")
    s1 = _system(_frame(_doc("ur5_hybrid")), "ur5_hybrid")
    m0, m1 = mac.build_model(s0), mac.build_model(s1)
    q, qd = UR5_DOWN + 0.1, np.linspace(-1, 1, 6)
    assert np.allclose(m1.output(q), m0.output(q), rtol=0, atol=1e-15)
    assert np.allclose(m1.output_jacobian(q), m0.output_jacobian(q), rtol=0, atol=1e-15)
    assert np.allclose(m1.output_drift(q, qd), m0.output_drift(q, qd), rtol=0, atol=1e-14)


# ----------------------------------------------------------------------------- the law

@pytest.fixture(scope="module")
def built(tmp_path_factory):
    doc = _doc()
    doc["controller"]["lq"] = None
    s = _system(doc, "ur5_task_frame_nolq")
    return s, mac.compile(s, tmp_path_factory.mktemp("tf"), log=lambda m: None)


@pytest.mark.exactness("hybrid")
def test_errors_in_the_frame_follow_the_designed_response(built):
    """Exact plant and stiffness, the controller at every RK4 stage, in contact on the tilted
    table from the start: the errors of x, y (in the table), fz (along its normal), and the
    three angles relative to it follow e'' + k2 e' + k1 e = 0 from their initial offsets, as
    RK4 at 1 ms integrates it (:func:`rk4_response`, the integrator's own error computed);
    what is left is round-off, at most one rounding per step of states up to pi over N = 1000
    steps, N eps pi / |e0| for the pose, and N eps k (1 m) / |e0| for the force row k d."""
    s, ctrl = built
    plant = make_plant(s)
    q0 = UR5_DOWN
    y0 = plant.measure(q0, np.zeros(6))[0]
    # the tool starts 0.5 mm into the table along its normal: fz = k d = 9.9 N
    assert 9.0 < y0[2] < 10.5
    delta = np.array([0.01, -0.008, 3.0, 0.02, -0.015, 0.01])  # m, N, rad
    yd = y0 + delta
    r = simulate(ctrl, s, QuinticMove(yd, yd, 0, 1), q0, duration=1.0, dt=1e-3, rate=None)
    rk4 = np.array([rk4_response(error_system(s), [-d, 0.0], 1e-3, r.t) for d in delta]).T
    off = np.abs(r.e - rk4).max(axis=0) / np.abs(delta)
    bound = 1000 * np.finfo(float).eps * np.where(np.arange(6) == 2, K, np.pi) / np.abs(delta)
    assert np.all(off < bound), (off, bound)
    assert set(r.status.tolist()) == {0}
    # in contact all along: the sensor's force along the table's normal (world axes)
    n = s.contact("arm").normal
    assert r.wrench[:, :3].dot(n).min() > 1.0
    # and the tip ends where the designed response puts it, in the table's coordinates: its
    # world position, from Pinocchio, mapped by numpy into the frame
    from mac.harness.reference import PinocchioArm
    F = s.task.frame
    p = PinocchioArm(s.arms[0], s.gravity).tip_pose(r.q[-1])[:3, 3]
    e_end = expm(error_system(s) * r.t[-1]) @ np.array([1.0, 0.0])
    want = yd[:2] - delta[:2] * e_end[0]
    # (RK4's global error is 1e-10 of the 1 cm offsets, so 1e-8 m holds with room)
    assert np.abs((F[:3, :3].T @ (p - F[:3, 3]))[:2] - want).max() < 1e-8


def test_mujocos_output_in_the_frame_is_pinocchios():
    """MuJoCo's arm (rebuilt from the description) read in the frame: its y and y' (the force
    row (e_z . n) k d and its rate with the plant's k) against the contact plant's on
    Pinocchio at the same state.  Both are forward kinematics of the same chain in double
    precision: a few hundred roundings of values up to 1 m (1e-13), so 1e-10 in the pose and
    k times that (2e-6 N) in the force row."""
    pytest.importorskip("mujoco")
    from mac.harness.mujoco_plant import MujocoPlant
    s = _system(_doc())
    rng = np.random.default_rng(7)
    q, qd = UR5_DOWN + rng.uniform(-1e-3, 1e-3, 6), rng.uniform(-0.2, 0.2, 6)
    mj = MujocoPlant(s, 1e-3)
    mj.reset(q, qd)
    y_mj, yd_mj = mj.output()
    k = mj.stiffness[0]
    assert k == K  # both plants take the file's table
    y, yd = make_plant(s).measure(q, qd)
    scale = np.where(np.arange(6) == 2, k, 1.0)
    assert np.all(np.abs(y_mj - y) < 1e-10 * scale), (y_mj - y)
    assert np.all(np.abs(yd_mj - yd) < 1e-10 * scale), (yd_mj - yd)
