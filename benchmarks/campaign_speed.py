"""Campaign throughput (docs/campaigns.md, "Throughput"): closed loops per second of
``mac campaign`` and the wall time of a 10,000-sample campaign, per example.

    python benchmarks/campaign_speed.py [--samples 100] [--workers 2] [--duration 6] [EXAMPLE ...]
    python benchmarks/campaign_speed.py --instructions [--samples 20] [EXAMPLE ...]
    python benchmarks/campaign_speed.py --before [...]

Each example (default: the free arms ur5 and puma560, the closed chain two_ur5 and the
contact plant ur5_hybrid) runs ``run_campaign(system, N, 0.3, duration=6)`` (every sample two
closed loops of 6 s at the file's rate, with and without LQ) on ``--workers`` processes and on
one (``--workers 1``: the single-core figure, which scales with the cores a machine gives);
printed: loops/s, the projected wall time of 10,000 samples (the compiles apart) and the
machine's load average before and after (other users of the cores slow every figure).

``--instructions`` counts instead the user-space instructions of one loop (``perf stat -e
instructions:u`` of two one-worker campaigns of N and 2N samples, their difference over N
samples' loops: the compiles and imports cancel), which the machine's load does not change.
``--before`` compiles the controller's library of the compiled loop with the firmware's
flags (``mac.build.CFLAGS``, -O2) instead of ``mac.harness.fastsim.LOOP_CFLAGS`` (-O3
-march=native), the loop before issue 28.
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import mac
from mac.build import CFLAGS
from mac.campaign import run_campaign
from mac.harness import fastsim

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ("ur5", "puma560", "two_ur5", "ur5_hybrid")
SAMPLES_10K = 10_000


def _load() -> str:
    return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg())


def throughput(name: str, samples: int, workers: int, duration: float) -> tuple[float, float]:
    """(loops/s, the projected seconds of 10,000 samples) of one campaign of `samples`."""
    system = mac.load_system(ROOT / "examples" / f"{name}.yaml")
    r = run_campaign(system, samples, 0.3, duration=duration, workers=workers)
    per_sample = 1 if r.one else 2  # with and without LQ, or one law
    rate = per_sample * samples / r.elapsed
    return rate, per_sample * SAMPLES_10K / rate


def instructions(name: str, samples: int, duration: float, before: bool) -> float:
    """User-space instructions of one closed loop (perf stat, see the module docstring)."""
    counts = []
    for n in (samples, 2 * samples):
        cmd = ["perf", "stat", "-x,", "-e", "instructions:u", sys.executable, __file__, "--one", name,
               "--samples", str(n), "--duration", str(duration), *(["--before"] if before else [])]
        err = subprocess.run(cmd, capture_output=True, text=True, check=True).stderr
        m = re.search(r"^(\d+),,instructions", err, re.M)
        if not m:
            raise RuntimeError(f"perf stat gave no instruction count: {err[-500:]}")
        counts.append(int(m.group(1)))
    system = mac.load_system(ROOT / "examples" / f"{name}.yaml")
    per_sample = 1 if system.controller.lq is None else 2
    return (counts[1] - counts[0]) / (per_sample * samples)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("examples", nargs="*", default=list(EXAMPLES))
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--instructions", action="store_true", help="count instructions per loop (perf stat)")
    ap.add_argument("--before", action="store_true", help="the controller's library at the firmware's -O2")
    ap.add_argument("--one", help=argparse.SUPPRESS)  # one one-worker campaign (what --instructions counts)
    args = ap.parse_args()
    if args.before:
        fastsim.LOOP_CFLAGS = list(CFLAGS)
    if args.one:
        run_campaign(mac.load_system(ROOT / "examples" / f"{args.one}.yaml"), args.samples, 0.3,
                     duration=args.duration, workers=1)
        return
    for name in args.examples:
        if args.instructions:
            n = instructions(name, args.samples, args.duration, args.before)
            print(f"{name:12s} {n / 1e6:8.1f} M instructions a closed loop of {args.duration:g} s", flush=True)
            continue
        before = _load()
        rows = []
        for w in sorted({args.workers, 1}, reverse=True):
            t0 = time.perf_counter()
            rate, t10k = throughput(name, args.samples, w, args.duration)
            rows.append(f"{w} worker(s) {rate:7.1f} loops/s (10,000 samples: {t10k / 60:5.1f} min; "
                        f"this run {time.perf_counter() - t0:.0f} s with its compiles)")
        print(f"{name:12s} " + "; ".join(rows) + f"; {before} -> {_load()}", flush=True)


if __name__ == "__main__":
    main()
