"""The symbolic model against Pinocchio, against textbook DH products and against seed 002."""
from __future__ import annotations

import numpy as np
import pytest

import mac
from mac.describe import Placement
from mac.harness import verify_model
from mac.harness.verify import random_states

from conftest import ERD, EXAMPLES


def _dh_std(theta, d, a, alpha):
    ct, st, ca_, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca_, st * sa, a * ct], [st, ct * ca_, -ct * sa, a * st],
                     [0, sa, ca_, d], [0, 0, 0, 1]])


def _dh_mod(theta, d, a, alpha):
    ct, st, ca_, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st, 0, a], [st * ca_, ct * ca_, -sa, -sa * d],
                     [st * sa, ct * sa, ca_, ca_ * d], [0, 0, 0, 1]])


PUMA_STD = [(0, 0, np.pi / 2), (0, 0.4318, 0), (0.15005, 0.0203, -np.pi / 2),
            (0.4318, 0, np.pi / 2), (0, 0, -np.pi / 2), (0, 0, 0)]          # (d, a, alpha)
PUMA_AKB = [(0, 0, 0), (0.2435, 0, -np.pi / 2), (-0.0934, 0.4318, 0),
            (0.4331, -0.0203, np.pi / 2), (0, 0, -np.pi / 2), (0, 0, np.pi / 2)]  # (d, a_{i-1}, alpha_{i-1})


def _system(system_file, arm: dict, orientation="zyx", gravity=(0, 0, -9.81)):
    return mac.load_system(system_file({"name": "s", "gravity": list(gravity), "arms": [arm],
                                        "task": {"orientation": orientation}}))


@pytest.mark.parametrize("table, rows, product", [("puma560", PUMA_STD, _dh_std),
                                                  ("puma560_akb", PUMA_AKB, _dh_mod)])
def test_dh_tables_match_textbook_products(system_file, table, rows, product):
    model = mac.build_model(_system(system_file, {"name": "a", "dh": table}))
    for q, _ in random_states(model.system, 20, seed=3):
        T = np.eye(4)
        for qi, (d, a, alpha) in zip(q, rows):
            T = T @ product(qi, d, a, alpha)
        np.testing.assert_allclose(model.tip_pose(q), T, atol=1e-14)


def test_puma560_pose_at_qz_matches_robotics_toolbox():
    # p560.fkine(qz) in the Robotics Toolbox: identity rotation, t = [0.4521, -0.15005, 0.4318]
    model = mac.build_model(mac.load_system(EXAMPLES / "puma560.yaml"))
    T = model.tip_pose(np.zeros(6))
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(T[:3, 3], [0.4521, -0.15005, 0.4318], atol=1e-15)


def _check_against_pinocchio(system, states=40):
    rep = verify_model(mac.build_model(system), n=states, seed=1)
    assert rep.ok, rep.table()
    # every quantity is compared, and at round-off, not merely under the 1e-9 gate
    assert set(rep.rel_err) == {"mass_matrix", "bias", "gravity", "output", "output_jacobian",
                                "output_drift", "tip_pose", "jacobian", "jacobian_drift"}
    assert max(rep.rel_err.values()) < 1e-11, rep.table()
    return rep


@pytest.mark.parametrize("table", ["puma560", "puma560_akb"])
@pytest.mark.parametrize("orientation", ["zyx", "none"])
def test_puma_against_pinocchio(system_file, table, orientation):
    arm = {"name": "a", "dh": table, "base": {"xyz": [0.1, -0.2, 0.7], "rpy": [0.1, 0.2, 0.3]},
           "tool": {"xyz": [0, 0, 0.1], "rpy": [0.3, 0, 0]}}
    _check_against_pinocchio(_system(system_file, arm, orientation))


def test_puma_with_armature_against_pinocchio(system_file):
    system = _system(system_file, {"name": "a", "dh": "puma560", "armature": True})
    # reflected rotor inertia G^2 Jm of Corke's table: 0.784, 2.325, 0.577, 0.191, 0.171, 0.194
    arm = [j.armature for j in system.arms[0].joints]
    np.testing.assert_allclose(arm, [62.6111 ** 2 * 200e-6, 107.815 ** 2 * 200e-6,
                                     53.7063 ** 2 * 200e-6, 76.0364 ** 2 * 33e-6,
                                     71.923 ** 2 * 33e-6, 76.686 ** 2 * 33e-6])
    _check_against_pinocchio(system, states=10)
    M0 = mac.build_model(_system(system_file, {"name": "a", "dh": "puma560"})).mass_matrix(np.zeros(6))
    M1 = mac.build_model(system).mass_matrix(np.zeros(6))
    np.testing.assert_allclose(np.diag(M1 - M0), arm, rtol=1e-14)


@pytest.mark.parametrize("urdf, tip", [
    ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    ("panda_description/urdf/panda.urdf", "panda_hand"),         # 7 DOF; fingers held at zero
    ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),  # continuous joints
    ("xarm_description/urdf/xarm7.urdf", "link_eef"),
    ("z1_description/urdf/z1.urdf", "link06"),
])
def test_urdf_arms_against_pinocchio(system_file, urdf, tip):
    arm = {"name": "a", "urdf": f"{ERD}/{urdf}", "tip": tip,
           "base": {"xyz": [0.3, 0.1, 0.2], "rpy": [0, 0.1, 1.0]}, "tool": {"xyz": [0, 0, 0.05]}}
    _check_against_pinocchio(_system(system_file, arm), states=15)


def test_urdf_root_frame(system_file):
    """With root: shoulder_link, the shoulder pan joint is held at zero and the chain's base
    is the shoulder link, placed at `base` in the world."""
    base = {"xyz": [1.0, 0, 0], "rpy": [0, 0, 0.5]}
    arm = {"name": "a", "urdf": f"{ERD}/ur_description/urdf/ur5_robot.urdf", "tip": "tool0",
           "root": "shoulder_link", "base": base}
    system = _system(system_file, arm)
    assert system.arms[0].nq == 5
    _check_against_pinocchio(system, states=10)
    full = mac.build_model(_system(system_file, {"name": "a", "tip": "tool0",
                                                 "urdf": f"{ERD}/ur_description/urdf/ur5_robot.urdf"}))
    q5 = np.array([0.3, -0.5, 0.7, 0.2, -0.4])
    T_full = full.tip_pose(np.r_[0.0, q5])
    T_sh = full.system.arms[0].joints[0].placement  # shoulder frame at pan angle 0
    expected = Placement(tuple(base["xyz"]), tuple(base["rpy"])).matrix @ np.linalg.inv(T_sh) @ T_full
    np.testing.assert_allclose(mac.build_model(system).tip_pose(q5), expected, atol=1e-14)


def test_prismatic_joints_inline_dh_against_pinocchio(system_file):
    """A cylindrical robot (revolute, prismatic, prismatic) in both DH conventions."""
    for conv in ("standard", "modified"):
        rows = [{"a": 0, "d": 0.3, "alpha": 0, "m": 5, "r": [0, 0, -0.1], "I": [0.1, 0.1, 0.05]},
                {"joint": "prismatic", "theta": "pi/2", "offset": 0.2, "a": 0, "alpha": "-pi/2",
                 "m": 3, "r": [0, 0, -0.2], "I": [0.05, 0.05, 0.01, 0.001, 0, 0]},
                {"joint": "prismatic", "theta": 0, "a": 0.1, "alpha": 0, "m": 1,
                 "r": [0, 0, 0.1], "I": [0.01, 0.01, 0.005]}]
        # the tool turn keeps the ZYX pitch off +-90 deg (the Euler rates are singular there)
        system = _system(system_file, {"name": "c", "dh": {"convention": conv, "links": rows},
                                       "tool": {"rpy": [0.4, 0.3, 0.2]}})
        assert [j.kind for j in system.arms[0].joints] == ["revolute", "prismatic", "prismatic"]
        _check_against_pinocchio(system, states=20)


def test_stacked_arms_are_block_diagonal(system_file):
    doc = {"name": "two", "arms": [
        {"name": "left", "dh": "puma560", "base": {"xyz": [0, 0.5, 0]}},
        {"name": "right", "urdf": f"{ERD}/ur_description/urdf/ur5_robot.urdf", "tip": "tool0",
         "base": {"xyz": [0, -0.5, 0], "rpy": [0, 0, 3.14159]}}]}
    system = mac.load_system(system_file(doc))
    model = mac.build_model(system)
    assert (model.nq, model.ny) == (12, 12)
    _check_against_pinocchio(system, states=10)
    q = np.linspace(-1, 1, 12)
    M = model.mass_matrix(q)
    assert np.all(M[:6, 6:] == 0) and np.all(M[6:, :6] == 0)


# --------------------------------------------------------------------- seed 002, section 4

M1, M2, M3, I1, I2, I3 = 10.0, 10.0, 5.0, 1.0, 1.0, 0.2
L1, L2, L3, l1, l2, l3 = 1.25, 1.25, 0.2, 0.65, 0.65, 0.1
G0 = 9.81


def _paper_planar(th, thd):
    """Eq. 38 of seed 002 in absolute link angles.  The OCR prints l (the centre-of-mass
    distance) where the link length L belongs and squares the gravity lever arms; this is the
    equation rebuilt from the Lagrangian of three links."""
    a = M2 * L1 * l2 + M3 * L1 * L2
    b, c = M3 * L1 * l3, M3 * L2 * l3
    c21, c31, c32 = np.cos(th[1] - th[0]), np.cos(th[2] - th[0]), np.cos(th[2] - th[1])
    s21, s31, s32 = np.sin(th[1] - th[0]), np.sin(th[2] - th[0]), np.sin(th[2] - th[1])
    M = np.array([[M1 * l1 ** 2 + (M2 + M3) * L1 ** 2 + I1, a * c21, b * c31],
                  [a * c21, M2 * l2 ** 2 + M3 * L2 ** 2 + I2, c * c32],
                  [b * c31, c * c32, M3 * l3 ** 2 + I3]])
    Cqd = np.array([-a * s21 * thd[1] ** 2 - b * s31 * thd[2] ** 2,
                    a * s21 * thd[0] ** 2 - c * s32 * thd[2] ** 2,
                    b * s31 * thd[0] ** 2 + c * s32 * thd[1] ** 2])
    G = G0 * np.array([(M1 * l1 + (M2 + M3) * L1) * np.cos(th[0]),
                       (M2 * l2 + M3 * L2) * np.cos(th[1]), M3 * l3 * np.cos(th[2])])
    J = np.array([[-L1 * np.sin(th[0]), -L2 * np.sin(th[1]), -L3 * np.sin(th[2])],
                  [L1 * np.cos(th[0]), L2 * np.cos(th[1]), L3 * np.cos(th[2])], [0, 0, 1]])
    return M, Cqd, G, J


def test_planar3_matches_seed_002_eq_38(system_file):
    system = _system(system_file, {"name": "p", "dh": "planar3"}, "planar", gravity=(0, -G0, 0))
    model = mac.build_model(system)
    S = np.tril(np.ones((3, 3)))  # absolute angles th = S q
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, qd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3)
        M, Cqd, G, J = _paper_planar(S @ q, S @ qd)
        np.testing.assert_allclose(model.mass_matrix(q), S.T @ M @ S, atol=1e-12)
        np.testing.assert_allclose(model.gravity(q), S.T @ G, atol=1e-11)
        np.testing.assert_allclose(model.bias(q, qd), S.T @ (Cqd + G), atol=1e-11)
        np.testing.assert_allclose(model.output_jacobian(q), J @ S, atol=1e-13)
        th = S @ q
        np.testing.assert_allclose(model.output(q)[:2], [L1 * np.cos(th[0]) + L2 * np.cos(th[1]) + L3 * np.cos(th[2]),
                                                         L1 * np.sin(th[0]) + L2 * np.sin(th[1]) + L3 * np.sin(th[2])], atol=1e-14)
    _check_against_pinocchio(system, states=20)


def test_graph_sizes_stay_small():
    """The recursions keep the CasADi graphs small: a regression guard at 1.5x the counts when
    they were written (M 399, bias 617, G 174); a Lagrangian derivation is orders larger."""
    counts = mac.build_model(mac.load_system(EXAMPLES / "puma560.yaml")).instruction_counts()
    assert counts["mass_matrix"] < 600 and counts["bias"] < 900 and counts["gravity"] < 300


def test_urdf_export_of_a_dh_arm_reproduces_its_dynamics(tmp_path):
    """mac bench hands DH arms to the Pinocchio reference as a URDF written from the chain."""
    import pinocchio as pin

    from mac.harness.bench import write_urdf

    system = mac.load_system(EXAMPLES / "puma560.yaml")
    model = mac.build_model(system)
    tip = write_urdf(system.arms[0], tmp_path / "puma.urdf")
    pm = pin.buildModelFromUrdf(str(tmp_path / "puma.urdf"))
    pm.gravity = pin.Motion(np.array([0, 0, -9.81]), np.zeros(3))
    pd = pm.createData()
    for q, qd in random_states(system, 5, seed=4):
        M = pin.crba(pm, pd, q)
        np.testing.assert_allclose(np.triu(M), np.triu(model.mass_matrix(q)), atol=1e-13)
        np.testing.assert_allclose(pin.rnea(pm, pd, q, qd, np.zeros(6)), model.bias(q, qd), atol=1e-12)
        pin.framesForwardKinematics(pm, pd, q)
        np.testing.assert_allclose(pd.oMf[pm.getFrameId(tip)].homogeneous, model.tip_pose(q), atol=1e-14)
