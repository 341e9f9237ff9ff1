"""`mac bench --python`: the cost of a controller call from Python, beside ``pinocchio.rnea``.

In one process, on the same state: ``ctrl.step`` and ``ctrl.step_x`` through the compiled
extension (csrc/mac_pyext.c), the same call through ctypes as mac 0.1's
``Controller.step`` made it (the "before"), ``pinocchio.rnea`` of the system's arms from
Python (Pinocchio's own C++ binding: what a Python user compares with), and the C tick of
the same objects: ``ctrl.step_many`` per state over a batch (one C loop, no Python in it).
Each figure is the best of several repeats of many calls (microseconds per call; the best
is the least disturbed by other processes).
"""
from __future__ import annotations

import ctypes
import tempfile
import timeit
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..build import Controller
from ..describe import System
from ..model import build_model, closure
from .reference import PinocchioSystem
from .simulate import default_simulation

__all__ = ["PythonCallResult", "python_call_bench"]


@dataclass
class PythonCallResult:
    """Microseconds per call of one system's controller from Python."""
    name: str
    entry: str                  # the timed entry: step or step_x
    tick_us: float              # step_many per state (the C tick of the same objects)
    step_us: float | None       # ctrl.step (None: the law has no step)
    step_out_us: float | None   # ctrl.step(..., out=u)
    step_x_us: float
    ctypes_us: float            # the ctypes call of mac 0.1 (step, else step_x)
    rnea_us: float | None       # pinocchio.rnea over the system's arms
    arms: int
    batch: int

    def summary(self) -> str:
        s = [f"{self.name}: C tick {self.tick_us:.3f} us (step_many per state, N = {self.batch})"]
        if self.step_us is not None:
            s.append(f"ctrl.step {self.step_us:.3f} us ({self.step_us - self.tick_us:+.3f} over the tick; "
                     f"out= {self.step_out_us:.3f} us)")
        s.append(f"ctrl.step_x {self.step_x_us:.3f} us")
        s.append(f"ctypes {self.entry} (before) {self.ctypes_us:.2f} us "
                 f"({self.ctypes_us / (self.step_us or self.step_x_us):.0f}x slower)")
        if self.rnea_us is not None:
            s.append(f"pinocchio.rnea {self.rnea_us:.3f} us" + (f" ({self.arms} arms)" if self.arms > 1 else ""))
        return "; ".join(s)


def _ctypes_call(ctrl: Controller):
    """The ctypes call of mac 0.1's Controller.step (or step_x), on a work struct of its own:
    every argument converted with np.asarray/ascontiguousarray and passed as a pointer."""
    lib, real = ctrl._lib, ctypes.c_float if ctrl.abi["real"] == "float" else ctypes.c_double
    dt = np.float32 if ctrl.abi["real"] == "float" else np.float64
    R = ctypes.POINTER(real)
    work = ctypes.create_string_buffer(ctrl.abi["work"])
    getattr(lib, f"{ctrl.name}_init")(work)

    def arr(x, n):
        a = np.ascontiguousarray(np.asarray(x, dtype=dt).reshape(-1))
        if a.size != n:
            raise ValueError(f"expected {n} values, got {a.size}")
        return a

    def ptr(a):
        return a.ctypes.data_as(R)

    if ctrl._has_step:
        f = getattr(lib, f"{ctrl.name}_step")

        def step(t, q, qd, yd, ydd, yddd):
            q, qd = arr(q, ctrl.nq), arr(qd, ctrl.nq)
            yd, ydd, yddd = arr(yd, ctrl.ny), arr(ydd, ctrl.ny), arr(yddd, ctrl.ny)
            tau = np.zeros(ctrl.nu, dtype=dt)
            int(f(work, float(t), ptr(q), ptr(qd), ptr(yd), ptr(ydd), ptr(yddd), ptr(tau)))
            return tau.astype(float)
        return step
    f = getattr(lib, f"{ctrl.name}_step_x")

    def step_x(t, x, ref):
        x = arr(x, ctrl.nx)
        ref = arr(np.asarray(ref, dtype=float), ctrl.nref)
        u = np.zeros(ctrl.nu, dtype=dt)
        int(f(work, float(t), ptr(x), ptr(ref), None, ptr(u)))
        return u.astype(float)
    return step_x


def python_call_bench(system: System, outdir: str | Path | None = None, *, number: int = 20000,
                      repeat: int = 15, batch: int = 1000, rnea: bool = True) -> PythonCallResult:
    """Time the calls of `system`'s controller from Python (compiled into `outdir`, default a
    temporary folder) beside ``pinocchio.rnea``; see the module docstring.

    The state is the start of the system's ``simulate:`` block, else the default start of
    :func:`mac.harness.simulate.default_simulation`, with small joint rates; the reference is
    the output there plus 1 cm / 0.01 rad.
    """
    # mac.compiler loads python-control and matplotlib (~0.6 s): only when a controller is compiled
    from ..compiler import compile as mac_compile

    with tempfile.TemporaryDirectory(prefix="mac-pycall-") as tmp:
        ctrl = mac_compile(system, Path(outdir or Path(tmp) / system.name), log=lambda m: None)
        model = build_model(system)
        sim = system.simulation or default_simulation(system, model)
        q = np.asarray(sim.q0, dtype=float)
        if getattr(sim, "object_pose", None) is not None:
            q = closure(system, sim.object_pose, sim.q0, model=model)
        qd = np.full(ctrl.nq, 0.05)
        x = np.r_[q, qd, np.zeros(ctrl.nx - 2 * ctrl.nq)]
        ncol = ctrl.nref // ctrl.ny
        ref = np.zeros((ctrl.ny, ncol))
        ref[:, 0] = model.output(q) + 0.01
        z = np.zeros(ctrl.ny)
        yd = ref[:, 0].copy()
        out = np.empty(ctrl.nu)
        X, REF = np.tile(x, (batch, 1)), np.tile(ref, (batch, 1, 1))
        U = np.empty((batch, ctrl.nu))
        old = _ctypes_call(ctrl)
        n_many = max(1, number // batch)
        cases = {"tick": (lambda: ctrl.step_many(0.0, X, REF, out=U), n_many, n_many * batch),
                 "step_x": (lambda: ctrl.step_x(0.0, x, ref), number, number)}
        if ctrl._has_step:
            cases["step"] = (lambda: ctrl.step(0.0, q, qd, yd, z, z), number, number)
            cases["step_out"] = (lambda: ctrl.step(0.0, q, qd, yd, z, z, out=out), number, number)
            cases["ctypes"] = (lambda: old(0.0, q, qd, yd, z, z), number // 10, number // 10)
        else:
            cases["ctypes"] = (lambda: old(0.0, x, ref), number // 10, number // 10)
        if rnea:
            ps = PinocchioSystem(system)
            args = [(a.model, a.data, q[s].copy(), qd[s].copy(), np.zeros(s.stop - s.start))
                    for a, s in zip(ps.arms, ps.slices)]
            if len(args) == 1:
                m, d, qa, va, aa = args[0]
                cases["rnea"] = (lambda: pin.rnea(m, d, qa, va, aa), number, number)
            else:
                cases["rnea"] = (lambda: [pin.rnea(*a) for a in args], number, number)
        # rounds of every case in turn, the best round of each: a disturbance by another
        # process spreads over the cases instead of hitting one
        best = {k: float("inf") for k in cases}
        for _ in range(repeat):
            for k, (fn, n, calls) in cases.items():
                best[k] = min(best[k], timeit.timeit(fn, number=n) / calls * 1e6)
        tick, step_x_us, ctypes_us = best["tick"], best["step_x"], best["ctypes"]
        step_us, step_out_us, rnea_us = best.get("step"), best.get("step_out"), best.get("rnea")
        return PythonCallResult(system.name, "step" if ctrl._has_step else "step_x", tick, step_us, step_out_us,
                                step_x_us, ctypes_us, rnea_us, len(system.arms), batch)
