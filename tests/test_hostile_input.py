"""Hostile input (issue 9, section 3): every case ends with exit 2 and one line
``mac: error: FILE: KEY: expected ...`` on stderr, quickly, without a traceback.

Most cases call :func:`mac.cli.main` in this process and read file descriptor 2 with
``capfd`` (so a C++ library writing there directly would show).  Cases that would hang or
eat memory without their fix (a FIFO, /dev/zero, alias bombs, towers of powers) and Ctrl-C
run ``python -m mac`` in a subprocess with a timeout.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from mac.cli import main
from mac import describe
from mac.describe import DescribeError, load_system

from conftest import ERD, EXAMPLES

ROOT = Path(__file__).resolve().parents[1]
ROW = "{a: 0.5, alpha: 0, m: 1.0, r: [-0.25, 0, 0], I: [0.01, 0.02, 0.02]}"
PUMA = str(EXAMPLES / "puma560.yaml")


def doc(extra: str = "", *, name: str = "x", row: str = ROW, orientation: str = "planar",
        arm: str = "a") -> str:
    """A valid 3-link planar system file whose first DH row is `row`, plus `extra`."""
    return (f"name: {name}\narms: [{{name: {arm}, dh: [{row}, {ROW}, {ROW}]}}]\n"
            f"task: {{orientation: {orientation}}}\n{extra}")


def urdf(tmp_path: Path, *, axis: str = "0 0 1", mimic: bool = False, child: str = "l2") -> Path:
    """A two-link URDF: optionally a zero axis, a mimic joint or a missing child link."""
    link = lambda n: (f'<link name="{n}"><inertial><mass value="1"/><origin xyz="0 0 0.1"/>'
                      '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
                      '</inertial></link>')
    lim = '<limit lower="-1" upper="1" effort="10" velocity="1"/>'
    p = tmp_path / "two.urdf"
    p.write_text(f'<robot name="two">{link("base")}{link("l1")}{link("l2")}'
                 '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
                 f'<axis xyz="0 0 1"/>{lim}</joint>'
                 f'<joint name="j2" type="revolute"><parent link="l1"/><child link="{child}"/>'
                 f'<origin xyz="0 0 0.3"/><axis xyz="{axis}"/>{lim}'
                 + ('<mimic joint="j1" multiplier="2"/>' if mimic else "") + "</joint></robot>")
    return p


def urdf_doc(urdf_ref: str | Path, tip: str, root: str | None = None, orientation: str = "none") -> str:
    r = f", root: {root}" if root else ""
    return (f"name: x\narms: [{{name: a, urdf: '{urdf_ref}', tip: {tip}{r}}}]\n"
            f"task: {{orientation: {orientation}}}\n")


def write(tmp_path: Path, text: str | bytes, name: str = "system.yaml") -> Path:
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


def one_line(rc: int, err: str, file: str | Path, key: str, words: str = "", code: int = 2) -> str:
    """Assert exit `code` and exactly one stderr line naming `file` and `key`."""
    lines = err.strip().splitlines()
    assert rc == code and len(lines) == 1, (rc, err)
    assert lines[0].startswith(f"mac: error: {file}: {key}: "), lines[0]
    assert words in lines[0], lines[0]
    assert "Traceback" not in err
    return lines[0]


def cli(capfd, *argv: str | Path) -> tuple[int, str]:
    """Run the command line in this process; return its exit code and everything on fd 2."""
    rc = main([str(a) for a in argv])
    return rc, capfd.readouterr().err


def subprocess_cli(*argv: str | Path, timeout: float = 20.0) -> subprocess.CompletedProcess:
    """Run ``python -m mac`` with a timeout: a hang fails the test instead of stalling it."""
    return subprocess.run([sys.executable, "-m", "mac", *map(str, argv)], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)


# ----------------------------------------------------------------------------- the file itself

def test_non_utf8_directory_and_oversized_files(tmp_path, capfd):
    p = write(tmp_path, "name: caf\xe9\narms: []\n".encode("latin-1"))
    one_line(*cli(capfd, "verify", p), p, "<top level>", "expected UTF-8 text; got byte 0xe9 at line 1")
    one_line(*cli(capfd, "verify", tmp_path), tmp_path, "<top level>", "got a directory")
    big = write(tmp_path, doc("#" + "x" * describe.MAX_FILE_BYTES + "\n"), "big.yaml")
    one_line(*cli(capfd, "verify", big), big, "<top level>", f"at most {describe.MAX_FILE_BYTES} bytes")


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_devices_are_refused_unread(device):
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    r = subprocess_cli("verify", device)
    one_line(r.returncode, r.stderr, device, "<top level>", "expected a regular system file; got a character device")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs")
def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)  # nobody writes: opening it for reading would block for ever
    r = subprocess_cli("verify", fifo)
    one_line(r.returncode, r.stderr, fifo, "<top level>", "got a FIFO")


# ----------------------------------------------------------------------------- YAML

def test_alias_bomb_is_refused_cheaply(tmp_path):
    """9 levels of 9 aliases, 341 bytes standing for 9^9 strings (31 s and 1.5 GB before)."""
    levels = ['&a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for prev, cur in zip("abcdefgh", "bcdefghi"):
        levels.append(f"&{cur} [" + ",".join([f"*{prev}"] * 9) + "]")
    p = write(tmp_path, "name: x\narms: [[" + ", ".join(levels) + "]]\n")
    r = subprocess_cli("verify", p)
    one_line(r.returncode, r.stderr, p, "arms[0][4]", "at most 20000 YAML nodes once aliases are expanded")


def test_recursive_alias_and_deep_nesting(tmp_path, capfd):
    p = write(tmp_path, "name: x\narms: &a [*a]\n")
    one_line(*cli(capfd, "verify", p), p, "arms[0]", "recursive alias")
    p = write(tmp_path, "name: x\narms: " + "[" * 5000 + "]" * 5000 + "\n", "deep.yaml")
    one_line(*cli(capfd, "verify", p), p, "<top level>", "nested levels")


@pytest.mark.parametrize("text, key", [
    (doc("name: y\n"), "name"),
    (doc("controller: {poles: {zeta: 1, omega_n: 5, zeta: 2}}\n"), "controller.poles.zeta"),
], ids=["name", "controller.poles.zeta"])
def test_duplicate_keys_are_refused(tmp_path, capfd, text, key):
    p = write(tmp_path, text)
    one_line(*cli(capfd, "verify", p), p, key, "duplicate key (lines")


def test_merge_keys_may_be_overridden(tmp_path):
    """'<<: *base' then an explicit key is YAML's override, not a duplicate."""
    p = write(tmp_path, f"name: x\narms: [{{name: a, dh: [&r {ROW}, {{<<: *r, a: 0.4}}, *r]}}]\n"
                        "task: {orientation: planar}\n")
    assert load_system(p).arms[0].nq == 3


def test_show_is_bounded():
    huge = [[list(range(10))] * 1000] * 1000  # 10^7 numbers by reference
    text = describe._show(huge)
    assert len(text) <= 60 and text.startswith("[[[0, 1, 2")
    assert "digits" in describe._show(10 ** 5000)


# ----------------------------------------------------------------------------- expressions

@pytest.mark.parametrize("expr", ["((((9**64)**64)**64)**64)**64", "sin((((10**64)**64)**64)**64)",
                                  "exp(exp(exp(10)))"])
def test_expensive_expressions_are_bounded_before_evaluation(tmp_path, expr):
    p = write(tmp_path, doc(f'gravity: [0, 0, "{expr}"]\n'))
    r = subprocess_cli("verify", p)
    one_line(r.returncode, r.stderr, p, "gravity[2]", "(constants in 1e-400 .. 1e400)")


# ----------------------------------------------------------------------------- numbers

NUMBERS = [
    ("controller: {lq: {horizon: 1e-300}}\n", ROW, "planar", "controller.lq.horizon", "in [0.001, 10000] s"),
    ("controller: {poles: {omega_n: 1e200}}\n", ROW, "planar", "controller.poles.omega_n", "in [0.001, 1000] rad/s"),
    ("controller: {poles: {omega_n: 1e150}}\n", ROW, "planar", "controller.poles.omega_n", "got 1e150"),
    ("controller: {lq: {q: 1e308}}\n", ROW, "planar", "controller.lq.q", "in [0, 1e10]"),
    ("controller: {lq: {r: 1e-308}}\n", ROW, "planar", "controller.lq.r", "in [1e-10, 1e10]"),
    ("controller: {lq: {q: 1e6, r: 1e-7}}\n", ROW, "planar", "controller.lq", "q / r <= 1e12"),
    ("gravity: [0, 0, 1e308]\n", ROW, "planar", "gravity[2]", "in [-100, 100] m/s^2"),
    ("gravity: [90, 90, 0]\n", ROW, "planar", "gravity", "|g| <= 100 m/s^2"),
    ("", ROW.replace("m: 1.0", "m: 1e300"), "planar", "arms[0].dh[0].m", "in (0, 1e6] kg; got 1e300"),
    ("", ROW.replace("a: 0.5", "a: 1e200"), "planar", "arms[0].dh[0].a", "in [-1000, 1000] m"),
    ("", ROW.replace("}", ", qlim: [1, -1]}"), "planar", "arms[0].dh[0].qlim", "lower < upper; got [1, -1]"),
    ("", ROW.replace("[0.01, 0.02, 0.02]", "[0.01, 0.01, 0.05]"), "none", "arms[0].dh[0].I", "triangle inequality"),
    ("", ROW.replace("[0.01, 0.02, 0.02]", "[1e300, 1e300, 1e300]"), "none", "arms[0].dh[0].I[0]", "[-1e6, 1e6] kg m^2"),
    ("simulate: {duration: 1e6, dt: 1e-3}\n", ROW, "planar", "simulate.duration", "in (0, 10000] s"),
    ("simulate: {duration: 1000, dt: 1e-5}\n", ROW, "planar", "simulate.duration", "at most 10000000 integration steps"),
    ("simulate: {dt: 1e-9}\n", ROW, "planar", "simulate.dt", "in [1e-6, 1] s"),
]


@pytest.mark.parametrize("extra, row, orientation, key, words", NUMBERS,
                         ids=[f"{c[3]}:{c[4][:24]}" for c in NUMBERS])
def test_numbers_out_of_their_sane_range(tmp_path, capfd, extra, row, orientation, key, words):
    p = write(tmp_path, doc(extra, row=row, orientation=orientation))
    one_line(*cli(capfd, "verify", p), p, key, words)


MOTORS = "gear: 50, rotor_inertia: 1.0e-4, torque_constant: 0.1, back_emf: 0.1, resistance: 1, inductance: 1.0e-3"
ARM_NUMBERS = [
    # (arm keys, rest of the file, key path, words): issue 11's motor and stiffness numbers
    (f"motors: {{{MOTORS.replace('gear: 50', 'gear: .inf')}}}", "", "arms[0].motors.gear", "finite number"),
    (f"motors: {{{MOTORS.replace('gear: 50', 'gear: 1e300')}}}", "", "arms[0].motors.gear", "in [-1e6, 1e6]; got 1e300"),
    (f"motors: [{{{MOTORS}}}, {{{MOTORS}}}, {{{MOTORS.replace('resistance: 1', 'resistance: .nan')}}}]", "",
     "arms[0].motors[2].resistance", "finite number"),
    (f"motors: {{{MOTORS.replace('inductance: 1.0e-3', 'inductance: 1e400')}}}", "",
     "arms[0].motors.inductance", "finite number"),
    (f"motors: {{{MOTORS}}}, joint_stiffness: 1e300", "", "arms[0].joint_stiffness", "in (0, 1e9] N m/rad; got 1e300"),
    (f"motors: {{{MOTORS}}}, joint_stiffness: -.inf", "", "arms[0].joint_stiffness", "finite number"),
    (f"motors: {{{MOTORS}}}, joint_stiffness: [1e4, 1e4, \"10**400\"]", "", "arms[0].joint_stiffness[2]",
     "exponent 400 is too large"),
    ("motors: [" + ", ".join(["{gear: 1}"] * 5000) + "]", "", "arms[0].motors", "got a list of 5000"),
    ("motors: " + "x" * 100_000, "", "arms[0].motors", "unknown motor table 'xxxx"),
    (f"motors: {{{MOTORS}}}", "controller: {input: voltage, poles: [-1e300, -2]}\n", "controller.poles[0]",
     "[-1000, 1000] rad/s"),
    (f"motors: {{{MOTORS}}}", "controller: {input: voltage, poles: [-1, .nan]}\n", "controller.poles[1]", "finite number"),
]


@pytest.mark.parametrize("arm, extra, key, words", ARM_NUMBERS, ids=[f"{c[2]}:{c[3][:24]}" for c in ARM_NUMBERS])
def test_motor_and_stiffness_numbers_out_of_range(tmp_path, capfd, arm, extra, key, words):
    text = (f"name: x\narms: [{{name: a, dh: [{ROW}, {ROW}, {ROW}], {arm}}}]\n"
            f"task: {{orientation: planar}}\n{extra}")
    p = write(tmp_path, text)
    line = one_line(*cli(capfd, "verify", p), p, key, words)
    assert len(line) < 400  # the 100 000-character table name is clipped


def test_planar_tasks_keep_placeholder_inertias(tmp_path):
    """Only the moment about the plane's normal acts in a planar task (examples/two_planar3)."""
    row = ROW.replace("[0.01, 0.02, 0.02]", "[0.01, 0.01, 0.05]")
    assert load_system(write(tmp_path, doc(row=row))).arms[0].nq == 3


# ----------------------------------------------------------------------------- names

@pytest.mark.parametrize("name, why", [
    ("_x", "a leading '_' is reserved by C"), ("a__b", "'__' is reserved"), ("a_", "a__step"),
    ("mac_eval", "the runtime's names"), ("MAC_zero", "the runtime's names"), ("Mac", "the runtime's names"),
    ("math", "shadow the C header <math.h>"), ("stddef", "<stddef.h>"), ("stdint", "<stdint.h>"),
    ("stdio", "<stdio.h>"), ("stdlib", "<stdlib.h>"), ("string", "<string.h>"), ("Float", "<float.h>"),
    ("limits", "<limits.h>"), ("main", "reserved in C"), ("static_assert", "C keyword"),
    ("alignas", "C keyword"), ("nullptr", "C keyword"), ("a" * 41, "it has 41 characters"),
    ("con", "device name on Windows"),
])
def test_system_names_that_would_break_the_build(tmp_path, capfd, name, why):
    p = write(tmp_path, doc(name=name))
    one_line(*cli(capfd, "verify", p), p, "name", why)


@pytest.mark.parametrize("arm, why", [("_a", "leading '_'"), ("mac_zero", "the runtime's names"),
                                      ("main", "reserved in C"), ("b" * 41, "41 characters")])
def test_arm_names_follow_the_same_rules(tmp_path, capfd, arm, why):
    p = write(tmp_path, doc(arm=arm))
    one_line(*cli(capfd, "verify", p), p, "arms[0].name", why)


def test_arm_names_may_be_header_names(tmp_path):
    """Arm names make no files (they are CasADi function names and controller.json data)."""
    assert load_system(write(tmp_path, doc(arm="math"))).arms[0].name == "math"


# ----------------------------------------------------------------------------- options

@pytest.mark.parametrize("extra, key", [
    ("controller: {internal_wrench: free}\n", "controller.internal_wrench"),
    ("controller: {load_weights: 2}\n", "controller.load_weights"),
    ("object: {mass: 1, inertia: [1, 1, 1], grasps: {a: {}}}\n", "object"),
])
def test_closed_chain_options_in_task_space_are_refused(tmp_path, capfd, extra, key):
    p = write(tmp_path, doc(extra))
    one_line(*cli(capfd, "verify", p), p, key,
             "applies to controller.formulation closed_chain or variable_structure or adaptive_sliding_mode or "
             "flexible_passivity only")


def test_null_damping_in_a_closed_chain_is_read_and_the_default_keeps_the_digest():
    """controller.null_damping damps a redundant chain's self-motion (issue 14); written at its
    default in a non-redundant chain it is the same description (digest) as leaving it out."""
    from mac.describe import system_from_dict
    import yaml

    path = EXAMPLES / "two_puma560.yaml"
    text = path.read_text()
    five = system_from_dict(yaml.safe_load(text.replace(
        "formulation: closed_chain", "formulation: closed_chain\n  null_damping: 5")), path)
    ten = system_from_dict(yaml.safe_load(text.replace(
        "formulation: closed_chain", "formulation: closed_chain\n  null_damping: 10")), path)
    plain = system_from_dict(yaml.safe_load(text), path)
    assert five.controller.options.null_damping == 5.0
    assert ten.digest == plain.digest != five.digest


@pytest.mark.parametrize("axis, key, words", [
    ("[0, 0, 0]", "object.grasps.left.joint.axis", "expected a non-zero axis"),
    ("[0, 0, 1]", "object.grasps.left.joint", "free to turn with every arm at rest"),
])
def test_bad_hinge_grasps_are_one_line_errors(tmp_path, capfd, axis, key, words):
    """A hinge axis of zero length, and hinges on the line through both grasps (each tool's z:
    the box spins with the arms at rest), exit 2 with the file, the key and the expectation."""
    text = (EXAMPLES / "two_puma560_hinge.yaml").read_text().replace("joint: {axis: [1, 0, 0]}",
                                                                    f"joint: {{axis: {axis}}}")
    p = write(tmp_path, text)
    one_line(*cli(capfd, "verify", p), p, key, words)


# ----------------------------------------------------------------------------- command line

@pytest.mark.parametrize("argv, key, words", [
    (["simulate", PUMA, "--rate", "7"], "--rate", "1/(k dt) such as 6.99301 or 7.04225 Hz; got 7 Hz"),
    (["simulate", PUMA, "--rate", "-5"], "--rate", "expected a rate >= 0 Hz"),
    (["simulate", PUMA, "--rate", "nan"], "--rate", "expected a rate >= 0 Hz"),
    (["simulate", PUMA, "--perturbation", "-2"], "--perturbation", "in (-1, 10]"),
    (["simulate", PUMA, "--plot", "/missing/x.png"], "--plot", "'/missing' is not one"),
    (["simulate", PUMA, "--plot", "x.exe"], "--plot", "expected an image file name"),
    (["bench", PUMA, "--iterations", "0"], "--iterations", "in [1, 100000000]; got 0"),
    (["verify", PUMA, "--states", "0"], "--states", "in [1, 100000]; got 0"),
    (["verify", PUMA, "--seed", "-1"], "--seed", "got -1"),
])
def test_command_line_values(capfd, tmp_path, argv, key, words):
    one_line(*cli(capfd, *argv, *(["-o", tmp_path / "out"] if argv[0] == "simulate" else [])),
             PUMA, key, words)


def test_usage_errors_are_one_line(capfd):
    rc, err = cli(capfd, "verify", PUMA, "--states", "many")
    assert rc == 2 and err.strip() == ("mac: error: argument --states: invalid int value: 'many' "
                                       "(see mac verify --help)")


def test_ctrl_c_gives_one_line_and_130():
    proc = subprocess.Popen([sys.executable, "-m", "mac", "verify", PUMA, "--states", "100000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        assert proc.stdout.readline()  # the model is built: the long verification is under way
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)  # no hang; generous for a loaded 2-core CI box
    finally:
        proc.kill()
    assert proc.returncode == 130 and err.strip() == "mac: interrupted", err


def test_internal_errors_are_one_line_unless_debugging(tmp_path, capfd, monkeypatch):
    def broken(path):
        raise RuntimeError("a bug\nover two lines")
    monkeypatch.setattr(describe, "load_system", broken)
    rc, err = cli(capfd, "verify", PUMA)
    assert rc == 1 and err.strip() == ("mac: internal error: RuntimeError: a bug over two lines "
                                       "(set MAC_DEBUG=1 for the traceback)")
    monkeypatch.setenv("MAC_DEBUG", "1")
    with pytest.raises(RuntimeError, match="a bug"):
        main(["verify", PUMA])


# ----------------------------------------------------------------------------- URDF

SO100 = f"{ERD}/so_arm_description/urdf/so100.urdf"
BAXTER = f"{ERD}/baxter_description/urdf/baxter.urdf"


def test_a_link_and_a_joint_of_one_name(tmp_path):
    """SO-100: link 'gripper' is the tip, joint 'gripper' (the jaw) is locked."""
    s = load_system(write(tmp_path, urdf_doc(SO100, "gripper")))
    assert [j.name for j in s.arms[0].joints] == ["shoulder_pan", "shoulder_lift", "elbow_flex",
                                                  "wrist_flex", "wrist_roll"]
    s = load_system(write(tmp_path, urdf_doc(SO100, "jaw")))
    assert s.arms[0].joints[-1].name == "gripper"


def test_tip_must_be_below_the_root(tmp_path, capfd):
    p = write(tmp_path, urdf_doc(BAXTER, "head", "left_arm_mount"))
    one_line(*cli(capfd, "verify", p), p, "arms[0].tip", "is not below root 'left_arm_mount'")


def test_mimic_joints_are_refused(tmp_path, capfd):
    p = write(tmp_path, urdf_doc(urdf(tmp_path, mimic=True), "l2"))
    one_line(*cli(capfd, "verify", p), p, "arms[0].urdf", "joint 'j2' of two.urdf mimics 'j1'")
    p = write(tmp_path, urdf_doc(urdf(tmp_path, mimic=True), "l1"), "leader.yaml")
    one_line(*cli(capfd, "verify", p), p, "arms[0].urdf", "held at zero while 'j1' moves")


def test_zero_joint_axis(tmp_path, capfd):
    p = write(tmp_path, urdf_doc(urdf(tmp_path, axis="0 0 0"), "l2"))
    one_line(*cli(capfd, "verify", p), p, "arms[0].urdf<j2>", "expected a non-zero axis")


def test_urdfdom_messages_do_not_precede_the_line(tmp_path, capfd):
    p = write(tmp_path, urdf_doc(urdf(tmp_path, child="nowhere"), "l2"))
    one_line(*cli(capfd, "verify", p), p, "arms[0].urdf",
             "child link [nowhere] of joint [j2] not found")


# ----------------------------------------------------------------------------- cannot compile

def test_more_outputs_than_joints(tmp_path, capfd):
    """verify refuses what compile refuses; the advice fits the file's orientation."""
    p = write(tmp_path, f"name: few\narms: [{{name: a, dh: [{ROW}, {ROW}]}}]\ntask: {{orientation: none}}\n")
    line = one_line(*cli(capfd, "verify", p), p, "task.orientation", "3 outputs for 2 joints (arm 'a' has 2)")
    assert "'planar'" not in line and "needs at least 3 joints" in line
    line = one_line(*cli(capfd, "compile", p, "-o", tmp_path / "out"), p, "task.orientation", "3 outputs")
    assert "'planar'" not in line and not (tmp_path / "out").exists()
    p = write(tmp_path, urdf_doc(SO100, "gripper", orientation="zyx"), "so.yaml")
    one_line(*cli(capfd, "verify", p), p, "task.orientation",
             "use orientation 'none' (position) or 'planar' (x, y, yaw) for arms of 3 to 5 joints")


def test_closed_chain_simulation_starts(tmp_path, capfd):
    """An object pose the arms cannot reach, or a start with rates, is the file's fault."""
    import re

    text = (EXAMPLES / "two_puma560.yaml").read_text()
    pose = re.compile(r"object_pose: \[[^\]]*\]")
    assert pose.search(text)
    p = write(tmp_path, pose.sub(lambda m: m[0] + "\n  qd0: [1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]", text), "qd.yaml")
    one_line(*cli(capfd, "simulate", p, "-o", tmp_path / "qd"), p, "simulate.qd0", "the closed-chain plant starts at rest")
    p = write(tmp_path, pose.sub("object_pose: [5, 0, 0, 0, 0, 0]", text), "far.yaml")
    one_line(*cli(capfd, "simulate", p, "-o", tmp_path / "far"), p, "simulate.object_pose",
             "expected a pose every arm can reach; closure: arm 'left' did not reach its grasp")


def test_a_closed_pipe_is_sigpipe_not_a_failed_check():
    """`mac schema | true`: the reader is gone before mac writes (it takes 0.1 s to start); mac
    says nothing and returns 128 + SIGPIPE, as a program killed by the pipe would, not 1 (a
    check failed)."""
    r = subprocess.run(["bash", "-c", f"{sys.executable} -m mac schema | true; echo ${{PIPESTATUS[0]}}"],
                       capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert r.stdout.strip() == "141" and r.stderr == ""


def test_regeneration_refuses_an_installed_copy(tmp_path, monkeypatch):
    """python -m mac.harness.golden outside a checkout: one line and exit 2, nothing written."""
    from mac.harness import golden

    monkeypatch.setattr(golden, "ROOT", tmp_path)
    assert golden.main([]) == 2
    assert list(tmp_path.iterdir()) == []
