"""The ``mac`` command line: ``mac verify SYSTEM.yaml`` (more subcommands per issue).

Exit status: 0 ok, 1 a check failed, 2 bad input (the message names the file, the key path
and what was expected).
"""
from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

from .describe import DescribeError, load_system

__all__ = ["main"]


def _verify(args: argparse.Namespace) -> int:
    from .harness import verify_model
    from .model import build_model

    t0 = time.perf_counter()
    system = load_system(args.system)
    t1 = time.perf_counter()
    model = build_model(system)
    t2 = time.perf_counter()
    print(f"{system.name}: {len(system.arms)} arm(s), nq = {model.nq}, ny = {model.ny}"
          f"  (describe {1e3 * (t1 - t0):.0f} ms, model {1e3 * (t2 - t1):.0f} ms)")
    counts = model.instruction_counts()
    print("SX instructions: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    report = verify_model(model, n=args.states, seed=args.seed)
    print(f"against Pinocchio:\n{report.table()}")
    return 0 if report.ok else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = argparse.ArgumentParser(prog="mac", description="multi-arm controller compiler")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("verify", help="compare the symbolic model with Pinocchio at random states")
    p.add_argument("system", help="system file (YAML)")
    p.add_argument("--states", type=int, default=200, help="number of random states (200)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.set_defaults(run=_verify)
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except DescribeError as exc:
        print(f"mac: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
