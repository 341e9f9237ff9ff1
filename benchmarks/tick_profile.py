"""Where one tick's instructions go: callgrind per function of ``<name>_step`` (issue 28).

    python benchmarks/tick_profile.py SYSTEM.yaml [SYSTEM.yaml ...] [--no-inline]

Compiles each system (``mac.compile_stages`` without the library build), builds
``csrc/mac_bench.c`` on it as ``mac bench`` counts (``-O3 -DNDEBUG``, no ``-march=native``:
valgrind 3.19 decodes no AVX-512) and prints the instructions per tick of ``<name>_step``
(what ``mac bench`` prints) and, per function, the instructions spent in its own body
(callgrind's exclusive cost, ``callgrind_annotate``).  At -O3 the runtime's static
functions are inlined into the step, so its share is one line; ``--no-inline`` builds with
``-fno-inline`` so that every C function is a line of its own (the total then differs a
little from the bench's: calls and spills come back).  libm's sin, cos, sincos and atan2
are lines of their own either way.  Needs valgrind.
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import mac
from mac.build import compiler_command, driver_defines, run_compiler
from mac.compiler import compile_stages
from mac.files import CSRC

TICKS = 2000  # as mac bench's count: the warm-up (a tenth) is counted too


def profile(path: str, no_inline: bool) -> tuple[str, float, list[tuple[float, str]]]:
    """(name, instructions per tick, [(instructions per tick, function), ...] largest first)."""
    system = mac.load_system(path)
    with tempfile.TemporaryDirectory(prefix="mac-profile-") as tmp:
        tmp = Path(tmp)
        compile_stages(system, tmp / "out", log=lambda m: None, build=False)
        cdir = tmp / "out" / "c"
        exe = tmp / "bench"
        flags = ["-std=c99", "-O3", "-DNDEBUG", "-g"] + (["-fno-inline"] if no_inline else [])
        run_compiler([*compiler_command(), *flags, *driver_defines(system.name), "-I", cdir, CSRC / "mac_bench.c",
                      *sorted(cdir.glob("*.c")), "-o", exe, "-lm"], tmp)
        out = tmp / "cg.out"
        fn = f"{system.name}_step"
        if (cdir / f"{system.name}.h").read_text().find(f"{fn}(") < 0:
            fn += "_x"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect={fn}",
                        str(exe), str(TICKS), "1"], check=True, capture_output=True)
        per = TICKS + TICKS // 10
        total = int(re.search(r"^(?:summary|totals):\s+(\d+)", out.read_text(), re.M).group(1)) / per
        ann = subprocess.run(["callgrind_annotate", "--inclusive=no", str(out)], check=True, capture_output=True,
                             text=True).stdout
        rows = []
        for line in ann.splitlines():
            m = re.match(r"\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(\S+):(\S+)", line)
            if m and not line.lstrip().startswith("Ir"):
                n = int(m.group(1).replace(",", "")) / per
                rows.append((n, m.group(3).split(" ")[0]))
        return system.name, total, sorted(rows, reverse=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("systems", nargs="+")
    ap.add_argument("--no-inline", action="store_true", help="build with -fno-inline: one line per C function")
    args = ap.parse_args()
    if shutil.which("valgrind") is None:
        print("tick_profile.py: valgrind is not installed (apt-get install valgrind)", file=sys.stderr)
        return 2
    for path in args.systems:
        name, total, rows = profile(path, args.no_inline)
        print(f"{name}: {total:,.0f} instructions per tick (callgrind{', -fno-inline' if args.no_inline else ''})")
        for n, fn in rows:
            if n >= 1:
                print(f"  {n:8,.0f}  {100 * n / total:5.1f} %  {fn}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
