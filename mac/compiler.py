"""The whole pipeline: describe -> model -> linearize -> design -> emit -> build.

:func:`compile` writes ``OUTDIR/c/`` (the C sources), ``OUTDIR/lib/`` (the shared library for
Python) and ``OUTDIR/controller.json`` (sizes and metadata) into a temporary sibling folder
and moves it into place only when every stage succeeded, so a failure never leaves a
half-written output folder behind.  An existing folder is replaced only if it is empty or a
previous mac output (its ``.mac-output`` marker); concurrent compiles into one folder are
serialized by :func:`mac.build.output_lock`, which also guards the removal of temporaries
that killed compiles left.
"""
from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import re
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable


from . import __version__
from .build import (TARGETS, BuildError, Controller, OutputError, build_shared, check_cross_toolchain,
                    compiler_command, output_lock)
from .describe import DescribeError, System, load_system
from .design import ChannelDesign, design_channel
from .emit import emit_c, emit_direct
from .linearize import LinearizationError
from .schema import SINGULAR_THRESHOLD
from .laws import law_of, unused_motor_data
from .laws.base import Blocks, ControlLaw, DirectLaw, sample_states
from .model import Model, build_model

__all__ = ["Blocks", "compile", "Compiled", "ControlLaw", "control_law", "sample_states"]


def control_law(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """The control law of `system`: its law builds it (:func:`mac.laws.law_of`); motor data
    its model does not use is a warning."""
    if warn is not None:
        for m in unused_motor_data(system):
            warn(m)
    return law_of(system).build(system, model, warn)


@dataclass
class Compiled:
    """Results of every stage of one compile (for reports and tests)."""
    system: System
    model: Model
    law: ControlLaw
    channels: dict[int, ChannelDesign]
    timings: dict[str, float] = field(default_factory=dict)
    tables: dict[str, ChannelDesign | None] = field(default_factory=dict)  # the law's LQ tables by name

    @property
    def channel(self) -> ChannelDesign:
        """The design of the lowest relative degree's channel (every output's, when all share it)."""
        return self.channels[min(self.channels)]


def compile(system_or_path: System | str | os.PathLike, outdir: str | os.PathLike, *,
            log: Callable[[str], None] | None = None, build: bool = True) -> Controller:
    """Compile a system into a controller folder and load it.

    Parameters
    ----------
    system_or_path : System or path
    outdir : path
        Output folder; replaced as a whole when the compile succeeds.
    log : callable or None
        Receives the stage timings and compile-time warnings (default: print to stderr).
    build : bool
        Also compile the shared library (needed for the returned Controller).

    Returns
    -------
    Controller
        The loaded controller; with ``build=False`` the stages' results (:class:`Compiled`).
    """
    log = log or (lambda msg: print(msg, file=sys.stderr))
    result = compile_stages(system_or_path, outdir, log=log, build=build)
    return Controller(outdir) if build else result  # type: ignore[return-value]


def compile_stages(system_or_path, outdir, *, log, build: bool = True, target: str | None = None) -> Compiled:
    """Run every stage, write `outdir` atomically, return the intermediate results.

    Parameters
    ----------
    system_or_path : System or path
    outdir : path
        New, empty, or a previous mac output (replaced as a whole); see :func:`check_output`.
    log : callable
    build : bool
        Also compile the shared library.
    target : str or None
        A cross target that will be compiled next (``mac compile --target``): its toolchain
        is checked before anything is written.

    Raises
    ------
    OutputError
        `outdir` must not or cannot be written (checked before the stages run).
    MissingTool
        No C compiler (``CC``), or no cross toolchain for `target`.
    BuildError
        The C compiler failed; the attempt is kept in ``.NAME.build-failed`` beside `outdir`
        (named in the message), the only thing a failed compile leaves behind.
    """
    timings: dict[str, float] = {}
    t = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal t
        now = time.perf_counter()
        timings[stage] = now - t
        t = now

    # every prerequisite first: a refused folder or a missing tool costs no stage and writes nothing
    dest = check_output(outdir)
    if build:
        compiler_command()
    if target:
        check_cross_toolchain(target)
    system = system_or_path if isinstance(system_or_path, System) else load_system(system_or_path)
    if system.path and Path(system.path).resolve().is_relative_to(dest.path):
        raise OutputError(outdir, f"holds the system file {system.path}, which replacing the folder would "
                                  "delete; choose an output folder outside it")
    lap("describe")
    model = build_model(system)
    lap("model")
    try:
        law = control_law(system, model, warn=lambda m: log(f"warning: {m}"))
    except LinearizationError as exc:
        raise DescribeError(system.path or "<memory>", "task", f"the outputs cannot be linearized: {exc}") from None
    lap("linearize")
    c = system.controller
    direct = isinstance(law, DirectLaw)
    # one channel design per relative degree the outputs have (001, eq. 9-16), and r + 1 for
    # outputs with integral action (the chain [int(e), e, .., e^(r-1)]: controller.force_integral,
    # controller.lq.integral)
    # (a finite horizon: the gain table on the log-warped grid, dense near T; 60-130 rows)
    # (a direct law, 002 / 003, has its own gains: no channel design)
    def design(r: int, lq) -> ChannelDesign:
        return (design_channel(r, lq=lq, poles=system.channel_poles(r), lq_grid="log") if c.poles
                else design_channel(r, c.zeta, c.omega_n, lq, lq_grid="log"))

    channels = {} if direct else {
        r: design(r, c.lq)
        for r in sorted(set(law.linearization.r) | {int(law.linearization.r[i]) + 1 for i in law.integral_rows})}
    # the law's own LQ tables beside the channels' (leader/follower: the coordinator, 001
    # eq. 30-31, and loop 3 of Fig. 3), each its own problem and horizon; None: off
    tables = [] if direct else [(t, None if t.lq is None else design(t.r, t.lq)) for t in law.lq_tables]
    lap("design")
    created = _make_parents(dest)
    try:
        with output_lock(dest.path, log):
            if time.perf_counter() - t > 0.01:
                lap("lock wait")  # another compile held the folder; not part of emit
            dest = check_output(outdir)  # again under the lock: another compile may have written it
            _remove_stale(dest.path)
            tmp = _make_temporary(dest.path)
            try:
                (tmp / "c").mkdir()
                threshold = float(SINGULAR_THRESHOLD[system.codegen.real] if c.options.singular_threshold is None
                                  else c.options.singular_threshold)
                res = (emit_direct(system, model, law, tmp / "c", singular_threshold=threshold) if direct else
                       emit_c(system, model, law, channels, tmp / "c", tables=tables,
                              singular_threshold=threshold))
                lap("emit")
                if build:
                    build_shared(tmp / "c", tmp / "lib", system.name)
                    lap("build")
                (tmp / "controller.json").write_text(json.dumps(res.meta, indent=1, sort_keys=True) + "\n")
                (tmp / MARKER).write_text(json.dumps({"mac_version": __version__, "name": system.name}) + "\n")
                _install(tmp, dest)
            except BuildError as exc:
                raise _keep_failed_build(tmp, dest.path, exc) from None
            except BaseException:
                shutil.rmtree(tmp, ignore_errors=True)
                raise
            shutil.rmtree(_failed_build_folder(dest.path), ignore_errors=True)  # out of date now
    except BuildError:
        raise
    except BaseException:
        for d in reversed(created):  # parents this compile made, if nothing else is in them
            with contextlib.suppress(OSError):
                d.rmdir()
        raise
    log(f"{system.name}: " + ", ".join(f"{k} {1e3 * v:.0f} ms" for k, v in timings.items())
        + "; SX instructions " + ", ".join(f"{k} {res.meta['instructions'][k]}"
                                          for k in ("lin", "u", "law") if k in res.meta["instructions"]))
    return Compiled(system, model, law, channels, timings, {t.name: d for t, d in tables})


# ----------------------------------------------------------------------------- the output folder

MARKER = ".mac-output"
"""The file that makes a folder a previous mac output (JSON: mac version and controller name)."""

# what mac itself writes into an output folder (a folder of only these, with mac's
# controller.json, is an output of a mac from before the marker)
_MAC_ENTRIES = frozenset({"c", "lib", "controller.json", MARKER, *TARGETS})


@dataclass
class OutputFolder:
    """A checked output folder.

    Attributes
    ----------
    path : Path
        Absolute, symlinks resolved (a link to a folder keeps pointing at the new output).
    shown : str
        As the user gave it, for messages.
    in_place : bool
        The folder is the current working directory: its entries are replaced, not the
        folder itself (a process's cwd must not be deleted under it).
    """
    path: Path
    shown: str
    in_place: bool


def is_mac_output(folder: str | os.PathLike) -> bool:
    """Whether `folder` is a previous mac output: it holds the ``.mac-output`` marker, or
    (written before the marker existed, or an in-place replacement killed half-way) nothing
    but mac's own entries with a controller.json written by mac."""
    folder = Path(folder)
    try:
        info = json.loads((folder / MARKER).read_text())
        if isinstance(info, dict) and "mac_version" in info:
            return True
    except (OSError, ValueError):
        pass
    try:
        entries = set(os.listdir(folder))
        meta = json.loads((folder / "controller.json").read_text())
    except (OSError, ValueError):
        return False
    return entries <= _MAC_ENTRIES and isinstance(meta, dict) and {"mac_version", "name"} <= meta.keys()


def check_output(outdir: str | os.PathLike) -> OutputFolder:
    """Check that mac may write `outdir`: a new folder in a writable parent, an existing empty
    folder, or a previous mac output (:func:`is_mac_output`), never a folder that contains the
    current one.

    Raises
    ------
    OutputError
        Naming the path and what was expected.
    """
    shown = os.fspath(outdir)
    path = Path(outdir).resolve()
    if path.parent == path:
        raise OutputError(shown, "is the root folder, expected an output folder below it")
    try:
        cwd = Path.cwd().resolve()
    except FileNotFoundError:
        cwd = None
    in_place = path == cwd
    if cwd is not None and not in_place and cwd.is_relative_to(path):
        raise OutputError(shown, f"contains the current folder {cwd}; mac replaces the output folder as a "
                                 "whole: choose another output folder")
    # the nearest existing ancestor must be a folder mac can write in (parents are created)
    anc = path.parent
    while not anc.exists() and not anc.is_symlink():
        anc = anc.parent
    if not anc.is_dir():
        raise OutputError(shown, f"{anc} is a file, expected a folder to hold the output")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(shown, f"cannot write in {anc}: {_why_not_writable(anc)}")
    if not (path.exists() or path.is_symlink()):
        return OutputFolder(path, shown, in_place)
    if not path.is_dir():
        raise OutputError(shown, "is a file, expected a folder (new, empty or a previous mac output)")
    try:
        entries = sorted(os.listdir(path))
    except OSError as exc:
        raise OutputError(shown, f"cannot be read ({exc.strerror})") from None
    if entries and not is_mac_output(path):
        listing = ", ".join(entries[:4]) + (", ..." if len(entries) > 4 else "")
        what = "is the current folder, which" if in_place else "exists and"
        raise OutputError(shown, f"{what} is neither empty nor a previous mac output (no {MARKER}; it holds "
                                 f"{listing}): refusing to replace it; remove it or choose another output folder")
    return OutputFolder(path, shown, in_place)


def _why_not_writable(folder: Path) -> str:
    try:
        if os.statvfs(folder).f_flag & os.ST_RDONLY:
            return os.strerror(errno.EROFS)
    except OSError:
        pass
    return os.strerror(errno.EACCES)


def _make_parents(dest: OutputFolder) -> list[Path]:
    """Create the missing parents of `dest` (with the umask); return them, outermost first."""
    missing = []
    p = dest.path.parent
    while not p.exists():
        missing.append(p)
        p = p.parent
    try:
        dest.path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(dest.shown, f"cannot create {dest.path.parent}: {exc.strerror}") from None
    return missing[::-1]


def _umask() -> int:
    """The process umask (read from /proc: setting and restoring it would race other threads)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _make_temporary(path: Path) -> Path:
    """A new temporary sibling ``.NAME.tmp-PID-XXXXXXXX`` of `path`, with the mode of the
    umask (mkdtemp makes 0700, which would make the output private)."""
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-{os.getpid()}-", dir=path.parent))
    except OSError as exc:
        raise OutputError(path, f"cannot write in {path.parent}: {exc.strerror}") from None
    os.chmod(tmp, 0o777 & ~_umask())
    return tmp


def _failed_build_folder(path: Path) -> Path:
    return path.with_name(f".{path.name}.build-failed")


def _keep_failed_build(tmp: Path, path: Path, exc: BuildError) -> BuildError:
    """Move the attempt of a failed C build to ``.NAME.build-failed`` (replacing an older one)
    for inspection, and re-point the error at it."""
    kept = _failed_build_folder(path)
    shutil.rmtree(kept, ignore_errors=True)
    try:
        tmp.rename(kept)
    except OSError:
        kept = tmp
    fix = lambda x: str(x).replace(str(tmp), str(kept))
    return BuildError([fix(c) for c in exc.command], Path(fix(exc.folder)), fix(exc.stderr),
                      note=" (kept for inspection; the next compile into "
                           f"{path.name} removes it)")


def _remove_stale(path: Path) -> None:
    """Remove the temporaries of compiles into `path` that were killed.

    Called under :func:`mac.build.output_lock`: every compile creates and removes its
    ``.NAME.tmp-PID-*`` / ``.NAME.old-PID`` while it holds the lock, so any that exist while
    we hold it belong to a dead process.  Folders of the older, unlocked scheme
    (``.NAME.XXXXXXXX``, ``.NAME.old.PID``) go only if they hold nothing but mac's entries."""
    name = re.escape(path.name)
    ours = re.compile(rf"\.{name}\.(tmp-\d+-\w+|old-\d+)")
    legacy = re.compile(rf"\.{name}\.([a-z0-9_]{{8}}|old\.\d+)")
    for entry in path.parent.iterdir():
        if ours.fullmatch(entry.name):
            shutil.rmtree(entry, ignore_errors=True)
        elif legacy.fullmatch(entry.name) and entry.is_dir() and not entry.is_symlink():
            with contextlib.suppress(OSError):
                if set(os.listdir(entry)) <= _MAC_ENTRIES:
                    shutil.rmtree(entry, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False where the
    system or file system cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _install(tmp: Path, dest: OutputFolder) -> None:
    """Move the complete output `tmp` to `dest` (under the output lock).

    An existing folder is swapped with `tmp` in one step where the system can (readers never
    see it missing), else renamed aside first; the old output is then deleted with `tmp`."""
    if dest.in_place:
        return _install_in_place(tmp, dest.path)
    path = dest.path
    if path.exists() and _exchange(tmp, path):
        shutil.rmtree(tmp, ignore_errors=True)  # now the old output
        return
    old = None
    if path.exists():
        old = path.with_name(f".{path.name}.old-{os.getpid()}")
        path.rename(old)
    tmp.rename(path)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _install_in_place(tmp: Path, path: Path) -> None:
    """Replace the entries of `path` (the current folder) by those of `tmp`, entry by entry.

    The marker goes first and comes back last, and controller.json is replaced first, so a
    compile killed half-way leaves a folder that :func:`is_mac_output` still recognizes (only
    mac's entries and a controller.json) and the next compile replaces."""
    (path / MARKER).unlink(missing_ok=True)
    new = ["controller.json", *sorted(set(os.listdir(tmp)) - {"controller.json", MARKER})]
    trash = tmp / ".old"
    trash.mkdir()
    for e in new:
        if not ((path / e).exists() and _exchange(tmp / e, path / e)):
            if (path / e).exists() or (path / e).is_symlink():
                (path / e).rename(trash / e)
            (tmp / e).rename(path / e)
    for e in set(os.listdir(path)) - set(new):
        (path / e).rename(trash / e)
    (tmp / MARKER).rename(path / MARKER)
    shutil.rmtree(tmp, ignore_errors=True)
