"""MJCF arms (issue 29): ``arms[].mjcf`` read like a URDF and proved like one.

References the code under test did not produce: MuJoCo's own inverse dynamics on the same
file (``mj_fullM``, ``qfrc_bias``, ``mj_inverse``: another parser and another algorithm),
Pinocchio's RNEA on its parse of the file, and, for the closed loop on MuJoCo's plant, the
same loop on mac's Pinocchio plant (the same ODE, the same RK4 and zero-order hold).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from mac.describe import load_system
from mac.model import build_model

from conftest import EXAMPLES
from test_hostile_input import cli, one_line

mujoco = pytest.importorskip("mujoco")

MJCF = EXAMPLES / "mjcf" / "ur5-style.xml"
SYSTEM = EXAMPLES / "ur5_mjcf.yaml"


def _states(n: int, nq: int, seed: int = 29):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi, nq), rng.uniform(-2, 2, nq), rng.uniform(-5, 5, nq)


def _variant(tmp_path: Path, edit, name: str = "arm.xml") -> Path:
    """The example's MJCF with `edit` applied to its text."""
    p = tmp_path / name
    p.write_text(edit(MJCF.read_text()))
    return p


def _no_keys(text: str) -> str:
    """The MJCF text without its keyframes (sized for the example's six joints)."""
    return re.sub(r"<keyframe>.*?</keyframe>", "", text, flags=re.S)


def _system_file(tmp_path: Path, arm: str) -> Path:
    p = tmp_path / "system.yaml"
    p.write_text(f"name: m\narms: [{arm}]\ntask: {{orientation: zyx}}\n")
    return p


def _compare_with_mujoco(system_file: Path, mjcf: Path) -> float:
    """Largest |mac - MuJoCo| / max(1, |MuJoCo|) of M, C qd + g and M qdd + C qd + g at 20
    random states (mac's model of `system_file`, MuJoCo's of `mjcf`, its joints in mac's
    order: the file's)."""
    model = build_model(load_system(system_file))
    m = mujoco.MjModel.from_xml_path(str(mjcf))
    d = mujoco.MjData(m)
    worst = 0.0
    for q, qd, qdd in _states(20, model.nq):
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_forward(m, d)  # (it sets qacc: the forward dynamics' at zero force)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        d.qacc[:] = qdd
        mujoco.mj_inverse(m, d)
        M_mac, h_mac = model.mass_matrix(q), model.bias(q, qd)
        for mac_v, mj_v in ((M_mac, M), (h_mac, d.qfrc_bias), (M_mac @ qdd + h_mac, d.qfrc_inverse)):
            worst = max(worst, float(np.abs(mac_v - mj_v).max() / max(1.0, np.abs(mj_v).max())))
    return worst


def test_the_model_equals_mujocos_inverse_dynamics_and_pinocchios_rnea():
    """The model stage's M and C qd + g of examples/ur5_mjcf.yaml against MuJoCo's on the same
    file and Pinocchio's RNEA on its parse, at 20 random states.  Both sides are double
    precision sums of a few hundred products of O(1..100) terms: they agree to ~1e-13
    relative (measured 5e-14 N m); the bound is mac verify's, 1e-9 relative."""
    import pinocchio as pin

    assert _compare_with_mujoco(SYSTEM, MJCF) < 1e-9
    model = build_model(load_system(SYSTEM))
    pm = pin.buildModelFromMJCF(str(MJCF))
    pd = pm.createData()
    for q, qd, qdd in _states(20, model.nq, seed=7):
        tau = pin.rnea(pm, pd, q, qd, qdd)
        mac_tau = model.mass_matrix(q) @ qdd + model.bias(q, qd)
        assert np.abs(mac_tau - tau).max() < 1e-9 * max(1.0, np.abs(tau).max())


def test_armature_and_a_joint_reference_angle_are_read_as_mujoco_reads_them(tmp_path):
    """MuJoCo's ``armature`` is in M and a chain joint's ``ref`` shifts the zero of its angle
    (the body's pose in the file is q = ref): mac's model of the edited file still equals
    MuJoCo's, q for q (MuJoCo's qpos), to the same bound."""
    def edit(t):
        t = t.replace('armature="0"', 'armature="0.05"')
        return t.replace('<joint name="elbow_joint" class="size3"', '<joint name="elbow_joint" class="size3" ref="0.4"')
    p = _variant(tmp_path, edit)
    f = _system_file(tmp_path, f"{{name: arm, mjcf: {p}, tip: tool0}}")
    s = load_system(f)
    assert [j.armature for j in s.arms[0].joints] == [0.05] * 6
    assert _compare_with_mujoco(f, p) < 1e-9


def test_verify_passes_on_the_example(capsys):
    """`mac verify` of the MJCF example: every quantity within 1e-9 relative of Pinocchio."""
    from mac.cli import main

    assert main(["verify", str(SYSTEM)]) == 0
    out = capsys.readouterr().out
    assert "tolerance 1e-09 relative: ok" in out, out


def test_the_arm_is_the_urdf_it_was_made_from():
    """The example's file was made from example-robot-data's UR5 URDF: the same joints (names,
    axes, limits, effort limits) and the same masses and inertias, to the URDF's own rounding
    of pi / 2 (1.57079632679, 5e-12 rad)."""
    mj, ur = load_system(SYSTEM).arms[0], load_system(EXAMPLES / "ur5.yaml").arms[0]
    assert mj.mjcf == MJCF.resolve() and mj.urdf is None and mj.source == "mjcf:mjcf/ur5-style.xml"
    for a, b in zip(mj.joints, ur.joints, strict=True):
        assert a.name == b.name and a.motor == b.motor and a.mass == b.mass
        assert np.allclose(a.qlim, b.qlim, atol=1e-10) and np.allclose(a.axis, b.axis, atol=1e-10)
        assert np.allclose(a.placement, b.placement, atol=1e-10) and np.allclose(a.inertia, b.inertia, atol=1e-10)
    assert np.allclose(mj.tip, ur.tip, atol=1e-10)


def test_the_closed_loop_on_mujoco_loading_the_file_is_the_pinocchio_loop(tmp_path, capsys):
    """`mac simulate --plant mujoco` on examples/ur5_mjcf.yaml: MuJoCo loads the user's file
    (its bodies, not the plant's own rebuild) and the exact law tracks it.  Reference: the same
    run on mac's Pinocchio plant.  Both integrate M(q) q'' + h = tau with RK4 at dt = 1 ms,
    the torque held over the 1 kHz tick, so they differ only by the dynamics' round-off
    (1e-13 relative, the test above) carried by a loop that decays errors at omega_n = 10
    rad/s: per step dq ~ dt^2 1e-13 |q''|, summed over 3000 steps and not grown by the
    stable loop, under 1e-15 rad (measured 9e-16 in q and qd); the bound allows 1e-10 for the
    two RK4s' different orders of sums.  The tracking error itself is the zero-order hold's at
    1 kHz, the same on both (7.3 um)."""
    from mac.cli import main
    from mac.harness.mujoco_plant import MujocoPlant, run_scenario_mujoco
    from mac.harness.simulate import run_scenario
    from mac.build import Controller

    out = tmp_path / "o"
    assert main(["simulate", str(SYSTEM), "--plant", "mujoco", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "status: 0 on all 3001 ticks" in text and "MuJoCo's plant" in text, text
    s = load_system(SYSTEM)
    plant = MujocoPlant(s)
    names = [mujoco.mj_id2name(plant.model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(plant.model.nbody)]
    assert "a0/wrist_3_link" in names and "a0sensor" in names  # the file's bodies, mac's sensor body
    assert plant.model.nu == 0 and plant.model.nkey == 0          # its actuators and keys left out
    ctrl = Controller(out)
    mj = run_scenario_mujoco(ctrl, s)
    pin_ = run_scenario(ctrl, s)
    assert set(mj.status.tolist()) == {0}
    gap = np.abs(mj.x - pin_.x).max()  # q and qd (rad, rad/s)
    print(f"MuJoCo - Pinocchio: state {gap:.3g}, torque {np.abs(mj.tau - pin_.tau).max():.3g} N m")
    assert gap < 1e-10
    assert np.abs(mj.e[:, :3]).max() < 1e-5  # the hold's error: 7.3 um measured, both plants


@pytest.mark.parametrize("case, key, words", [
    ("missing", "arms[0].mjcf", "expected an existing MJCF file"),
    ("both", "arms[0].mjcf", "expected one of 'dh', 'urdf' or 'mjcf'; the arm already has 'urdf'"),
    ("urdf_as_mjcf", "arms[0].mjcf", "could not"),
    ("yaml_as_mjcf", "arms[0].mjcf", "could not"),
    ("massless_body", "arms[0].mjcf", "MuJoCo could not compile arm.xml: Error: mass and inertia of moving bodies"),
    ("geom_inertia", "arms[0].mjcf", "has no <inertial>"),
    ("free_joint", "arms[0].mjcf", "is of type JointModelFreeFlyer; supported: hinge, slide"),
    ("ball_joint", "arms[0].mjcf", "is of type JointModelSpherical"),
    ("damping", "arms[0].mjcf<elbow_joint>", "has damping 0.5; expected 0"),
    ("frictionloss", "arms[0].mjcf<elbow_joint>", "has frictionloss 0.1; expected 0"),
    ("gravcomp", "arms[0].mjcf", "has gravcomp 1; expected 0"),
    ("coupled", "arms[0].mjcf", "couples joints"),
    ("no_tip", "arms[0].tip", "missing required key"),
    ("bad_tip", "arms[0].tip", "frame 'tool' is not in arm.xml (close: tool0"),
    ("armature_key", "arms[0].armature", "a MJCF arm takes its armature from the MJCF file"),
])
def test_bad_mjcf_arms_are_refused_in_one_line(tmp_path, capfd, case, key, words):
    """Each bad MJCF arm: exit 2 and one line naming the file, the key and what was expected,
    nothing written."""
    erd = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    edits = {
        "massless_body": lambda t: re.sub(r'<inertial pos="0 0 0" mass="0.1879"[^>]*/>', "", t),
        "geom_inertia": lambda t: re.sub(r'(<inertial pos="0 0 0" mass="0.1879"[^>]*/>)',
                                         '<geom type="sphere" size="0.04"/>', t),
        "free_joint": lambda t: _no_keys(t).replace('<body name="base_link" childclass="ur5">',
                                                    '<body name="base_link" childclass="ur5"><freejoint/>'),
        "ball_joint": lambda t: _no_keys(t).replace('<joint name="wrist_3_joint" class="size1"/>',
                                                    '<joint name="wrist_3_joint" type="ball"/>'),
        "damping": lambda t: t.replace('<joint name="elbow_joint" class="size3"', '<joint name="elbow_joint" class="size3" damping="0.5"'),
        "frictionloss": lambda t: t.replace('<joint name="elbow_joint" class="size3"', '<joint name="elbow_joint" class="size3" frictionloss="0.1"'),
        "gravcomp": lambda t: t.replace('<body name="forearm_link"', '<body name="forearm_link" gravcomp="1"'),
        "coupled": lambda t: t.replace("<keyframe>", '<equality><joint joint1="wrist_1_joint" joint2="wrist_2_joint"/></equality><keyframe>'),
    }
    arm = "{name: arm, mjcf: arm.xml, tip: tool0}"
    if case in edits:
        _variant(tmp_path, edits[case])
    elif case == "missing":
        arm = "{name: arm, mjcf: nowhere.xml, tip: tool0}"
    elif case == "both":
        _variant(tmp_path, lambda t: t)
        arm = f"{{name: arm, urdf: '{erd}', mjcf: arm.xml, tip: tool0}}"
    elif case == "urdf_as_mjcf":
        arm = f"{{name: arm, mjcf: '{erd}', tip: tool0}}"
    elif case == "yaml_as_mjcf":
        arm = f"{{name: arm, mjcf: {SYSTEM}, tip: tool0}}"
    else:
        _variant(tmp_path, lambda t: t)
        arm = {"no_tip": "{name: arm, mjcf: arm.xml}", "bad_tip": "{name: arm, mjcf: arm.xml, tip: tool}",
               "armature_key": "{name: arm, mjcf: arm.xml, tip: tool0, armature: true}"}[case]
    f = _system_file(tmp_path, arm)
    one_line(*cli(capfd, "compile", f, "-o", tmp_path / "out"), f, key, words)
    assert not (tmp_path / "out").exists()
