"""Stage 6, build: compile the generated C and load it into Python.

The sources of ``OUTDIR/c/`` are compiled once with the firmware flags (C99, ``-Wall -Wextra
-Wpedantic -Werror``) and linked twice: into a plain shared library,
``OUTDIR/lib/_mac_<name>_<hash>.so`` (bound with :mod:`ctypes` for the model functions and
the checks), and with ``csrc/mac_pyext.c`` into the controller's CPython extension,
``OUTDIR/lib/py/_macx_<name>_<hash>.<abi>.so`` (the hot calls: ``step``, ``step_x``,
``step_many``, ``alpha``, ``beta``, ``transform``).  Both are named by the hash of what went
into them, so two different builds never share a name inside one process (``dlopen`` and
the import system cache by path and name).

Why the C API by hand, not a library (measured on a UR5 ``step``, this 2-core machine, the
extra cost of one call from Python over the C tick, best of several runs; docs/python.md):
ctypes (mac 0.1) +15 us; cffi's API mode +2.4 us with one ``ffi.from_buffer`` per array
and no checks, +5.5 us with the shape and dtype checks in Python; Cython 3.3 with typed
memoryviews +1.3 to +1.7 us (a buffer acquisition per argument), 30,700 lines of C per
controller and 4.5 s to compile them on every ``mac compile``; the C API with
``METH_FASTCALL`` +0.15 to +0.26 us, checks included, from a 620-line wrapper compiled in
0.5 s that needs only Python's and NumPy's headers.  (Cython reaches the C API's cost
only by calling NumPy's C API itself, i.e. the same code in another syntax plus a build
dependency.)  NumPy is a dependency already: nothing is added to pyproject.toml.

:class:`Controller` does not trust ``controller.json``: the library reports its own identity
and sizes (``<name>_abi()``), every field is compared with the JSON, and the buffers passed to
C are sized by the library; the extension's ``abi()`` must equal the library's.  Every other
key of controller.json is read with bounds (:func:`read_meta`: size, nesting, types) and
checked against the sha256 per key that the library's ``<name>_meta()`` reports.  A library
or extension that is damaged (:func:`elf_problem`, checked before it is mapped), does not
load or does not match is rebuilt once from ``OUTDIR/c/``; a folder that still disagrees
raises :class:`LoadError`.  A load that a concurrent compile's swap of the folder cut in two
starts over on the new folder (docs/python.md, "What loading checks").
"""
from __future__ import annotations

import contextlib
import ctypes
import fcntl
import hashlib
import json
import os
import re
import shlex
import shutil
import stat
import subprocess
import struct
import sys
import sysconfig
import tempfile
import time
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

from .errors import BuildError, DescribeError
from .files import CSRC

__all__ = ["BuildError", "CFLAGS", "build_shared", "check_cross_toolchain", "compiler_command", "Controller",
           "driver_defines", "load", "optimize_flag", "LoadError", "MissingTool", "OutputError", "output_lock", "Plan",
           "PlanError", "target_cflags"]

CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]


def target_cflags(target: str, opt: str = "-O2") -> list[str]:
    """The firmware flags (CFLAGS) for a cross target of TARGETS, at optimization `opt`."""
    return [*TARGETS[target], *(f for f in CFLAGS if not f.startswith("-O")), opt]


def optimize_flag(meta: dict) -> str:
    """The cross build's optimization flag for a folder's controller.json: -O2, or -Os where
    it names ``optimize: size`` (codegen.optimize; speed folders do not name it)."""
    return {"speed": "-O2", "size": "-Os"}[meta.get("optimize", "speed")]


def driver_defines(name: str) -> list[str]:
    """-D flags that point the drivers in csrc/ (bench, fuzz, firmware main) at controller `name`."""
    return [f"-DMAC_BENCH_NAME={name}", f"-DMAC_BENCH_UPPER={name.upper()}", f'-DMAC_BENCH_HEADER="{name}.h"']


class MissingTool(DescribeError):
    """A program mac needs is not installed (a missing prerequisite: exit 2 in the CLI).

    Parameters
    ----------
    tool : str
        What was looked for, as the user wrote it (``CC=gcc-13``, ``arm-none-eabi-gcc``).
    expected : str
        Why it is needed and how to get it.
    """

    def __init__(self, tool: str, expected: str) -> None:
        super().__init__(tool, "", expected)
        # one line "TOOL: what to do"; there is no key path inside a file to name
        self.args = (f"{tool}: {expected}",)

    def __str__(self) -> str:
        return self.args[0]


class OutputError(DescribeError):
    """An output folder mac must not or cannot write (exit 2 in the CLI).

    Parameters
    ----------
    path : path
        The output folder as the user gave it.
    expected : str
        What is wrong and what was expected.
    """

    def __init__(self, path: str | os.PathLike, expected: str) -> None:
        super().__init__(str(path), "output folder", expected)


class LoadError(DescribeError):
    """A controller folder whose library and ``controller.json`` disagree, or that holds none.

    Parameters
    ----------
    folder : path
        The controller folder.
    field : str
        The field that differs (``nq``, ``digest``, ...) or the file that is unusable.
    expected : str
        Both values and what to do.
    """

    def __init__(self, folder: str | os.PathLike, field: str, expected: str) -> None:
        super().__init__(str(folder), field, expected)
        self.folder, self.field = Path(folder), field


def compiler_command() -> list[str]:
    """The C compiler as a command: $CC split as a shell would (``CC="ccache gcc"``,
    ``CC="gcc -m64"``, as make runs it), else cc, else gcc.

    Raises
    ------
    MissingTool
        $CC cannot be split or its program is not found, or there is no cc/gcc.
    """
    cc = os.environ.get("CC", "").strip()
    if not cc:
        for name in ("cc", "gcc"):
            if shutil.which(name):
                return [name]
        raise MissingTool("cc", "no C compiler found (cc, gcc): install one (apt-get install gcc) or set CC")
    try:
        argv = shlex.split(cc)
    except ValueError as exc:
        raise MissingTool(f"CC={cc}", f"cannot be split into words ({exc}); expected a compiler "
                                      "command such as CC=gcc or CC='ccache gcc'") from None
    if not argv or shutil.which(argv[0]) is None:
        where = "no such executable" if argv and os.sep in argv[0] else "no such program on PATH"
        raise MissingTool(f"CC={cc}", f"not found ({where}: {argv[0] if argv else cc!r}); expected an "
                                      "installed C compiler, e.g. CC=gcc or CC='ccache gcc', or CC unset")
    return argv


def run_compiler(cmd: Sequence[str], folder: Path, cwd: Path | None = None) -> None:
    """Run a compiler command (in `cwd`, default `folder`); raise :class:`BuildError` naming
    `folder` with its stderr on failure (:class:`MissingTool` if its program does not exist)."""
    try:
        r = subprocess.run([str(c) for c in cmd], cwd=cwd or folder, capture_output=True, text=True)
    except FileNotFoundError:
        raise MissingTool(str(cmd[0]), "not found on PATH (needed to compile the generated C)") from None
    if r.returncode != 0:
        raise BuildError(cmd, folder, r.stderr + r.stdout)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's live process
    return True


@contextlib.contextmanager
def output_lock(outdir: str | os.PathLike, log: Callable[[str], None] | None = None) -> Iterator[Path]:
    """Hold the lock of output folder `outdir`: ``fcntl.flock`` on ``.NAME.lock`` beside it.

    Every compile into `outdir` (and every cross compile inside it) writes under this lock,
    so concurrent compiles are serialized and the folder is always one complete output.  The
    holder removes the lock file before it releases the lock; a waiter that then wakes up on
    the removed file starts over on the new one, so no lock file is left behind.

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    OutputError
        The lock file cannot be created (read-only or foreign parent folder).
    """
    outdir = Path(outdir)
    path = outdir.parent / f".{outdir.name}.lock"
    waited = False
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            raise OutputError(outdir, f"cannot write in {outdir.parent}: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if log and not waited:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
                log(f"waiting for the compile into {outdir} that holds {path} (pid {holder})")
                waited = True
            fcntl.flock(fd, fcntl.LOCK_EX)
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the previous holder removed this file: lock the current one
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)
        os.close(fd)


EXT_SOURCE = CSRC / "mac_pyext.c"
#: flags of the extension's own wrapper (Python's and NumPy's headers are not -Wpedantic clean;
#: the controller's objects keep the firmware flags, CFLAGS)
EXT_CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-fno-strict-aliasing"]


def _sources_hash(cdir: Path) -> "hashlib._Hash":
    h = hashlib.sha256()
    for p in sorted(Path(cdir).iterdir()):
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    return h


def extension_paths(cdir: Path, libdir: Path, name: str) -> tuple[str, Path]:
    """The module name and file of the controller's CPython extension: ``_macx_<name>_<hash>``
    in ``libdir/py/``, the hash over the sources of `cdir`, the wrapper (csrc/mac_pyext.c,
    mac_driver.h), the interpreter's ABI tag and NumPy's version, so that a module name is
    never reused for different code within one process (imports and ``dlopen`` cache)."""
    h = _sources_hash(cdir)
    for p in (EXT_SOURCE, CSRC / "mac_driver.h"):
        h.update(p.read_bytes())
    h.update(f"{sysconfig.get_config_var('EXT_SUFFIX')};numpy {np.__version__};{EXT_CFLAGS}".encode())
    module = f"_macx_{name}_{h.hexdigest()[:16]}"
    return module, Path(libdir) / "py" / (module + (sysconfig.get_config_var("EXT_SUFFIX") or ".so"))


def _real_type(cdir: Path, name: str) -> str:
    m = re.search(rf"typedef (float|double) {name}_real;", (Path(cdir) / f"{name}.h").read_text())
    if not m:
        raise BuildError(["(read)", str(Path(cdir) / f"{name}.h")], Path(cdir), f"no typedef of {name}_real")
    return m.group(1)


def _link_to(out: Path, link: Callable[[Path], None]) -> None:
    """Link to a temporary name and rename: a killed or failed link never leaves a truncated
    file under the name that the next load would trust."""
    out.parent.mkdir(parents=True, exist_ok=True)
    for stale in out.parent.glob(".*.so.*.tmp"):  # a linker killed mid-write
        pid = stale.name.rsplit(".", 2)[-2]
        if pid.isdigit() and not _pid_alive(int(pid)):
            stale.unlink(missing_ok=True)
    tmp = out.parent / f".{out.name}.{os.getpid()}.tmp"
    rec = out.parent / f".{out.name}.sha256.{os.getpid()}.tmp"
    try:
        link(tmp.resolve())
        size, digest = _file_sha256(tmp)
        rec.write_text(f"{size} {digest}\n")
        os.replace(tmp, out)
        os.replace(rec, build_record(out))
    finally:
        tmp.unlink(missing_ok=True)
        rec.unlink(missing_ok=True)


def build_record(lib: Path) -> Path:
    """``.<file>.sha256`` beside a built library: its size and sha256 as the build wrote it
    (checked before every load: :func:`record_problem`)."""
    return Path(lib).with_name(f".{Path(lib).name}.sha256")


def _file_sha256(path: Path) -> tuple[int, str]:
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
            size += len(block)
    return size, h.hexdigest()


def record_problem(lib: Path, actual: Path | None = None) -> str | None:
    """How library `lib` (or its copy `actual`) differs from what its build recorded
    (:func:`build_record`: size, sha256), None if it does not."""
    try:
        with open(build_record(lib), "rb") as f:
            words = f.read(200).decode(errors="replace").split()
    except FileNotFoundError:
        return f"no build record {build_record(lib).name} beside it"
    except OSError as exc:
        return f"its build record cannot be read: {exc.strerror}"
    if len(words) != 2 or not words[0].isdigit() or not re.fullmatch(r"[0-9a-f]{64}", words[1]):
        return f"its build record {build_record(lib).name} is not 'SIZE SHA256'"
    try:
        size = os.stat(actual or lib).st_size
        if size != int(words[0]):
            return f"{size} B, its build wrote {words[0]} B"
        if _file_sha256(actual or lib)[1] != words[1]:
            return "its sha256 is not the one its build recorded"
    except OSError as exc:
        return f"cannot be read: {exc.strerror}"
    return None


def build_shared(cdir: Path, libdir: Path, name: str, extra_flags: Sequence[str] = (),
                 extension: bool = True) -> Path:
    """Compile every ``.c`` of `cdir` into a shared library in `libdir`, and (`extension`) the
    controller's CPython extension into ``libdir/py/`` from the same objects.

    The sources are compiled once with the firmware flags (CFLAGS); the library (for
    ctypes: the model functions) and the extension (csrc/mac_pyext.c, the hot calls) are
    linked from those objects, so both run the same machine code.

    Returns
    -------
    Path
        ``libdir/_mac_<name>_<hash>.so``.
    """
    cdir, libdir = Path(cdir), Path(libdir)
    sources = sorted(cdir.glob("*.c"))
    out = libdir / f"_mac_{name}_{_sources_hash(cdir).hexdigest()[:16]}.so"
    module, ext = extension_paths(cdir, libdir, name)
    need_lib, need_ext = not out.exists(), extension and not ext.exists()
    if not (need_lib or need_ext):
        return out
    libdir.mkdir(parents=True, exist_ok=True)
    cc = compiler_command()
    with tempfile.TemporaryDirectory(prefix="mac-obj-") as tmpdir:
        objdir = Path(tmpdir)
        run_compiler([*cc, *CFLAGS, *extra_flags, "-fPIC", "-c", *[s.resolve() for s in sources]], cdir, cwd=objdir)
        objs = [objdir / (s.stem + ".o") for s in sources]
        if need_lib:
            _link_to(out, lambda tmp: run_compiler([*cc, *CFLAGS, *extra_flags, "-fPIC", "-shared", "-o", tmp,
                                                    *objs, "-lm"], cdir, cwd=objdir))
        if need_ext:
            inc = [sysconfig.get_paths()["include"], np.get_include(), cdir.resolve(), CSRC]
            if not (Path(inc[0]) / "Python.h").is_file():
                raise MissingTool("Python.h", f"not found in {inc[0]} (the controller's Python extension needs "
                                              "the interpreter's headers): apt-get install python3-dev")
            flag = "1" if _real_type(cdir, name) == "float" else "0"
            wrapper = objdir / "mac_pyext.o"
            run_compiler([*cc, *EXT_CFLAGS, "-fPIC", *[f"-I{i}" for i in inc], *driver_defines(name),
                          f"-DMAC_PY_MODULE={module}", f"-DMAC_PY_FLOAT={flag}", "-c", EXT_SOURCE, "-o", wrapper],
                         cdir, cwd=objdir)
            _link_to(ext, lambda tmp: run_compiler([*cc, "-shared", "-o", tmp, wrapper, *objs, "-lm"], cdir, cwd=objdir))
    return out


_EXTENSIONS: dict[Path, object] = {}  # loaded extension modules by file (a module loads once)


def import_extension(path: Path, module: str):
    """Import the extension file `path` as `module` (not entered in sys.modules: each
    controller build has its own name, and nothing imports it by name)."""
    import importlib.machinery
    import importlib.util

    key = Path(path).resolve()
    if key not in _EXTENSIONS:
        loader = importlib.machinery.ExtensionFileLoader(module, str(key))
        spec = importlib.util.spec_from_file_location(module, str(key), loader=loader)
        mod = importlib.util.module_from_spec(spec)
        loader.exec_module(mod)
        _EXTENSIONS[key] = mod
    return _EXTENSIONS[key]


# ----------------------------------------------------------------------------- what a load checks

#: controller.json is refused unread past this size, and past this nesting (mac writes ~10 kB, depth 5)
META_MAX_BYTES = 1 << 20
META_MAX_DEPTH = 16
#: loads of a folder that a compile is swapping: how often one starts over (~1.5 s in all)
_LOAD_ATTEMPTS = 40

_C_NAME = re.compile(r"[A-Za-z_]\w*")


def _meta_error(outdir: Path, key: str, expected: str) -> "LoadError":
    """A LoadError naming ``OUTDIR/controller.json`` and the key (its folder stays OUTDIR)."""
    err = LoadError(Path(outdir) / "controller.json", key, expected)
    err.folder = Path(outdir)
    return err


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _list_of(check, n: int | None = None):
    return lambda v: isinstance(v, list) and (n is None or len(v) == n) and all(check(x) for x in v)


def _dict_of(check):
    return lambda v: isinstance(v, dict) and all(isinstance(k, str) and check(x) for k, x in v.items())


def _meta_schema(meta: dict) -> dict:
    """key -> (check, what it must hold) for every key mac writes into controller.json."""
    size = lambda v: _is_int(v) and 0 <= v <= 1_000_000
    ny, nx = (meta.get(k) if size(meta.get(k)) else None for k in ("ny", "nx"))
    schema = {
        "mac_version": (lambda v: isinstance(v, str), "a version string"),
        "name": (lambda v: isinstance(v, str) and bool(_C_NAME.fullmatch(v)), "a C identifier"),
        "digest": (lambda v: isinstance(v, str) and bool(re.fullmatch(r"[0-9a-f]{64}", v)), "a sha256 (64 hex digits)"),
        "real": (lambda v: v in ("double", "float"), "'double' or 'float'"),
        "source": (lambda v: v is None or isinstance(v, str), "a file name or null"),
        **{k: (size, "an integer from 0 to 1000000") for k in ("nq", "ny", "nu", "nw", "nz", "nx", "nref", "nmeas")},
        # 0: the sliding laws' normal force f_n (a direct law's output of relative degree 0)
        "relative_degree": (_list_of(lambda r: _is_int(r) and 0 <= r <= 16, ny),
                            f"a list of {ny if ny is not None else 'ny'} integers from 0 to 16"),
        "state_names": (_list_of(lambda x: isinstance(x, str), nx),
                        f"a list of {nx if nx is not None else 'nx'} strings"),
        "hold_compensation": (lambda v: isinstance(v, bool), "true or false"),
        "arms": (lambda v: _list_of(lambda x: isinstance(x, str))(v) and len(v) > 0, "a non-empty list of arm names"),
        "status": (lambda v: _dict_of(_is_int)(v) and len(v) > 0, "an object of status names and their bits"),
        "model_functions": (lambda v: _dict_of(lambda x: isinstance(x, dict))(v)
                            and all(isinstance(k, str) and _C_NAME.fullmatch(k) for k in v),
                            "an object of the model functions' names (C identifiers) and sizes"),
        "instructions": (_dict_of(_is_int), "an object of function names and instruction counts"),
    }
    optional = {
        "law": (lambda v: v == "direct", "absent (a feedback-linearizing law) or 'direct' (a sliding-mode law)"),
        "optimize": (lambda v: v == "size", "absent (codegen.optimize speed) or 'size'"),
        "nv": (size, "an integer from 0 to 1000000 (leader_follower only)"),
        "leader": (lambda v: isinstance(v, str), "an arm name (leader_follower only)"),
        "ns": (size, "an integer from 0 to 1000000 (a direct law's state size)"),
        "state0": (_list_of(_is_number, meta.get("ns") if size(meta.get("ns")) else None),
                   "a list of ns numbers (a direct law's initial state)"),
    }
    return {k: (c, w, True) for k, (c, w) in schema.items()} | {k: (c, w, False) for k, (c, w) in optional.items()}


def _short(value) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + "..."


def read_meta(outdir: str | os.PathLike) -> dict:
    """``OUTDIR/controller.json`` read with bounds (size, nesting) and checked key by key:
    the types and sizes mac writes, no key missing, none added.

    Raises
    ------
    FileNotFoundError
        There is no controller.json.
    LoadError
        One line naming OUTDIR/controller.json, the key and what it must hold.
    """
    outdir = Path(outdir)
    path = outdir / "controller.json"
    fail = lambda key, expected: _meta_error(outdir, key, expected)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC | os.O_NONBLOCK)
    except FileNotFoundError:
        raise FileNotFoundError(f"{outdir} holds no compiled controller (controller.json missing)") from None
    except OSError as exc:
        raise fail("", f"cannot be read ({exc.strerror}); recompile the folder") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise fail("", "is not a regular file; recompile the folder")
        if st.st_size > META_MAX_BYTES:
            raise fail("", f"is larger than {META_MAX_BYTES >> 20} MiB ({st.st_size} B): not written by "
                           "mac; recompile the folder")
        data = os.read(fd, META_MAX_BYTES + 1)
    finally:
        os.close(fd)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail("", f"is not UTF-8 (byte {exc.start}); recompile the folder") from None
    depth = deepest = 0
    for ch in re.findall(r"[\[\]{}]", re.sub(r'"(?:[^"\\]|\\.)*"', "", text)):
        depth += 1 if ch in "[{" else -1
        deepest = max(deepest, depth)
        if deepest > META_MAX_DEPTH:
            raise fail("", f"nested deeper than {META_MAX_DEPTH} levels: not written by mac; recompile the folder")
    try:
        meta = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise fail("", f"not JSON ({str(exc).splitlines()[0][:120]}); recompile the folder") from None
    if not isinstance(meta, dict):
        raise fail("", f"expected a JSON object, got {type(meta).__name__}; recompile the folder")
    schema = _meta_schema(meta)
    for key in meta:
        if key not in schema:
            raise fail(key, f"not written by mac (controller.json holds only {', '.join(sorted(schema))}); "
                            "recompile the folder")
    for key, (check, what, required) in schema.items():
        if key not in meta:
            if required:
                raise fail(key, f"missing, expected {what}; recompile the folder")
            continue
        if not check(meta[key]):
            raise fail(key, f"expected {what}, got {_short(meta[key])}; recompile the folder")
    # which optional keys belong together (nv and leader; law, ns and state0) is checked with
    # every other value against the library (Controller._check_meta_digests)
    return meta


def _c_name(cdir: Path) -> str | None:
    """The controller whose sources `cdir` holds: the one NAME with ``NAME_runtime.c`` and
    ``NAME.h`` (None if none or several)."""
    try:
        names = [p.name[:-len("_runtime.c")] for p in Path(cdir).iterdir() if p.name.endswith("_runtime.c")]
    except OSError:
        return None
    names = [n for n in names if _C_NAME.fullmatch(n) and (Path(cdir) / f"{n}.h").is_file()]
    return names[0] if len(names) == 1 else None


def _generation(outdir: Path) -> tuple[int, int, int] | None:
    """The identity of the folder now at `outdir` (a compile swaps in a new one), None if absent:
    its inode and change time (a rename changes it, and a deleted generation's inode may be
    reused by a later one)."""
    try:
        st = os.stat(outdir)
    except OSError:
        return None
    return st.st_dev, st.st_ino, st.st_ctime_ns


def _swapping(outdir: Path, generation) -> bool:
    """Whether a compile swapped `outdir` since `generation`, or holds its :func:`output_lock`
    now (an in-place install, or the moment between two renames where no atomic exchange
    exists); a lock file that a killed compile left is not held."""
    if _generation(outdir) != generation:
        return True
    try:
        fd = os.open(outdir.parent / f".{outdir.name}.lock", os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return False
    finally:
        os.close(fd)  # (releases the probe's lock)
    return False


class _Swapped(OSError):
    """A load saw two generations of a folder (a compile swapped it): start over."""

    def __init__(self, first: "LoadError") -> None:
        super().__init__(str(first))
        self.first = first


def elf_problem(path: str | os.PathLike) -> str | None:
    """What makes `path` unsafe to ``dlopen`` (None if nothing): not an ELF shared object for
    this machine, or a header, program segment or section table past the end of the file (a
    truncated library would be mapped past its end: SIGBUS, not an error)."""
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            head = f.read(64)
            if len(head) < 52 or head[:4] != b"\x7fELF":
                return f"not an ELF file, {size} B"
            wide = sys.maxsize > 2 ** 32
            if head[4] != (2 if wide else 1) or head[5] != (1 if sys.byteorder == "little" else 2):
                return "an ELF file of another word size or byte order"
            e = "<" if head[5] == 1 else ">"
            if struct.unpack_from(e + "H", head, 16)[0] != 3:
                return "an ELF file that is not a shared object"
            if wide:
                phoff, shoff = struct.unpack_from(e + "QQ", head, 32)
                phent, phnum, shent, shnum = struct.unpack_from(e + "HHHH", head, 54)
            else:
                phoff, shoff = struct.unpack_from(e + "II", head, 28)
                phent, phnum, shent, shnum = struct.unpack_from(e + "HHHH", head, 42)
            if phoff + phent * phnum > size or shoff + shent * shnum > size:
                return f"truncated: its headers end past its {size} B"
            f.seek(phoff)
            table = f.read(phent * phnum)
            for i in range(phnum):
                if wide:
                    ptype, = struct.unpack_from(e + "I", table, i * phent)
                    offset, = struct.unpack_from(e + "Q", table, i * phent + 8)
                    filesz, = struct.unpack_from(e + "Q", table, i * phent + 32)
                else:
                    ptype, offset = struct.unpack_from(e + "II", table, i * phent)
                    filesz, = struct.unpack_from(e + "I", table, i * phent + 16)
                if ptype == 1 and offset + filesz > size:  # PT_LOAD
                    return f"truncated: a segment ends at {offset + filesz} B, the file at {size} B"
    except OSError as exc:
        return f"cannot be read: {exc.strerror}"
    except struct.error:
        return "truncated ELF headers"
    return None


class Controller:
    """The compiled controller of an output folder, behind the methods of the contract.

    Parameters
    ----------
    outdir : path
        A folder written by :func:`mac.compile` (``c/``, ``lib/``, ``controller.json``).

    Notes
    -----
    Model methods (``mass_matrix``, ``bias``, ``gravity``, ``output``, ``output_jacobian``,
    ``output_drift``, ``tip_pose``) call the generated C of ``<name>_model.c``;
    ``alpha``, ``beta``, ``transform`` and ``step`` call the runtime.  ``last_status`` holds
    the status bits of the last runtime call (0 = ok; see ``status_codes``); on a non-finite
    input or a singular output map alpha, beta and z come back as zeros with the bit set.

    ``controller.json`` is not trusted: it is read with bounds and checked key by key
    (:func:`read_meta`); the library's ``<name>_abi()`` (mac version, name, description
    digest, real type, nq, ny, nu, nw, nz, work size) must equal it field by field and its
    ``<name>_meta()`` (a sha256 per key) every other key; every buffer handed to C is sized by
    the library (``abi``; the CasADi model functions' own ``*_work`` and ``*_sparsity_*``).
    A load that a compile's swap of the folder cut in two starts over (bounded).

    Raises
    ------
    LoadError
        controller.json is malformed (naming OUTDIR/controller.json and the key), or the
        folder is inconsistent even after one rebuild of its library.
    FileNotFoundError
        The folder holds no ``controller.json``.
    """

    def __init__(self, outdir: str | os.PathLike) -> None:
        self.outdir = Path(outdir)
        # a compile into this folder swaps in a new generation atomically and deletes the old
        # one: a load that read part of one and part of the next, or found the old one's files
        # going, starts over on the current one (bounded; _swapping tells a swap from damage)
        for attempt in range(_LOAD_ATTEMPTS):
            generation = _generation(self.outdir)
            try:
                self._load(generation)
                return
            except (LoadError, OSError) as exc:
                if attempt + 1 == _LOAD_ATTEMPTS or not _swapping(self.outdir, generation):
                    raise (exc.first if isinstance(exc, _Swapped) else exc) from None
            time.sleep(min(0.005 * (attempt + 1), 0.1))

    def _load(self, generation) -> None:
        self._generation = generation  # the folder's identity before anything was read
        self.meta = read_meta(self.outdir)
        name = self.meta["name"]
        found = _c_name(self.outdir / "c")
        if found != name:  # before anything is built: an edited name must not build a library
            raise _meta_error(self.outdir, "name", f"controller.json says {name!r}, but c/ holds the "
                              + (f"controller {found!r}" if found else "sources of no controller")
                              + "; recompile the folder")
        m = self.meta
        self.name = name
        self._lib, self.abi, self.library = self._open_library()
        self._check_meta_digests()
        # the library's sizes, not the JSON's, size every buffer handed to C (they are equal here)
        self.nq, self.ny, self.nu, self.nw, self.nz = (self.abi[k] for k in ("nq", "ny", "nu", "nw", "nz"))
        self.nx, self.nref, self.nmeas = (self.abi[k] for k in ("nx", "nref", "nmeas"))
        #: channels of the linear system, beta's columns: ny, or both arms' for leader_follower
        self.nv: int = self.abi.get("nv", self.ny)
        #: leader_follower: the arm that tracks the references (None for the other laws)
        self.leader: str | None = self.meta.get("leader")
        self.relative_degree: tuple[int, ...] = tuple(int(r) for r in m["relative_degree"])
        self.state_names: list[str] = list(m["state_names"])
        if len(self.relative_degree) != self.ny or len(self.state_names) != self.nx:
            raise LoadError(self.outdir, "relative_degree", "controller.json's relative degrees or state "
                                                            "names do not fit the library's sizes; recompile")
        self.status_codes = m["status"]
        #: the step extrapolates by half a tick (controller.hold_compensation): call it once per tick
        self.hold_compensation = bool(m.get("hold_compensation", False))
        self.arms = m["arms"]
        #: a direct law (variable_structure, adaptive_sliding_mode): u straight from the state,
        #: not alpha + beta v; its persistent state is ``state`` (ns values)
        self.direct = m.get("law") == "direct"
        self.ns: int = int(self.abi.get("ns", 0))
        self._real = ctypes.c_float if self.abi["real"] == "float" else ctypes.c_double
        self._np = np.float32 if self.abi["real"] == "float" else np.float64
        # the hot calls go through the extension; its Work object owns this controller's
        # work struct (ctypes sees the same bytes: _work)
        self._ext, self.extension = self._open_extension()
        self._x = self._ext.Work()
        self._work = (ctypes.c_char * self.abi["work"]).from_address(self._x.address)
        # <name>_step exists for relative-degree-2 torque laws only; step_x for every law
        self._has_step = bool(self._ext.has_step)
        if self._has_step != (getattr(self._lib, f"{self.name}_step", None) is not None):
            raise LoadError(self.outdir, "step", "the extension and the library disagree on <name>_step; "
                                                 "recompile the folder")
        R = ctypes.POINTER(self._real)
        # the library's runtime entry points stay callable through ctypes (on _work), typed
        for fname, args, res in (("init", [], None), ("conditioning", [], self._real),
                                 ("step", [self._real, R, R, R, R, R, R], ctypes.c_int),
                                 ("step_x", [self._real, R, R, R, R], ctypes.c_int),
                                 ("feedback_x", [R, R, R, R], ctypes.c_int)):
            f = getattr(self._lib, f"{self.name}_{fname}", None)
            if f is not None:
                f.argtypes, f.restype = [ctypes.c_void_p, *args], res
        self._model: dict[str, tuple] = {}
        for fname in m["model_functions"]:
            info = self._casadi_sizes(fname)
            f = getattr(self._lib, fname)
            f.restype = ctypes.c_int
            f.argtypes = [ctypes.POINTER(R), ctypes.POINTER(R), ctypes.POINTER(ctypes.c_int), R, ctypes.c_int]
            iw = (ctypes.c_int * max(info["sz_iw"], 1))()
            w = (self._real * max(info["sz_w"], 1))()
            self._model[fname[len(self.name) + 1:]] = (f, info, iw, w)
        self.reset()

    # ------------------------------------------------------------------ loading
    def _open_library(self) -> tuple[ctypes.CDLL, dict, Path]:
        """Build (if missing), load and check the library against controller.json.

        A library that does not load, has no ``<name>_abi`` or disagrees with the JSON is
        deleted and rebuilt from ``c/`` once (a stale or truncated file under the expected
        name); if the rebuilt one still fails, the folder itself is inconsistent."""
        cdir, libdir = self.outdir / "c", self.outdir / "lib"
        lib = build_shared(cdir, libdir, self.name)
        for attempt in (1, 2):
            handle = None
            try:
                damage = elf_problem(lib) or record_problem(lib)
                if damage:
                    raise LoadError(self.outdir, lib.relative_to(self.outdir).as_posix(),
                                    f"is damaged ({damage}); recompile the folder")
                try:
                    handle = ctypes.CDLL(str(lib.resolve()))
                except OSError as exc:
                    raise LoadError(self.outdir, lib.relative_to(self.outdir).as_posix(),
                                    f"does not load ({exc}); recompile the folder") from None
                return handle, self._check_abi(handle, lib), lib
            except LoadError as first:
                if attempt == 2:
                    raise
                if handle is not None:
                    # dlopen caches by path: unload, or the rebuilt file would not be read
                    import _ctypes
                    _ctypes.dlclose(handle._handle)
                if _generation(self.outdir) != self._generation:
                    raise _Swapped(first) from None  # not damage: a compile swapped the folder
                try:
                    lib.unlink(missing_ok=True)
                    lib = build_shared(cdir, libdir, self.name)
                except OSError:
                    raise first from None  # a read-only folder: the mismatch is the news
        raise AssertionError("unreachable")

    def _open_extension(self):
        """Build (if missing), import and check the controller's extension: its
        ``<name>_abi()`` and work size must be the library's (checked against the JSON).  A
        mismatch deletes and rebuilds it once; the rebuilt file is imported from a fresh
        path (``dlopen`` caches by path)."""
        cdir, libdir = self.outdir / "c", self.outdir / "lib"
        module, path = extension_paths(cdir, libdir, self.name)
        build_shared(cdir, libdir, self.name)
        where = path.relative_to(self.outdir).as_posix()
        for attempt in (1, 2):
            try:
                damage = elf_problem(path) or record_problem(path)
                if damage:
                    raise LoadError(self.outdir, where, f"is damaged ({damage}); recompile the folder")
                try:
                    if attempt == 1:
                        mod = import_extension(path, module)
                    else:  # a private copy: the old file may be mapped under this path already
                        copy = path.with_name(f".{path.name}.{os.getpid()}.{id(self)}.load")
                        shutil.copyfile(path, copy)
                        damage = elf_problem(copy) or record_problem(path, copy)
                        if damage:
                            copy.unlink(missing_ok=True)
                            raise LoadError(self.outdir, where, f"is damaged ({damage}); recompile the folder")
                        try:
                            mod = import_extension(copy, module)
                        finally:
                            copy.unlink(missing_ok=True)
                except ImportError as exc:
                    raise LoadError(self.outdir, where, f"does not import ({exc}); recompile the folder") from None
                abi = parse_abi(mod.abi())
                if abi != self.abi or mod.work_size() != self.abi["work"]:
                    raise LoadError(self.outdir, "abi", f"{where}: {self.name}_abi() is {mod.abi()!r}, the "
                                                        f"library's {self.abi}; recompile the folder")
                return mod, path
            except LoadError as first:
                if attempt == 2:
                    raise
                if _generation(self.outdir) != self._generation:
                    raise _Swapped(first) from None
                try:
                    path.unlink(missing_ok=True)
                    build_shared(cdir, libdir, self.name)
                except OSError:
                    raise first from None
        raise AssertionError("unreachable")

    def _check_abi(self, handle: ctypes.CDLL, lib: Path) -> dict:
        """The library's ``<name>_abi()`` as a dict, checked field by field against the JSON."""
        where = lib.relative_to(self.outdir).as_posix()
        try:
            f = getattr(handle, f"{self.name}_abi")
        except AttributeError:
            raise LoadError(self.outdir, "abi", f"{where} has no {self.name}_abi(): not a controller "
                                                f"{self.name!r} of this mac; recompile the folder") from None
        f.restype = ctypes.c_char_p
        text = (f() or b"").decode(errors="replace")
        abi = parse_abi(text)
        m = self.meta
        for key, jkey in (("mac", "mac_version"), ("name", "name"), ("digest", "digest"), ("real", "real"),
                          ("nq", "nq"), ("ny", "ny"), ("nu", "nu"), ("nw", "nw"), ("nz", "nz"),
                          ("nx", "nx"), ("nref", "nref"), ("nmeas", "nmeas")):
            if key not in abi:
                raise LoadError(self.outdir, key, f"{where}: {self.name}_abi() reports no {key!r} "
                                                  f"(it returned {text!r}); recompile the folder")
            if m.get(jkey) != abi[key]:
                raise _meta_error(self.outdir, jkey, f"controller.json says {m.get(jkey)!r}, the library "
                                                     f"{where} says {abi[key]!r}; recompile the folder")
        if abi.get("nv") != m.get("nv"):  # leader_follower only: both or neither
            raise _meta_error(self.outdir, "nv", f"controller.json says {m.get('nv')!r}, the library "
                                                 f"{where} says {abi.get('nv')!r}; recompile the folder")
        ws = getattr(handle, f"{self.name}_work_size", None)
        if not isinstance(abi.get("work"), int) or ws is None:
            raise LoadError(self.outdir, "work", f"{where}: no work size in {text!r}; recompile the folder")
        ws.restype = ctypes.c_size_t
        if int(ws()) != abi["work"]:
            raise LoadError(self.outdir, "work", f"{self.name}_abi() says {abi['work']} B, "
                                                 f"{self.name}_work_size() {int(ws())} B in {where}")
        return abi

    def _check_meta_digests(self) -> None:
        """Every key of controller.json against what the library was compiled with
        (``<name>_meta()``: a sha256 per key, :func:`mac.emit.meta_digests`)."""
        from .emit import meta_digests  # CasADi's code generation: only when a library is loaded

        where = self.library.relative_to(self.outdir).as_posix()
        f = getattr(self._lib, f"{self.name}_meta", None)
        if f is None:
            raise LoadError(self.outdir, "meta", f"{where} has no {self.name}_meta() (compiled by an older mac): "
                                                 "its controller.json cannot be checked; recompile the folder")
        f.restype = ctypes.c_char_p
        compiled = dict(item.partition(" ")[::2] for item in (f() or b"").decode(errors="replace").split("; "))
        ours = meta_digests(self.meta)
        for key in sorted(set(compiled) | set(ours)):
            if key not in ours:
                raise _meta_error(self.outdir, key, f"missing; the library {where} was compiled with it; "
                                                    "recompile the folder")
            if key not in compiled:
                raise _meta_error(self.outdir, key, f"controller.json says {_short(self.meta[key])}, the library "
                                                    f"{where} was compiled without it; recompile the folder")
            if compiled[key] != ours[key]:
                raise _meta_error(self.outdir, key, f"controller.json says {_short(self.meta[key])}, not what the "
                                                    f"library {where} was compiled with; recompile the folder")
        self.library_meta = compiled

    def _casadi_sizes(self, fname: str) -> dict:
        """Work sizes and output shapes of a CasADi-generated function, from the library."""
        lib, I = self._lib, ctypes.c_int  # casadi_int is int in mac's generated code
        try:
            work, n_in, n_out = (getattr(lib, f"{fname}_{s}") for s in ("work", "n_in", "n_out"))
            sp_in, sp_out = getattr(lib, f"{fname}_sparsity_in"), getattr(lib, f"{fname}_sparsity_out")
        except AttributeError:
            raise LoadError(self.outdir, f"model_functions.{fname}",
                            f"controller.json names {fname}, the library has no such function; "
                            "recompile the folder") from None
        sz = [I() for _ in range(4)]
        work(*[ctypes.byref(v) for v in sz])
        n_in.restype = n_out.restype = I
        sp_in.restype = sp_out.restype = ctypes.POINTER(I)
        sp_in.argtypes = sp_out.argtypes = [I]
        # CasADi's compressed pattern: [nrow, ncol, 1] when dense, else [nrow, ncol, colind..., row...]
        dense = lambda sp: sp[2] == 1 or sp[2 + sp[1]] == sp[0] * sp[1]
        ins = [sp_in(i) for i in range(n_in())]
        if len(ins) > 2 or any(sp[0] * sp[1] != self.nq or not dense(sp) for sp in ins):
            raise LoadError(self.outdir, f"model_functions.{fname}", f"inputs are not (q[, qd]) of nq = {self.nq}")
        outs = [sp_out(i) for i in range(n_out())]
        if not all(dense(sp) for sp in outs):
            raise LoadError(self.outdir, f"model_functions.{fname}", "an output is not dense")
        return {"sz_arg": sz[0].value, "sz_res": sz[1].value, "sz_iw": sz[2].value, "sz_w": sz[3].value,
                "n_in": len(ins), "out_shapes": [[sp[0], sp[1]] for sp in outs]}

    # ------------------------------------------------------------------ plumbing
    def _arr(self, x, n: int):
        a = np.ascontiguousarray(np.asarray(x, dtype=self._np).reshape(-1))
        if a.size != n:
            raise ValueError(f"expected {n} values, got {a.size}")
        return a

    def _ptr(self, a: np.ndarray):
        return a.ctypes.data_as(ctypes.POINTER(self._real))

    def _call_model(self, key: str, *args) -> list[np.ndarray]:
        f, info, iw, w = self._model[key]
        R = ctypes.POINTER(self._real)
        ins = [self._arr(a, n) for a, n in zip(args, [self.nq, self.nq])]
        outs = [np.zeros(int(np.prod(s)), dtype=self._np) for s in info["out_shapes"]]
        arg = (R * max(info["sz_arg"], 1))(*[self._ptr(a) for a in ins])
        res = (R * max(info["sz_res"], 1))(*[self._ptr(o) for o in outs])
        if f(arg, res, iw, w, 0) != 0:
            raise RuntimeError(f"{self.name}_{key} failed")
        return [o.reshape(s[::-1]).T.astype(float) for o, s in zip(outs, info["out_shapes"])]

    # ------------------------------------------------------------------ the contract
    @property
    def conditioning(self) -> float:
        """The runtime's conditioning estimate of the last step or feedback (about
        sigma_min / sigma_max of the systems it solved; ``<name>_conditioning``)."""
        return self._x.conditioning

    @property
    def last_status(self) -> int:
        """The status bits of the last runtime call (0 = ok; ``status_codes``)."""
        return self._x.last_status

    @last_status.setter
    def last_status(self, value: int) -> None:
        self._x.last_status = int(value)

    def reset(self) -> None:
        """Re-initialize the work struct (drops the held torque; a direct law's persistent
        state back to its initial value, ``<name>_reset``)."""
        self._x.reset()

    @property
    def state(self) -> np.ndarray:
        """A direct law's persistent state (ns,), a copy (``<name>_work.state``: the force
        integral, the parameter estimates); assigning writes it into the work struct."""
        return self._state_view().astype(float)

    @state.setter
    def state(self, value) -> None:
        v = np.asarray(value, dtype=float)
        if v.shape != (self.ns,):
            raise ValueError(f"expected {self.name}'s state as {self.ns} values, shape ({self.ns},); got shape "
                             f"{v.shape}")
        # finite in the controller's real type: 1e300 is a finite double but inf as a float
        big = float(np.finfo(self._np).max)
        if not np.all(np.isfinite(v)) or np.any(np.abs(v) > big):
            raise ValueError(f"expected {self.ns} values finite in {np.dtype(self._np).name} (|v| <= {big:.3g}) "
                             f"for {self.name}'s state")
        self._state_view()[:] = v

    def _state_view(self) -> np.ndarray:
        # the work struct's first field (mac.emit.emit_direct), ns reals of the controller's type
        return np.frombuffer(self._work, dtype=self._np, count=self.ns)

    def step(self, t: float, q, qd, yd, yd_dot, yd_ddot, out: np.ndarray | None = None) -> np.ndarray:
        """Joint torques (nu,) for the state (q, qd) and the references at time t (s); the
        status bits go to ``last_status``.

        q, qd: (nq,); yd, yd_dot, yd_ddot: (ny,).  Arrays of the controller's real type,
        C-contiguous and of exactly that shape, are read in place; lists and other real
        dtypes (ints, float32) are converted; other shapes, bool, complex and object raise
        ``ValueError``.  `out`: a float64 C-contiguous (nu,) array written in place and
        returned (else a new array)."""
        if not self._has_step:
            raise TypeError(f"{self.name} has relative degrees {self.relative_degree}: step() is for "
                            "relative degree 2; use step_x(t, x, ref)")
        return self._x.step(t, q, qd, yd, yd_dot, yd_ddot, out)

    def step_x(self, t: float, x, ref, meas=None, out: np.ndarray | None = None) -> np.ndarray:
        """The inputs u (nu,) for the measured state x (nx,: ``state_names``) and the
        references ref (ny, max(r) + 1): row i = y_i, y_i', ..., y_i^(max r) (output i reads
        its first r_i + 1), at time t (s); meas: the sensor values (nmeas,), None when there are
        none.  The status bits go to ``last_status``.  Argument rules and `out` as
        :meth:`step`."""
        return self._x.step_x(t, x, ref, meas, out)

    def step_many(self, t, X, REF, meas=None, out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """N ticks in one C loop: row k is ``step_x(t[k], X[k], REF[k], meas[k])``, in order on
        this controller's work struct (a tick's persistent state, the held torque, carries to
        the next, as N ``step_x`` calls would).

        Parameters
        ----------
        t : float or (N,)
            One time for every state, or one per state (s).
        X : (N, nx)
        REF : (N, ny, max(r) + 1)
        meas : (N, nmeas) or None
        out : (N, nu) float64, optional
            Written in place and returned.

        Returns
        -------
        U : (N, nu) float64
        status : (N,) int32
            Each tick's status bits; ``last_status`` is the last tick's.
        """
        return self._x.step_many(t, X, REF, meas, out)

    def feedback_x(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """alpha (nu,), beta (nu, nv) and z = T(x) (nz,) at the measured state x (nx,):
        u = alpha + beta v (``<name>_feedback_x``)."""
        return self._x.feedback(3, x)

    def _check_affine(self) -> None:
        if self.direct:
            raise TypeError(f"{self.name} is a sliding-mode law, not u = alpha + beta v: alpha and beta "
                            "are not defined; use step_x(t, x, ref, meas)")

    def _check_qd(self, qd) -> None:
        if qd is not None and self.nx != 2 * self.nq:
            raise TypeError(f"{self.name}'s state is {self.nx} values ({', '.join(self.state_names[:3])}, ...): "
                            "pass the state x alone")

    def alpha(self, q, qd=None, out: np.ndarray | None = None) -> np.ndarray:
        """alpha(x), shape (nu,), at (q, qd) or at the full state x (``alpha(x)``); `out` as
        :meth:`step`."""
        self._check_affine()
        self._check_qd(qd)
        return self._x.feedback(0, q, qd, out)

    def beta(self, q, qd=None, out: np.ndarray | None = None) -> np.ndarray:
        """beta(x), shape (nu, nv), at (q, qd) or at the full state x; `out`: (nu, nv) float64
        C-contiguous."""
        self._check_affine()
        self._check_qd(qd)
        return self._x.feedback(1, q, qd, out)

    def transform(self, q, qd=None, out: np.ndarray | None = None) -> np.ndarray:
        """z = T(x), shape (nz,): per output [y_i, y_i', ..., y_i^(r_i - 1)], at (q, qd) or
        at the full state x; `out` as :meth:`step`."""
        self._check_qd(qd)
        return self._x.feedback(2, q, qd, out)

    def mass_matrix(self, q) -> np.ndarray:
        return self._call_model("mass_matrix", q)[0]

    def bias(self, q, qd) -> np.ndarray:
        return self._call_model("bias", q, qd)[0].ravel()

    def gravity(self, q) -> np.ndarray:
        return self._call_model("gravity", q)[0].ravel()

    def output(self, q) -> np.ndarray:
        return self._call_model("output", q)[0].ravel()

    def output_jacobian(self, q) -> np.ndarray:
        return self._call_model("output_jacobian", q)[0]

    def output_drift(self, q, qd) -> np.ndarray:
        return self._call_model("output_drift", q, qd)[0].ravel()

    def tip_pose(self, q, arm: str | int = 0) -> np.ndarray:
        i = self.arms.index(arm) if isinstance(arm, str) else arm
        return self._call_model("tip_pose", q)[i]

    # ------------------------------------------------------------------ the reference generator
    @property
    def has_planner(self) -> bool:
        """The library holds the C reference generator (``codegen.planner``: ``<name>_plan``)."""
        return getattr(self._lib, f"{self.name}_plan", None) is not None

    def plan(self, y0, goal, via=None, *, t0: float = 0.0, duration: float = 1.0, fractions=None,
             orientation: str = "euler") -> "Plan":
        """A planned move of the C reference generator (``<name>_plan``; docs/c-api.md).

        Parameters
        ----------
        y0, goal : array_like (ny,)
            Start and goal outputs (absolute; m, rad, N).
        via : array_like (m, ny) or None
            Via points, absolute (m <= ``codegen.planner``).
        t0, duration : float
            Start and length of the move, s (duration > 0).
        fractions : array_like (m,) or None
            Where each via point is passed (increasing in (0, 1)); None: equal fractions.
        orientation : {'euler', 'shortest'}

        Raises
        ------
        PlanError
            A nonzero status (``.status``: the bits of ``status_codes``).
        """
        if not self.has_planner:
            raise LoadError(self.outdir, "codegen.planner", "a controller compiled with codegen.planner "
                                                            "(this one has no <name>_plan)")
        return Plan(self, y0, goal, via, t0, duration, fractions, orientation)


class PlanError(ValueError):
    """A nonzero status of the C reference generator; ``status`` holds its bits."""

    def __init__(self, call: str, status: int) -> None:
        super().__init__(f"{call} returned status {status}")
        self.status = status


class Plan:
    """One move of the C reference generator (``<name>_plan_t``, owned here), from
    :meth:`Controller.plan`.  ``ref(t)`` is ``<name>_ref``: (ny, r + 1), the rows of
    ``step_x``'s ``ref``; ``duration(...)`` ``<name>_plan_duration``; ``retime(t0, T)``."""

    def __init__(self, ctrl: Controller, y0, goal, via, t0: float, duration: float, fractions, orientation: str):
        self._c, name, lib = ctrl, ctrl.name, ctrl._lib
        R, P = ctrl._real, ctypes.POINTER(ctrl._real)
        self._rows = (ctrl.ny, ctrl.nref // ctrl.ny)
        lib[f"{name}_plan_size"].restype = ctypes.c_size_t
        self._buf = ctypes.create_string_buffer(int(lib[f"{name}_plan_size"]()))
        self._fn = {}
        for fname, args in (("plan", [P, P, ctypes.c_int, P, P, ctypes.c_int, R, R]),
                            ("plan_duration", [P, P, P, P]), ("plan_retime", [R, R]), ("ref", [R, P])):
            f = lib[f"{name}_{fname}"]
            f.argtypes, f.restype = [ctypes.c_void_p, *args], ctypes.c_int
            self._fn[fname] = f
        orient = {"euler": 0, "shortest": 1}
        if orientation not in orient:
            raise ValueError(f"orientation: expected 'euler' or 'shortest'; got {orientation!r}")
        # (arrays of any length go to C as they are: the C checks what it is given)
        arr = lambda x: None if x is None else np.ascontiguousarray(np.asarray(x, dtype=ctrl._np).reshape(-1))
        self._keep = [arr(y0), arr(via), arr(goal), arr(fractions)]
        for a, n in ((self._keep[0], ctrl.ny), (self._keep[2], ctrl.ny)):
            if a.size != n:
                raise ValueError(f"expected {n} outputs, got {a.size}")
        n_via = 0 if via is None else int(np.asarray(via).reshape(-1, ctrl.ny).shape[0])
        if fractions is not None and self._keep[3].size != n_via:
            raise ValueError(f"expected {n_via} fractions, got {self._keep[3].size}")
        ptr = lambda a: None if a is None else ctrl._ptr(a)
        self._check("plan", self._fn["plan"](self._buf, ptr(self._keep[0]), ptr(self._keep[1]), n_via,
                                             ptr(self._keep[2]), ptr(self._keep[3]), orient[orientation],
                                             t0, duration))

    @staticmethod
    def _check(call: str, status: int) -> None:
        if status:
            raise PlanError(call, status)

    def ref(self, t: float) -> np.ndarray:
        """(ny, r + 1) at time t (s): row i = y_i, y_i', ..., y_i^(r)."""
        out = np.zeros(self._rows[0] * self._rows[1], dtype=self._c._np)
        self._check("ref", self._fn["ref"](self._buf, t, self._c._ptr(out)))
        return out.reshape(self._rows).astype(float)

    def duration(self, velocity=None, acceleration=None, jerk=None) -> float:
        """The smallest duration (s) within the limits (ny values each, or None)."""
        lim = [None if v is None else self._c._arr(v, self._rows[0]) for v in (velocity, acceleration, jerk)]
        T = self._c._real(0)
        self._check("plan_duration", self._fn["plan_duration"](
            self._buf, *[None if v is None else self._c._ptr(v) for v in lim], ctypes.byref(T)))
        return float(T.value)

    def retime(self, t0: float, duration: float) -> None:
        """Set the move's start and duration (s)."""
        self._check("plan_retime", self._fn["plan_retime"](self._buf, t0, duration))


_ABI_INTS = frozenset({"nq", "ny", "nu", "nw", "nz", "nx", "nref", "nmeas", "work", "nv"})


def parse_abi(text: str) -> dict:
    """``"mac 0.1.0; name p3; ...; work 368"`` (``<name>_abi()``: keys separated by "; ", key and
    value by one space) as a dict; the sizes as int."""
    out: dict = {}
    for item in text.split("; "):
        key, _, value = item.strip().partition(" ")
        if key:
            out[key] = int(value) if key in _ABI_INTS and value.isdigit() else value
    return out


def load(outdir: str | os.PathLike) -> Controller:
    """Load a compiled controller folder (builds its library if it is missing).

    Raises
    ------
    LoadError
        The library and ``controller.json`` disagree (after one rebuild of the library).
    """
    return Controller(outdir)


# ----------------------------------------------------------------------------- Cortex-M

TARGETS = {
    "cortex-m4f": ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"],
}
CROSS_CC = "arm-none-eabi-gcc"


def check_cross_toolchain(target: str = "cortex-m4f") -> None:
    """Raise :class:`MissingTool` (a missing prerequisite) unless the cross toolchain of
    `target` is installed; called before a compile writes anything."""
    if target not in TARGETS:
        raise MissingTool(f"--target {target}", f"unknown target; known: {', '.join(sorted(TARGETS))}")
    for tool in (CROSS_CC, "arm-none-eabi-size", "arm-none-eabi-nm"):
        if shutil.which(tool) is None:
            raise MissingTool(tool, f"not found on PATH (--target {target} needs it): "
                                    "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi")


def cross_compile(outdir: str | os.PathLike, target: str = "cortex-m4f", opt: str | None = None) -> dict:
    """Compile ``OUTDIR/c/`` for a microcontroller and measure the controller's footprint.

    Objects go to ``OUTDIR/<target>/``, written under the folder's :func:`output_lock` into a
    temporary folder that replaces it only when every step succeeded (a failure leaves no
    ``OUTDIR/<target>/``).  The controller is ``<name>_control.o`` and ``<name>_runtime.o``;
    ``<name>_model.o`` (model functions for checks) is reported apart.

    `opt` (None: the folder's ``codegen.optimize``, -O2 for speed, -Os for size) is the
    optimization flag.

    Returns
    -------
    dict
        ``flash`` (.text + .rodata, bytes), ``ram`` (.data + .bss + the work struct), ``work``
        (sizeof the work struct), ``model_flash``, per-object section sizes and the flags;
        ``optimize`` (speed or size) and ``flash_linked``: .text + .rodata of the two objects
        after a relocatable ``--gc-sections`` link that keeps every global function of
        ``<name>_runtime.o`` (the API of ``<name>.h``), what a firmware link with
        ``--gc-sections`` keeps of them (CasADi's unused query functions drop out).

    Raises
    ------
    MissingTool
        The cross toolchain is not installed (checked before anything is written).
    BuildError
        A compiler run failed (the message names ``OUTDIR/c``; the objects are removed).
    """
    check_cross_toolchain(target)
    outdir = Path(outdir)
    with output_lock(outdir):
        final = outdir / target
        for stale in outdir.glob(f".{target}.*.tmp"):  # a killed cross compile (all write under the lock)
            shutil.rmtree(stale, ignore_errors=True)
        obj_dir = outdir / f".{target}.{os.getpid()}.tmp"
        obj_dir.mkdir()
        try:
            r = _cross_objects(outdir, obj_dir, target, opt)
            shutil.rmtree(final, ignore_errors=True)
            obj_dir.rename(final)
        finally:
            shutil.rmtree(obj_dir, ignore_errors=True)
    return r


def _cross_objects(outdir: Path, obj_dir: Path, target: str, opt: str) -> dict:
    """The cross compile of :func:`cross_compile`, objects into `obj_dir`."""
    meta = json.loads((outdir / "controller.json").read_text())
    name = meta["name"]
    optimize = meta.get("optimize", "speed")  # controller.json names it only for size builds
    opt = opt or optimize_flag(meta)
    flags = [*target_cflags(target, opt), "-ffunction-sections", "-fdata-sections"]
    cdir = outdir / "c"
    sizes = {}
    for src in sorted(cdir.glob("*.c")):
        obj = obj_dir / (src.stem + ".o")
        run_compiler([CROSS_CC, *flags, "-c", src.resolve(), "-o", obj.resolve()], cdir)
        out = subprocess.run(["arm-none-eabi-size", "-A", str(obj)], capture_output=True, text=True, check=True).stdout
        sec = {"text": 0, "rodata": 0, "data": 0, "bss": 0}
        for line in out.splitlines():
            m = re.match(r"^\.(text|rodata|data|bss)\S*\s+(\d+)", line)
            if m:
                sec[m.group(1)] += int(m.group(2))
        sizes[src.stem] = sec
    probe = obj_dir / "work_size.c"
    probe.write_text(f'#include "{name}.h"\nchar mac_work_bytes[sizeof({name}_work)];\n')
    run_compiler([CROSS_CC, *flags, "-I", cdir.resolve(), "-c", probe.resolve(), "-o", (obj_dir / "work_size.o").resolve()], cdir)
    nm = subprocess.run(["arm-none-eabi-nm", "-S", str(obj_dir / "work_size.o")], capture_output=True, text=True, check=True).stdout
    work = int(nm.split()[1], 16)
    ctrl = [sizes[f"{name}_control"], sizes[f"{name}_runtime"]]
    objs = [obj_dir / f"{name}_control.o", obj_dir / f"{name}_runtime.o"]
    api = subprocess.run(["arm-none-eabi-nm", "-g", "--defined-only", str(objs[1])], capture_output=True,
                         text=True, check=True).stdout
    roots = [f"-u{line.split()[2]}" for line in api.splitlines() if len(line.split()) == 3
             and line.split()[1] == "T"]
    linked = obj_dir / "controller_gc.o"
    # a relocatable link: no startup or libraries, only what the API reaches (-u roots)
    run_compiler([CROSS_CC, *TARGETS[target], "-nostdlib", "-r", "-Wl,--gc-sections", *roots,
                  *(o.resolve() for o in objs), "-o", linked.resolve()], cdir)
    out = subprocess.run(["arm-none-eabi-size", "-A", str(linked)], capture_output=True, text=True, check=True).stdout
    flash_linked = sum(int(m.group(2)) for line in out.splitlines()
                       if (m := re.match(r"^\.(text|rodata)\S*\s+(\d+)", line)))
    return {"target": target, "flags": flags, "work": work, "optimize": optimize, "flash_linked": flash_linked,
            "flash": sum(s["text"] + s["rodata"] for s in ctrl),
            "ram": sum(s["data"] + s["bss"] for s in ctrl) + work,
            "model_flash": sizes[f"{name}_model"]["text"] + sizes[f"{name}_model"]["rodata"],
            "objects": sizes}
