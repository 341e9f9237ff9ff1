"""The robustness table of docs/robustness.md: per law family, a campaign on plants that differ
from the controller's model (every link's mass, centre of mass and inertia +-E, joint friction
the controller does not model, elastic joints' springs +-S) with a drive's readings (noise,
encoder quantization, a one-tick delay): p50 / p99 / max of the position error and of the
law's own metrics, and how many samples diverged.

    python benchmarks/robustness.py [--samples 200] [--error 0.1] [--rate 1000] [--families rigid ...]
                                    [--no-readings] [--files DIR] [--out table.md] [--json results.json]

Each family is an example under examples/, copied into DIR (default ./robustness-systems)
with the drive's rate and readings in its ``simulate:`` block (``rate``, ``measurement``:
docs/cli.md), so every row can be rerun by hand with ``mac campaign`` on that copy (the script
prints the command).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import yaml

import mac
from mac.campaign import run_campaign
from mac.harness.lawharness import BASE_METRICS, harness_of
from mac.harness.simulate import default_simulation
from mac.laws import actuation

ROOT = Path(__file__).resolve().parent.parent

#: family -> example (the rigid UR5 first: the others' yardstick)
FAMILIES = {
    "rigid": "ur5.yaml",
    "voltage, exact law": "puma560_voltage.yaml",
    "voltage, designed for the hold": "puma560_voltage_1khz.yaml",
    "voltage, designed for the hold, third pole at 500 rad/s": ("puma560_voltage_1khz.yaml",
                                                              {"poles": [-10.0, -10.0, -500.0]}),
    "flexible, exact linearization": "ur5_flexible.yaml",
    "flexible, 004's law (the default)": "ur5_flexible_passivity.yaml",
    "hybrid force/position": "ur5_hybrid.yaml",
    "hybrid force/position, force integral": ("ur5_hybrid.yaml", {"force_integral": True}),
    "leader/follower": "two_ur5_leader_follower.yaml",
    "closed chain": "two_planar3.yaml",
    "flexible closed chain, exact linearization": "two_planar3_flexible.yaml",
    "flexible closed chain, 004's law": "two_planar3_flexible_passivity.yaml",
    "variable structure (002)": "two_planar3_circle.yaml",
    "adaptive sliding mode (003)": "two_planar3_circle_adaptive.yaml",
    # issue 27's forms (measured with fewer samples: docs/robustness.md says how many)
    "hybrid, tool-carried task frame and task.weights": "ur5_tool_frame.yaml",
    "hybrid, face contact": "ur5_face.yaml",
    "hybrid, face contact, force integral": ("ur5_face.yaml", {"force_integral": True}),
    "hybrid, curved surface": "panda_curved.yaml",
    "hybrid, force from joint torques": "ur5_hybrid_joint_torques.yaml",
    "variable structure (002), two constraints (corner)": "two_planar3_corner.yaml",
    "variable structure (002), two constraints (edge, in space)": "two_puma560_edge.yaml",
    "variable structure (002), moving surface": "two_planar3_moving_floor.yaml",
    "adaptive sliding mode (003), in space": "two_puma560_slide_adaptive.yaml",
    "plan follower (Table 2)": "two_puma560_table2.yaml",
    "leader/follower, three arms": "three_ur5_leader_follower.yaml",
}
SHORT = {"rigid": "rigid", "voltage, exact law": "voltage", "voltage, designed for the hold": "voltage-sampled",
         "voltage, designed for the hold, third pole at 500 rad/s": "voltage-fast-pole", "flexible, exact linearization": "flexible-exact",
         "flexible, 004's law (the default)": "flexible-004", "hybrid force/position": "hybrid",
         "hybrid force/position, force integral": "hybrid-integral",
         "leader/follower": "leader-follower", "closed chain": "chain",
         "flexible closed chain, exact linearization": "flexible-chain", "flexible closed chain, 004's law": "flexible-chain-004",
         "variable structure (002)": "vs", "adaptive sliding mode (003)": "adaptive",
         "hybrid, tool-carried task frame and task.weights": "tool-frame", "hybrid, face contact": "face",
         "hybrid, face contact, force integral": "face-integral",
         "hybrid, curved surface": "curved", "hybrid, force from joint torques": "joint-torques",
         "variable structure (002), two constraints (corner)": "vs-corner",
         "variable structure (002), two constraints (edge, in space)": "vs-edge",
         "variable structure (002), moving surface": "vs-moving", "adaptive sliding mode (003), in space": "adaptive-space",
         "plan follower (Table 2)": "plan-follower", "leader/follower, three arms": "three-arms"}

#: a drive's readings: 19-bit encoders on the joints and motors (2 pi / 2^19 = 12 urad), white
#: noise of about one count on positions, 1 mrad/s on rates (a filtered encoder difference at
#: 1 kHz), 10 mA on currents, and the reading one tick old
NOISE = {"q": 1.0e-5, "qd": 1.0e-3, "i": 1.0e-2, "theta": 1.0e-5, "theta_d": 1.0e-3}
ENCODER = 524288
DELAY = 1


def readings(system) -> dict:
    """The ``simulate.measurement`` block for `system`'s state groups."""
    act = actuation(system)
    groups = ("q", "qd") + {"voltage": ("i",), "flexible": ("theta", "theta_d")}.get(act, ())
    return {"noise": {g: NOISE[g] for g in groups}, "encoder": ENCODER, "delay": DELAY, "seed": 0}


def family_file(example, folder: Path, with_readings: bool, rate: float | None, tag: str) -> Path:
    """A copy of `example` (a file name, or (file name, controller keys to set)) in `folder`,
    named `tag`, whose ``simulate:`` block has the readings and `rate` (Hz; None: the
    example's own)."""
    example, controller = (example, {}) if isinstance(example, str) else example
    src = ROOT / "examples" / example
    doc = yaml.safe_load(src.read_text())
    doc["controller"] = {**(doc.get("controller") or {}), **controller}
    for key in ("urdf", "mjcf"):  # relative robot files stay where the example's are
        for arm in doc.get("arms", []):
            if isinstance(arm.get(key), str) and not arm[key].startswith(("package://", "/")):
                arm[key] = str((src.parent / arm[key]).resolve())
    if not doc.get("simulate"):  # the default run of mac simulate, written out (a block's defaults differ)
        sim = default_simulation(*(lambda s: (s, mac.build_model(s)))(mac.load_system(src)))
        doc["simulate"] = {k: np.asarray(v).tolist() for k in ("q0", "qd0", "object_pose", "duration", "dt",
                                                                 "rate", "offset", "move", "move_time")
                           if (v := getattr(sim, k)) is not None}
    if rate is not None:
        doc["simulate"]["rate"] = rate
    if with_readings:
        doc["simulate"]["measurement"] = readings(mac.load_system(src))
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / f"{tag}.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def row(name: str, path: Path, samples: int, error: float, viscous: float, coulomb: float,
        stiffness: float, motor: float, seed: int) -> dict:
    system = mac.load_system(path)
    elastic, driven = actuation(system) == "flexible", actuation(system) == "voltage"
    t0 = time.perf_counter()
    res = run_campaign(system, samples, error, seed, viscous=viscous, coulomb=coulomb,
                       stiffness=stiffness if elastic else 0.0, motor=motor if driven else 0.0)
    own = [m for m in harness_of(system).metrics() if m.key not in {b.key for b in BASE_METRICS}]
    p = res.percentiles
    cell = lambda c, key, q: None if p[c][key] is None else p[c][key][q]
    return {
        "family": name, "example": path.name, "rate": res.rate, "loop": res.loop.split(" ")[0],
        "one_controller": res.one, "samples": samples, "elapsed": time.perf_counter() - t0,
        "position": {c: {q: cell(c, "position", q) for q in (50, 99, 100)} for c in ("lq", "nolq")},
        "lost": {c: len(res.lost(c)) for c in ("lq", "nolq")},
        "first_lost": {c: (res.lost(c) or [(None, None)])[0][1] for c in ("lq", "nolq")},
        "own": [{"key": m.key, "label": m.label, "unit": m.unit, "scale": m.scale,
                 "p99": cell("lq", m.key, 99), "max": cell("lq", m.key, 100)} for m in own],
        "command": (f"mac campaign {path} --samples {samples} --param-error {error:g} --seed {seed} "
                    f"--viscous {viscous:g} --coulomb {coulomb:g}"
                    + (f" --stiffness-error {stiffness:g}" if elastic and stiffness else "")
                    + (f" --motor-error {motor:g}" if driven and motor else "")),
    }


def _mm(v) -> str:
    return "-" if v is None else f"{1e3 * v:.3g}"


def table(rows: list[dict]) -> str:
    lines = ["| law family (example, rate) | p50 | p99 | max | without LQ, max | diverged | its own metrics (p99 / max) |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        pos, lq = r["position"], "lq"
        val = lambda m, k: "-" if m[k] is None else f"{m['scale'] * m[k]:.3g}"
        own = "; ".join(f"{m['label'].replace('|', chr(92) + '|')} {val(m, 'p99')} / {val(m, 'max')} {m['unit']}"
                        for m in r["own"]) or "-"  # (a label's |x| would end the cell)
        nolq = "(no LQ)" if r["one_controller"] else _mm(pos["nolq"][100])
        lost = f"{r['lost'][lq]} of {r['samples']}" + ("" if r["one_controller"] else f" ({r['lost']['nolq']} without LQ)")
        rate = "continuous" if r["rate"] is None else f"{r['rate'] / 1e3:g} kHz"
        lines.append(f"| {r['family']} ({r['example']}, {rate}) | {_mm(pos[lq][50])} | {_mm(pos[lq][99])} | "
                     f"{_mm(pos[lq][100])} | {nolq} | {lost} | {own} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--error", type=float, default=0.1, help="relative link parameter error E")
    ap.add_argument("--viscous", type=float, default=0.5, help="viscous friction up to (N m s/rad)")
    ap.add_argument("--coulomb", type=float, default=0.5, help="Coulomb friction up to (N m)")
    ap.add_argument("--stiffness", type=float, default=0.2, help="springs' relative error S (elastic joints)")
    ap.add_argument("--motor", type=float, default=0.1, help="motor constants' relative error (voltage input)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--families", nargs="+", choices=list(SHORT.values()), default=list(SHORT.values()))
    ap.add_argument("--no-readings", action="store_true", help="the plant's exact state, no noise/encoder/delay")
    ap.add_argument("--rate", type=float, default=1000.0, help="the control rate, Hz (0: each example's own)")
    ap.add_argument("--files", default="robustness-systems", help="where the families' system files go")
    ap.add_argument("--out", help="write the markdown table here")
    ap.add_argument("--json", help="write every row's numbers here")
    args = ap.parse_args(argv)
    rows = []
    for name, example in FAMILIES.items():
        if SHORT[name] not in args.families:
            continue
        path = family_file(example, Path(args.files), not args.no_readings, args.rate or None, SHORT[name])
        r = row(name, path, args.samples, args.error, args.viscous, args.coulomb, args.stiffness, args.motor,
                args.seed)
        r["example"] = example if isinstance(example, str) else f"{example[0]} + {example[1]}"
        rows.append(r)
        print(f"{name}: {r['elapsed']:.0f} s, loop {r['loop']}; {r['command']}", flush=True)
    text = table(rows)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
