"""The leader/follower UR5 pair of docs/laws/leader_follower.md: per pair of link
parameter errors (leader / follower), the largest relative position and velocity errors with
and without the optimal coordinator (001, eq. 28-31), 1 kHz along the example's move, both
arms starting on target.

    python benchmarks/leader_follower.py [--errors -0.1,0.1 0,0.2 0.1,0.1]

``--modes``: instead, one table of 001 Fig. 3's loop combinations (none, 1, 3, 1 + 3 without
contact; 1 + 2, 3 + 2 on the follower's push) under the plan and the measured follower, for
the UR5 pair, the three UR5 and the pair with the follower's force, per error pair (default
-0.1,0.1): the largest relative position and velocity errors, the leader's error, the force
error where loop 2 is on, and the status bits.  A measured follower has no loop 3 (the law
refuses ``corrector`` there), so its rows are none, 1 and 1 + 2.

    python benchmarks/leader_follower.py --modes [--errors -0.1,0.1] [--duration S]
        [--systems pair three push] [--followers plan measured] [--loops none 1 3 1+3 1+2 3+2]
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

import mac
from mac.describe import system_from_dict
from mac.harness.plants import scaled_params
from mac.harness.simulate import STATUS_BITS, SimResult, scenario_reference, simulate

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"

#: the systems of the --modes table: key -> (label, example); the push example for loop 2
SYSTEMS = {"pair": ("two UR5", EXAMPLES / "two_ur5_leader_follower.yaml"),
           "three": ("three UR5", EXAMPLES / "three_ur5_leader_follower.yaml"),
           "push": ("two UR5, push", EXAMPLES / "two_ur5_lf_push.yaml")}
#: 001 Fig. 3's loops on the follower: combination -> (loop 1 the coordinator, loop 3 the
#: corrector); loop 2 is the push example's task.force
LOOPS = {"none": (False, False), "1": (True, False), "3": (False, True), "1+3": (True, True),
         "1+2": (True, False), "3+2": (False, True)}
#: the rows of the table: (system, follower, loops); a measured follower has no loop 3
MODES = tuple((s, f, lp) for s in SYSTEMS for f in ("plan", "measured")
              for lp in (("1+2", "3+2") if s == "push" else ("none", "1", "3", "1+3"))
              if not (f == "measured" and "3" in lp))


def mode_system(example: Path, follower: str, loops: str):
    """`example` read with ``controller.follower: follower`` and the loops of `loops` (a key
    of :data:`LOOPS`): loop 1 is the example's own ``coordinator`` block, loop 3 a
    ``corrector`` with the leader's ``lq`` weights (so that it has the leader's gains, the
    reading of docs/laws/leader_follower.md under which the plan follower's relative error
    does not see the leader's own error)."""
    on1, on3 = LOOPS[loops]
    doc = yaml.safe_load(example.read_text())
    c = doc["controller"]
    if ("2" in loops) != bool(doc.get("task", {}).get("force")):
        raise ValueError(f"{example.name}: loops {loops} need{'' if '2' in loops else ' no'} task.force")
    c["follower"] = follower
    c["coordinator"] = copy.deepcopy(c["coordinator"]) if on1 else None
    c["corrector"] = copy.deepcopy(c["lq"]) if on3 else None
    return system_from_dict(doc, example)


def on_target(system) -> np.ndarray:
    """Both arms on target: without contact every follower in the leader's joints (the
    examples' offsets are their bases' layout, so the same joints put each follower on the
    leader's output plus d); with contact the file's q0 (the closure, the push at its target)."""
    q0 = np.array(system.simulation.q0, dtype=float)
    if system.task.force:
        return q0
    n = system.arms[0].nq
    return np.tile(q0[:n], len(system.arms))


def errors_of(system, leader_error: float, follower_error: float) -> dict:
    """The plant's link parameters: the leader's masses and inertias times 1 + leader_error,
    every follower's times 1 + follower_error (:func:`scaled_params`)."""
    lead = system.controller.options.leader
    return scaled_params(system, {a.name: leader_error if a.name == lead else follower_error
                                  for a in system.arms})


@dataclass
class ModeRow:
    """One row of the --modes table, SI units (m, m/s, N)."""
    system: str
    follower: str
    loops: str
    relative: float
    relative_velocity: float
    leader: float
    force: float | None
    status: int                 # the OR of every tick's status bits
    flagged: int                # ticks with a status bit
    ticks: int
    result: SimResult = dataclasses.field(repr=False)


def run_mode(key: str, follower: str, loops: str, leader_error: float, follower_error: float,
             out: Path, duration: float | None = None) -> ModeRow:
    """Compile and simulate one row (a :data:`SYSTEMS` key, follower, :data:`LOOPS` key) at
    1 kHz (RK4 1 ms, zero-order hold), both arms starting on target (:func:`on_target`) under
    the link parameter errors; `duration` defaults to the example's."""
    label, example = SYSTEMS[key]
    system = mode_system(example, follower, loops)
    ctrl = mac.compile(system, out, log=lambda m: None)
    q0 = on_target(system)
    r = simulate(ctrl, system, scenario_reference(system, q0), q0,
                 duration=system.simulation.duration if duration is None else duration,
                 params=errors_of(system, leader_error, follower_error))
    st = np.asarray(r.status, dtype=int)
    return ModeRow(label, follower, loops, r.max_relative_error(), r.max_relative_velocity_error(),
                   r.max_position_error(), r.max_force_error(), int(np.bitwise_or.reduce(st)),
                   int(np.count_nonzero(st)), len(st), r)


def _status(row: ModeRow) -> str:
    if not row.status:
        return f"0 on all {row.ticks} ticks"
    names = "|".join(n for b, n in STATUS_BITS.items() if row.status & b)
    return f"{names} on {row.flagged} of {row.ticks} ticks"


def modes(pairs, duration: float | None = None, systems=None, followers=None, loops=None) -> None:
    """Print the --modes table (the rows of :data:`MODES` in `systems`, `followers` and
    `loops`, each all when None) per error pair."""
    rows = [m for m in MODES if (systems is None or m[0] in systems)
            and (followers is None or m[1] in followers) and (loops is None or m[2] in loops)]
    head = (f"{'system':<14} | {'follower':<8} | {'loops':<5} | {'rel. position (mm)':>18} | "
            f"{'rel. velocity (mm/s)':>20} | {'leader (mm)':>11} | {'force (N)':>9} | status")
    with tempfile.TemporaryDirectory() as tmp:
        for pair in pairs:
            ea, eb = (float(v) for v in pair.split(","))
            print(f"link masses and inertias: leader {ea:+.0%}, followers {eb:+.0%}")
            print(head)
            for i, (key, follower, lp) in enumerate(rows):
                row = run_mode(key, follower, lp, ea, eb, Path(tmp) / str(i), duration)
                force = "-" if row.force is None else f"{row.force:.3g}"
                print(f"{row.system:<14} | {follower:<8} | {lp:<5} | {1e3 * row.relative:18.3g} | "
                      f"{1e3 * row.relative_velocity:20.3g} | {1e3 * row.leader:11.3g} | {force:>9} | "
                      f"{_status(row)}", flush=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--errors", nargs="+", default=None,
                    help="leader,follower relative errors of the plant's masses and inertias "
                         "(default -0.1,0.1 0,0.2 0.1,0.1; with --modes -0.1,0.1)")
    ap.add_argument("--modes", action="store_true",
                    help="the table of loop combinations under the plan and the measured follower")
    ap.add_argument("--duration", type=float, default=None,
                    help="with --modes: simulated time, s (default: each example's)")
    ap.add_argument("--systems", nargs="+", choices=list(SYSTEMS), default=None,
                    help="with --modes: only these systems (pair, three, push)")
    ap.add_argument("--followers", nargs="+", choices=["plan", "measured"], default=None,
                    help="with --modes: only these followers")
    ap.add_argument("--loops", nargs="+", choices=list(LOOPS), default=None,
                    help="with --modes: only these loop combinations")
    args = ap.parse_args(argv)
    if args.modes:
        modes(args.errors or ["-0.1,0.1"], args.duration, args.systems, args.followers, args.loops)
        return
    if any(v is not None for v in (args.duration, args.systems, args.followers, args.loops)):
        ap.error("--duration, --systems, --followers and --loops go with --modes")
    args.errors = args.errors or ["-0.1,0.1", "0,0.2", "0.1,0.1"]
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
