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
    (lambda t: {"name": "x", "arms": [{"name": "a", "dh": "puma560", "urdf": UR5}]}, "arms[0]", "exactly one of 'dh'"),
    (lambda t: {"name": "x", "arms": [_arm(base={"xyz": [0, 0]})]}, "arms[0].base.xyz", "list of 3 numbers"),
    (lambda t: {"name": "x", "gravity": [0, 0, "down"], "arms": [_arm()]}, "gravity[2]", "unknown name 'down'"),
    (lambda t: {"name": "x", "arms": [_arm()], "task": {"orientation": "xyz"}}, "task.orientation", "expected one of zyx, none, planar"),
    (lambda t: {"name": "x", "arms": [_arm()], "codegen": {"real": "half"}}, "codegen.real", "expected one of double, float"),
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
                "controller": {"formulation": "closed_chain"}}, "arms[0]", "needs exactly 6"),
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
                               "(did you mean 'puma560'?); built-in tables: planar3, puma560, puma560_akb"
    r = subprocess.run([sys.executable, "-m", "mac", "verify", str(EXAMPLES / "puma560.yaml"),
                        "--states", "20"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "mass_matrix" in r.stdout and "tolerance 1e-09 relative: ok" in r.stdout
