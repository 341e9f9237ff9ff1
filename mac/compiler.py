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

import casadi as ca
import numpy as np

from . import __version__
from .build import (TARGETS, BuildError, Controller, OutputError, build_shared, check_cross_toolchain,
                    compiler_command, output_lock)
from .describe import DescribeError, System, load_system
from .design import ChannelDesign, design_channel
from .emit import emit_c
from .linearize import AffineSystem, Linearization, LinearizationError, linearize, mechanical_system
from .schema import NULL_DAMPING, SINGULAR_THRESHOLD
from .model import (Model, build_model, closed_chain_torque, closed_chain_torque_from_blocks,
                    euler_rates_from_omega, grasp_inverse, internal_wrench_command, joint_bounds, object_output,
                    rnea)

__all__ = ["Blocks", "compile", "Compiled", "ControlLaw", "control_law", "sample_states"]


def sample_states(system: System, n: int = 24, seed: int = 0) -> list[np.ndarray]:
    """Random states x = [q, qd] within the joint limits (where finite) for compile-time checks."""
    rng = np.random.default_rng(seed)
    lo, hi = joint_bounds(system)
    return [np.concatenate([rng.uniform(lo, hi), rng.uniform(-1, 1, len(lo))]) for _ in range(n)]


@dataclass
class ControlLaw:
    """The feedback in the measured joint state (q, qd) of every arm, ready to emit.

    ``A(x) w = v - b(x)`` decides the generalized acceleration w (NW), the input map
    ``tau = U(x, w)`` (affine in w) the torques (NU), ``z = T(x)`` the linearizing coordinates,
    so that ``tau = alpha(x) + beta(x) v`` (001, eq. 5-6; 000, eq. 11-12).

    Attributes
    ----------
    q, qd : SX (nq,)
    A, b, z : SX
    linearization : Linearization
        The engine's result (in its own state variables).
    U : SX (NU,)
        The input map in (q, qd, w[, aux][, blocks.x, blocks.K_sym, blocks.P_sym]): for an arm
        one Newton-Euler pass with qdd = w (the engine's preliminary feedback M w + C qd + G
        without forming M), for a closed chain the load distribution of seed 000 eq. 12.
    w : SX (NW,)
        The symbol of the generalized acceleration in U.
    H : SX (NW,) or None
        Null-space term of a redundant A: w = A^+ (v - b) + (I - A^+ A) H (000, eq. 12).
    aux, aux_val : SX or None
        Symbols in U for values the linearization computes once (cos and sin of q; for a
        closed chain also each arm's commanded internal contact wrench), and those values.
    blocks : Blocks or None
        Square systems the runtime solves numerically between lin and u (closed chain).
    A_inv, A_cond : SX (NW, NY), (1,) or None
        A^-1 in closed form (closed chain: blockdiag(I, E(e))) and a conditioning estimate of
        A; the runtime multiplies by A^-1 instead of factoring A, unless the estimate is
        below the singular threshold, where it damps A as after an LU.
    """
    q: ca.SX
    qd: ca.SX
    A: ca.SX
    b: ca.SX
    z: ca.SX
    linearization: Linearization
    U: ca.SX
    w: ca.SX
    H: ca.SX | None = None
    aux: ca.SX | None = None
    aux_val: ca.SX | None = None
    blocks: "Blocks | None" = None
    A_inv: ca.SX | None = None
    A_cond: ca.SX | None = None


@dataclass
class Blocks:
    """``K_j x_j = P_j w + c_j`` for j < NBLK, each k x k, solved by the runtime's LU after w
    and before u (for a closed chain each arm's ``(P J_i) theta_i'' = PX_i w + acc0_i``).

    Attributes
    ----------
    K, P, c : lists of SX (k, k), (k, k), (k, 1)
        Their values in (q, qd), computed by lin.
    x, K_sym, P_sym : SX (NBLK k,), (NBLK k k,), (NBLK k k,)
        The symbols of the solutions and of the (column-major, stacked) matrices in U.
    """
    K: list
    P: list
    c: list
    x: ca.SX
    K_sym: ca.SX
    P_sym: ca.SX

    @property
    def k(self) -> int:
        return int(self.K[0].shape[0])

    def __len__(self) -> int:
        return len(self.K)


def _object_samples(system: System, n: int = 16, seed: int = 0) -> list[np.ndarray]:
    """Random object states (pose, twist) off the ZYX singularity, for the engine's checks."""
    rng = np.random.default_rng(seed)
    k = 3 if system.task.orientation == "planar" else 6
    out = []
    for _ in range(n):
        y = rng.uniform(-1, 1, k)
        if k == 6:
            y[4] = rng.uniform(-1.2, 1.2)
        out.append(np.concatenate([y, rng.uniform(-1, 1, k)]))
    return out


def control_law(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """Linearize `system` with the engine and express the feedback in the joint state."""
    s = model.sym
    where = system.path or "<memory>"
    if system.controller.formulation == "task_space":
        if model.ny > model.nq:
            # advice that fits the file: 'none'/'planar' only help arms of 3 to 5 joints
            o, k = system.task.orientation, model.ny // len(system.arms)
            short = [a for a in system.arms if a.nq < k]
            if o == "zyx" and all(a.nq >= 3 for a in short):
                advice = "use orientation 'none' (position) or 'planar' (x, y, yaw) for arms of 3 to 5 joints"
            else:
                advice = f"orientation '{o}' has {k} outputs per arm and needs at least {k} joints in each"
            raise DescribeError(where, "task.orientation",
                                f"{model.ny} outputs for {model.nq} joints ("
                                + ", ".join(f"arm '{a.name}' has {a.nq}" for a in short)
                                + f"): the outputs cannot be decoupled; {advice}")
        H = None
        if model.ny < model.nq:
            # redundant arm: damp the self-motion, H = -k qd in joint accelerations
            H = -float(system.controller.extra.get("null_damping", NULL_DAMPING)) * s.qd
        aff = mechanical_system(s.q, s.qd, s.M, s.bias, s.y, Jy=s.Jy, Jy_drift=s.Jy_drift, ydot=s.ydot, null=H)
        lin = linearize(aff, sample_states(system), warn=warn)
        # tau = M w + C qd + G as one Newton-Euler pass with qdd = w, reusing cos/sin of q
        n = model.nq
        w, cs = ca.SX.sym("w", n), ca.SX.sym("cs", 2 * n)
        U = []
        for a in system.arms:
            sl = model.arm_slice(a.name)
            idx = list(range(sl.start, sl.stop))
            cs_arm = ca.vertcat(cs[idx], cs[[n + i for i in idx]])
            U.append(rnea(a, s.q[sl], s.qd[sl], w[sl], system.gravity, cs=cs_arm))
        return ControlLaw(s.q, s.qd, lin.A, lin.b, lin.T, lin, U=ca.vertcat(*U), w=w, H=H,
                          aux=cs, aux_val=ca.vertcat(ca.cos(s.q), ca.sin(s.q)))
    # closed chain: outputs = object pose y, state = (y, nu) with y' = Gamma(y) nu, nu' = w
    cc = model.closed_chain
    k = int(cc.y.numel())
    ys, ns = ca.SX.sym("y", k), ca.SX.sym("nu", k)
    if k == 6:
        ydot = ca.vertcat(ns[:3], euler_rates_from_omega(ys[3:], ns[3:]))
    else:
        ydot = ns
    aff = AffineSystem(x=ca.vertcat(ys, ns), f=ca.vertcat(ydot, ca.SX.zeros(k)),
                       g=ca.vertcat(ca.SX.zeros(k, k), ca.SX.eye(k)), h=ys)
    lin = linearize(aff, _object_samples(system), warn=warn)
    at_joints = ca.Function("at", [aff.x], [lin.A, lin.b, lin.T])(ca.vertcat(cc.y, cc.nu_))
    # the same A, b, T straight from the object rotation (no sin(atan2(...))), and A^-1
    T, A, b, A_inv, A_cond = _checked_object_output(system, model, at_joints)
    w = ca.SX.sym("w", k)
    if system.controller.extra.get("internal_wrench") == "free":
        # tau is affine in w; emitted as u(q, qd, w), cheaper than forming N (nu x k) and d
        tau = closed_chain_torque(cc, system, w)
        return ControlLaw(s.q, s.qd, A, b, T, lin, U=tau, w=w, A_inv=A_inv, A_cond=A_cond)
    # the internal-wrench law: each arm's joint accelerations by the runtime's LU, the grasp's
    # pseudo-inverse in closed form
    K, P, c = list(cc.P_J), list(cc.PX), list(cc.acc0)
    m, n = len(K), model.nq
    blocks = Blocks(K, P, c, x=ca.SX.sym("x", m * k), K_sym=ca.SX.sym("K", m * k * k),
                    P_sym=ca.SX.sym("P", m * k * k))
    lam = ca.vertcat(*internal_wrench_command(cc, system))
    # aux = [cos q; sin q; internal wrench commands (m k); (G G')^-1; Mo; bo], for u
    aux_val = ca.vertcat(ca.cos(s.q), ca.sin(s.q), lam, ca.vec(grasp_inverse(cc)), ca.vec(cc.Mo), cc.bo)
    aux = ca.SX.sym("aux", aux_val.numel())
    o = 2 * n + m * k
    tau = closed_chain_torque_from_blocks(
        system, s.q, s.qd, w, blocks.x, blocks.K_sym, blocks.P_sym, aux[2 * n:o],
        ca.reshape(aux[o:o + k * k], k, k), ca.reshape(aux[o + k * k:o + 2 * k * k], k, k),
        aux[o + 2 * k * k:], cs=aux[:2 * n])
    return ControlLaw(s.q, s.qd, A, b, T, lin, U=tau, w=w, aux=aux, aux_val=aux_val, blocks=blocks,
                      A_inv=A_inv, A_cond=A_cond)


def _checked_object_output(system: System, model: Model, derived) -> tuple[ca.SX, ...]:
    """:func:`mac.model.object_output`, checked against the engine's T, A, b (carried to the
    joint state) at sample joint states, and A^-1 against A."""
    T, A, b, A_inv, cond = object_output(model.closed_chain, system.task.orientation)
    s = model.sym
    fn = ca.Function("check", [s.q, s.qd], [derived[2], derived[0], derived[1], T, A, b, ca.mtimes(A_inv, A)])
    for x in sample_states(system, 8):
        n = model.nq
        v = [np.array(e.full()) for e in fn(x[:n], x[n:])]
        for name, d, c in zip("TAb", v[:3], v[3:6]):
            if np.all(np.isfinite(d)) and not np.allclose(c, d, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(d).max())):
                raise LinearizationError(f"the object's closed form of {name} differs from the engine's")
        if np.all(np.isfinite(v[6])) and not np.allclose(v[6], np.eye(len(v[6])), atol=1e-9):
            raise LinearizationError("the closed form of A^-1 is not the inverse of A")
    return T, A, b, A_inv, cond


@dataclass
class Compiled:
    """Results of every stage of one compile (for reports and tests)."""
    system: System
    model: Model
    law: ControlLaw
    channel: ChannelDesign
    timings: dict[str, float] = field(default_factory=dict)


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
    if any(r != 2 for r in law.linearization.r):
        raise DescribeError(system.path or "<memory>", "task",
                            f"relative degrees {law.linearization.r}: the runtime supports 2 for every output")
    lap("linearize")
    c = system.controller
    channel = design_channel(2, c.zeta, c.omega_n, c.lq)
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
                res = emit_c(system, model, law, channel, tmp / "c",
                             singular_threshold=float(c.extra.get(
                                 "singular_threshold", SINGULAR_THRESHOLD[system.codegen.real])))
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
                                          for k in ("lin", "u") if k in res.meta["instructions"]))
    return Compiled(system, model, law, channel, timings)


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
