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

import casadi as ca
import numpy as np

from .build import BuildError, Controller, build_shared
from .describe import DescribeError, System, load_system
from .design import ChannelDesign, design_channel
from .emit import emit_c
from .linearize import AffineSystem, Linearization, LinearizationError, linearize, mechanical_system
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
            raise DescribeError(where, "task.orientation",
                                f"{model.ny} outputs for {model.nq} joints: the outputs cannot be "
                                "decoupled; use orientation 'none' or 'planar' for this arm")
        H = None
        if model.ny < model.nq:
            # redundant arm: damp the self-motion, H = -k qd in joint accelerations
            H = -float(system.controller.extra.get("null_damping", 10.0)) * s.qd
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
    outdir = Path(outdir)
    outdir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.", dir=outdir.parent))
    try:
        (tmp / "c").mkdir()
        res = emit_c(system, model, law, channel, tmp / "c",
                     singular_threshold=float(c.extra.get(
                         "singular_threshold", 1e-3 if system.codegen.real == "float" else 1e-6)))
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
        + "; SX instructions " + ", ".join(f"{k} {res.meta['instructions'][k]}"
                                          for k in ("lin", "u") if k in res.meta["instructions"]))
    return Compiled(system, model, law, channel, timings)
