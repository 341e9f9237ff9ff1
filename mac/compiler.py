"""The whole pipeline: describe -> model -> linearize -> design -> emit -> build.

:func:`compile` writes ``OUTDIR/c/`` (the C sources), ``OUTDIR/lib/`` (the shared library for
Python) and ``OUTDIR/controller.json`` (sizes and metadata) into a temporary sibling folder
and moves it into place only when every stage succeeded, so a failure never leaves a
half-written output folder behind.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .build import BuildError, Controller, build_shared
from .describe import DescribeError, System, load_system
from .design import ChannelDesign, design_channel
from .emit import emit_c
from .linearize import Linearization, LinearizationError, linearize, mechanical_system
from .model import Model, build_model

__all__ = ["compile", "Compiled", "sample_states", "linearize_system"]


def sample_states(system: System, n: int = 24, seed: int = 0) -> list[np.ndarray]:
    """Random states x = [q, qd] within the joint limits (where finite) for compile-time checks."""
    rng = np.random.default_rng(seed)
    lo, hi = [], []
    for a in system.arms:
        for j in a.joints:
            span = np.pi if j.kind == "revolute" else 0.5
            lim = j.qlim if j.qlim is not None and np.all(np.isfinite(j.qlim)) else (-span, span)
            lo.append(max(lim[0], -span))
            hi.append(min(lim[1], span))
    return [np.concatenate([rng.uniform(lo, hi), rng.uniform(-1, 1, len(lo))]) for _ in range(n)]


def linearize_system(system: System, model: Model, warn: Callable[[str], None] | None = None) -> Linearization:
    """The task-space linearization of `system` (seed 001, eq. 5-6)."""
    s = model.sym
    if system.controller.formulation != "task_space":
        raise DescribeError(system.path or "<memory>", "controller.formulation",
                            f"'{system.controller.formulation}' is not compiled yet; expected task_space")
    if model.ny > model.nq:
        raise DescribeError(system.path or "<memory>", "task.orientation",
                            f"{model.ny} outputs for {model.nq} joints: the outputs cannot be "
                            "decoupled; use orientation 'none' or 'planar' for this arm")
    aff = mechanical_system(s.q, s.qd, s.M, s.bias, s.y)
    return linearize(aff, sample_states(system), warn=warn)


@dataclass
class Compiled:
    """Results of every stage of one compile (for reports and tests)."""
    system: System
    model: Model
    linearization: Linearization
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
    """
    log = log or (lambda msg: print(msg, file=sys.stderr))
    result = compile_stages(system_or_path, outdir, log=log, build=build)
    return Controller(outdir) if build else result  # type: ignore[return-value]


def compile_stages(system_or_path, outdir, *, log, build: bool = True) -> Compiled:
    """Run every stage, write `outdir` atomically, return the intermediate results."""
    timings: dict[str, float] = {}
    t = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal t
        now = time.perf_counter()
        timings[stage] = now - t
        t = now

    system = system_or_path if isinstance(system_or_path, System) else load_system(system_or_path)
    lap("describe")
    model = build_model(system)
    lap("model")
    try:
        lin = linearize_system(system, model, warn=lambda m: log(f"warning: {m}"))
    except LinearizationError as exc:
        raise DescribeError(system.path or "<memory>", "task", f"the outputs cannot be linearized: {exc}") from None
    if any(r != 2 for r in lin.r):
        raise DescribeError(system.path or "<memory>", "task",
                            f"relative degrees {lin.r}: the runtime supports 2 for every output")
    lap("linearize")
    c = system.controller
    channel = design_channel(2, c.zeta, c.omega_n, c.lq)
    lap("design")
    outdir = Path(outdir)
    outdir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.", dir=outdir.parent))
    try:
        (tmp / "c").mkdir()
        res = emit_c(system, model, lin, channel, tmp / "c",
                     singular_threshold=float(c.extra.get("singular_threshold", 1e-6)))
        lap("emit")
        if build:
            build_shared(tmp / "c", tmp / "lib", system.name)
            lap("build")
        (tmp / "controller.json").write_text(json.dumps(res.meta, indent=1, sort_keys=True) + "\n")
        old = None
        if outdir.exists():
            old = outdir.with_name(f".{outdir.name}.old.{os.getpid()}")
            outdir.rename(old)
        tmp.rename(outdir)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BuildError:
        raise  # keeps the temporary folder named in the error, for inspection
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    log(f"{system.name}: " + ", ".join(f"{k} {1e3 * v:.0f} ms" for k, v in timings.items())
        + f"; lin {res.meta['instructions']['lin']} SX instructions")
    return Compiled(system, model, lin, channel, timings)
