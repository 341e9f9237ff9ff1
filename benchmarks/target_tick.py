"""Instructions of one tick of every example law's float build on the emulated Cortex-M4F,
and what fits at 168 MHz (issue 28's table in docs/firmware.md).

    python benchmarks/target_tick.py [--states 32] [EXAMPLE ...] [--also EXAMPLE ...]

Per law one example (the float example where there is one, else a float copy of the law's
example in ``PICK``, ``codegen.real: float``; every law of examples/ is covered): the
instructions ``<name>_step_x`` executes per tick on QEMU's mps2-an386 (-O2, as
``mac compile --target cortex-m4f``; mac.harness.firmware.count_calls, one trace line per
instruction), mean and max over states of a closed-loop run, the VDIV/VSQRT among them (14
cycles each: "cycles, at least" is the largest of instructions + 13 x VDIV/VSQRT), the
tick time at 168 MHz with one instruction per cycle (a lower bound: an instruction count, not
a cycle count) and the largest control rate with 50 % headroom.  Needs arm-none-eabi-gcc and
qemu-system-arm.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import mac
from mac.build import cross_compile
from mac.harness.firmware import CLOCK_HZ, HEADROOM, tick_budget, tick_instructions, tick_states
from mac.laws import law_of

ROOT = Path(__file__).resolve().parents[1]

#: the example of each law where it has no float one (the firmware table's systems)
PICK = {"motor_voltage": "puma560_voltage", "flexible_joint": "ur5_flexible", "hybrid": "ur5_hybrid",
        "closed_chain": "two_puma560", "leader_follower": "two_ur5_leader_follower",
        "variable_structure": "two_planar3_circle", "adaptive_sliding_mode": "two_planar3_circle_adaptive",
        "flexible_closed_chain": "two_planar3_flexible", "flexible_passivity": "ur5_flexible_passivity"}


def law_examples() -> list[tuple[str, str]]:
    """(law, example) for every law of examples/: its float example, else PICK's, else the first."""
    by_law: dict[str, list] = {}
    for f in sorted((ROOT / "examples").glob("*.yaml")):
        s = mac.load_system(f)
        by_law.setdefault(law_of(s).name, []).append((f.stem, s.codegen.real))
    out = []
    for law, exs in by_law.items():
        floats = [e for e, real in exs if real == "float"]
        out.append((law, floats[0] if floats else PICK.get(law, exs[0][0])))
    return sorted(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=32, help="states of the closed-loop run per law (32)")
    ap.add_argument("examples", nargs="*", help="examples/ names (default: one per law)")
    ap.add_argument("--also", nargs="*", default=[], help="examples/ names to add to the default rows")
    args = ap.parse_args()
    rows = [(law_of(mac.load_system(ROOT / "examples" / f"{e}.yaml")).name, e) for e in args.examples] or law_examples()
    rows += [(law_of(mac.load_system(ROOT / "examples" / f"{e}.yaml")).name, e) for e in args.also]
    mhz = CLOCK_HZ / 1e6
    print("| law | example (float) | flash | instructions / tick, mean | max | of them VDIV/VSQRT | "
          "cycles, at least | "
          f"tick at {mhz:.0f} MHz, 1 instr./cycle | largest rate, {HEADROOM * 100:.0f} % headroom |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="mac-tick-") as tmp:
        for law, ex in rows:
            t0 = time.perf_counter()
            system = mac.load_system(ROOT / "examples" / f"{ex}.yaml")
            system = dataclasses.replace(system, codegen=dataclasses.replace(system.codegen, real="float"))
            out = Path(tmp) / ex
            ctrl = mac.compile(system, out, log=lambda m: None)
            flash = cross_compile(out, "cortex-m4f")["flash"]
            counts, long = tick_instructions(out, Path(tmp) / f"{ex}-fw", *tick_states(ctrl, system, args.states))
            b = tick_budget(counts, long)
            print(f"| {law} | {ex} | {flash:,} B | {b['mean']:,.0f} | {b['max']:,} | {b['long_max']} | "
                  f"{b['cycles_max']:,} | "
                  f"{b['t_max'] * 1e6:.1f} us | {b['rate'] / 1e3:.1f} kHz |", flush=True)
            print(f"  ({ex}: {time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
