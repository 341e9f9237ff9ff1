"""The C reference generator's cost (codegen.planner; docs/c-api.md, "The reference generator").

    python benchmarks/planner_cost.py [SYSTEM.yaml] [--calls N]

Compiles SYSTEM (default examples/ur5_planned.yaml, which sets codegen.planner) and times, in
one C program built with the firmware flags (-O2), ``<name>_plan`` of the file's move (its via
points, the shortest rotation), ``<name>_ref`` at N times along it and
``<name>_plan_duration``; then, where arm-none-eabi-gcc is installed, the Cortex-M4F flash
(.text + .rodata) of ``<name>_plan.o`` and ``<name>_plan_jet.o`` (-O2, the target's flags).
Timing is noisy on a shared machine: repeat, and compare within one run.
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

MAIN = r"""
#define _POSIX_C_SOURCE 199309L  /* clock_gettime under -std=c99 */
#include <stdio.h>
#include <time.h>
#include "{name}_plan.h"
static double now(void) {{ struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }}
int main(void) {{
  static {name}_plan_t p;
  {R} y0[] = {{{y0}}}, goal[] = {{{goal}}}, via[] = {{{via}}}, lim[] = {{{lim}}}, ref[{NAME}_NREF], T, acc = 0;
  int i, s = 0, n = {calls}, reps = 200;
  double t0 = now(), t1, t2;
  for (i = 0; i < reps; ++i) s |= {name}_plan(&p, y0, {vp}, {nvia}, goal, NULL, {orient}, {start}, {dur});
  t1 = now();
  for (i = 0; i < n; ++i) {{ s |= {name}_ref(&p, {start} + {dur} * 1.2 * i / n, ref); acc += ref[0]; }}
  t2 = now();
  s |= {name}_plan_duration(&p, lim, NULL, NULL, &T);
  printf("plan %.3f us, ref %.3f us per call, plan_duration %.3f ms (status %d, %g %g)\n",
         1e6 * (t1 - t0) / reps, 1e6 * (t2 - t1) / n, 1e3 * (now() - t2), s, (double)acc, (double)T);
  return s;
}}
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("system", nargs="?", default=str(ROOT / "examples" / "ur5_planned.yaml"))
    ap.add_argument("--calls", type=int, default=200000)
    a = ap.parse_args()
    import numpy as np

    import mac
    from mac.build import CFLAGS, CROSS_CC, TARGETS, compiler_command
    from mac.harness.simulate import scenario_reference

    system = mac.load_system(a.system)
    if system.codegen.planner is None:
        print(f"{a.system}: sets no codegen.planner", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        ctrl = mac.compile(system, out, log=lambda m: None)
        ref = scenario_reference(system, system.simulation.q0, max(ctrl.relative_degree))
        pts = np.asarray(getattr(ref, "points", None))
        if pts.ndim != 2:
            print(f"{a.system}: its simulate block plans no move", file=sys.stderr)
            return 2
        vias = pts[1:-1][:system.codegen.planner]
        num = lambda v: ", ".join(repr(float(x)) for x in np.ravel(v)) or "0"
        c = MAIN.format(name=system.name, NAME=system.name.upper(), R=f"{system.name}_real", calls=a.calls,
                        y0=num(pts[0]), goal=num(pts[-1]), via=num(vias), nvia=len(vias),
                        vp="via" if len(vias) else "NULL", lim=num(np.full(pts.shape[1], 0.5)),
                        orient=int(bool(getattr(ref, "shortest", False))), start=repr(float(ref.t0)),
                        dur=repr(float(ref.T)))
        (Path(tmp) / "main.c").write_text(c)
        cdir = out / "c"
        exe = Path(tmp) / "bench"
        srcs = [str(cdir / f) for f in (f"{system.name}_plan.c", f"{system.name}_plan_jet.c") if (cdir / f).exists()]
        subprocess.run([*compiler_command(), *CFLAGS, "-I", str(cdir), str(Path(tmp) / "main.c"), *srcs,
                        "-o", str(exe), "-lm"], check=True)
        print(f"{system.name}: {len(vias)} via points, ny {ctrl.ny}, r {max(ctrl.relative_degree)}: ", end="")
        print(subprocess.run([str(exe)], capture_output=True, text=True).stdout.strip())
        if shutil.which(CROSS_CC):
            flash = {}
            for s in srcs:
                obj = Path(tmp) / (Path(s).stem + ".o")
                subprocess.run([CROSS_CC, *TARGETS["cortex-m4f"], "-O2", "-std=c99", "-ffunction-sections",
                                "-I", str(cdir), "-c", s, "-o", str(obj)], check=True)
                sz = subprocess.run(["arm-none-eabi-size", "-A", str(obj)], capture_output=True, text=True).stdout
                flash[Path(s).name] = sum(int(m.group(2)) for line in sz.splitlines()
                                          if (m := re.match(r"^\.(text|rodata)\S*\s+(\d+)", line)))
            print("Cortex-M4F flash (-O2): " + ", ".join(f"{k} {v} B" for k, v in flash.items()))
        else:
            print(f"Cortex-M4F flash: {CROSS_CC} not installed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
