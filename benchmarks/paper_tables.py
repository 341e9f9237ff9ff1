"""Tables 1 and 2 of paper 001 (one PUMA 560; two in leader/follower mode): calibrate the
unknowns on the 0 % (0/0) column, then run every column as a prediction and print it beside
the paper with mac / paper per cell.

    python benchmarks/paper_tables.py [--system examples/puma560_table1.yaml] [--no-fit] [--lowered-torque]
    python benchmarks/paper_tables.py --table 2 [--system examples/two_puma560_table2.yaml] [--no-fit]
    python benchmarks/paper_tables.py --table 2 --readings    (every reading side by side, no fit)

Table 2's file keeps Table 1's kept design (reading D: poles, rate, LQ weights, the sign of the
columns) and needs no fit (reading plan-D-back: its coordinator has the leader's LQ weights).
Without ``--no-fit``, :func:`mac.harness.paper.calibrate_table2` (about 40 controllers) fits the
coordinator's q, q_rate on the 0/0 column with the coordinator alone: how the measured
reading's were found.  ``--readings`` runs the file under every reading of
:data:`mac.harness.paper.READINGS2` (follower measured / plan, Table 1's reading A or D design,
one 6 s move or Table 1's path out and back) and prints every cell beside the paper for each.

Table 1's fit (a few minutes on 2 cores) has three stages: the trajectory time from the
velocity / position ratio the paper prints (:func:`mac.harness.paper.fit_move_time`), omega_n
from its position error per parameter error at +-30 % without LQ
(:func:`mac.harness.paper.fit_omega_n`), then the control rate on the 0 % column without LQ and
the LQ weights q, q_rate on the 0 % column's LQ / no-LQ ratios (:func:`mac.harness.paper.calibrate_table1`
with omega_n fixed).  It prints the values to write into the system file; ``--no-fit`` runs the
file's values as they are (what ``mac simulate examples/puma560_table1.yaml --table`` prints).
``--readings`` prints Table 1 under every reading tried (:data:`READINGS`, their fitted values
written in), side by side: the table of docs/verification.md.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mac
from mac.harness.paper import (CELLS, READINGS2, TABLE1, band, band2, calibrate_table1, calibrate_table2,
                               fit_move_time, fit_omega_n, readings2_lines, run_reading, run_table1, run_table2,
                               table2_lines, table_lines, with_coordinator, with_design, with_move_time, with_reading)

ROOT = Path(__file__).resolve().parents[1]

#: Table 1's readings tried: (name, what it assumes, move time s, omega_n rad/s, rate Hz, q, q_rate,
#: the plant error of the paper's column p).  The values are each reading's own fit (this
#: script's stages, the ones named), none read off a nonzero cell one by one.
READINGS = (
    ("A", "T 6 s (Table 2's); omega_n, rate, LQ on the 0 % column; plant x (1 + p)",
     6.0, 19.7, 1000 / 12, 1.6e6, 1.8, lambda p: p),
    ("B", "as A; plant x (1 - p)", 6.0, 19.7, 1000 / 12, 1.6e6, 1.8, lambda p: -p),
    ("C", "T 3.2 s from the velocity / position ratio; omega_n, rate, LQ on the 0 % column; plant x (1 - p)",
     3.2, 12.6, 500.0, 1.7e5, 1300.0, lambda p: -p),
    ("D", "T 3.2 s from the ratio; omega_n 24.9 from the position error per parameter error at +-30 %; "
          "rate, LQ on the 0 % column; plant x (1 - p) (kept)",
     3.2, 24.9, None, None, None, lambda p: -p),
    ("E", "as D; plant x (1 + p)", 3.2, 24.9, None, None, None, lambda p: p),
    ("F", "as D; plant = nominal / (1 + p) (the model p above the plant, exactly)",
     3.2, 24.9, None, None, None, lambda p: 1.0 / (1.0 + p) - 1.0),
)


def readings(system, tmp: Path) -> None:
    """Every reading of :data:`READINGS` run (None: the file's value), then one table: per cell
    the paper's number and mac / paper under each reading, mac's number under the kept one."""
    res = {}
    for name, what, T, w, rate, q, qr, plant_of in READINGS:
        s = with_design(with_move_time(system, T), omega_n=w, rate=rate, q=q, q_rate=qr)
        res[name] = run_reading(s, tmp / name, plant_of)
        worst = max(max(max(r), 1 / min(r)) for p, (_, r) in res[name].items() if p != 0)
        print(f"{name}: {what}: nonzero columns within {worst:.3g}x", flush=True)
    names = [r[0] for r in READINGS]
    print("\n| paper column | cell | paper | " + " | ".join(names) + " | mac (D) |")
    print("|---|---|---|" + "---|" * len(names) + "---|")
    for i, p in enumerate(TABLE1["errors"]):
        for j, (k, lab, unit) in enumerate(CELLS):
            print(f"| {p:+.0%} | {lab} ({unit}) | {TABLE1[k][i]:g} | "
                  + " | ".join(f"{res[n][p][1][j]:.2f}" for n in names) + f" | {res['D'][p][0][j]:.3g} |")
    print("| all nonzero | worst max(r, 1/r) | | " + " | ".join(
        f"{max(max(max(r), 1 / min(r)) for p, (_, r) in res[n].items() if p != 0):.2f}" for n in names) + " | |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", type=int, choices=(1, 2), default=1, help="which table of 001")
    ap.add_argument("--system", default=None, help="the table's system file (default: its example)")
    ap.add_argument("--no-fit", action="store_true", help="run the file's gains and rate as they are")
    ap.add_argument("--quiet", action="store_true", help="do not print every evaluation of the fit")
    ap.add_argument("--readings", action="store_true",
                    help="the table under every reading tried, side by side, then stop (Table 1: "
                         "READINGS; Table 2: READINGS2)")
    ap.add_argument("--lowered-torque", action="store_true",
                    help="also print the table with each column's actuators at (1 - |error|) x the "
                         "commanded torque (the other reading of 001's lowered available torque)")
    args = ap.parse_args()
    if args.table == 2:
        return table2(args)
    system = mac.load_system(args.system or ROOT / "examples" / "puma560_table1.yaml")
    c, sim = system.controller, system.simulation
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        if args.readings:
            return readings(system, Path(tmp))
        if not args.no_fit:
            say = None if args.quiet else print
            T = fit_move_time(system, Path(tmp) / "time", print_=say)
            print(f"\nmove time from the velocity / position ratio: {T:g} s")
            system = with_move_time(system, T)
            w = fit_omega_n(system, Path(tmp) / "omega", print_=say)
            print(f"omega_n from the position error per parameter error at +-30 %: {w:g} rad/s\n")
            cal = calibrate_table1(system, Path(tmp) / "fit", omega_n=w, lq_ratio=True, print_=say)
            print(f"\nfitted ({time.perf_counter() - t:.0f} s): move time {T:g} s, omega_n = {cal.omega_n:g} rad/s "
                  f"(zeta {c.zeta:g}); on the 0 % column: rate = {cal.rate:g} Hz (dt {sim.dt:g} s), LQ q = {cal.q:g}, "
                  f"q_rate = {cal.q_rate:g} (r {c.lq['r']:g})")
            print("0 % column, mac / paper: " + ", ".join(f"{x:.3g}" for x in cal.ratios()))
            print(f"file's values: omega_n = {c.omega_n:g}, rate = {sim.rate:g}, q = {c.lq['q']:g}, "
                  f"q_rate = {c.lq.get('q_rate', c.lq['q']):g}")
            system = with_design(system, omega_n=cal.omega_n, rate=cal.rate, q=cal.q, q_rate=cal.q_rate)
        with_lq, without = run_table1(system, Path(tmp) / "table")
        print()
        print("\n".join(table_lines(with_lq, without, True)))
        print(f"every predicted cell (nonzero columns) within a factor {band(with_lq, without):.3g} "
              f"of the paper; the calibrated 0 % column within "
              f"{band({0.0: with_lq[0.0]}, {0.0: without[0.0]}, nonzero=False):.3g}")
        if args.lowered_torque:
            with_lq, without = run_table1(system, Path(tmp) / "lowered", lowered_torque=True)
            print("\nthe same, each column's actuators at (1 - |error|) x the commanded torque:")
            print("\n".join(table_lines(with_lq, without, True)))


def table2(args) -> None:
    system = mac.load_system(args.system or ROOT / "examples" / "two_puma560_table2.yaml")
    if args.readings:
        with tempfile.TemporaryDirectory() as tmp:
            runs = {n: run_table2(with_reading(system, n), Path(tmp) / n) for n in READINGS2}
        print("\n".join(readings2_lines(runs)))
        return
    co = system.controller.options.coordinator
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        if not args.no_fit:
            q, qr, zero, _ = calibrate_table2(system, Path(tmp) / "fit", print_=None if args.quiet else print)
            print(f"\nfitted on the 0/0 column with the coordinator ({time.perf_counter() - t:.0f} s): "
                  f"coordinator q = {q:g}, q_rate = {qr:g} (r {co['r']:g}); file's: q = {co['q']:g}, "
                  f"q_rate = {co.get('q_rate', co['q']):g}")
            system = with_coordinator(system, q=q, q_rate=qr)
        with_co, without = run_table2(system, Path(tmp) / "table")
        print()
        print("\n".join(table2_lines(with_co, without, True)))
        print(f"every cell of the columns but 0/0 within a factor {band2(with_co, without):.3g} of the paper; "
              f"the 0/0 column within {band2({(0.0, 0.0): with_co[(0.0, 0.0)]}, {(0.0, 0.0): without[(0.0, 0.0)]}, nonzero=False):.3g}")


if __name__ == "__main__":
    main()
