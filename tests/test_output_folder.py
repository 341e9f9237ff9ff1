"""The output folder and the compiled library: what ``mac compile -o DIR`` may replace, that a
failure leaves nothing behind, the lock of concurrent compiles, the umask, bad output paths
and compilers (exit 2, one line), and a ``mac.load`` that checks the library itself."""
from __future__ import annotations

import ctypes
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import mac
from mac import build, cli
from mac.build import LoadError

from conftest import ROOT, write_system

PLANAR3 = {"name": "p3", "gravity": [0, -9.81, 0], "arms": [{"name": "arm", "dh": "planar3"}],
           "task": {"orientation": "planar"}}
MAC = [sys.executable, "-m", "mac"]


@pytest.fixture
def p3(tmp_path) -> Path:
    """A tiny system file (the built-in planar 3-link arm, planar task) in its own folder."""
    d = tmp_path / "src"
    d.mkdir()
    return write_system(d, PLANAR3)


def run_cli(capsys, *argv: str) -> tuple[int, str]:
    """`mac ARGV` in this process: exit status and stderr."""
    code = cli.main([str(a) for a in argv])
    return code, capsys.readouterr().err


def one_error_line(err: str) -> str:
    """The single ``mac: error:`` line of a bad-input run (no traceback, nothing else)."""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mac: error: "), err
    return lines[0]


def leftovers(parent: Path, name: str = "out") -> list[str]:
    """Temporaries, lock files or kept builds of output folder `name` in `parent`."""
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}."))


def assert_complete_output(out: Path, name: str = "p3") -> mac.Controller:
    ctrl = mac.load(out)
    assert ctrl.name == name and (out / ".mac-output").is_file()
    assert json.loads((out / ".mac-output").read_text()) == {"mac_version": mac.__version__, "name": name}
    return ctrl


# ----------------------------------------------------------------------------- what may be replaced

def test_foreign_folder_is_refused_and_its_files_survive(tmp_path, p3, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "controller.json").write_text("{}")  # a controller.json alone does not make it mac's
    code, err = run_cli(capsys, "compile", p3, "-o", out)
    line = one_error_line(err)
    assert code == 2
    assert f"{out}: output folder: exists and is neither empty nor a previous mac output" in line
    assert "no .mac-output" in line and "notes.txt" in line
    assert (out / "notes.txt").read_text() == "mine" and sorted(os.listdir(out)) == ["controller.json", "notes.txt"]
    assert leftovers(tmp_path) == []


def test_empty_folder_is_used_and_previous_output_replaced(tmp_path, p3, capsys):
    out = tmp_path / "out"
    out.mkdir()
    code, _ = run_cli(capsys, "compile", p3, "-o", out)
    assert code == 0
    assert_complete_output(out)
    (out / "c" / "extra.txt").write_text("old")  # a previous mac output is replaced as a whole
    code, _ = run_cli(capsys, "compile", p3, "-o", out)
    assert code == 0 and not (out / "c" / "extra.txt").exists()
    assert_complete_output(out)
    assert leftovers(tmp_path) == []


def test_output_path_that_is_a_file_is_refused(tmp_path, p3, capsys):
    f = tmp_path / "out"
    f.write_text("data")
    code, err = run_cli(capsys, "compile", p3, "-o", f)
    assert code == 2 and f.read_text() == "data"
    assert one_error_line(err) == (f"mac: error: {f}: output folder: is a file, expected a folder "
                                   "(new, empty or a previous mac output)")


def test_output_path_whose_parent_is_a_file_is_refused(tmp_path, p3, capsys):
    f = tmp_path / "notes.txt"
    f.write_text("data")
    code, err = run_cli(capsys, "compile", p3, "-o", f / "out")
    assert code == 2 and f.read_text() == "data"
    assert one_error_line(err) == (f"mac: error: {f / 'out'}: output folder: {f} is a file, "
                                   "expected a folder to hold the output")


def test_current_folder_only_when_empty_or_a_mac_output_and_never_deleted(tmp_path, p3, capsys, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    (work / "data.csv").write_text("1,2")
    monkeypatch.chdir(work)
    code, err = run_cli(capsys, "compile", p3, "-o", ".")
    assert code == 2 and (work / "data.csv").read_text() == "1,2"
    assert "mac: error: .: output folder: is the current folder, which is neither empty nor a previous " \
           "mac output" in one_error_line(err)
    (work / "data.csv").unlink()
    inode = os.stat(".").st_ino
    for _ in range(2):  # empty, then a previous mac output: replaced in place
        code, _ = run_cli(capsys, "compile", p3, "-o", ".")
        assert code == 0
        assert os.stat(".").st_ino == inode and Path.cwd() == work  # the cwd itself was kept
        assert_complete_output(work)
        assert sorted(os.listdir(work)) == [".mac-output", "c", "controller.json", "lib"]
    assert leftovers(tmp_path, "work") == []
    # a folder that contains the current one would take the cwd with it
    monkeypatch.chdir(work / "c")
    code, err = run_cli(capsys, "compile", p3, "-o", "..")
    assert code == 2 and "output folder: contains the current folder" in one_error_line(err)
    assert_complete_output(work)


def test_system_file_inside_the_output_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".mac-output").write_text(json.dumps({"mac_version": mac.__version__, "name": "p3"}))
    p = write_system(out, PLANAR3)
    code, err = run_cli(capsys, "compile", p, "-o", out)
    assert code == 2 and p.is_file() and "holds the system file" in one_error_line(err)


# ----------------------------------------------------------------------------- a failure leaves nothing

def test_killed_compile_leaves_temporaries_that_the_next_compile_removes(tmp_path, p3):
    out = tmp_path / "out"
    # an older mac's mkdtemp folder (.NAME.XXXXXXXX) of mac's entries only goes too; a user's
    # look-alike with other files stays
    (tmp_path / ".out.k2j3h4g5" / "c").mkdir(parents=True)
    (tmp_path / ".out.settings" / "mine").mkdir(parents=True)
    proc = subprocess.Popen([*MAC, "compile", str(p3), "-o", str(out)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    try:
        while not any(n.startswith(".out.tmp-") for n in os.listdir(tmp_path)):
            assert proc.poll() is None and time.monotonic() < deadline, "the compile ended first"
            time.sleep(0.005)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert any(n.startswith(".out.tmp-") for n in leftovers(tmp_path)) and not out.exists()
    mac.compile(p3, out, log=lambda m: None)
    assert_complete_output(out)
    assert leftovers(tmp_path) == [".out.settings"]


def test_failed_build_keeps_one_named_folder_until_the_next_compile(tmp_path, p3, capsys, monkeypatch):
    bad_cc = tmp_path / "badcc"
    bad_cc.write_text("#!/bin/sh\necho 'badcc: internal error' >&2\nexit 1\n")
    bad_cc.chmod(0o755)
    out = tmp_path / "out"
    monkeypatch.setenv("CC", str(bad_cc))
    code, err = run_cli(capsys, "compile", p3, "-o", out)
    kept = tmp_path / ".out.build-failed"
    assert code == 1 and not out.exists()
    assert f"build failed in {kept / 'c'} (kept for inspection" in err and "badcc: internal error" in err
    assert ".out.tmp-" not in err  # the message points at the folder that exists
    assert (kept / "c" / "p3_control.c").is_file() and leftovers(tmp_path) == [".out.build-failed"]
    monkeypatch.delenv("CC")
    code, _ = run_cli(capsys, "compile", p3, "-o", out)
    assert code == 0 and leftovers(tmp_path) == []


def test_failed_stage_removes_the_parents_it_created(tmp_path, p3, monkeypatch):
    import mac.compiler

    def emit_fails(*args, **kwargs):
        raise RuntimeError("emit failed")

    monkeypatch.setattr(mac.compiler, "emit_c", emit_fails)  # a failure after the parents exist
    with pytest.raises(RuntimeError, match="emit failed"):
        mac.compile(p3, tmp_path / "a" / "b" / "out", log=lambda m: None)
    assert sorted(os.listdir(tmp_path)) == ["src"]


def _fake_cross_tools(tmp_path: Path, gcc_body: str) -> Path:
    """A bin folder with stand-ins for the arm-none-eabi tools."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    for tool, body in (("arm-none-eabi-gcc", gcc_body), ("arm-none-eabi-size", "exit 0"),
                       ("arm-none-eabi-nm", "exit 0")):
        (bindir / tool).write_text(f"#!/bin/sh\n{body}\n")
        (bindir / tool).chmod(0o755)
    return bindir


def test_target_without_toolchain_writes_nothing(tmp_path, p3, capsys, monkeypatch):
    monkeypatch.setattr(build, "CROSS_CC", "arm-none-eabi-gcc-not-installed")
    out = tmp_path / "out"
    t0 = time.perf_counter()
    code, err = run_cli(capsys, "compile", p3, "-o", out, "--target", "cortex-m4f")
    assert time.perf_counter() - t0 < 5  # before any stage
    assert code == 2 and one_error_line(err) == (
        "mac: error: arm-none-eabi-gcc-not-installed: not found on PATH (--target cortex-m4f needs it): "
        "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi")
    assert sorted(os.listdir(tmp_path)) == ["src"]


def test_failed_cross_compile_removes_its_objects_folder(tmp_path, p3, capsys, monkeypatch):
    bindir = _fake_cross_tools(tmp_path, "echo 'arm-none-eabi-gcc: error: bad cpu' >&2\nexit 1")
    monkeypatch.setenv("PATH", f"{bindir}{os.pathsep}{os.environ['PATH']}")
    out = tmp_path / "out"
    code, err = run_cli(capsys, "compile", p3, "-o", out, "--target", "cortex-m4f")
    assert code == 1 and "bad cpu" in err and f"build failed in {out / 'c'}" in err
    assert_complete_output(out)  # the host output is complete; no target objects
    assert sorted(os.listdir(out)) == [".mac-output", "c", "controller.json", "lib"]
    assert leftovers(tmp_path) == []


# ----------------------------------------------------------------------------- lock and mode

def test_concurrent_compiles_into_one_folder_both_finish_with_one_complete_output(tmp_path):
    out = tmp_path / "out"
    # two systems of different names, so a mixed folder would show
    systems = [write_system(tmp_path, {**PLANAR3, "name": n}, f"{n}.yaml") for n in ("pa", "pb")]
    procs = [subprocess.Popen([*MAC, "compile", str(s), "-o", str(out)], cwd=ROOT, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for s in systems]
    results = [(p.wait(timeout=120), *p.communicate()) for p in procs]
    assert [r[0] for r in results] == [0, 0], results
    name = json.loads((out / "controller.json").read_text())["name"]
    assert_complete_output(out, name)
    assert sorted(p.name for p in (out / "c").iterdir() if p.name.endswith(".h") and p.name.startswith("p")) == \
        sorted(f"{name}{s}.h" for s in ("", "_config", "_control", "_lu", "_model"))
    assert leftovers(tmp_path) == []


def test_output_folder_gets_the_umask_mode(tmp_path, p3):
    old = os.umask(0o027)
    try:
        mac.compile(p3, tmp_path / "out", log=lambda m: None)
    finally:
        os.umask(old)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o750  # mkdtemp alone gives 0700
    assert (tmp_path / "out" / "c").stat().st_mode & 0o777 == 0o750


def test_compile_waits_for_the_lock_holder_and_leaves_no_lock_file(tmp_path, p3):
    out = tmp_path / "out"
    with build.output_lock(out):
        p = subprocess.Popen([*MAC, "compile", str(p3), "-o", str(out)], cwd=ROOT, text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        first = p.stdout.readline()
        assert first.startswith(f"waiting for the compile into {out} that holds {tmp_path / '.out.lock'}"), first
        time.sleep(0.5)
        assert p.poll() is None and not out.exists()  # it writes nothing while another holds the lock
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 0, stderr
    assert_complete_output(out)
    assert leftovers(tmp_path) == []


# ----------------------------------------------------------------------------- bad paths and compilers

def _can_write(folder: Path) -> bool:
    try:
        (folder / ".probe").write_text("")
    except OSError:
        return False
    (folder / ".probe").unlink()
    return True


def test_read_only_parent_is_refused(tmp_path, p3, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if _can_write(ro):
            pytest.skip("this user can write in a 0555 folder (root)")
        code, err = run_cli(capsys, "compile", p3, "-o", ro / "out")
        assert code == 2 and one_error_line(err) == (
            f"mac: error: {ro / 'out'}: output folder: cannot write in {ro}: Permission denied")
        assert os.listdir(ro) == []
    finally:
        ro.chmod(0o755)


def test_read_only_file_system_is_refused(tmp_path, p3):
    ro = tmp_path / "ro"
    ro.mkdir()
    probe = subprocess.run(["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o ro tmpfs {ro}"],
                           capture_output=True) if shutil.which("unshare") else None
    if probe is None or probe.returncode != 0:
        pytest.skip("no unshare/mount for a read-only tmpfs")
    r = subprocess.run(["unshare", "-rm", "sh", "-c", f'mount -t tmpfs -o ro tmpfs "$1" && shift && exec "$@"',
                        "sh", str(ro), *MAC, "compile", str(p3), "-o", str(ro / "out")],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2
    assert one_error_line(r.stderr) == (f"mac: error: {ro / 'out'}: output folder: cannot write in {ro}: "
                                        "Read-only file system")


def test_unwritable_parent_message_without_permissions(tmp_path, p3, capsys, monkeypatch):
    # root ignores permissions: the same refusal, with the write test answered for it
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if Path(p) == ro else real(p, mode, **kw))
    code, err = run_cli(capsys, "compile", p3, "-o", ro / "out")
    assert code == 2 and one_error_line(err) == (
        f"mac: error: {ro / 'out'}: output folder: cannot write in {ro}: Permission denied")
    assert os.listdir(ro) == []


def test_cc_not_found_is_bad_input(tmp_path, p3, capsys, monkeypatch):
    monkeypatch.setenv("CC", "gcc-13-not-installed -O2")
    code, err = run_cli(capsys, "compile", p3, "-o", tmp_path / "out")
    assert code == 2 and one_error_line(err) == (
        "mac: error: CC=gcc-13-not-installed -O2: not found (no such program on PATH: "
        "'gcc-13-not-installed'); expected an installed C compiler, e.g. CC=gcc or CC='ccache gcc', or CC unset")
    assert sorted(os.listdir(tmp_path)) == ["src"]


def test_cc_with_arguments_is_split_like_make(tmp_path, p3, monkeypatch):
    # a wrapper in a folder with a space, quoted, plus an argument: CC="'.../my cc' --mark"
    d = tmp_path / "my tools"
    d.mkdir()
    wrapper = d / "my cc"
    log = tmp_path / "cc.log"
    wrapper.write_text(f'#!/bin/sh\necho "$1" >> "{log}"\nshift\nexec {shutil.which("gcc") or "cc"} "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("CC", f"'{wrapper}' --mark")
    ctrl = mac.compile(p3, tmp_path / "out", log=lambda m: None)
    calls = log.read_text().split()  # compile the objects, link the library and the extension
    assert calls and set(calls) == {"--mark"}
    assert ctrl.step(0.0, np.zeros(3), np.zeros(3), ctrl.output(np.zeros(3)), np.zeros(3), np.zeros(3)).shape == (3,)


# ----------------------------------------------------------------------------- load checks the library

@pytest.fixture
def compiled_p3(tmp_path, p3) -> Path:
    """A compiled (not loaded) p3 folder."""
    from mac.compiler import compile_stages

    out = tmp_path / "out"
    compile_stages(p3, out, log=lambda m: None)
    return out


def test_load_refuses_controller_json_that_disagrees_with_the_library(compiled_p3):
    meta_path = compiled_p3 / "controller.json"
    meta = json.loads(meta_path.read_text())
    meta_path.write_text(json.dumps({**meta, "nq": 2}))  # was an overrun of the step's buffers
    with pytest.raises(LoadError) as info:
        mac.load(compiled_p3)
    err = info.value
    assert isinstance(err, ValueError) and err.field == "nq" and err.folder == compiled_p3
    lib = next((compiled_p3 / "lib").glob("*.so")).name
    assert str(err) == (f"{compiled_p3}/controller.json: nq: controller.json says 2, the library lib/{lib} "
                        "says 3; recompile the folder")


def test_load_reads_sizes_from_the_library(compiled_p3):
    ctrl = mac.load(compiled_p3)
    meta = json.loads((compiled_p3 / "controller.json").read_text())
    assert ctrl.abi["digest"] == meta["digest"] and ctrl.abi["real"] == "double"
    assert (ctrl.nq, ctrl.ny, ctrl.nu, ctrl.nz) == (3, 3, 3, 6)
    ws = getattr(ctrl._lib, f"{ctrl.name}_work_size")
    ws.restype = ctypes.c_size_t
    assert ctrl.abi["work"] == ws() > 0 and len(ctrl._work) == ws()  # the library's sizeof


def test_truncated_library_is_rebuilt_once(compiled_p3):
    lib = next((compiled_p3 / "lib").glob("*.so"))
    data = lib.read_bytes()
    lib.unlink()
    lib.write_bytes(data[:200])  # a linker killed mid-write, under the expected name
    ctrl = mac.load(compiled_p3)
    assert ctrl.library == lib and lib.stat().st_size == len(data)
    assert ctrl.mass_matrix(np.zeros(3)).shape == (3, 3)


def test_stale_library_under_the_expected_name_is_rebuilt(tmp_path, compiled_p3):
    from mac.compiler import compile_stages

    # another system of the same name (other gravity, so another digest and other torques)
    other_sys = write_system(tmp_path, {**PLANAR3, "gravity": [0, -1.0, 0]}, "other.yaml")
    other = tmp_path / "other"
    compile_stages(other_sys, other, log=lambda m: None)
    lib = next((compiled_p3 / "lib").glob("*.so"))
    lib.unlink()
    shutil.copyfile(next((other / "lib").glob("*.so")), lib)
    ctrl = mac.load(compiled_p3)
    assert ctrl.abi["digest"] == json.loads((compiled_p3 / "controller.json").read_text())["digest"]
    np.testing.assert_allclose(ctrl.gravity(np.zeros(3)), [377.685, 129.9825, 4.905], rtol=1e-12)


def test_parse_abi_keeps_text_fields_as_text():
    abi = build.parse_abi("mac 0.1.0; name p3; digest 0123456789; real float; nq 3; ny 3; nu 3; nw 3; nz 6; work 368")
    assert abi == {"mac": "0.1.0", "name": "p3", "digest": "0123456789", "real": "float", "nq": 3, "ny": 3,
                   "nu": 3, "nw": 3, "nz": 6, "work": 368}
