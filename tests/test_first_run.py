"""The first run on a fresh machine: a missing optional prerequisite is bad set-up (exit 2, the
exact install line), never an internal error; ``mac simulate`` does not wait minutes for the
compiled loop's build (it runs the Python loop and says why); every C++ build of minutes
reports what it builds, that it is still going, and how long it took."""
from __future__ import annotations

import os
import stat
import sys
import time
from pathlib import Path

import pytest

from mac.cli import main
from mac.harness import cppbuild, fastsim

from conftest import EXAMPLES

INSTALL = "python -m pip install 'cmeel-eigen>=3.4.1,<3.5'"


@pytest.fixture
def no_eigen(tmp_path, monkeypatch):
    """A pin wheel whose prefix has Pinocchio's headers but not Eigen's (what the examples
    extra alone installed before)."""
    prefix = tmp_path / "cmeel.prefix"
    (prefix / "include" / "pinocchio" / "algorithm").mkdir(parents=True)
    (prefix / "include" / "pinocchio" / "algorithm" / "crba.hpp").write_text("")
    monkeypatch.setattr(cppbuild, "_cmeel_prefix", lambda: prefix)
    monkeypatch.delenv("MAC_FASTSIM", raising=False)
    monkeypatch.delenv("MAC_PLANTGEN", raising=False)
    monkeypatch.delenv("MAC_REFERENCE", raising=False)
    saved = dict(fastsim._BUILT)  # what this process built: not there for the test
    fastsim._BUILT.clear()
    yield prefix
    fastsim._BUILT.clear()
    fastsim._BUILT.update(saved)


def test_missing_eigen_is_bad_set_up_with_the_install_line(no_eigen, capsys):
    with pytest.raises(cppbuild.MissingPrerequisite) as exc:
        cppbuild.reference_command()
    assert str(exc.value).endswith(INSTALL) and "Eigen" in str(exc.value)
    assert main(["bench", str(EXAMPLES / "puma560.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mac: error: Eigen's C++ headers are missing")
    assert INSTALL in err[0] and "--no-reference" in err[0] and "internal error" not in err[0]


def test_simulate_without_eigen_runs_the_python_loop_and_says_why(no_eigen, tmp_path, capsys):
    assert main(["simulate", str(EXAMPLES / "puma560.yaml"), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert f"loop: Python (mac.harness.simulate; the compiled loop cannot be built here: Eigen's C++ headers " \
           f"are missing" in out and INSTALL in out
    assert "max position error" in out
    # asked for explicitly, the compiled loop is a prerequisite: exit 2 with the line
    assert main(["simulate", str(EXAMPLES / "puma560.yaml"), "-o", str(tmp_path / "out"), "--loop", "compiled"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and INSTALL in err[0]


def _fake_compiler(tmp_path: Path, seconds: float, fail: bool = False) -> Path:
    """A 'compiler' that answers the probes at once and takes `seconds` to write its -o."""
    exe = tmp_path / "slowcc"
    exe.write_text("#!/bin/sh\n"
                   'out=""; prev=""\n'
                   'for a in "$@"; do [ "$prev" = "-o" ] && out="$a"; prev="$a"; done\n'
                   '[ -z "$out" ] && { echo "slowcc 1.0"; exit 0; }\n'
                   f"sleep {seconds}\n"
                   + ('echo "boom: no such header" >&2; exit 1\n' if fail else 'echo built > "$out"\n'))
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    return exe


def test_a_build_says_what_it_builds_that_it_is_going_and_how_long_it_took(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(cppbuild, "EVERY", 0.5)
    src = tmp_path / "prog.cpp"
    src.write_text("int main() {}\n")
    lines: list[str] = []
    t0 = time.monotonic()
    out = cppbuild.cached_build("demo", "prog", [src], [str(_fake_compiler(tmp_path, 2.2))], note=lines.append,
                                label="a demo program")
    took = time.monotonic() - t0
    assert out.read_text() == "built\n" and out.parent.parent == tmp_path / "cache" / "mac"
    assert lines[0] == f"mac: building prog.cpp (a demo program): a few minutes, once; cached in {out.parent}"
    still = [line for line in lines if line.startswith("mac: still building prog.cpp (a demo program) (")]
    assert len(still) >= 2  # one every EVERY = 0.5 s of a 2.2 s build (ticks of 1 s: at least two)
    assert lines[-1] == f"mac: built prog.cpp in {round(took)} s" or lines[-1] == f"mac: built prog.cpp in {int(took)} s"
    lines.clear()
    assert cppbuild.cached_build("demo", "prog", [src], [str(_fake_compiler(tmp_path, 2.2))],
                                 note=lines.append) == out and lines == []  # cached: silent


def test_a_failed_build_keeps_the_compilers_words(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    src = tmp_path / "prog.cpp"
    src.write_text("int main() {}\n")
    with pytest.raises(cppbuild.BuildFailed, match="prog.cpp did not compile .*boom: no such header"):
        cppbuild.cached_build("demo", "prog", [src], [str(_fake_compiler(tmp_path, 0.1, fail=True))],
                              note=lambda m: None)
    assert not list((tmp_path / "cache" / "mac").glob("demo-*/prog"))


def test_the_background_build_runs_detached_and_logs(tmp_path, monkeypatch):
    """build_in_background starts ``python -m mac.harness.fastsim --build`` in a session of
    its own; with prebuilt programs named ($MAC_FASTSIM, $MAC_PLANTGEN) it has nothing to
    compile and its log says it is done."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("MAC_FASTSIM", sys.executable)
    monkeypatch.setenv("MAC_PLANTGEN", sys.executable)
    monkeypatch.setenv("PYTHONPATH", str(Path(fastsim.__file__).resolve().parents[2]))
    started, log = fastsim.build_in_background()
    assert started and log == tmp_path / "cache" / "mac" / "build.log"
    deadline = time.monotonic() + 60
    while "the compiled loop is built" not in (log.read_text() if log.exists() else ""):
        assert time.monotonic() < deadline, log.read_text() if log.exists() else "no log"
        time.sleep(0.2)
    assert "building the compiled loop (pid " in log.read_text()
    assert fastsim.programs_built()  # both named prebuilt


def test_the_cli_loop_choice(no_eigen, monkeypatch):
    from mac.harness.fastsim import choose_loop

    assert choose_loop("python") == (False, "--loop python")
    fast, why = choose_loop("auto")
    assert not fast and why.startswith("the compiled loop cannot be built here") and INSTALL in why
    monkeypatch.setenv("MAC_FASTSIM", sys.executable)
    monkeypatch.setenv("MAC_PLANTGEN", sys.executable)
    assert choose_loop("auto") == (True, None)
    assert os.environ["MAC_BACKGROUND_BUILD"] == "0"  # the suite starts no detached build (conftest)
