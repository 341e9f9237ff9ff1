"""Golden generated code: ``generated/<example>/`` holds the emitted C of the examples.

Rebuild with ``python -m mac.harness.golden``; ``--check`` exits 1 when a file differs (CI and
the tests run the check).  The files depend on the CasADi version that generated them, which
``generated/CASADI_VERSION`` records.

A file is current when its text equals the golden one except in floating-point literals, which
may differ by ``LITERAL_RTOL`` relative: the design's gains come from LAPACK (the Riccati
solve behind the LQ gains), whose last digits depend on the CPU's kernels (seen: 41.421356237308984
against 41.42135623730913 for the same wheels on two machines).
"""
from __future__ import annotations

import argparse
import math
import re
import shutil
import sys
import tempfile
from pathlib import Path

import casadi

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "generated"
#: one example of every law, of every actuation (torque, voltage, flexible) and of float
EXAMPLES = ("puma560", "ur5", "puma560_voltage", "puma560_voltage_1khz", "ur5_flexible", "ur5_flexible_1khz", "puma560_float", "ur5_hybrid",
            "two_planar3", "two_planar3_flexible", "two_ur5_leader_follower", "two_ur5_lf_push",
            "two_planar3_circle", "two_planar3_circle_adaptive", "two_planar3_corner", "two_planar3_moving_floor",
            "two_planar3_flexible_passivity", "ur5_runtime_payload")

__all__ = ["regenerate", "differences", "same_text", "LITERAL_RTOL"]

#: how far a floating-point literal of the generated code may move (relative) between machines
LITERAL_RTOL = 1e-9
_FLOAT = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![\w.])")


def _emit(example: str, out: Path) -> None:
    # mac.compiler loads python-control and matplotlib (~0.6 s): not by import mac.harness.golden (same_text)
    from ..compiler import compile_stages

    compile_stages(ROOT / "examples" / f"{example}.yaml", out, log=lambda m: None, build=False)


def regenerate() -> None:
    """Rewrite generated/ from the examples."""
    GOLDEN.mkdir(exist_ok=True)
    for ex in EXAMPLES:
        dest = GOLDEN / ex
        if dest.exists():
            shutil.rmtree(dest)
        _emit(ex, dest)
    (GOLDEN / "CASADI_VERSION").write_text(casadi.__version__ + "\n")


def differences(exact: bool = False) -> list[str]:
    """Files of generated/ that the current compiler would write differently; `exact`: byte for
    byte, literals too (a refactor on one machine must keep every golden byte-identical)."""
    diffs = []
    with tempfile.TemporaryDirectory() as tmp:
        for ex in EXAMPLES:
            out = Path(tmp) / ex
            _emit(ex, out)
            for sub in ("c", "."):
                new, old = out / sub, GOLDEN / ex / sub
                names = sorted({p.name for p in new.iterdir() if p.is_file()} |
                               ({p.name for p in old.iterdir() if p.is_file()} if old.is_dir() else set()))
                diffs += [f"{ex}/{sub}/{n}".replace("/./", "/") for n in names
                          if not (new / n).is_file() or not (old / n).is_file()
                          or not same_text((new / n).read_text(), (old / n).read_text(), rtol=0.0 if exact else LITERAL_RTOL)]
    return diffs


def same_text(a: str, b: str, rtol: float = LITERAL_RTOL) -> bool:
    """Whether `a` and `b` are equal outside their numeric literals and equal within `rtol`
    (relative, and 1e-300 absolute) in them."""
    if a == b:
        return True
    if rtol == 0.0:
        return False
    pa, pb = _FLOAT.split(a), _FLOAT.split(b)
    na, nb = _FLOAT.findall(a), _FLOAT.findall(b)
    if pa != pb or len(na) != len(nb):
        return False
    for x, y in zip(na, nb):
        if x == y:
            continue
        u, v = float(x), float(y)
        if not math.isclose(u, v, rel_tol=rtol, abs_tol=1e-300):
            return False
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mac.harness.golden", description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare instead of rewriting")
    ap.add_argument("--exact", action="store_true",
                    help="with --check: byte for byte, literals too (for a refactor on one machine)")
    args = ap.parse_args(argv)
    if not (ROOT / "pyproject.toml").is_file() or not (ROOT / "examples").is_dir():
        # an installed copy: generated/ and examples/ belong to the repository
        print(f"mac: error: {ROOT}: expected a checkout of the mac repository (generated/ and examples/ "
              "live there; install it with python -m pip install -e .)", file=sys.stderr)
        return 2
    if not args.check:
        regenerate()
        print(f"rewrote {GOLDEN}")
        return 0
    d = differences(exact=args.exact)
    for f in d:
        print(f"out of date: generated/{f}")
    return 1 if d else 0


if __name__ == "__main__":
    sys.exit(main())
