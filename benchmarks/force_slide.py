"""The sliding UR5 of docs/laws/hybrid.md: press 15 N on a table and slide 10 cm along y in
2 s, the table 30 % stiffer than the controller's model, 0.2 N / 5 mN m of sensor noise, with
and without the LQ corrector; plots force and position against their references and prints
the errors.

    python benchmarks/force_slide.py [-o docs/ur5_slide.png] [--stiffness 1.3]
"""
from __future__ import annotations

import argparse
import copy
import tempfile
from pathlib import Path

import numpy as np
import yaml

import mac
from mac.describe import system_from_dict
from mac.design import QuinticMove
from mac.harness.plants import make_plant
from mac.harness.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent
Q0 = np.array([0, -1.57, 1.57, -1.57, -1.57, 0])
NOISE = [0.2] * 3 + [0.005] * 3


def run(lq: bool, stiffness: float, noise) -> "mac.harness.simulate.SimResult":
    doc = yaml.safe_load((ROOT / "examples" / "ur5_hybrid.yaml").read_text())
    doc.pop("simulate")
    doc["name"] = "slide_lq" if lq else "slide"
    if not lq:
        doc["controller"]["lq"] = None
    k = doc["environment"][0]["stiffness"]
    # the table 15 / k into the tip: the model's 15 N at the start
    tip = mac.build_model(mac.load_system(ROOT / "examples" / "ur5.yaml")).tip_pose(Q0)[:3, 3]
    doc["environment"][0]["surface"]["point"] = (tip + [0, 0, 15 / k]).tolist()
    system = system_from_dict(copy.deepcopy(doc), ROOT / "examples" / f"{doc['name']}.yaml")
    ctrl = mac.compile(system, Path(tempfile.mkdtemp()) / "out", log=lambda m: None)
    y0 = make_plant(system).measure(Q0, np.zeros(6))[0]
    y0[2] = 15.0
    y1 = y0.copy()
    y1[1] += 0.10
    return simulate(ctrl, system, QuinticMove(y0, y1, 0.5, 2.5), Q0, duration=3.5, dt=1e-3, rate=1000.0,
                    environment={"arm": {"stiffness": stiffness * k}}, sensor_noise=noise, seed=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default=str(ROOT / "docs" / "ur5_slide.png"))
    ap.add_argument("--stiffness", type=float, default=1.3, help="the table's k / the model's")
    args = ap.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for lq, style in ((False, "-"), (True, "--")):
        r = run(lq, args.stiffness, NOISE)
        name = "with LQ" if lq else "without LQ"
        fe = r.e[r.t >= 1.0, 2]
        pos = np.linalg.norm(r.e[:, :2], axis=1)
        print(f"{name}: force error after 1 s rms {np.sqrt(np.mean(fe ** 2)):.3f} N, max {np.abs(fe).max():.3f} N; "
              f"position error max {1e3 * pos.max():.4f} mm; slid {100 * (r.y[-1, 1] - r.y[0, 1]):.3f} cm; "
              f"contact force {r.wrench[:, 2].min():.2f} to {r.wrench[:, 2].max():.2f} N")
        ax[0].plot(r.t, r.wrench[:, 2], style, lw=0.8, label=f"measured fz (noise-free), {name}")
        ax[1].plot(r.t, 1e3 * r.y[:, 1], style, label=f"y, {name}")
        ax[2].plot(r.t, 1e3 * pos, style, label=f"|position error| (x, y), {name}")
    ax[0].plot(r.t, r.yd[:, 2], "k:", label="reference")
    ax[1].plot(r.t, 1e3 * r.yd[:, 1], "k:", label="reference")
    ax[0].set_ylabel("N")
    ax[1].set_ylabel("mm")
    ax[2].set_ylabel("mm")
    ax[2].set_xlabel("t (s)")
    for a in ax:
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    ax[0].set_title(f"UR5 pressing 15 N while sliding 10 cm: table k x {args.stiffness}, sensor noise 0.2 N")
    fig.tight_layout()
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
