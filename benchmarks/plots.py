"""One figure per law family (issue 23): each example's ``simulate:`` block (or its default run)
through the figure of ``mac simulate --plot`` (:func:`mac.harness.plots.plot`; an object on a
surface :func:`mac.laws.variable_structure.harness.figure`), written to docs/plots/<family>.png.

    python benchmarks/plots.py [--out docs/plots] [--dpi 90] [family ...]

The PNGs are reduced to a 64-colour palette (Pillow) to stay small; the figures themselves are
those of ``mac simulate EXAMPLE --plot``.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mac
from mac.harness.plots import panels
from mac.harness.simulate import run_scenario

ROOT = Path(__file__).resolve().parent.parent

#: family -> the example that shows it
FAMILIES = {
    "task_space": "puma560_table1",           # 001's Table 1 run: the 10-13.2 s window, the start offset clipped
    "closed_chain": "two_puma560",            # the object's pose, the internal wrench
    "voltage": "puma560_voltage",             # motor currents and armature voltages (default run)
    "flexible": "ur5_flexible",               # spring deflections in mrad (default run)
    "hybrid": "ur5_hybrid",                   # the contact force and f_d
    "leader_follower": "two_ur5_leader_follower",  # e_rel and its rate
    "variable_structure": "two_planar3_circle",    # 002: f_n, f_nd, s_p, s_f
    "adaptive_sliding_mode": "two_planar3_circle_adaptive",  # 003: the estimates beside the plant's
}


def figure(family: str, out: Path, workdir: Path, dpi: int) -> str:
    """Compile and run the family's example, write its figure; one line to print."""
    from mac.laws.variable_structure.harness import figure as surface_figure, plant_note
    from mac.harness.simulate import plot

    name = FAMILIES[family]
    system = mac.load_system(ROOT / "examples" / f"{name}.yaml")
    ctrl = mac.compile(system, workdir / name, log=lambda m: None)
    t = time.perf_counter()
    r = run_scenario(ctrl, system, fast=True)
    wall = time.perf_counter() - t
    # the control rate: the simulate: block's, or the default run's (one record per tick)
    rate = system.simulation.rate if system.simulation is not None else 1.0 / (r.t[1] - r.t[0])
    mode = "continuous control" if rate is None else f"{rate:.6g} Hz"
    path = out / f"{family}.png"
    if r.normal_force is not None:
        fig = surface_figure(system, r, path, title=f"{name}: {r.t[-1]:g} s at {mode}{plant_note(system)}", dpi=dpi)
    else:
        fig = plot(r, path, title=f"{name}: {r.t[-1]:g} s at {mode}, plant x 1", dpi=dpi)
    _shrink(path)
    return (f"{family:22s} {name:28s} {len(panels(fig)):2d} panels, {path.stat().st_size // 1024:4d} kB "
            f"({wall:.1f} s run)")


def _shrink(path: Path, colours: int = 64) -> None:
    """The PNG as an adaptive palette of `colours` (a few lines and shades: no visible loss)."""
    from PIL import Image

    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=colours, method=Image.Quantize.MEDIANCUT)
    small.save(path, optimize=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("families", nargs="*", metavar="family", help=f"some of {', '.join(FAMILIES)} (default: all)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "plots"))
    ap.add_argument("--dpi", type=int, default=90)
    args = ap.parse_args(argv)
    unknown = [f for f in args.families if f not in FAMILIES]
    if unknown:
        ap.error(f"unknown family {', '.join(unknown)}; expected some of {', '.join(FAMILIES)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for family in args.families or FAMILIES:
            print(figure(family, out, Path(tmp), args.dpi), flush=True)


if __name__ == "__main__":
    main()
