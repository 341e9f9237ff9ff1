"""An object sliding on a surface (docs/laws/variable_structure.md): seed 002's
simulation (section 4) in both coordinate choices, the variable-structure law against mac's
exact-linearization closed chain on the same wrong object (40 kg true, 20 kg in the model),
002's robust term, and 003's adaptive sliding mode with wrong object and links; the largest
motion and force errors after the start (t >= 0.1 s), and the figures; then 003 in space (two
PUMA 560 sliding a box, examples/two_puma560_slide_adaptive.yaml) on the exact and +-10 %
links, on the compiled loop, with its internal-wrench error (003 eq. 54-55's F_I, open loop).

    python benchmarks/surface.py [--figures docs] [--space]
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np

import mac
from mac.laws.variable_structure import harness as surface
from mac.harness.plants import scaled_params
from mac.harness.simulate import run_scenario, scenario_reference

ROOT = Path(__file__).resolve().parent.parent


def with_bounds(system, bounds, boundary):
    """`system` with 002 eq. 25's bounds delta_T and the boundary layer Delta."""
    o = system.controller.options
    sliding = {**o.sliding, "bounds": np.asarray(bounds, float), "boundary": np.asarray(boundary, float)}
    return dataclasses.replace(system, name=f"{system.name}_bounded", controller=dataclasses.replace(
        system.controller, options=dataclasses.replace(o, sliding=sliding)))


def line(name: str, run, after: float = 0.1) -> str:
    e, ef = run.max_errors(after)
    final = np.abs(run.r_p[-1] - run.r_pd[-1])
    return (f"{name:58s} " + " ".join(f"{v:9.2e}" for v in e) + f" {ef:9.3f} N   final "
            + " ".join(f"{v:8.1e}" for v in final) + f" {abs(run.f_n[-1] - run.f_nd[-1]):8.1e} N")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", default=None, help="folder for the PNG figures (default: none)")
    ap.add_argument("--space", action="store_true", help="only the last block: 003 in space")
    args = ap.parse_args(argv)
    if args.space:
        with tempfile.TemporaryDirectory() as tmp:
            space(Path(tmp))
        return
    ex = ROOT / "examples"
    curv = mac.load_system(ex / "two_planar3_circle.yaml")
    world = mac.load_system(ex / "two_planar3_circle_world.yaml")
    print(f"{'run (max over t >= 0.1 s: r_p1, r_p2, f_n)':58s} {'r_p1':>9s} {'r_p2':>9s} {'f_n':>11s}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        vsc, lin = surface.compare(curv, tmp / "curv")
        print(line("002 curvilinear (arc m, theta rad), gains as printed", vsc))
        print(line("  exact linearization (closed_chain), same wrong object", lin))
        vw, lw = surface.compare(world, tmp / "world")
        print(line("002 world (x m, theta rad), gains as printed", vw))
        print(line("  exact linearization (closed_chain), same wrong object", lw))
        bounded = with_bounds(curv, [250, 20, 0], [0.02, 0.02, 0.005])
        ctrl = mac.compile(bounded, tmp / "bounded", log=lambda m: None)
        rb = run_scenario(ctrl, bounded)
        ref = scenario_reference(bounded, rb.q[0])
        vb = surface.surface_run(rb, ref, bounded, s=surface.switching(bounded, rb, ref))
        print(line("002 curvilinear, delta_T = 250 N, 20 N m, Delta = 0.02 (motion)", vb))
        chatter = with_bounds(curv, [250, 20, 0], [0.005, 0.005, 0.005])
        ctrl = mac.compile(chatter, tmp / "chatter", log=lambda m: None)
        rc = run_scenario(ctrl, chatter)
        print(line("002 curvilinear, the same delta_T with Delta = 0.005", surface.surface_run(
            rc, scenario_reference(chatter, rc.q[0]), chatter)))
        asm = mac.load_system(ex / "two_planar3_circle_adaptive.yaml")
        actrl = mac.compile(asm, tmp / "asm", log=lambda m: None)
        runs003 = {}
        for tag, params in (("object 40 kg / 4 kg m^2", None),
                            ("object and links +20 %", scaled_params(asm, {a.name: 0.2 for a in asm.arms}))):
            r = run_scenario(actrl, asm, params=params)
            ref = scenario_reference(asm, r.q[0])
            run = surface.surface_run(r, ref, asm, s=surface.switching(asm, r, ref))
            runs003[tag] = (r, run)
            print(line(f"003 adaptive, {tag}", run))
            yaw = r.y[:, 1]
            cmd = np.stack([20 * np.cos(yaw), 20 * np.sin(yaw), 0 * yaw], axis=1)
            ie = np.abs(r.internal[:, :3] - cmd)[r.t >= 0.1].max(axis=0)
            beta = r.state[:, :-1]
            print(f"    internal force error (arm 1: fx, fy N, mz N m) {ie[0]:.2f} {ie[1]:.2f} {ie[2]:.2f}; "
                  f"object mass estimate {beta[0, -10]:.1f} -> {beta[-1, -10]:.2f} kg; estimates within "
                  f"[0, 3 |alpha(0)|]: {bool(np.all(beta >= 0) and np.all(beta <= 3 * beta[0] + 1e-9))}")
        space(tmp)
        if args.figures:
            out = Path(args.figures)
            out.mkdir(parents=True, exist_ok=True)
            surface.plot((vsc, lin), ["r_p1 = -(r_f + a) phi (m)", "theta (rad)"], out / "vsc_002_curvilinear.png",
                         "002 sec. 4: variable structure vs exact linearization, object 40 kg (model 20 kg)")
            surface.plot((vw, lw), ["x (m)", "theta (rad)"], out / "vsc_002_world.png",
                         "002 sec. 4, world coordinates: variable structure vs exact linearization")
            r, run = runs003["object and links +20 %"]
            surface.plot((run,), ["r_p1 (m)", "theta (rad)"], out / "asm_003.png",
                         "003: adaptive sliding mode, object 40 kg (model 20), links +20 %")
            _plot_estimates(r, out / "asm_003_estimates.png")
            print(f"wrote the figures into {out}")


def space(tmp: Path) -> None:
    """003 in space: the box 6 kg (the model's 4 kg), every link's masses and inertias x 1, 1.1
    and 0.9 (--perturbation), on the compiled loop; errors over simulate.window, and each arm's
    internal-wrench error over t >= 0.1 s (after the start's force transient)."""
    from mac.laws.adaptive_sliding_mode.harness import estimate_excursion
    from scipy.spatial.transform import Rotation

    system = mac.load_system(ROOT / "examples" / "two_puma560_slide_adaptive.yaml")
    ctrl = mac.compile(system, tmp / "asm_space", log=lambda m: None)
    w0, w1 = system.simulation.window
    print(f"003 in space, two PUMA 560, box 6 kg (model 4), max over {w0:g}-{w1:g} s:")
    for p in (0.0, 0.1, -0.1):
        r = run_scenario(ctrl, system, perturbation=p, fast=True)
        m = (r.t >= w0) & (r.t <= w1)
        e = np.abs(r.e[m])
        beta = r.state[:, :-1]
        live = beta[0] > 0
        print(f"  links x {1 + p:.1f}: x, y {1e3 * e[:, :2].max():.3f} mm, angles {1e3 * e[:, 2:5].max():.3f} mrad, "
              f"f_n {e[:, 5].max():.2e} N (final {abs(r.e[-1, 5]):.1e}), |Phi| {np.abs(r.phi).max():.1e}, "
              f"estimates: largest excursion {100 * estimate_excursion(r):.0f} %, "
              f"{int(np.sum(np.isclose(beta[-1], 3 * beta[0]) & live))} of {int(live.sum())} at the bound, "
              f"box mass {beta[0, -10]:.2f} -> {beta[-1, -10]:.3f} kg")
        # 003 eq. 55's F_I is commanded in the box's axes: the plant's internal wrench
        # (SimResult.internal, world axes at each tip) against it turned by the box's ZYX angles
        late = r.t >= 0.1
        R = Rotation.from_euler("ZYX", r.r[:, 3:6]).as_matrix()  # (n, 3, 3), yaw, pitch, roll
        for i, a in enumerate(system.arms):
            f = np.asarray(system.controller.options.internal_wrench[a.name], float)
            want = np.concatenate([R @ f[:3], R @ f[3:]], axis=1)
            err = np.abs(r.internal[:, 6 * i:6 * i + 6] - want)[late].max(axis=0)
            print(f"    {a.name} internal wrench error, max over t >= 0.1 s: force (x, y, z) "
                  + ", ".join(f"{v:.2g}" for v in err[:3]) + " N, moment (x, y, z) "
                  + ", ".join(f"{v:.2g}" for v in err[3:]) + f" N m (|F_I| {np.linalg.norm(f[:3]):g} N)")


def _plot_estimates(r, path) -> None:
    """The estimates beta over time, each over its start (the object's mass and inertia and
    every parameter that moved by more than 1 %)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    beta = r.state[:, :-1]
    b0 = np.where(beta[0] > 0, beta[0], 1.0)
    rel = beta / b0
    moved = [i for i in range(beta.shape[1]) if beta[0, i] > 0 and np.abs(rel[:, i] - 1).max() > 0.01]
    names = {60: "object m", 69: "object Izz", 64: "object Ixx"}
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in moved:
        ax.plot(r.t, rel[:, i], label=names.get(i, f"arm {1 + i // 30} link {1 + (i % 30) // 10} p{i % 10}"))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("beta / beta(0)")
    ax.set_title("003 eq. 41: the estimates of |alpha| (object 40 kg / model 20 kg, links +20 %)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main()
