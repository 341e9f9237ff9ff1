"""``task.frame.fixed_to: tool`` and ``task.weights``: hybrid outputs in a task frame carried by
the tool, and 000 eq. 21's weighted rows y = W_p p + W_F F (000 sec. 4, eq. 20-25; 001 eq.
17-19), examples/ur5_tool_frame.yaml (a UR5 pressing along its tool's axis): the keys and
their refusals, the law's output, its Jacobian and drift against Pinocchio's kinematics written
out in numpy, and the law's exactness on its contact plant (compiles C)."""
from __future__ import annotations

import copy
import subprocess
import sys

import numpy as np
import pytest
import yaml
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

import mac
from mac.compiler import control_law
from mac.describe import DescribeError, system_from_dict
from mac.design import QuinticMove
from mac.harness.plants import make_plant
from mac.harness.simulate import simulate

from conftest import EXAMPLES
from ref_zoh import error_system
from rk4_order import rk4_response

pin = pytest.importorskip("pinocchio")

UR5_DOWN = np.array([0, -1.57, 1.57, -1.57, -1.57, 0])          # tool0 pointing down
K = 20000.0    # N/m: the example's table
EPS = np.finfo(float).eps


def _doc(name: str = "ur5_tool_frame") -> dict:
    doc = yaml.safe_load((EXAMPLES / f"{name}.yaml").read_text())
    doc.pop("simulate", None)
    return doc


def _system(doc: dict, name: str = "toolf"):
    doc = copy.deepcopy(doc)
    doc["name"] = name
    return system_from_dict(doc, EXAMPLES / f"{name}.yaml")


def _with(doc: dict, **task) -> dict:
    doc = copy.deepcopy(doc)
    doc["task"].update(task)
    return doc


#: a tool frame off the tip (5 cm along the tool, a little aside) and turned off its axis
OFFSET = {"fixed_to": "tool", "xyz": [0.01, -0.02, 0.05], "rpy": [float(np.pi), 0.1, 0.2]}
WEIGHTS = {"z": [1.0, 5e-4]}   # y_z = z + 5e-4 fz (m): W_p - W_F k n_z^2 = 1 - 10 = -9


# ----------------------------------------------------------------------------- the file

def test_the_tool_frame_and_the_weights_are_read():
    s = _system(_doc())
    assert s.task.on_tool and s.task.frame_on == "tool"
    # rpy [pi, 0, 0]: Rx(pi) = diag(1, -1, -1) in tool0's frame, at its origin
    assert np.allclose(s.task.frame, np.diag([1.0, -1.0, -1.0, 1.0]), rtol=0, atol=1e-15)
    assert s.task.weights == () and s.task.weight("z") == (0.0, 1.0)
    w = _system(_with(_doc(), weights=WEIGHTS))
    assert w.task.weights == (("z", 1.0, 5e-4),) and w.task.weight("z") == (1.0, 5e-4)
    # on the tool, an axis is turned by the tip's rotation: R_tip R_F e_c
    R = Rotation.from_euler("ZYX", [0.3, -0.2, 0.1]).as_matrix()
    assert np.allclose(s.task.axis_at(2, R), -R[:, 2], rtol=0, atol=1e-15)


def test_the_defaults_keep_the_digest():
    """fixed_to: world and weights: {} are the files without them (the goldens stay valid);
    the same placement on the tool is another system."""
    world = _doc("ur5_task_frame")
    said = _with(world, frame={**world["task"]["frame"], "fixed_to": "world"})
    assert _system(said, "ur5_task_frame").digest == _system(world, "ur5_task_frame").digest
    assert _system(_with(world, weights={}), "ur5_task_frame").digest == _system(world, "ur5_task_frame").digest
    tool = _with(world, frame={**world["task"]["frame"], "fixed_to": "tool"})
    assert _system(tool, "ur5_task_frame").digest != _system(world, "ur5_task_frame").digest
    assert _system(_with(world, weights=WEIGHTS), "ur5_task_frame").digest != \
        _system(world, "ur5_task_frame").digest


def _lf_push() -> dict:
    doc = _doc("two_ur5_lf_push")
    doc["task"]["weights"] = {"y": [1.0, 1e-3]}
    return doc


@pytest.mark.parametrize("make, key, words", [
    (lambda: _with(_doc(), frame={"fixed_to": "object"}), "task.frame.fixed_to", "'object' needs a held object"),
    (lambda: _with(_doc(), frame={"fixed_to": "base"}), "task.frame.fixed_to", "expected one of world, tool, object"),
    (lambda: _with(_doc("ur5"), weights=WEIGHTS), "task.weights", "no task.force"),
    (lambda: _with(_doc(), weights={"x": [1.0, 1.0]}), "task.weights.x", "not a wrench row"),
    (lambda: _with(_doc(), weights={"fz": [1.0, 1.0]}), "task.weights.fz", "expected an axis of task.force"),
    (lambda: _with(_doc(), weights={"z": [1.0, 0.0]}), "task.weights.z", "W_F != 0"),
    (lambda: _with(_doc(), weights={"z": [1.0]}), "task.weights.z", ""),
    (lambda: _with(_doc(), weights={"z": [1.0, float("nan")]}), "task.weights.z[1]", "finite"),
    (lambda: _with(_doc(), weights=[1.0, 1.0]), "task.weights", ""),
    # a world frame whose row z + W_F k d does not move along z: W_p = W_F k n_z^2 (n_z = 1)
    (lambda: _with(_doc("ur5_hybrid"), weights={"z": [1.0, 1.0 / K]}), "task.weights.z", "barely moves"),
    (_lf_push, "task.weights", "leader/follower pair"),
])
def test_bad_tool_frame_and_weight_keys_are_refused_by_name(make, key, words):
    with pytest.raises(DescribeError) as err:
        _system(make())
    assert err.value.key == key, err.value
    assert words in err.value.expected, err.value
    assert "\n" not in str(err.value)


def test_the_command_line_refuses_an_object_frame_in_one_line(tmp_path):
    doc = _with(_doc(), frame={"fixed_to": "object"})
    doc["name"] = "toolf_object"
    f = tmp_path / "toolf_object.yaml"
    f.write_text(yaml.safe_dump(doc))
    r = subprocess.run([sys.executable, "-m", "mac", "compile", str(f), "-o", str(tmp_path / "out")],
                       capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert "task.frame.fixed_to" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


# ----------------------------------------------------------------------------- the output

def _numpy_output(s, arm, q: np.ndarray) -> np.ndarray:
    """000 eq. 21's y of one arm, written out from Pinocchio's tip placement T (world): the
    world pose of the frame (T F on the tool, F^-1 T in the world) -- its origin and ZYX angles
    -- with the force row W_p p_c + W_F (e_c . n) k d, e_c the frame's axis c in the world and
    d = (point - p_tip) . n the penetration at the tip origin."""
    T = arm.tip_pose(q)
    F = s.task.frame
    TF = T @ F if s.task.on_tool else np.linalg.solve(F, T)
    y = np.concatenate([TF[:3, 3], Rotation.from_matrix(TF[:3, :3]).as_euler("ZYX")])
    ct = s.contact("arm")
    c = "xyz".index(s.task.force_axis("arm"))
    e = (T[:3, :3] @ F[:3, :3] if s.task.on_tool else F[:3, :3])[:, c]
    d = (ct.point - T[:3, 3]) @ ct.normal
    wp, wf = s.task.weight(s.task.force_axis("arm"))
    y[c] = wp * y[c] + wf * (e @ ct.normal) * ct.stiffness * d
    return y


def _diff(a, b):  # a - b, the angles modulo 2 pi
    out = a - b
    out[3:] = np.angle(np.exp(1j * out[3:]))
    return out


@pytest.mark.parametrize("task", [
    {},                                                      # the example: Rx(pi) on tool0
    {"frame": OFFSET},                                       # off the tip, turned off its axis
    {"frame": OFFSET, "weights": WEIGHTS},                   # and weighted
], ids=["example", "offset", "offset-weighted"])
def test_the_laws_output_and_its_derivatives_are_pinocchios(task):
    """The linearized output h(q) (000 eq. 21), its Jacobian A = dh/dq (the decoupling matrix
    after tau = M w + C qd + g, so y'' = A w + b), y' = A qd and the drift b, against the numpy
    writing of :func:`_numpy_output` on Pinocchio's forward kinematics, differentiated by
    central differences; the contact plant's y, y' against it too.

    Tolerances, per row times its scale s (1 for the pose, |W_p| + |W_F| k (1 m) for the force
    row: k d with d up to 1 m): y to round-off, 1e-12 s.  A by central differences with h =
    1e-6: truncation h^2 / 6 |y'''| (< 100 s for a 1 m arm away from pitch +-pi/2) plus rounding
    2 eps pi s / (2 h), 2e-11 + 7e-10, so 1e-8 s.  b by the central second difference along q +
    t qd with h = 1e-4: truncation h^2 / 12 |y''''| (< 81 s with |qd_i| <= 0.5) plus rounding 4
    eps pi s / h^2, 7e-8 + 3e-7, so 3e-6 s."""
    from mac.harness.reference import PinocchioArm
    s = _system(_with(_doc(), **task))
    law = control_law(s, mac.build_model(s))
    lin = law.linearization
    arm = PinocchioArm(s.arms[0], s.gravity)
    wp, wf = s.task.weight("z")
    scale = np.array([1.0, 1.0, abs(wp) + abs(wf) * K, 1.0, 1.0, 1.0])
    plant = make_plant(s)
    rng = np.random.default_rng(11)
    for q in [UR5_DOWN] + [UR5_DOWN + rng.uniform(-0.3, 0.3, 6) for _ in range(3)]:
        qd = rng.uniform(-0.5, 0.5, 6)
        x = np.concatenate([q, qd])
        Tz = lin("T", x).ravel()
        y, yd = Tz[0::2], Tz[1::2]
        y_np = _numpy_output(s, arm, q)
        assert np.all(np.abs(_diff(y, y_np)) < 1e-12 * scale), _diff(y, y_np)
        h = 1e-6
        J = np.column_stack([_diff(_numpy_output(s, arm, q + h * e), _numpy_output(s, arm, q - h * e)) / (2 * h)
                             for e in np.eye(6)])
        A = lin("A", x)
        assert np.all(np.abs(A - J) < 1e-8 * scale[:, None]), np.abs(A - J).max(axis=1)
        assert np.all(np.abs(yd - A @ qd) < 1e-12 * scale)
        h = 1e-4
        d2 = (_diff(_numpy_output(s, arm, q + h * qd), y_np) - _diff(y_np, _numpy_output(s, arm, q - h * qd))) / h ** 2
        assert np.all(np.abs(lin("b", x).ravel() - d2) < 3e-6 * scale), lin("b", x).ravel() - d2
        # the plant the closed loop is measured on reads the same output and rate
        yp, ydp = plant.measure(q, qd)
        assert np.all(np.abs(_diff(yp, y_np)) < 1e-12 * scale)
        assert np.all(np.abs(ydp - J @ qd) < 1e-8 * scale * np.abs(qd).sum())


def test_a_world_frames_weighted_row_is_pinocchios():
    """task.weights on a frame fixed in the world (the tilted table): the same numpy writing,
    y_z = z_F + 5e-4 (e_z . n) k d, and its Jacobian (tolerances as above)."""
    from mac.harness.reference import PinocchioArm
    s = _system(_with(_doc("ur5_task_frame"), weights=WEIGHTS))
    lin = control_law(s, mac.build_model(s)).linearization
    arm = PinocchioArm(s.arms[0], s.gravity)
    scale = np.array([1.0, 1.0, 1.0 + 5e-4 * K, 1.0, 1.0, 1.0])
    q, qd = UR5_DOWN + 0.05, np.linspace(-0.5, 0.5, 6)
    x = np.concatenate([q, qd])
    y_np = _numpy_output(s, arm, q)
    assert np.all(np.abs(_diff(lin("T", x).ravel()[0::2], y_np)) < 1e-12 * scale)
    h = 1e-6
    J = np.column_stack([_diff(_numpy_output(s, arm, q + h * e), _numpy_output(s, arm, q - h * e)) / (2 * h)
                         for e in np.eye(6)])
    assert np.all(np.abs(lin("A", x) - J) < 1e-8 * scale[:, None])


@pytest.mark.parametrize("name, task", [
    ("ur5_tool_frame", {}), ("ur5_tool_frame", {"frame": OFFSET, "weights": WEIGHTS}),
    ("ur5_task_frame", {"weights": WEIGHTS}),
], ids=["tool", "offset-weighted", "world-weighted"])
def test_mujocos_output_on_the_tool_and_weighted_is_pinocchios(name, task):
    """MuJoCo's arm (rebuilt from the description) read as the law defines y: its y and y'
    (the frame's world pose on the tool, the force row W_p p_z + W_F (e_z . n) k d with the
    plant's k) against the contact plant's on Pinocchio at the same state.  Both are forward
    kinematics of the same chain in double precision, a few hundred roundings of values up to
    1 m (1e-13), so 1e-10 times the row's scale (|W_p| + |W_F| k for the force row), as in
    tests/test_task_frame.py."""
    pytest.importorskip("mujoco")
    from mac.harness.mujoco_plant import MujocoPlant
    s = _system(_with(_doc(name), **task))
    rng = np.random.default_rng(7)
    q, qd = UR5_DOWN + rng.uniform(-1e-3, 1e-3, 6), rng.uniform(-0.2, 0.2, 6)
    mj = MujocoPlant(s, 1e-3)
    mj.reset(q, qd)
    y_mj, yd_mj = mj.output()
    assert mj.stiffness[0] == K  # both plants take the file's table
    y, yd = make_plant(s).measure(q, qd)
    wp, wf = s.task.weight("z")
    scale = np.array([1.0, 1.0, abs(wp) + abs(wf) * K, 1.0, 1.0, 1.0])
    assert np.all(np.abs(_diff(y_mj, y)) < 1e-10 * scale), y_mj - y
    assert np.all(np.abs(yd_mj - yd) < 1e-10 * scale), yd_mj - yd


# ----------------------------------------------------------------------------- the law

def _compile(tmp_path_factory, task: dict, name: str):
    doc = _with(_doc(), **task)
    doc["controller"]["lq"] = None
    s = _system(doc, name)
    return s, mac.compile(s, tmp_path_factory.mktemp(name), log=lambda m: None)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return _compile(tmp_path_factory, {}, "ur5_tool_frame_nolq")


@pytest.fixture(scope="module")
def built_weighted(tmp_path_factory):
    return _compile(tmp_path_factory, {"frame": OFFSET, "weights": WEIGHTS}, "ur5_tool_weighted_nolq")


def _exact_run(s, ctrl, delta):
    """From the example's start (in contact), offsets delta on every output; returns the run,
    the RK4 writing of the designed response and y0."""
    plant = make_plant(s)
    y0 = plant.measure(UR5_DOWN, np.zeros(6))[0]
    yd = y0 + delta
    r = simulate(ctrl, s, QuinticMove(yd, yd, 0, 1), UR5_DOWN, duration=1.0, dt=1e-3, rate=None)
    rk4 = np.array([rk4_response(error_system(s), [-d, 0.0], 1e-3, r.t) for d in delta]).T
    return r, rk4, y0


@pytest.mark.exactness("hybrid")
def test_errors_along_the_tool_follow_the_designed_response(built):
    """Exact plant and stiffness, the controller at every RK4 stage, in contact from the start:
    x, y of tool0's origin, fz along the tool's axis (e_z(q) . n) k d, and the frame's three
    world angles follow e'' + k2 e' + k1 e = 0 from their offsets as RK4 at 1 ms integrates it
    (:func:`rk4_response`); what is left is round-off, at most one rounding per step of states
    up to pi over N = 1000 steps, N eps pi / |e0| for the pose and N eps k (1 m) / |e0| for the
    force row."""
    s, ctrl = built
    delta = np.array([0.01, -0.008, 3.0, 0.02, -0.015, 0.01])  # m, N, rad
    r, rk4, y0 = _exact_run(s, ctrl, delta)
    # the tool starts 0.5 mm into the table along its axis: fz = k d = 9.9 N, its roll about 0
    assert 9.0 < y0[2] < 10.5 and abs(y0[5]) < 0.01
    off = np.abs(r.e - rk4).max(axis=0) / np.abs(delta)
    bound = 1000 * EPS * np.where(np.arange(6) == 2, K, np.pi) / np.abs(delta)
    assert np.all(off < bound), (off, bound)
    assert set(r.status.tolist()) == {0}
    # the sensor's force (world axes) along the tool's axis at the end, from Pinocchio's
    # rotation in numpy, is the designed fz: the spring's k d plus the damper's b d', whose
    # share is below b |d'| <= 30 N s/m x 1e-6 m/s (the tip at rest to RK4's error)
    from mac.harness.reference import PinocchioArm
    T = PinocchioArm(s.arms[0], s.gravity).tip_pose(r.q[-1])
    e_end = expm(error_system(s) * r.t[-1]) @ np.array([1.0, 0.0])
    want = y0 + delta - delta * e_end[0]
    f_axis = r.wrench[-1, :3] @ (T[:3, :3] @ s.task.frame[:3, 2])
    assert abs(f_axis - want[2]) < 1e-3, (f_axis, want[2])
    assert np.abs(T[:2, 3] - want[:2]).max() < 1e-8  # RK4's 1e-10 of the 1 cm offsets, with room


@pytest.mark.exactness("hybrid")
def test_a_weighted_row_on_an_offset_tool_frame_follows_the_designed_response(built_weighted):
    """The same with the frame off the tip and turned (OFFSET) and the row z_F + 5e-4 fz (m, 000
    eq. 21 with W_p = 1, W_F = 5e-4 m/N): all six errors against the designed response to
    round-off, N eps s / |e0| with s = pi for the pose and |W_p| + |W_F| k (1 m) = 11 m for the
    mixed row."""
    s, ctrl = built_weighted
    delta = np.array([0.01, -0.008, 0.002, 0.02, -0.015, 0.01])  # m, m (z + 5e-4 fz), rad
    r, rk4, _ = _exact_run(s, ctrl, delta)
    off = np.abs(r.e - rk4).max(axis=0) / np.abs(delta)
    bound = 1000 * EPS * np.where(np.arange(6) == 2, 1.0 + 5e-4 * K, np.pi) / np.abs(delta)
    assert np.all(off < bound), (off, bound)
    assert set(r.status.tolist()) == {0}
    assert r.wrench[:, :3].dot(s.contact("arm").normal).min() > 1.0  # in contact all along


# ----------------------------------------------------------------------------- a face on the tool

FACE_TASK = {"frame": {"fixed_to": "tool", "rpy": [float(np.pi), 0, 0]}, "weights": {"mx": [1.0, 0.1]}}


def _numpy_face_output(s, arm, q: np.ndarray) -> np.ndarray:
    """y = [x, y, fz, yaw, my, mx] of examples/ur5_face.yaml with its frame on the tool and mx
    weighted, written out from Pinocchio's tip placement T: the world pose of T F, fz = (e_z .
    n) k d, and the face's moment of the Winkler bed (docs/laws/hybrid.md, "Face contact"),
    m = R m_t(u), u = -R' n, m_t = [-k_rx u_z u_y, k_ry u_z u_x, (k_rx - k_ry) u_x u_y] with
    k_rx = k b^2 / 12, k_ry = k a^2 / 12, along the tool's axes e_c = R R_F e_c; the mx row
    1.0 roll + 0.1 e_x . m (task.weights)."""
    T = arm.tip_pose(q)
    R, F = T[:3, :3], s.task.frame
    TF = T @ F
    y = np.concatenate([TF[:3, 3], Rotation.from_matrix(TF[:3, :3]).as_euler("ZYX")])
    ct = s.contact("arm")
    n, k = ct.normal, ct.stiffness
    (a, b) = ct.face
    krx, kry = k * b ** 2 / 12, k * a ** 2 / 12
    u = -(R.T @ n)
    m = R @ np.array([-krx * u[2] * u[1], kry * u[2] * u[0], (krx - kry) * u[0] * u[1]])
    e = (R @ F[:3, :3])
    y[2] = (e[:, 2] @ n) * k * (ct.point - T[:3, 3]) @ n
    y[4] = e[:, 1] @ m
    y[5] = 1.0 * y[5] + 0.1 * (e[:, 0] @ m)
    return y


def test_a_faces_moment_rows_on_the_tool_are_pinocchios():
    """The face example's frame carried by the tool, its mx row weighted: the law's output and
    Jacobian against :func:`_numpy_face_output` (tolerances as for the force rows above, the
    moment rows' scale |W_p| + |W_F| k_r pi, k_r = 4.17 N m/rad)."""
    from mac.harness.reference import PinocchioArm
    doc = _doc("ur5_face")
    q0 = np.array(yaml.safe_load((EXAMPLES / "ur5_face.yaml").read_text())["simulate"]["q0"])
    s = _system(_with(doc, **FACE_TASK), "face_tool")
    lin = control_law(s, mac.build_model(s)).linearization
    arm = PinocchioArm(s.arms[0], s.gravity)
    kr = K * 0.05 ** 2 / 12
    scale = np.array([1.0, 1.0, K, 1.0, kr * np.pi, 1.0 + 0.1 * kr * np.pi])
    rng = np.random.default_rng(5)
    for q in [q0] + [q0 + rng.uniform(-0.2, 0.2, 6) for _ in range(2)]:
        qd = rng.uniform(-0.5, 0.5, 6)
        x = np.concatenate([q, qd])
        y = lin("T", x).ravel()[0::2]
        y_np = _numpy_face_output(s, arm, q)
        assert np.all(np.abs(_diff(y, y_np)) < 1e-12 * scale), _diff(y, y_np)
        h = 1e-6
        J = np.column_stack([_diff(_numpy_face_output(s, arm, q + h * e), _numpy_face_output(s, arm, q - h * e))
                             / (2 * h) for e in np.eye(6)])
        assert np.all(np.abs(lin("A", x) - J) < 1e-8 * scale[:, None]), np.abs(lin("A", x) - J).max(axis=1)
        yp, _ = make_plant(s).measure(q, qd)
        assert np.all(np.abs(_diff(yp, y_np)) < 1e-12 * scale)


@pytest.mark.exactness("hybrid")
def test_a_faces_weighted_moment_on_the_tool_follows_the_designed_response(tmp_path):
    """The face example with its frame on the tool and mx weighted (1.0 roll + 0.1 mx): x, y,
    fz, yaw, my and the mixed row follow the designed response from their offsets to round-off,
    N eps s / |e0| (s = pi for the pose, k (1 m) for fz, pi k_r for my, 1 + 0.1 pi k_r for the
    mixed row), the controller at every RK4 stage on the contact plant's face."""
    doc = _with(_doc("ur5_face"), **FACE_TASK)
    doc["controller"]["lq"] = None
    s = _system(doc, "face_tool_nolq")
    ctrl = mac.compile(s, tmp_path, log=lambda m: None)
    q0 = np.array(yaml.safe_load((EXAMPLES / "ur5_face.yaml").read_text())["simulate"]["q0"])
    y0 = make_plant(s).measure(q0, np.zeros(6))[0]
    delta = np.array([0.01, -0.008, 3.0, 0.02, 0.05, -0.01])   # m, N, rad, N m, rad + 0.1 N m
    yd = y0 + delta
    r = simulate(ctrl, s, QuinticMove(yd, yd, 0, 1), q0, duration=1.0, dt=1e-3, rate=None)
    rk4 = np.array([rk4_response(error_system(s), [-d, 0.0], 1e-3, r.t) for d in delta]).T
    kr = K * 0.05 ** 2 / 12
    off = np.abs(r.e - rk4).max(axis=0) / np.abs(delta)
    bound = 1000 * EPS * np.array([np.pi, np.pi, K, np.pi, np.pi * kr, 1 + 0.1 * np.pi * kr]) / np.abs(delta)
    assert np.all(off < bound), (off, bound)
    assert set(r.status.tolist()) == {0}
