"""The leader/follower UR5 pair of docs/laws/leader_follower.md: per pair of link
parameter errors (leader / follower), the largest relative position and velocity errors with
and without the optimal coordinator (001, eq. 28-31), 1 kHz along the example's move, both
arms starting on target.

    python benchmarks/leader_follower.py [--errors -0.1,0.1 0,0.2 0.1,0.1]
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np

import mac
from mac.harness.plants import scaled_params
from mac.harness.simulate import scenario_reference, simulate

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--errors", nargs="+", default=["-0.1,0.1", "0,0.2", "0.1,0.1"],
                    help="leader,follower relative errors of the plant's masses and inertias")
    args = ap.parse_args(argv)
    system = mac.load_system(ROOT / "examples" / "two_ur5_leader_follower.yaml")
    off = dataclasses.replace(system, controller=dataclasses.replace(system.controller, options=dataclasses.replace(
        system.controller.options, coordinator=None)))
    names = [a.name for a in system.arms]
    leader = system.controller.options.leader
    follower = next(n for n in names if n != leader)
    with tempfile.TemporaryDirectory() as tmp:
        ctrls = {k: mac.compile(s, Path(tmp) / k, log=lambda m: None) for k, s in (("with", system), ("without", off))}
        print(f"{'leader / follower':>18} | rel. position (mm) with / without | rel. velocity (mm/s) with / without "
              "| leader position (mm)")
        for pair in args.errors:
            ea, eb = (float(v) for v in pair.split(","))
            params = scaled_params(system, {leader: ea, follower: eb})
            out = {}
            for k, s in (("with", system), ("without", off)):
                q0 = np.tile(np.array(s.simulation.q0)[:6], 2)  # the follower on its target
                r = simulate(ctrls[k], s, scenario_reference(s, q0), q0, duration=s.simulation.duration,
                             params=params)
                out[k] = (1e3 * r.max_relative_error(), 1e3 * r.max_relative_velocity_error(),
                          1e3 * r.max_position_error())
            print(f"{f'{ea:+.0%} / {eb:+.0%}':>18} | {out['with'][0]:14.3g} / {out['without'][0]:<14.3g} "
                  f"| {out['with'][1]:16.3g} / {out['without'][1]:<16.3g} | {out['with'][2]:.3g}")


if __name__ == "__main__":
    main()
