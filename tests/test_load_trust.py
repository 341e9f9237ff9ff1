"""Loading trusts nothing it can check (issue 24, items 3 and 8).

A damaged library is loaded in a subprocess (a crash must not take pytest down): a truncated,
zeroed or changed library in lib/ or lib/py/, or one without its build record, is rebuilt from
c/, never a signal, and a LoadError naming it where it cannot be rebuilt.  An edited or
malformed controller.json (loaded in this process: the checks come before anything is mapped)
is a one-line LoadError naming OUTDIR/controller.json and the key; an edited name builds no
stray library; loads while another process recompiles into the same folder never fail and
always give a self-consistent controller (what it reports is what its library was compiled
with).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT
from mac.build import build_record, record_problem

EXAMPLE = "puma560_3dof"

# loads OUT and steps it, prints "ok NQ R NX" or the LoadError's one line (exit 3); anything else: a traceback
LOADER = textwrap.dedent("""
    import sys
    import mac
    from mac.build import LoadError
    try:
        c = mac.load(sys.argv[1])
    except LoadError as exc:
        print(str(exc))
        sys.exit(3)
    import numpy as np
    x = np.zeros(c.nx)
    c.step_x(0.0, x, np.zeros((c.ny, max(c.relative_degree) + 1)))
    print("ok", c.nq, c.relative_degree, len(c.state_names))
""")


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    from mac.compiler import compile_stages

    out = tmp_path_factory.mktemp("trust") / "base"
    compile_stages(EXAMPLES / f"{EXAMPLE}.yaml", out, log=lambda m: None)
    return out


@pytest.fixture
def out(tmp_path, base) -> Path:
    dest = tmp_path / "out"
    shutil.copytree(base, dest, symlinks=True)
    return dest


def load_in_subprocess(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", LOADER, str(folder)], cwd=ROOT, text=True,
                          capture_output=True, timeout=300)


def _edit(folder: Path, change) -> None:
    p = folder / "controller.json"
    meta = json.loads(p.read_text())
    change(meta)
    p.write_text(json.dumps(meta, indent=1))


# ----------------------------------------------------------------------------- damaged libraries

def _flip_a_byte(lib: Path) -> None:
    data = bytearray(lib.read_bytes())
    data[len(data) // 3] ^= 0xFF  # inside the code: still a well-formed ELF file of its size
    lib.write_bytes(bytes(data))


DAMAGES = {
    "truncated": lambda lib: os.truncate(lib, 1000),
    "zeroed": lambda lib: lib.write_bytes(b"\0" * lib.stat().st_size),  # its size, no ELF header
    "byte flipped": _flip_a_byte,
    "record missing": lambda lib: build_record(lib).unlink(),
}


@pytest.mark.parametrize("damage", [d if d == "truncated" else pytest.param(d, marks=pytest.mark.slow)
                                    for d in sorted(DAMAGES)])  # the case in the fast tier
@pytest.mark.parametrize("where", ["lib", "lib/py"])
def test_damaged_library_is_rebuilt_not_a_signal(out, where, damage):
    lib = next((out / where).glob("*.so"))
    good = lib.read_bytes()
    DAMAGES[damage](lib)
    damaged = lib.read_bytes()
    r = load_in_subprocess(out)
    assert r.returncode == 0, (r.returncode, r.stdout, r.stderr[-2000:])
    assert r.stdout.startswith("ok 3")
    # rebuilt from c/ under its name
    assert lib.stat().st_size == len(good) and record_problem(lib) is None
    assert damage == "record missing" or lib.read_bytes() != damaged


def test_truncated_library_in_a_read_only_folder_is_a_load_error(out):
    """Where it cannot be rebuilt (lib/ read-only: a bind mount, as root ignores the mode)."""
    lib = next((out / "lib").glob("*.so"))
    os.truncate(lib, 1000)
    ro = 'mount --bind "$1" "$1" && mount -o remount,bind,ro "$1" && shift && exec "$@"'
    probe = subprocess.run(["unshare", "-rm", "sh", "-c", ro, "sh", str(out / "lib"), "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"no read-only bind mount here (unshare -rm: {probe.stderr.decode().strip()[:80]})")
    r = subprocess.run(["unshare", "-rm", "sh", "-c", ro, "sh", str(out / "lib"), sys.executable, "-c", LOADER,
                        str(out)], cwd=ROOT, text=True, capture_output=True, timeout=300)
    assert r.returncode == 3, (r.returncode, r.stdout, r.stderr[-2000:])
    assert r.stdout == (f"{out}: lib/{lib.name}: is damaged (truncated: its headers end past its 1000 B); "
                        "recompile the folder\n")
    assert lib.stat().st_size == 1000


# ----------------------------------------------------------------------------- edited controller.json

EDITS = {  # key: (change, words in the message)
    "relative_degree": (lambda m: m.update(relative_degree=[3, 2, 2]), "not what the library lib/_mac_puma560_3dof_"),
    "relative_degree-type": (lambda m: m.update(relative_degree="2"), "expected a list of 3 integers"),
    "state_names": (lambda m: m["state_names"].__setitem__(0, "theta[0]"), "the library"),
    "state_names-type": (lambda m: m.update(state_names=[1, 2, 3, 4, 5, 6]), "expected a list of 6 strings"),
    "status": (lambda m: m["status"].update(SINGULAR=64), "the library"),
    "arms": (lambda m: m.update(arms=["left"]), "not what the library"),
    "hold_compensation": (lambda m: m.update(hold_compensation=True), "not what the library"),
    "hold_compensation-type": (lambda m: m.update(hold_compensation="yes"), "expected true or false"),
    "model_functions": (lambda m: m.update(model_functions=[]), "expected an object"),
    "model_functions-missing": (lambda m: m.pop("model_functions"), "missing"),
    "model_functions-edited": (lambda m: m["model_functions"].pop(next(iter(m["model_functions"]))),
                               "the library"),
    "law": (lambda m: m.update(law="direct"), "was compiled without it"),
    "nq-value": (lambda m: m.update(nq=2), "the library lib/_mac_puma560_3dof_"),
    "digest": (lambda m: m.update(digest="0" * 64), "the library lib/_mac_puma560_3dof_"),
    "law-unknown": (lambda m: m.update(law="fuzzy"), "expected absent (a feedback-linearizing law) or 'direct'"),
    "nq": (lambda m: m.update(nq="3"), "expected an integer"),
    "state_names-missing": (lambda m: m.pop("state_names"), "missing"),
    "extra": (lambda m: m.update(gains=[1, 2]), "not written by mac"),
}


def load_error(folder: Path) -> str:
    """The LoadError of loading `folder` (in this process: nothing here can crash it), one line."""
    import mac
    from mac.build import LoadError

    with pytest.raises(LoadError) as info:
        mac.load(folder)
    assert info.value.folder == folder
    line = str(info.value)
    assert "\n" not in line
    return line


@pytest.mark.parametrize("case", sorted(EDITS))
def test_edited_controller_json_is_one_line_naming_the_key(out, case):
    change, words = EDITS[case]
    _edit(out, change)
    line = load_error(out)
    key = case.split("-")[0] if case != "extra" else "gains"
    assert line.startswith(f"{out / 'controller.json'}: {key}: ") and line.endswith("; recompile the folder"), line
    assert words in line, line


# explicit ids: a pytest before 9.2 names a test by its whole string parameter, and the
# 200 kB name in PYTEST_CURRENT_TEST (over Linux's 128 KiB per string) fails every exec
@pytest.mark.parametrize("text, words", [
    pytest.param("[" * 100_000 + "]" * 100_000, "nested deeper than 16 levels", id="deep-list"),
    pytest.param('{"a": ' * 5000 + "1" + "}" * 5000, "nested deeper than 16 levels", id="deep-object"),
    pytest.param("{not json", "not JSON", id="not-json"),
    pytest.param("[1, 2]", "expected a JSON object", id="list"),
    pytest.param("", "not JSON", id="empty"),
    pytest.param('{"name": "\udc80"}', "is not UTF-8", id="surrogate"),
])
def test_malformed_controller_json(out, text, words):
    (out / "controller.json").write_text(text, errors="surrogateescape")
    line = load_error(out)
    assert line.startswith(f"{out / 'controller.json'}: <top level>: ") and words in line, line


def test_huge_controller_json_is_refused_unread(out):
    with open(out / "controller.json", "ab") as f:
        f.truncate(64 << 20)
    assert "is larger than 1 MiB" in load_error(out)


@pytest.mark.parametrize("name", ["other", "puma560", "../x", "puma560_3dof_model"])
def test_edited_name_builds_no_stray_library(out, name):
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    _edit(out, lambda m: m.update(name=name))
    shutil.rmtree(out / "lib")  # a load that trusted the name would build lib/_mac_<name>_*.so
    assert load_error(out).startswith(f"{out / 'controller.json'}: name: ")
    assert not (out / "lib").exists()
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == [p for p in before if p.parts[0] != "lib"]


def test_missing_controller_json_is_file_not_found(out):
    import mac

    (out / "controller.json").unlink()
    with pytest.raises(FileNotFoundError, match="holds no compiled controller"):
        mac.load(out)


# ----------------------------------------------------------------------------- loads during recompiles

RECOMPILER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    import mac.compiler
    from mac.compiler import compile_stages
    text, out, until = Path(sys.argv[1]).read_text(), Path(sys.argv[2]), time.monotonic() + float(sys.argv[3])
    if sys.argv[4] == "rename":  # a file system without renameat2(RENAME_EXCHANGE): renamed aside first
        mac.compiler._exchange = lambda a, b: False
    i = 0
    while time.monotonic() < until:
        system = out.parent / f"gain{i % 7}.yaml"  # another gain: another digest, other C
        system.write_text(text.replace("omega_n: 20.0", f"omega_n: {20.5 + i % 7}"))
        compile_stages(system, out, log=lambda m: None)
        i += 1
    print(i)
""")


@pytest.mark.slow
@pytest.mark.parametrize("swap, seconds", [("exchange", 20.0), ("rename", 10.0)])
def test_loads_during_recompiles_never_fail_and_are_self_consistent(out, swap, seconds):
    import ctypes

    import mac
    from mac.build import parse_abi
    from mac.emit import meta_digests

    proc = subprocess.Popen([sys.executable, "-c", RECOMPILER, str(EXAMPLES / f"{EXAMPLE}.yaml"), str(out),
                             str(seconds), swap], cwd=ROOT, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    loads, failures, digests = 0, [], set()
    try:
        while proc.poll() is None:
            try:
                c = mac.load(out)
            except Exception as exc:  # noqa: BLE001 - counting every kind
                failures.append(f"{type(exc).__name__}: {exc}")
                continue
            loads += 1
            # self-consistent: what it reports is what its library was compiled with
            abi = c._lib[f"{c.name}_abi"]
            abi.restype = ctypes.c_char_p
            assert parse_abi(abi().decode())["digest"] == c.meta["digest"] == c.abi["digest"]
            assert c.library_meta == meta_digests(c.meta)
            assert c.relative_degree == tuple(c.meta["relative_degree"]) and c.nx == len(c.state_names)
            digests.add(c.meta["digest"])
    finally:
        stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr[-2000:]
    recompiles = int(stdout.split()[-1])
    assert recompiles >= 2 and len(digests) >= 2, (recompiles, digests)
    assert failures == [], f"{len(failures)} of {loads + len(failures)} loads failed: {failures[:3]}"
