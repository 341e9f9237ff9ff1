"""describe: the system file, built-in tables, URDF lookup, and every kind of bad input."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mac
from mac.describe import DescribeError, builtin_tables, parse_expression, resolve_urdf

from conftest import ERD, EXAMPLES

UR5 = f"{ERD}/ur_description/urdf/ur5_robot.urdf"


def test_builtin_tables_and_their_numbers():
    assert {"puma560", "puma560_akb", "planar3"} <= set(builtin_tables())
    s = mac.load_system(EXAMPLES / "puma560.yaml")
    j = s.arms[0].joints
    assert [jt.mass for jt in j] == [0, 17.4, 4.8, 0.82, 0.34, 0.09]
    assert j[1].motor["G"] == 107.815 and j[3].motor["Tc"] == (11.2e-3, -16.9e-3)
    np.testing.assert_allclose(j[0].qlim, np.radians([-160, 160]))


def test_expressions_are_parsed_without_eval():
    assert float(parse_expression("-160*deg")) == pytest.approx(-160 * np.pi / 180)
    assert float(parse_expression("sqrt(2)/2 + atan2(1, 1)")) == pytest.approx(2 ** 0.5 / 2 + np.pi / 4)
    x = parse_expression("sqrt(x**2 + y**2) - 1", ["x", "y"])
    sym = {str(v): v for v in x.free_symbols}
    assert float(x.subs({sym["x"]: 3, sym["y"]: 4})) == 4
    for bad in ["__import__('os')", "x.real", "[1, 2]", "open('f')", "lambda: 1", "1 if 1 else 2"]:
        with pytest.raises(ValueError):
            parse_expression(bad)


def test_package_uri_from_example_robot_data_and_ros_package_path(tmp_path, monkeypatch):
    p = resolve_urdf(UR5, tmp_path)
    assert p.name == "ur5_robot.urdf" and p.is_file()
    pkg = tmp_path / "ws" / "src" / "my_robot"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "package.xml").write_text("<package><name>my_robot</name></package>")
    (pkg / "urdf" / "r.urdf").write_text(p.read_text())
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ws"))
    assert resolve_urdf("package://my_robot/urdf/r.urdf", tmp_path) == (pkg / "urdf" / "r.urdf").resolve()
    with pytest.raises(FileNotFoundError, match="ROS_PACKAGE_PATH"):
        resolve_urdf("package://nothing_here/r.urdf", tmp_path)


def test_relative_urdf_path(system_file, tmp_path):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "ur5.urdf").write_text(resolve_urdf(UR5, tmp_path).read_text())
    s = mac.load_system(system_file({"name": "r", "arms": [
        {"name": "a", "urdf": "robots/ur5.urdf", "tip": "tool0"}]}))
    assert s.arms[0].nq == 6 and s.arms[0].urdf == (tmp_path / "robots" / "ur5.urdf").resolve()


def test_digest_is_stable_and_sensitive(system_file):
    doc = {"name": "d", "arms": [{"name": "a", "dh": "puma560"}]}
    a = mac.load_system(system_file(doc, "a.yaml")).digest
    assert a == mac.load_system(system_file(doc, "b.yaml")).digest
    doc["gravity"] = [0, 0, -9.80]
    assert a != mac.load_system(system_file(doc, "c.yaml")).digest


# ----------------------------------------------------------------------------- bad input

ROW = {"a": 0.5, "alpha": 0, "m": 1.0, "r": [-0.25, 0, 0], "I": [0.01, 0.02, 0.02]}


def _arm(**kw):
    return {"name": "a", "dh": [dict(ROW), dict(ROW)], **kw}


def _urdf(tmp_path: Path, joint_type: str = "revolute", mass: float = 1.0) -> str:
    """A two-link URDF whose second joint has the given type and mass."""
    p = tmp_path / "two.urdf"
    link = lambda n, m: (f'<link name="{n}"><inertial><mass value="{m}"/><origin xyz="0 0 0.1"/>'
                         '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
                         '</inertial></link>')
    limit = '<limit lower="-1" upper="1" effort="10" velocity="1"/>'
    p.write_text(f'<robot name="two">{link("base", 1)}{link("l1", 1)}{link("l2", mass)}'
                 '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
                 f'<axis xyz="0 0 1"/>{limit}</joint>'
                 f'<joint name="j2" type="{joint_type}"><parent link="l1"/><child link="l2"/>'
                 f'<origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>{limit}</joint></robot>')
    return str(p)


BAD = [
    # (document patch, expected key path, words of the message)
    (lambda t: {"arms": [_arm()]}, "name", "missing required key"),
    (lambda t: {"name": "x", "arms": [_arm()], "gravty": [0, 0, -9.81]}, "gravty", "did you mean 'gravity'"),
    (lambda t: {"name": "x", "arms": [_arm(bse={"xyz": [0, 0, 0]})]}, "arms[0].bse", "did you mean 'base'"),
    (lambda t: {"name": "x", "arms": [{"name": "a", "dh": "puma650"}]}, "arms[0].dh", "unknown DH table 'puma650' (did you mean 'puma560'?)"),
    (lambda t: {"name": "x", "arms": [{"name": "a", "urdf": UR5, "tip": "tool1"}]}, "arms[0].tip", "frame 'tool1' is not in ur5_robot.urdf"),
    (lambda t: {"name": "x", "arms": [{"name": "a", "urdf": UR5}]}, "arms[0].tip", "missing required key"),
    (lambda t: {"name": "x", "arms": [{"name": "a", "urdf": _urdf(t, "planar"), "tip": "l2"}]}, "arms[0].urdf", "is of type JointModelPlanar"),
    (lambda t: {"name": "x", "arms": [{"name": "a", "urdf": _urdf(t, "floating"), "tip": "l2"}]}, "arms[0].urdf", "supported: revolute, continuous, prismatic"),
    (lambda t: {"name": "x", "arms": [{"name": "a", "urdf": _urdf(t, mass=0.0), "tip": "l2"}]}, "arms[0].urdf<j2>", "expected a mass in (0, 1e6] kg"),
    (lambda t: {"name": "x", "arms": [{"name": "a", "urdf": "missing.urdf", "tip": "l2"}]}, "arms[0].urdf", "expected an existing URDF file"),
    (lambda t: {"name": "x", "arms": [_arm(dh=[dict(ROW, m=0)])]}, "arms[0].dh[0].m", "expected a number in (0, 1e6] kg; got 0"),
    (lambda t: {"name": "x", "arms": [_arm(dh=[dict(ROW, m=-2)])]}, "arms[0].dh[0].m", "expected a number in (0, 1e6] kg; got -2"),
    (lambda t: {"name": "x", "arms": [_arm(dh=[dict(ROW, I=[0.01, -0.02, 0.02])])]}, "arms[0].dh[0].I", "positive definite"),
    (lambda t: {"name": "x", "arms": [_arm(dh=[dict(ROW, I=[1, 1, 1, 2, 0, 0])])]}, "arms[0].dh[0].I", "positive definite"),
    (lambda t: {"name": "x", "arms": [_arm(dh={"convention": "craig", "links": [ROW]})]}, "arms[0].dh.convention", "expected one of standard, modified"),
    (lambda t: {"name": "x", "arms": [_arm(dh={"links": [dict(ROW, alpha="pi/")]})]}, "arms[0].dh.links[0].alpha", "constant expression"),
    (lambda t: {"name": "x", "arms": [_arm(dh=[{"a": 1}])]}, "arms[0].dh[0].alpha", "missing required key"),
    (lambda t: {"name": "2arms", "arms": [_arm()]}, "name", "expected a C identifier"),
    (lambda t: {"name": "int", "arms": [_arm()]}, "name", "expected a C identifier"),
    (lambda t: {"name": "x", "arms": [_arm(name="left-arm")]}, "arms[0].name", "expected a C identifier"),
    (lambda t: {"name": "x", "arms": [_arm(), _arm()]}, "arms[1].name", "unique arm name"),
    (lambda t: {"name": "x", "arms": []}, "arms", "non-empty list"),
    (lambda t: {"name": "x", "arms": [{"name": "a", "dh": "puma560", "urdf": UR5}]}, "arms[0].urdf", "expected one of 'dh', 'urdf' or 'mjcf'; the arm already has 'dh'"),
    (lambda t: {"name": "x", "arms": [_arm(base={"xyz": [0, 0]})]}, "arms[0].base.xyz", "list of 3 numbers"),
    (lambda t: {"name": "x", "gravity": [0, 0, "down"], "arms": [_arm()]}, "gravity[2]", "unknown name 'down'"),
    (lambda t: {"name": "x", "arms": [_arm()], "task": {"orientation": "xyz"}}, "task.orientation", "expected one of zyx, none, planar"),
    (lambda t: {"name": "x", "arms": [_arm()], "codegen": {"real": "half"}}, "codegen.real", "expected one of double, float"),
    (lambda t: {"name": "x", "arms": [_arm()], "codegen": {"optimize": "tiny"}}, "codegen.optimize", "expected one of speed, size; got 'tiny'"),
    (lambda t: {"name": "x", "arms": [_arm()], "controller": {"poles": {"zeta": 1, "omega": 5}}}, "controller.poles.omega", "did you mean 'omega_n'"),
    (lambda t: {"name": "x", "arms": [_arm()], "controller": {"poles": {"omega_n": -5}}}, "controller.poles.omega_n", "expected a number in [0.001, 1000] rad/s; got -5"),
    (lambda t: {"name": "x", "arms": [_arm()], "controller": {"formulation": "closed_chain"}}, "object", "needs an 'object' block"),
    (lambda t: {"name": "x", "arms": [_arm()], "object": {"mass": 1, "inertia": [1, 1, 1], "grasps": {"b": {}}}}, "object.grasps.b", "expected the name of an arm"),
    (lambda t: {"name": "x", "arms": [_arm(), _arm(name="b")], "object": {"mass": 1, "inertia": [1, 1, 1], "grasps": {"b": {}}}}, "object.grasps.a", "every arm needs a grasp"),
    (lambda t: {"name": "x", "arms": [_arm()], "object": {"mass": 1, "inertia": [1, 1, 0], "grasps": {"a": {}}}}, "object.inertia", "positive definite"),
    (lambda t: {"name": "x", "arms": [_arm(dh=[])]}, "arms[0].dh", "non-empty list of at most 64 DH rows"),
    (lambda t: {"name": "x", "gravity": [0, 0, 10 ** 400], "arms": [_arm()]}, "gravity[2]", "finite number"),
    (lambda t: {"name": "x", "gravity": [0, 0, "+".join(["1"] * 3000)], "arms": [_arm()]}, "gravity[2]", "too long"),
    (lambda t: {"name": "x", "gravity": [0, 0, "9**9**9"], "arms": [_arm()]}, "gravity[2]", "too large"),
    (lambda t: {"name": "x", "arms": [{"name": "a", "urdf": "a\0b", "tip": "t"}]}, "arms[0].urdf", "expected an existing URDF"),
    (lambda t: {"name": "x", "arms": [_arm()], "controller": {"lq": False}}, "controller.lq", "lq: null"),
    (lambda t: {"name": "x", "arms": [_arm()], "controller": {"poles": 0}}, "controller.poles", "expected a mapping"),
    (lambda t: {"name": "x", "arms": [_arm()], "task": []}, "task", "expected a mapping"),
    (lambda t: {"name": "x", "arms": [_arm()], "simulate": {"rate": 300}}, "simulate.rate", "whole number k >= 1 of integration steps"),
    (lambda t: {"name": "x", "arms": [_arm()], "simulate": {"perturbation": -1.5}}, "simulate.perturbation", "in (-1, 10]"),
    (lambda t: {"name": "x", "arms": [_arm(dh=[dict(ROW)] * 5), _arm(name="b", dh=[dict(ROW)] * 7)],
                "object": {"mass": 1, "inertia": [1, 1, 1], "grasps": {"a": {}, "b": {}}},
                "controller": {"formulation": "closed_chain"}}, "arms[0]", "needs at least 6"),
]


@pytest.mark.parametrize("make, key, words", BAD, ids=[b[1] + ":" + b[2][:24] for b in BAD])
def test_bad_input_names_file_key_and_expectation(system_file, tmp_path, make, key, words):
    path = system_file(make(tmp_path))
    with pytest.raises(DescribeError) as info:
        mac.load_system(path)
    err = info.value
    assert err.file == str(path) and err.key == key, str(err)
    assert words in err.expected, str(err)
    assert str(err).startswith(f"{path}: {key}: ")


def test_bad_yaml_and_missing_file(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("name: x\narms: [\n")
    with pytest.raises(DescribeError, match=r"broken.yaml: <top level>: expected valid YAML at line"):
        mac.load_system(p)
    with pytest.raises(DescribeError, match="expected a readable system file"):
        mac.load_system(tmp_path / "nope.yaml")


def test_cli_exit_codes(system_file):
    bad = system_file({"name": "x", "arms": [{"name": "a", "dh": "puma650"}]})
    r = subprocess.run([sys.executable, "-m", "mac", "verify", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip() == f"mac: error: {bad}: arms[0].dh: unknown DH table 'puma650' " \
                               "(did you mean 'puma560'?); built-in tables: planar3, puma560, puma560_3dof, puma560_akb"
    r = subprocess.run([sys.executable, "-m", "mac", "verify", str(EXAMPLES / "puma560.yaml"),
                        "--states", "20"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "mass_matrix" in r.stdout and "tolerance 1e-09 relative: ok" in r.stdout


# ----------------------------------------------------------------------------- motors, flexible joints, voltage, poles (issue 11)

MOTOR = {"gear": 50, "rotor_inertia": 1e-4, "viscous": 2e-3, "torque_constant": 0.1,
         "back_emf": 0.11, "resistance": 1.5, "inductance": 1e-3}


def _planar(**arm):
    """One planar3 arm (3 joints) with the given extra arm keys, planar task."""
    return {"name": "x", "arms": [{"name": "a", "dh": "planar3", **arm}], "task": {"orientation": "planar"}}


def test_motors_per_joint_are_read_in_order(system_file):
    m = [dict(MOTOR, gear=g, resistance=r) for g, r in ((50, 1.0), (-80, 2.0), (120, 3.5))]
    s = mac.load_system(system_file({**_planar(motors=m), "controller": {"input": "voltage"}}))
    mo = s.arms[0].motors
    assert mo.gear.tolist() == [50, -80, 120] and mo.resistance.tolist() == [1.0, 2.0, 3.5]
    assert mo.rotor_inertia.tolist() == [1e-4] * 3 and mo.back_emf.tolist() == [0.11] * 3
    assert mo.source == "inline" and s.controller.input == "voltage"


def test_one_motor_mapping_is_every_joints_and_viscous_defaults_to_zero(system_file):
    s = mac.load_system(system_file(_planar(motors={"gear": 100, "rotor_inertia": 2e-4},
                                            joint_stiffness=5000)))
    mo, arm = s.arms[0].motors, s.arms[0]
    assert mo.gear.tolist() == [100] * 3 and mo.rotor_inertia.tolist() == [2e-4] * 3
    assert mo.viscous.tolist() == [0.0] * 3
    assert mo.torque_constant is None and mo.resistance is None and mo.inductance is None
    assert arm.joint_stiffness.tolist() == [5000.0] * 3
    assert s.controller.input == "torque"  # flexible joints are torque-driven (the default)
    s = mac.load_system(system_file(_planar(motors={"gear": 100, "rotor_inertia": 2e-4},
                                            joint_stiffness=[1e4, "2e4", "3*1e4"])))
    assert s.arms[0].joint_stiffness.tolist() == [1e4, 2e4, 3e4]


def test_inductance_zero_is_allowed(system_file):
    s = mac.load_system(system_file({**_planar(motors=dict(MOTOR, inductance=0)),
                                     "controller": {"input": "voltage"}}))
    assert s.arms[0].motors.inductance.tolist() == [0.0] * 3


def test_the_builtin_puma560_motor_table(system_file):
    s = mac.load_system(EXAMPLES / "puma560_voltage.yaml")
    mo = s.arms[0].motors
    assert mo.source == "builtin:puma560" and s.controller.input == "voltage"
    # gear, rotor inertia and viscous friction are the DH table's (Corke & Armstrong-Helouvry 1994)
    j = s.arms[0].joints
    assert mo.gear.tolist() == [jt.motor["G"] for jt in j] == [-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686]
    assert mo.rotor_inertia.tolist() == [jt.motor["Jm"] for jt in j]
    assert mo.viscous.tolist() == [jt.motor["B"] for jt in j]
    assert mo.torque_constant.tolist() == [0.228] * 3 + [0.07] * 3
    np.testing.assert_array_equal(mo.back_emf, mo.torque_constant)
    assert mo.resistance.tolist() == [2.0] * 3 + [5.0] * 3 and mo.inductance.tolist() == [2.5e-3] * 6
    assert all(jt.armature == 0 for jt in j)  # the motors bring G^2 Jm; armature stays off
    assert "puma560" not in [t for t in builtin_tables() if t.endswith("_motors")]
    assert "puma560_motors" not in builtin_tables()  # a motor table is not a DH table


@pytest.mark.parametrize("example, actuation", [
    ("puma560_voltage", "voltage"), ("ur5_voltage", "voltage"), ("puma560_flexible", "flexible"),
    ("ur5_flexible", "flexible"), ("two_planar3_flexible", "flexible")])
def test_issue_11_examples_load(example, actuation):
    from mac.laws import actuation as act, actuations_of
    s = mac.load_system(EXAMPLES / f"{example}.yaml")
    assert act(s) == actuation and actuation in actuations_of(s.controller.formulation)
    assert all(a.motors is not None and a.motors.gear.shape == (a.nq,) for a in s.arms)
    if actuation == "flexible":
        for a in s.arms:  # the lowest elastic frequency stays well above omega_n
            wmin = np.sqrt(a.joint_stiffness / (a.motors.gear ** 2 * a.motors.rotor_inertia)).min()
            assert wmin > 10 * s.controller.omega_n


def test_explicit_poles(system_file):
    s = mac.load_system(system_file({**_planar(), "controller": {"poles": [-8, "-10", [-4, 3], [-4, -3]]}}))
    c = s.controller
    assert c.poles == (-8.0, -10.0, (-4.0, 3.0), (-4.0, -3.0))
    assert (c.zeta, c.omega_n) == (1.0, 10.0)  # the defaults, unused
    assert s.channel_poles(4) == [-8.0, -10.0, (-4.0, 3.0), (-4.0, -3.0)]
    with pytest.raises(DescribeError) as info:
        s.channel_poles(2)
    assert info.value.key == "controller.poles"
    assert "expected 2 poles for relative degree 2" in info.value.expected and "got 4" in info.value.expected
    from mac.design import design_channel
    d = design_channel(2, lq=None, poles=mac.load_system(system_file(
        {**_planar(), "controller": {"poles": [-8, -10]}}, "p2.yaml")).channel_poles(2))
    np.testing.assert_allclose(d.k, [80.0, 18.0])  # (s + 8)(s + 10) = s^2 + 18 s + 80
    assert mac.load_system(system_file({**_planar(), "controller": {"poles": {"zeta": 0.7}}},
                                       "p3.yaml")).controller.poles is None


def test_digest_sees_every_new_number(system_file):
    base = {**_planar(motors=[dict(MOTOR) for _ in range(3)]), "controller": {"input": "voltage"}}
    ref = mac.load_system(system_file(base, "a.yaml")).digest
    assert ref == mac.load_system(system_file(base, "b.yaml")).digest

    def changed(edit):
        import copy
        doc = copy.deepcopy(base)
        edit(doc)
        return mac.load_system(system_file(doc, "c.yaml")).digest != ref
    assert changed(lambda d: d["arms"][0]["motors"][2].update(resistance=1.6))
    assert changed(lambda d: d["arms"][0]["motors"][0].update(inductance=2e-3))
    assert changed(lambda d: d["arms"][0]["motors"][1].update(viscous=0))
    assert changed(lambda d: d["controller"].update(input="torque"))
    assert changed(lambda d: d["controller"].update(poles=[-5, -6, -7]))
    assert changed(lambda d: (d["controller"].update(input="torque"),
                              d["arms"][0].update(joint_stiffness=1e4)))
    # a file without the new keys keeps its digest; writing their defaults changes nothing
    plain = _planar()
    a = mac.load_system(system_file(plain, "d.yaml")).digest
    assert a == mac.load_system(system_file({**plain, "controller": {"input": "torque"}}, "e.yaml")).digest


def _motors_of(n, **change):
    return [dict(MOTOR, **(change if i == n else {})) for i in range(3)]


MOTOR_BAD = [
    # (document, expected key path, words of the message)
    (_planar(motors=_motors_of(2, resistance=0)), "arms[0].motors[2].resistance", "expected a number in (0, 1e6] ohm; got 0"),
    (_planar(motors=_motors_of(1, torque_constant=-0.1)), "arms[0].motors[1].torque_constant", "(0, 1e6] N m/A"),
    (_planar(motors=_motors_of(0, back_emf=0)), "arms[0].motors[0].back_emf", "(0, 1e6] V s/rad"),
    (_planar(motors=_motors_of(0, rotor_inertia=0)), "arms[0].motors[0].rotor_inertia", "(0, 1e6] kg m^2"),
    (_planar(motors=_motors_of(1, inductance=-1e-3)), "arms[0].motors[1].inductance", "[0, 1e6] H; got -0.001"),
    (_planar(motors=_motors_of(2, viscous=-1)), "arms[0].motors[2].viscous", "[0, 1e6] N m s/rad"),
    (_planar(motors=_motors_of(2, gear=0)), "arms[0].motors[2].gear", "non-zero gear ratio"),
    (_planar(motors=_motors_of(2, gear="1/0")), "arms[0].motors[2].gear", "expected a number"),
    (_planar(motors=_motors_of(0, gear=".inf")), "arms[0].motors[0].gear", "constant expression"),
    (_planar(motors=_motors_of(1, resistnce=2)), "arms[0].motors[1].resistnce", "did you mean 'resistance'"),
    (_planar(motors={"rotor_inertia": 1e-4}), "arms[0].motors.gear", "missing required key"),
    (_planar(motors=[MOTOR, MOTOR]), "arms[0].motors", "expected 3 motor mappings (one per joint)"),
    (_planar(motors=5), "arms[0].motors", "a motor table's name, a list of mappings"),
    (_planar(motors="puma650"), "arms[0].motors", "unknown motor table 'puma650' (did you mean 'puma560'?)"),
    (_planar(motors="puma560"), "arms[0].motors", "the motor table 'puma560' has 6 motors"),
    (_planar(motors=[MOTOR, MOTOR, {"gear": 3}]), "arms[0].motors[2].rotor_inertia", "expected it for every joint or for none"),
    (_planar(joint_stiffness=1e4), "arms[0].motors", "flexible joints (joint_stiffness) need every arm's motors"),
    (_planar(motors={"gear": 100}, joint_stiffness=1e4), "arms[0].motors.rotor_inertia", "need the motors' rotor_inertia"),
    (_planar(motors={"gear": 100, "rotor_inertia": 1e-4}, joint_stiffness=0), "arms[0].joint_stiffness", "(0, 1e9] N m/rad; got 0"),
    (_planar(motors={"gear": 100, "rotor_inertia": 1e-4}, joint_stiffness=[1e4, -1, 1e4]), "arms[0].joint_stiffness[1]", "(0, 1e9] N m/rad"),
    (_planar(motors={"gear": 100, "rotor_inertia": 1e-4}, joint_stiffness=[1e4, 1e4]), "arms[0].joint_stiffness", "expected a list of 3 numbers"),
    (_planar(motors={"gear": 100, "rotor_inertia": 1e-4}, joint_stiffness=".nan"), "arms[0].joint_stiffness", "expected a number"),
    ({"name": "x", "arms": [{"name": "a", "dh": "puma560", "armature": True, "motors": "puma560"}]},
     "arms[0].armature", "counted twice"),
    ({"name": "x", "arms": [{"name": "a", "dh": "puma560", "motors": "puma560"},
                            {"name": "b", "dh": "puma560", "motors": "puma560", "joint_stiffness": 1e4}]},
     "arms[0].joint_stiffness", "arm 'b' has flexible joints (joint_stiffness); expected every arm flexible or none"),
    ({**_planar(motors=MOTOR, joint_stiffness=1e4), "controller": {"input": "voltage"}},
     "controller.input", "expected torque with flexible joints"),
    ({**_planar(), "controller": {"input": "voltage"}}, "arms[0].motors", "controller.input voltage needs every arm's motors"),
    ({**_planar(motors={"gear": 10, "rotor_inertia": 1e-4}), "controller": {"input": "voltage"}},
     "arms[0].motors.torque_constant", "controller.input voltage needs the motors' torque_constant"),
    ({**_planar(motors=[{k: v for k, v in MOTOR.items() if k != "inductance"}] * 3), "controller": {"input": "voltage"}},
     "arms[0].motors[0].inductance", "needs the motors' inductance"),
    ({**_planar(), "controller": {"input": "current"}}, "controller.input", "expected one of torque, voltage"),
    ({**_planar(), "controller": {"poles": [-8, 0]}}, "controller.poles[1]", "open left half-plane (real part < 0"),
    ({**_planar(), "controller": {"poles": [-8, [1, 2], [1, -2]]}}, "controller.poles[1]", "got 1 + 2j"),
    ({**_planar(), "controller": {"poles": [[-4, 3], -8]}}, "controller.poles", "conjugate"),
    ({**_planar(), "controller": {"poles": [-8, "inf"]}}, "controller.poles[1]", "unknown name 'inf'"),
    ({**_planar(), "controller": {"poles": [-8, 2e3]}}, "controller.poles[1]", "[-1000, 1000] rad/s"),
    ({**_planar(), "controller": {"poles": [-8, [-1, 2, 3]]}}, "controller.poles[1]", "list of 2 numbers"),
    ({**_planar(), "controller": {"poles": []}}, "controller.poles", "expected a list of 1 to 16 poles"),
    ({**_planar(), "controller": {"poles": [-1] * 17}}, "controller.poles", "got 17"),
    ({**_planar(), "controller": {"poles": [-8, True]}}, "controller.poles[1]", "expected a number"),
]


@pytest.mark.parametrize("doc, key, words", MOTOR_BAD, ids=[f"{b[1]}:{b[2][:24]}" for b in MOTOR_BAD])
def test_bad_motor_stiffness_input_and_poles(system_file, doc, key, words):
    path = system_file(doc)
    with pytest.raises(DescribeError) as info:
        mac.load_system(path)
    err = info.value
    assert err.file == str(path) and err.key == key, str(err)
    assert words in err.expected, str(err)
    assert "\n" not in str(err)


def test_voltage_and_flexible_support_come_from_the_law_registry(system_file, monkeypatch):
    """closed_chain has no voltage law: the message says which formulations have it, as the
    registry lists them (a new entry there lifts the refusal without touching describe)."""
    import yaml
    from mac import laws
    doc = yaml.safe_load((EXAMPLES / "two_planar3.yaml").read_text())
    for a in doc["arms"]:
        a["motors"] = dict(MOTOR)
    doc["controller"]["input"] = "voltage"
    with pytest.raises(DescribeError) as info:
        mac.load_system(system_file(doc))
    assert info.value.key == "controller.input"
    assert "the voltage law exists for controller.formulation task_space only; this file uses " \
           "closed_chain" in info.value.expected
    # a registered closed-chain voltage law is taken; without task_space's flexible law, refused
    voltage_chain = type("VoltageChain", (type(laws.closed_chain.LAW),), {"actuation": "voltage"})()
    monkeypatch.setattr(laws, "REGISTRY", laws.REGISTRY + (voltage_chain,))
    assert mac.load_system(system_file(doc, "b.yaml")).controller.input == "voltage"
    monkeypatch.setattr(laws, "REGISTRY", tuple(law for law in laws.REGISTRY if law is not laws.flexible_joint.LAW))
    with pytest.raises(DescribeError) as info:
        mac.load_system(EXAMPLES / "ur5_flexible.yaml")
    assert info.value.key == "arms[0].joint_stiffness" and "the flexible law exists for" in info.value.expected


def test_mac_explain_the_new_keys():
    for key, words in (("arms[0].motors", "table name | list of mappings"),
                       ("arms[1].motors[2].resistance", "ohm"),
                       ("arms[].motors.inductance", "0: the current follows"),
                       ("arms[].joint_stiffness", "N m/rad"),
                       ("controller.input", "torque | voltage"),
                       ("controller.poles[]", "conjugate")):
        r = subprocess.run([sys.executable, "-m", "mac", "explain", key], capture_output=True, text=True)
        assert r.returncode == 0 and words in r.stdout, (key, r.stdout, r.stderr)


# ----------------------------------------------------------------------------- describe and the laws

def test_describe_does_not_know_laws():
    """issue 25: describe reads, a law reads its own keys (mac/laws/<law>/keys.py through
    Law.read_options and check_contact); describe asks the laws' attributes (holds_object,
    on_surface, pairs, contact), so no module of mac/describe/ names a formulation or the
    schema's lists of them."""
    from mac import laws
    for path in sorted((Path(mac.__file__).parent / "describe").glob("*.py")):
        text = path.read_text()
        for word in (*laws.formulations(), "HOLDING", "CONSTRAINED"):
            assert word not in text, f"mac/describe/{path.name} names {word}"


def test_a_law_reads_its_own_keys(monkeypatch):
    """describe hands the formulation's law the controller keys left to it and what it has read
    (mac.describe.OptionsContext); what the law returns is the system's typed options."""
    from mac import laws
    from mac.describe import OptionsContext
    law = laws.formulation("leader_follower")
    original, seen = type(law).read_options, {}

    def spy(self, rd, extra, context):
        seen.update(keys=set(extra), context=context)
        return original(self, rd, extra, context)

    monkeypatch.setattr(type(law), "read_options", spy)
    s = mac.load_system(EXAMPLES / "two_ur5_leader_follower.yaml")
    assert isinstance(seen["context"], OptionsContext) and "leader" in seen["keys"]
    assert [a.name for a in seen["context"].arms] == [a.name for a in s.arms]
    assert s.controller.options.leader == seen["context"].node["leader"]


def test_the_sliding_gains_default_to_the_schemas(tmp_path):
    """controller.sliding's defaults are the schema keys' (002 sec. 4: lambda 20 per motion
    coordinate and 0.01 for f_n, R 1000 and 3000), spread over the outputs by the law's reader."""
    import yaml
    from mac import schema
    doc = yaml.safe_load((EXAMPLES / "two_planar3_circle.yaml").read_text())
    del doc["controller"]["sliding"]
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(doc))
    sliding = mac.load_system(p).controller.options.sliding
    for key in ("lambda", "R"):
        motion, force = schema.key(f"controller.sliding.{key}").default
        assert sliding[key].tolist() == [motion, motion, force]
    assert sliding["lambda"].tolist() == [20, 20, 0.01] and sliding["R"].tolist() == [1000, 1000, 3000]
    assert sliding["epsilon"].tolist() == [schema.key("controller.sliding.epsilon").default] * 3


def test_a_surface_laws_gains_are_read_with_its_surface(tmp_path):
    """Law.read_surface runs where the sliding gains were always read, as soon as
    object.constraint is: before controller.torque_limits, so a file wrong in both still names
    the gains (the order of describe's messages is unchanged by the laws reading their keys)."""
    import yaml
    doc = yaml.safe_load((EXAMPLES / "two_planar3_circle.yaml").read_text())
    doc["controller"].update(sliding={"lambda": -1}, torque_limits=[-1] * 6)
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key == "controller.sliding.lambda[0]"
    doc["controller"].update(sliding=None, lq={"q": 1})
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key == "controller.lq" and "not used by controller.formulation variable_structure" in info.value.expected


def test_a_formulation_can_have_laws_with_and_without_an_object(tmp_path):
    """A law is chosen by its formulation, actuation, contact and whether the arms hold an
    object (mac.laws.law_of): a formulation may have a free-arm law and a held-object law
    (004's passivity law for free arms and for a chain: mac.laws.flexible_passivity's LAWS).
    The system's law is the variant that matches its object; what the held-object variant
    cannot do (one flexible UR5 holding an object in 3-D) it refuses, naming the key."""
    import yaml
    from mac import laws

    assert laws.formulations(holds_object=True)[-1] == "flexible_passivity"
    held = mac.load_system(EXAMPLES / "two_planar3_flexible_passivity.yaml")
    assert held.object is not None and laws.law_of(held).holds_object
    assert laws.law_of(held) is laws.formulation("flexible_passivity", holds_object=True)
    doc = yaml.safe_load((EXAMPLES / "two_planar3_flexible_passivity.yaml").read_text())
    for k in ("object", "simulate"):
        doc.pop(k)
    doc["controller"].pop("internal_wrench")
    p = tmp_path / "free.yaml"
    p.write_text(yaml.safe_dump(doc))
    assert laws.law_of(mac.load_system(p)) is laws.formulation("flexible_passivity", holds_object=False)
    doc = yaml.safe_load((EXAMPLES / "ur5_flexible_passivity.yaml").read_text())
    doc["object"] = {"mass": 1.0, "com": [0, 0, 0], "inertia": [0.01, 0.01, 0.01, 0, 0, 0],
                     "grasps": {doc["arms"][0]["name"]: {"xyz": [0, 0, 0.05]}}}
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key == "task.orientation" and "expected planar" in info.value.expected


def test_the_passivity_law_takes_the_period_with_a_held_object_only(tmp_path):
    """controller.period is the tick of the held-object variant's internal force integral (004
    eq. 44); the free-arm law integrates nothing and refuses it with its reason."""
    import yaml
    doc = yaml.safe_load((EXAMPLES / "ur5_flexible_passivity.yaml").read_text())
    doc["controller"]["period"] = 0.002
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key == "controller.period" and "integrates nothing" in info.value.expected
    assert "not used by controller.formulation flexible_passivity" in info.value.expected
    doc = yaml.safe_load((EXAMPLES / "two_planar3_flexible_passivity.yaml").read_text())
    doc["controller"]["period"] = 0.002
    p.write_text(yaml.safe_dump(doc))
    assert mac.load_system(p).controller.options.period == 0.002
    assert mac.load_system(EXAMPLES / "two_planar3_flexible_passivity.yaml").controller.options.period == 0.001


@pytest.mark.parametrize("form, example, key, value, why", [
    ("flexible_passivity", "ur5_flexible_passivity.yaml", "null_damping", 1.0, "not redundant"),
    ("flexible_passivity", "ur5_flexible_passivity.yaml", "hold_compensation", False, "extrapolate"),
    ("flexible_passivity", "ur5_flexible_passivity.yaml", "poles", {"omega_n": 5}, "controller.passivity"),
    ("adaptive_sliding_mode", "two_planar3_circle_adaptive.yaml", "lq", None, "controller.sliding"),
])
def test_a_shared_key_a_law_does_not_take_is_refused_with_its_reason(tmp_path, form, example, key, value, why):
    """Law.unused: the schema's shared controller keys a law does not take are refused by
    describe with the law's reason (even written as null or false: the key means nothing
    there), and do not apply to the formulation in the key table and the JSON Schema."""
    import yaml
    from mac import schema
    doc = yaml.safe_load((EXAMPLES / example).read_text())
    assert doc["controller"]["formulation"] == form
    doc["controller"][key] = value
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key == f"controller.{key}" and why in info.value.expected
    assert f"not used by controller.formulation {form}" in info.value.expected
    assert form not in schema.key(f"controller.{key}").formulations


def test_closed_chain_takes_the_period_of_its_integral(tmp_path):
    """closed_chain's controller.period (once refused: its tick integrated nothing) is the
    period of controller.lq.integral; at its default it leaves the digest as it was."""
    import yaml
    from mac import schema
    doc = yaml.safe_load((EXAMPLES / "two_planar3.yaml").read_text())
    base = mac.load_system(EXAMPLES / "two_planar3.yaml")
    p = tmp_path / "s.yaml"
    for period, same in ((0.001, True), (0.002, False)):
        doc["controller"]["period"] = period
        p.write_text(yaml.safe_dump(doc))
        s = mac.load_system(p)
        assert s.controller.options.period == period and (s.digest == base.digest) == same
    fs = schema.key("controller.period").formulations  # () when every formulation takes it
    assert fs == () or "closed_chain" in fs
