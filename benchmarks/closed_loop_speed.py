"""Closed-loop time: the Python loop (mac.harness.simulate.simulate) beside the compiled one
(mac.harness.fastsim.simulate_fast), 6 s at a 1 kHz zero-order hold with an RK4 plant.

    python benchmarks/closed_loop_speed.py [--duration 6] [SYSTEM ...]
    python benchmarks/closed_loop_speed.py --instructions [SYSTEM]

Prints per system the Python loop's time and, for the compiled loop with the plant's
dynamics generated (the default: the free arms' aba, the closed chains' constrained step) and
through Pinocchio's templates (``dynamics="pinocchio"``: aba, ``constraintDynamics``):
its total (plant set-up, the C++ call, the records; the reference is sampled once by
``CompiledLoop``) and the C++ call alone (median of 5 runs after one warm-up; the first call
builds the C++ loop, the generated dynamics and the controller's library once), and the
largest difference of q from the Python loop (and of the internal wrench for the closed
chain).  `--instructions` counts the compiled loop's instructions instead (valgrind's
callgrind, one run of each dynamics, summed per library: the generated plant, the loop with
Pinocchio's templates, the controller, libm), which a loaded or virtual machine does not
change.

Measured on this 2-core virtual machine (its speed varies by about 30 % from minute to
minute; the closing note of issue 12 has the run these numbers come from):

    see docs/install.md, "The free arms' dynamics, generated" and "The closed chains' step,
    generated"
"""
from __future__ import annotations

import argparse
import dataclasses
import re
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

import mac
from mac.harness.fastsim import CompiledLoop, fallback_reason, simulate_fast
from mac.harness.simulate import run_scenario, scenario_reference, simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CASES = [("ur5", [0.3, -1.2, 1.5, -0.8, 1.2, 0.4], 1e-3), ("puma560_voltage", [0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, np.pi / 2], 1e-4),
         ("ur5_flexible", [0.3, -1.2, 1.5, -0.8, 1.2, 0.4], 1e-4), ("two_ur5", None, 1e-3),
         ("three_ur5", None, 1e-3), ("two_panda", None, 1e-3), ("two_puma560", None, 1e-3),
         ("two_planar3_flexible", None, 1e-4)]
DYNAMICS = ("generated", "pinocchio")


def _setup(name, q0, tmp):
    system = mac.load_system(EXAMPLES / f"{name}.yaml")
    ctrl = mac.compile(system, Path(tmp) / name, log=lambda m: None)
    if q0 is None:  # a closed chain: the closure of the simulate: block's object pose
        from mac.model import closure
        q0 = closure(system, system.simulation.object_pose, system.simulation.q0)
    return system, ctrl, np.asarray(q0, float)


def timings(args) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for name, q0, dt in CASES:
            if args.systems and name not in args.systems:
                continue
            system, ctrl, q0 = _setup(name, q0, tmp)
            why = fallback_reason(ctrl, system)
            if why:
                sim = dataclasses.replace(system.simulation, duration=args.duration, rate=1000.0, dt=dt)
                t0 = time.perf_counter()
                run_scenario(ctrl, dataclasses.replace(system, simulation=sim))
                print(f"{name:16s} dt {dt:g} s: python {time.perf_counter() - t0:8.3f} s; compiled: n/a ({why})")
                continue
            ref = scenario_reference(system, q0, max(ctrl.relative_degree))
            kw = dict(duration=args.duration, dt=dt, rate=1000.0)
            t0 = time.perf_counter()
            a = simulate(ctrl, system, ref, q0, **kw)
            py = time.perf_counter() - t0
            line = f"{name:16s} dt {dt:g} s: python {py:8.3f} s"
            for dyn in DYNAMICS:
                simulate_fast(ctrl, system, ref, q0, dynamics=dyn, **kw)  # warm-up: builds and loads once
                tot, loop = [], []
                for _ in range(5):
                    t0 = time.perf_counter()
                    b = simulate_fast(ctrl, system, ref, q0, dynamics=dyn, **kw)
                    tot.append(time.perf_counter() - t0)
                    loop.append(b.loop_seconds)
                line += (f"; compiled ({dyn}) total {1e3 * np.median(tot):7.1f} ms, C++ call {1e3 * np.median(loop):7.1f} ms "
                         f"({py / np.median(tot):.0f}x), max |dq| {np.abs(a.q - b.q).max():.1e}, "
                         f"status equal {np.array_equal(a.status, b.status)}"
                         + (f", max |d internal| {np.abs(a.internal - b.internal).max():.1e}" if a.internal.size else ""))
            print(line)


def one_run(name: str, dynamics: str, duration: float) -> None:
    """One compiled run (what --instructions counts; everything built beforehand)."""
    case = {c[0]: c for c in CASES}[name]
    with tempfile.TemporaryDirectory() as tmp:
        system, ctrl, q0 = _setup(name, case[1], tmp)
        ref = scenario_reference(system, q0, max(ctrl.relative_degree))
        loop = CompiledLoop(ctrl, system, ref, q0, duration=duration, dt=case[2], rate=1000.0, dynamics=dynamics)
        loop.run()


def instructions(args) -> None:
    name = (args.systems or ["ur5"])[0]
    for dyn in DYNAMICS:  # build and cache first, outside valgrind
        one_run(name, dyn, 0.01)
    with tempfile.TemporaryDirectory() as tmp:
        for dyn in DYNAMICS:
            out = Path(tmp) / f"cg.{dyn}"
            subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable,
                            __file__, "--one-run", dyn, "--duration", str(args.duration), name],
                           check=True, capture_output=True)
            text = subprocess.run(["callgrind_annotate", str(out)], check=True, capture_output=True, text=True).stdout
            parts = defaultdict(int)
            for line in text.splitlines():
                m = re.match(r"\s*([\d,]+)\s", line)
                if not m:
                    continue
                n = int(m.group(1).replace(",", ""))
                for key, pat in (("generated plant", "/plant-"), ("loop and Pinocchio's templates", "mac_fastsim.so"),
                                 ("controller", "_mac_fastctl_"), ("libm (the whole process)", "libm.so")):
                    if pat in line:
                        parts[key] += n
            total = sum(parts.values())
            print(f"{name} {args.duration:g} s, dynamics {dyn}: {total / 1e6:.1f} M instructions in the loop ("
                  + ", ".join(f"{k} {v / 1e6:.1f} M" for k, v in sorted(parts.items(), key=lambda kv: -kv[1])) + ")")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--instructions", action="store_true", help="count instructions (callgrind) instead of timing")
    ap.add_argument("--one-run", choices=DYNAMICS, help=argparse.SUPPRESS)
    ap.add_argument("systems", nargs="*", help="a subset of " + ", ".join(c[0] for c in CASES))
    args = ap.parse_args()
    if args.one_run:
        one_run((args.systems or ["ur5"])[0], args.one_run, args.duration)
    elif args.instructions:
        instructions(args)
    else:
        timings(args)


if __name__ == "__main__":
    main()
