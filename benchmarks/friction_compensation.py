"""Friction compensation in the law (``arms[].friction``): the closed loop of
examples/ur5_friction.yaml on plants whose joint friction the controller knows exactly, knows
within +-E, or does not know at all (the same law compiled without the friction key).

Per case, the default run (2 s at 1 kHz, the compiled loop) on N plants drawn as
``mac campaign --friction-error E`` draws them (:func:`mac.campaign.draw_params`; the links
exact): p50 and max of the largest position and orientation errors, with the LQ corrector.

    python benchmarks/friction_compensation.py [--samples 40] [--error 0.5]
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np

import mac
from mac.campaign import draw_params
from mac.harness.simulate import run_scenario

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "ur5_friction.yaml"


def _errors(ctrl, system, params) -> tuple[float, float]:
    r = run_scenario(ctrl, system, fast=True, params=params)
    return r.max_position_error(), r.max_orientation_error()  # mac simulate's and campaign's


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=40)
    ap.add_argument("--error", type=float, default=0.5, help="E, the friction's relative error")
    args = ap.parse_args(argv)
    system = mac.load_system(EXAMPLE)
    blind = dataclasses.replace(system, arms=tuple(dataclasses.replace(a, friction=None) for a in system.arms))
    with tempfile.TemporaryDirectory() as tmp:
        knows = mac.compile(system, Path(tmp) / "knows", log=lambda m: None)
        ignores = mac.compile(blind, Path(tmp) / "ignores", log=lambda m: None)
        cases = {"knows it exactly": (knows, 0.0), f"knows it within +-{args.error:g}": (knows, args.error),
                 "does not know it": (ignores, 0.0)}
        print(f"{EXAMPLE.name}: {args.samples} plants each, the links exact, default run (2 s at 1 kHz), with LQ")
        print(f"{'the law ...':32s} {'position p50':>14s} {'max':>10s}   {'orientation p50':>16s} {'max':>10s}")
        for label, (ctrl, err) in cases.items():
            out = []
            for i in range(args.samples if err else 1):
                params, _ = draw_params(system, 0.0, 0, i, friction_error=err)
                # the plant's friction: the draw's, else the file's (blind's arms have none)
                for a in system.arms:
                    params[a.name].setdefault("viscous", np.asarray(a.friction[0], float))
                    params[a.name].setdefault("coulomb", np.asarray(a.friction[1], float))
                out.append(_errors(ctrl, system, params))
            pos, ang = np.array(out).T
            print(f"{label:32s} {1e3 * np.median(pos):11.4g} mm {1e3 * pos.max():7.4g} mm   "
                  f"{1e3 * np.median(ang):11.4g} mrad {1e3 * ang.max():7.4g} mrad")


if __name__ == "__main__":
    main()
