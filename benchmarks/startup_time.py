"""Start-up cost of `import mac`, `mac --help` and `mac --version` (median of repeated runs of
a fresh interpreter; issue: under 0.3 s on the project's 2-core machine).

    python benchmarks/startup_time.py [--runs 15]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

CASES = {
    "import mac": [sys.executable, "-c", "import mac"],
    "mac --help": [sys.executable, "-m", "mac", "--help"],
    "mac --version": [sys.executable, "-m", "mac", "--version"],
    "python (baseline)": [sys.executable, "-c", "pass"],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=15)
    args = ap.parse_args()
    for name, cmd in CASES.items():
        times = []
        for _ in range(args.runs):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            times.append(time.perf_counter() - t0)
        print(f"{name:18} median {statistics.median(times):.3f} s  (min {min(times):.3f}, max {max(times):.3f}, "
              f"{args.runs} runs)")


if __name__ == "__main__":
    main()
