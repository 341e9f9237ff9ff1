"""Hostile input to the laws and their command lines (issue 24, items 4-7): every case ends
with exit 2 and exactly one line ``mac: error: FILE: KEY: expected ...`` on stderr, quickly,
without a traceback, and leaves no output behind.  The corpus is also in
``benchmarks/hostile_cases.py`` (``python benchmarks/hostile_cases.py --laws``).

One parametrized test per class: a --scheduler that is no Dask scheduler (servers started
here on 127.0.0.1), a surface's or a coordinate's expression (domain, poles, overflow near the
start, a normal without a position part), a law's number (motors, springs, boundary layers,
rates, a plant object, a contact), a URDF file (too large, a symbolic-link loop), an output
path that cannot be written (checked before the work), and the compile-time checks that
checked nothing.
"""
from __future__ import annotations

import dataclasses
import http.server
import os
import socketserver
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from mac.cli import main

from conftest import EXAMPLES

ROOT = Path(__file__).resolve().parents[1]
PUMA = str(EXAMPLES / "puma560.yaml")
SECONDS = 60.0  # every case is refused before any long work: seconds at most on a loaded box


def _corpus():
    """benchmarks/hostile_cases.py, whose case builders the tests share (one writing of each case)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("hostile_cases", ROOT / "benchmarks" / "hostile_cases.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_CASES = _corpus()
example, circle = _CASES.ex, _CASES.circle  # examples/NAME.yaml with edits; the circle with Phi / r_p1 replaced


def one_line(rc: int, err: str, file: str | Path, key: str, words: str = "") -> str:
    """Exit 2 and exactly one stderr line naming `file` and `key`, with `words` in it."""
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, (rc, err)
    assert lines[0].startswith(f"mac: error: {file}: {key}: "), lines[0]
    assert words in lines[0], lines[0]
    assert "Traceback" not in err and "internal error" not in err
    return lines[0]


def cli(capfd, *argv: str | Path) -> tuple[int, str]:
    """The command line in this process, bounded in time; its exit code and fd 2."""
    t0 = time.monotonic()
    rc = main([str(a) for a in argv])
    assert time.monotonic() - t0 < SECONDS, f"took {time.monotonic() - t0:.0f} s"
    return rc, capfd.readouterr().err


def write(tmp_path: Path, text: str, name: str = "system.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# ----------------------------------------------------------------------------- item 4: --scheduler

class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


class _Odd(socketserver.BaseRequestHandler):
    """Answers every connection with 8 bytes of 0xff: a frame length of 1.8e19 to Dask."""

    def handle(self):
        self.request.sendall(b"\xff" * 8)
        time.sleep(2)


@pytest.fixture
def server(request):
    """A server on 127.0.0.1 of the kind the parameter names; its address."""
    srv = (http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Quiet) if request.param == "http"
           else socketserver.ThreadingTCPServer(("127.0.0.1", 0), _Odd))
    srv.daemon_threads = True
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    yield f"127.0.0.1:{srv.server_address[1]}"
    srv.shutdown()
    srv.server_close()


@pytest.mark.parametrize("server, words", [
    ("http", "no Dask handshake within 5 s"),
    ("odd", "its first 8 bytes announce a frame of 18446744073709551615 bytes"),
], indirect=["server"], ids=["http-server", "0xff-bytes"])
def test_scheduler_that_is_no_dask_scheduler(tmp_path, server, words):
    """Probed before anything is compiled (200 s of campaign, or a 3 EiB allocation, before)."""
    pytest.importorskip("distributed")
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "mac", "campaign", PUMA, "--samples", "2", "--param-error",
                        "0.1", "--workers", "1", "--quiet", "--scheduler", f"tcp://{server}",
                        "-o", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=SECONDS, cwd=ROOT)
    one_line(r.returncode, r.stderr, PUMA, "--scheduler", words)
    assert time.monotonic() - t0 < 30 and not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- item 5: expressions

SURFACES = [
    # (Phi or None, coordinate 0 or None, key, words)
    ("x/0 + sqrt(x**2 + y**2) - 1", None, "object.constraint.surface", "its value is not finite at x = 0, y = 1"),
    ("sqrt(x**2 + y**2) - 1 + acos(2)", None, "object.constraint.surface", "its value is not finite"),
    ("sqrt(x**2 + y**2) - 1 + sqrt(-1)", None, "object.constraint.surface", "its value is complex"),
    (None, "x/0", "object.constraint.coordinates[0]", "its value is not finite"),
    ("x**x**x + y - 1", None, "object.constraint.surface", "not finite at x = -0.001"),
    ("sqrt(x) + y - 1", None, "object.constraint.surface", "not finite at x = -0.001"),
    (None, "log(x)", "object.constraint.coordinates[0]", "its value is not finite at x = 0"),
    ("tan(x + pi/2) + y - 1", None, "object.constraint.surface", "its value is not finite"),
    ("cosh(900*x) + y - 2", None, "object.constraint.surface", "its value reaches 1.75e+19 at x = 0.05"),
    ("y - 1 + 1e-3*exp(400*x)", None, "object.constraint.surface", "its gradient reaches"),
    ("(x**64)**64 + y - 1", None, "object.constraint.surface", "along simulate.offset and simulate.move"),
    ("yaw", None, "object.constraint.surface", "grad Phi has no x, y part"),
]


@pytest.mark.parametrize("phi, coord, key, words", SURFACES, ids=[c[0] or f"coordinate {c[1]}" for c in SURFACES])
def test_surface_expressions_are_checked_around_the_start(tmp_path, capfd, phi, coord, key, words):
    """Phi, the coordinates and their first and second derivatives, real, finite and at most
    describe.SURFACE_MAX_VALUE within describe.SURFACE_REACH of simulate.object_pose."""
    edits = [(_CASES.CIRCLE_COORDS, 'coordinates: ["x", "y"]')] if phi == "yaw" else []
    p = write(tmp_path, circle(phi, coord, *edits))
    one_line(*cli(capfd, "compile", p, "-o", tmp_path / "out"), p, key, words)
    assert not (tmp_path / "out").exists()


def test_coordinate_with_a_pole_at_the_start_pitch(tmp_path, capfd):
    p = write(tmp_path, example("two_puma560_slide", ("coordinates: [x, y, yaw, pitch, roll]",
                                                      'coordinates: [x, y, yaw, "tan(pitch + pi/2)", roll]')))
    one_line(*cli(capfd, "verify", p), p, "object.constraint.coordinates[3]", "its value is not finite")


def test_a_smooth_surface_still_loads(tmp_path):
    """What the check allows: the examples' ring, and a steep but tame one."""
    import mac

    mac.load_system(EXAMPLES / "two_planar3_circle.yaml")
    mac.load_system(write(tmp_path, circle("sqrt(x**2 + y**2) - 1 + 0.01*sin(50*x)")))


# ----------------------------------------------------------------------------- item 5: numbers

NUMBERS = [
    # (command, file text, key, words)
    ("compile", circle(None, None, ("boundary: [0.005, 0.005, 0.005]", "boundary: [1e-320, 1e-320, 1e-320]")),
     "controller.sliding.boundary[0]", "at least 1e-9"),
    ("compile", example("ur5_voltage", ("torque_constant: 0.13", "torque_constant: 1e-300")),
     "arms[0].motors[0].torque_constant", "expected a number in [1e-9, 1e6] N m/A"),
    ("compile", example("two_planar3_flexible", ("joint_stiffness: 2.0e4", "joint_stiffness: 1e-300")),
     "arms[0].joint_stiffness", "in [0.001, 1e9] N m/rad"),
    ("simulate", example("two_planar3_flexible", ("rate: 10000", "rate: 1e-300")),
     "simulate.rate", "at least one tick in the run"),
    ("compile", example("two_ur5_leader_follower", ("  leader: left\n", "  leader: left\n  force_integral: true\n")),
     "controller.force_integral", "this file uses leader_follower"),
    ("simulate", circle(None, None, ("object: {mass: 40.0,", "object: {mass: 1.0e6,")),
     "simulate.plant.object.mass", "at most 100 x object.mass = 2000 kg"),
    ("simulate", example("ur5_hybrid", ("stiffness: 20000", "stiffness: 1.0e9")),
     "environment[0].stiffness", "RK4 step can integrate"),
    ("compile", example("ur5_voltage", ("inductance: 0.6e-3", "inductance: 5e-324")),
     "arms[0].motors[0].inductance", "or 0 (no electrical state)"),
    ("compile", example("two_planar3_circle_adaptive", ("boundary: 0.05", "boundary: 1e-300")),
     "controller.adaptation.boundary", "at least 1e-9"),
]


@pytest.mark.parametrize("command, text, key, words", NUMBERS, ids=[c[2] for c in NUMBERS])
def test_law_numbers_that_break_the_arithmetic(tmp_path, capfd, command, text, key, words):
    p = write(tmp_path, text)
    one_line(*cli(capfd, command, p, "-o", tmp_path / "out"), p, key, words)
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- item 5: URDF files

def _urdf_doc(ref: str) -> str:
    return f"name: x\narms: [{{name: a, urdf: {ref}, tip: l2}}]\ntask: {{orientation: none}}\n"


@pytest.mark.parametrize("kind, words", [
    ("300 MB", "expected a URDF file of at most 16777216 bytes"),
    ("symlink loop", "Symlink loop"),
], ids=["300MB", "symlink-loop"])
def test_urdf_files_that_cannot_be_read(tmp_path, capfd, kind, words):
    if kind == "300 MB":
        with open(tmp_path / "a.urdf", "wb") as f:  # sparse: 300 MB long, one block on disk
            f.write(b'<robot name="big">')
            f.truncate(300_000_000)
    else:
        (tmp_path / "a.urdf").symlink_to("b.urdf")
        (tmp_path / "b.urdf").symlink_to("a.urdf")
    p = write(tmp_path, _urdf_doc("a.urdf"))
    one_line(*cli(capfd, "verify", p), p, "arms[0].urdf", words)


# ----------------------------------------------------------------------------- item 6: outputs

CAMPAIGN = ["campaign", PUMA, "--samples", "2", "--param-error", "0.1", "--workers", "1", "--quiet"]


@pytest.mark.parametrize("argv, key, words", [
    ([*CAMPAIGN, "--out", "/dev/full"], "--out", "is a device, a FIFO or a socket"),
    ([*CAMPAIGN, "--out", "/proc/x.json"], "--out", "cannot create a file in '/proc'"),
    (["report", PUMA, "-o", "/proc/r.html", "--sections", "system", "--no-bench"], "-o",
     "cannot create a file in '/proc'"),
], ids=["campaign-/dev/full", "campaign-/proc", "report-/proc"])
def test_outputs_are_checked_before_the_work(tmp_path, capfd, argv, key, words):
    if not os.path.exists("/proc/self") or not os.path.exists("/dev/full"):
        pytest.skip("no /proc or /dev/full")
    one_line(*cli(capfd, *argv), PUMA, key, words)


def test_mac_report_refuses_the_contact_mac_simulate_refuses(tmp_path, capfd):
    p = write(tmp_path, example("ur5_hybrid", ("stiffness: 20000", "stiffness: 1.0e9")))
    one_line(*cli(capfd, "report", p, "-o", tmp_path / "r.html", "--sections", "simulate", "--no-bench"),
             p, "environment[0].stiffness", "RK4 step can integrate")
    assert not (tmp_path / "r.html").exists()


def test_outputs_are_written_atomically(tmp_path, monkeypatch):
    """A write that fails leaves the old file whole and no temporary file beside it."""
    from mac import report

    out = tmp_path / "r.json"
    out.write_text("old")
    report.write_atomic(out, "new")
    assert out.read_text() == "new"

    def full(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OSError):
        report.write_atomic(out, "x" * 100_000)
    monkeypatch.undo()
    assert out.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


# ----------------------------------------------------------------------------- item 7: checks that check

@pytest.mark.parametrize("text, key, words", [
    (circle(None, None, ("R: [1000, 1000, 3000]", "R: [1.0e9, 1000, 3000]"), ("  object_pose: [0, 1, 0]\n", "")),
     "simulate.object_pose", "required by controller.formulation variable_structure"),
], ids=["sliding.R without object_pose"])
def test_the_tick_check_cannot_be_skipped(tmp_path, capfd, text, key, words):
    p = write(tmp_path, text)
    one_line(*cli(capfd, "compile", p, "-o", tmp_path / "out"), p, key, words)
    assert not (tmp_path / "out").exists()


def test_a_closed_form_check_that_checked_nothing_refuses(tmp_path):
    """An inductance describe does not see (a program's System): every sample of the
    compile-time closed-form check is non-finite, and that is an error, not a pass."""
    import mac
    from mac.describe import DescribeError

    s = mac.load_system(EXAMPLES / "ur5_voltage.yaml")
    a = s.arms[0]
    arm = dataclasses.replace(a, motors=dataclasses.replace(a.motors, inductance=np.full(a.nq, 5e-324)))
    with pytest.raises(DescribeError, match="no finite sample: the engine's A and b were non-finite"):
        mac.compile(dataclasses.replace(s, arms=(arm,)), tmp_path / "out", log=lambda m: None)
    assert not (tmp_path / "out").exists()
