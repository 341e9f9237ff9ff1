"""The runtime's conditioning estimate at states around the singular sets of the PUMA 560,
UR5 and Panda, against numpy's sigma_min / sigma_max (issue 9's table).

    python benchmarks/singularity_table.py [--states 20000] [--seed 20261215]

Per arm: how many states have a true conditioning below the threshold / 10 and how many of
those returned status 0 (must be none), the estimate / true ratio, and the largest torque of
a status-0 step per decade of the true conditioning (qd = 0, target y(q) + 0.01).
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import mac
from mac.harness.singular import conditioning_table, near_singular_states

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=20000)
    ap.add_argument("--seed", type=int, default=20261215)
    ap.add_argument("examples", nargs="*", default=["puma560", "ur5", "panda"])
    args = ap.parse_args()
    eps = 1e-6
    with tempfile.TemporaryDirectory() as tmp:
        for ex in args.examples:
            system = mac.load_system(ROOT / "examples" / f"{ex}.yaml")
            model = mac.build_model(system)
            ctrl = mac.compile(system, Path(tmp) / ex, log=lambda m: None)
            qs = near_singular_states(model, args.states, np.random.default_rng(args.seed), points=60)
            r = conditioning_table(ctrl, model, qs)
            below = r.true < eps / 10
            ratio = r.estimate / r.true
            res = r.true > 1e-8
            print(f"{ex}: {args.states} states, {below.sum()} with true c < {eps / 10:g}, of which "
                  f"{np.sum(below & (r.status == 0))} returned status 0; estimate / true (true > 1e-8) "
                  f"{ratio[res].min():.3f} .. {ratio[res].max():.3f}, median {np.median(ratio[res]):.3f}; "
                  f"largest status-0 torque {r.worst_ok_torque():.3g} N m")
            print(f"  {'true c':>16} {'states':>7} {'status 0':>9} {'max |tau| at status 0 (N m)':>29}")
            for lo in 10.0 ** np.arange(-10, 0):
                sel = (r.true >= lo) & (r.true < 10 * lo)
                ok = sel & (r.status == 0)
                if sel.any():
                    print(f"  [{lo:.0e}, {10 * lo:.0e}) {sel.sum():7d} {ok.sum():9d} "
                          f"{(r.tau_max[ok].max() if ok.any() else 0):29.3g}")


if __name__ == "__main__":
    main()
