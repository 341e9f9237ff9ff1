"""The C++ programs of the harness (the benchmark's Pinocchio reference, the compiled closed
loop and its dynamics generator): their compile command on the ``pin`` wheel's headers, their
cache, and builds that report themselves.

A build takes minutes on two cores, so every build says what it builds, that it is still
going (a spinner with the elapsed seconds on a terminal, a plain line every
:data:`EVERY` seconds in a log) and ``built ... in N s``.  A missing prerequisite (Eigen's
headers, a C++ compiler) raises :class:`MissingPrerequisite` with the exact install line
(the command line's exit 2).
"""
from __future__ import annotations

import fcntl
import hashlib
import importlib.util
import os
import platform
import shlex
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path
from typing import Callable, Sequence

from ..errors import MissingPrerequisite

__all__ = ["EIGEN_INSTALL", "EVERY", "REPORTER", "BuildFailed", "cache_root", "cached_build", "cached_path",
           "reference_command", "run_reported"]

#: the install line for the one header package pin's wheel does not bring (the bench extra)
EIGEN_INSTALL = "python -m pip install 'cmeel-eigen>=3.4.1,<3.5'"
#: seconds between two "still building" lines when stderr is not a terminal
EVERY = 30.0


class BuildFailed(RuntimeError):
    """A C++ program of the harness did not compile (the message carries the compiler's tail)."""


def cache_root() -> Path:
    """mac's cache of built C++ programs: ``$XDG_CACHE_HOME/mac`` (``~/.cache/mac``)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mac"


def _cmeel_prefix() -> Path:
    """The ``cmeel.prefix`` folder of the ``pin`` wheel (headers in include/, libraries in
    lib/), found without importing pinocchio (a second of import time)."""
    spec = importlib.util.find_spec("pinocchio")
    for base in ([Path(p) for p in spec.submodule_search_locations] if spec and spec.submodule_search_locations
                 else []):
        for p in base.resolve().parents:
            if p.name == "cmeel.prefix":
                return p
            if (p / "cmeel.prefix").is_dir():
                return p / "cmeel.prefix"
    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"


def reference_command(prefix: Path | None = None) -> list[str]:
    """The C++ compile command of the harness programs, before the source and ``-o``: the
    flags of the controller's bench build (``-O3 -march=native``) on the headers of the ``pin``
    wheel (Pinocchio, Boost) and of ``cmeel-eigen``; header-only, nothing is linked.

    (Pinocchio's C++ URDF parser is not linked in: the wheel's ``libpinocchio_parsers`` is
    built for baseline x86-64, and a model it fills is not laid out as this program's
    ``-march=native`` one: it crashes freeing it.  The arm comes as the joints of Pinocchio's
    Python parse of the same URDF instead.)

    Raises
    ------
    MissingPrerequisite
        A header is missing; the message gives the install line.
    """
    prefix = prefix or _cmeel_prefix()
    inc = prefix / "include"
    if not (inc / "pinocchio" / "algorithm" / "crba.hpp").exists():
        raise MissingPrerequisite(f"Pinocchio's C++ headers are missing ({inc / 'pinocchio'}): "
                                  "python -m pip install 'pin>=3.0'")
    if not (inc / "eigen3" / "Eigen" / "Core").exists():
        raise MissingPrerequisite(f"Eigen's C++ headers are missing ({inc / 'eigen3' / 'Eigen' / 'Core'}, "
                                  f"package cmeel-eigen): {EIGEN_INSTALL}")
    cxx = shlex.split(os.environ.get("CXX", "")) or [shutil.which("c++") or shutil.which("g++") or "g++"]
    return [*cxx, "-std=c++17", "-O3", "-march=native", "-DNDEBUG", "-w",
            "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
            "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
            f"-I{inc}", f"-I{inc / 'eigen3'}"]


_KEYS: dict[tuple, str] = {}


def _compiler_key(cmd: Sequence[str]) -> str:
    """Hash of the command, the compiler and what -march=native means here (probed once per
    process and command)."""
    if tuple(cmd) in _KEYS:
        return _KEYS[tuple(cmd)]
    h = hashlib.sha256("\0".join(cmd).encode())
    for probe in (["--version"], ["-march=native", "-Q", "--help=target"]):
        try:
            r = subprocess.run([cmd[0], *probe], capture_output=True, text=True)
            h.update(r.stdout.encode())
        except OSError as exc:
            raise MissingPrerequisite(f"no C++ compiler ({cmd[0]}: {exc}): install g++ "
                                      "(apt-get install g++) or set CXX") from None
    h.update(platform.machine().encode())
    _KEYS[tuple(cmd)] = h.hexdigest()
    return _KEYS[tuple(cmd)]


def cached_path(kind: str, filename: str, sources: Sequence[Path], cmd: Sequence[str],
                link: Sequence[str] = ()) -> Path:
    """Where :func:`cached_build` keeps this build: ``cache_root()/KIND-<hash>/FILENAME``, the
    hash covering the sources, the command and the compiler (the file may not exist yet)."""
    h = hashlib.sha256()
    for src in sources:
        h.update(Path(src).read_bytes())
    h.update(_compiler_key([*cmd, *link]).encode())
    return cache_root() / f"{kind}-{h.hexdigest()[:16]}" / filename


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


#: where a build's lines go when its caller passes no `note` (a test session points it past
#: pytest's capture, so that a build of minutes is seen: tests/conftest.py)
REPORTER: list[Callable[[str], None]] = [_stderr]


def _say(note: Callable[[str], None] | None) -> Callable[[str], None]:
    return note or REPORTER[0]


_SPIN = "|/-\\"


class _Ticker:
    """'still going' for a step of unknown length: a spinner with the elapsed seconds on a
    terminal (no `note`, stderr a tty), else a line every :data:`EVERY` seconds."""

    def __init__(self, what: str, note: Callable[[str], None] | None) -> None:
        self.what, self.note, self.t0, self.last = what, note, time.monotonic(), time.monotonic()
        self.tty = note is None and REPORTER[0] is _stderr and sys.stderr.isatty()
        self.frame = 0

    def tick(self) -> None:
        now = time.monotonic()
        if self.tty:
            self.frame += 1
            sys.stderr.write(f"\r  {_SPIN[self.frame % 4]} {self.what}: {now - self.t0:.0f} s ")
            sys.stderr.flush()
        elif now - self.last >= EVERY:
            self.last = now
            _say(self.note)(f"mac: still {self.what} ({now - self.t0:.0f} s)")

    def done(self) -> float:
        if self.tty:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()
        return time.monotonic() - self.t0


def run_reported(cmd: Sequence[str], what: str, *, cwd: Path | None = None,
                 note: Callable[[str], None] | None = None) -> subprocess.CompletedProcess:
    """Run `cmd` (a build of unknown length), telling `note` (default: stderr) that it is
    still ``WHAT`` while it runs; returns its CompletedProcess (text output captured)."""
    ticker = _Ticker(what, note)
    proc = subprocess.Popen(list(map(str, cmd)), cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while True:
            try:
                out, err = proc.communicate(timeout=1.0)
                break
            except subprocess.TimeoutExpired:
                ticker.tick()
    except BaseException:  # Ctrl-C: the compiler goes too
        proc.kill()
        proc.wait()
        ticker.done()
        raise
    ticker.done()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _lock(path: Path, what: str, note: Callable[[str], None] | None):
    """An exclusive flock on `path`, waiting (and saying so) while another process holds it."""
    f = open(path, "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return f
    except BlockingIOError:
        pass
    _say(note)(f"mac: waiting for another mac process {what} (log: {cache_root() / 'build.log'})")
    ticker = _Ticker(f"waiting for {what}", note)
    while True:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            break
        except BlockingIOError:
            time.sleep(1.0)
            ticker.tick()
    _say(note)(f"mac: waited {ticker.done():.0f} s for {what}")
    return f


def cached_build(kind: str, filename: str, sources: Sequence[Path], cmd: Sequence[str],
                 link: Sequence[str] = (), *, note: Callable[[str], None] | None = None,
                 error: type[Exception] = BuildFailed, label: str = "") -> Path:
    """``cmd SOURCE -o OUT link`` (SOURCE = ``sources[0]``; the rest, headers, are hashed too)
    built once into :func:`cached_path`; concurrent first uses wait for one build (``flock``).
    The build takes minutes and reports itself to `note` (default: stderr): what it builds
    (`label`), that it is still going, and how long it took.  A failed build raises `error`."""
    out = cached_path(kind, filename, sources, cmd, link)
    if out.is_file():
        return out
    folder = out.parent
    folder.mkdir(parents=True, exist_ok=True)
    src = Path(sources[0]).name
    what = f"building {src}" + (f" ({label})" if label else "")
    with _lock(folder.parent / f"{folder.name}.lock", what, note):
        if out.is_file():  # built by whoever held the lock
            return out
        _say(note)(f"mac: {what}: a few minutes, once; cached in {folder}")
        tmp = folder / f".{filename}.{os.getpid()}"
        t0 = time.monotonic()
        r = run_reported([*cmd, str(sources[0]), "-o", str(tmp), *link], what, note=note)
        if r.returncode != 0:
            tmp.unlink(missing_ok=True)
            raise error(f"{src} did not compile ({cmd[0]}): " + (r.stderr or r.stdout).strip()[-1500:])
        os.replace(tmp, out)
        _say(note)(f"mac: built {src} in {time.monotonic() - t0:.0f} s")
    return out
