"""Published numbers the harness prints beside its own.

Table 1 of seed 001 (Bejczy & Tarn, *Robot control as a system control problem*): one PUMA
560 along a planned trajectory, dynamic-model parameter errors 0 to 30 %, max position and
velocity errors with and without the optimal error-correcting (LQ) loop.  The OCR of the
table is rough: the column order of the signs follows the header as printed
(0, -5, +5, -10, +10, -20, +20, -30, +30 %), the value read as "3.~O" is 3.10 and
"o1.6ol .1 .65" is 4.64, 4.65 (consistent with the errors growing linearly with the
parameter error, as every other column does).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..describe import System

__all__ = ["TABLE1", "is_paper_system", "table1_row", "table_lines"]

TABLE1 = {
    "errors": (0.0, -0.05, 0.05, -0.10, 0.10, -0.20, 0.20, -0.30, 0.30),
    "position_with_lq_mm": (0.008, 0.23, 0.23, 0.46, 0.46, 0.91, 0.91, 1.37, 1.37),
    "position_without_lq_mm": (0.027, 0.77, 0.77, 1.55, 1.55, 3.10, 3.10, 4.64, 4.65),
    "velocity_with_lq_mm_s": (0.024, 0.099, 0.084, 0.19, 0.17, 0.36, 0.35, 0.54, 0.53),
    "velocity_without_lq_mm_s": (0.053, 0.32, 0.30, 0.61, 0.61, 1.21, 1.21, 1.81, 1.82),
}


def table1_row(error: float) -> dict | None:
    """The paper's numbers for a parameter error (None when the paper has no such column)."""
    for i, e in enumerate(TABLE1["errors"]):
        if abs(e - error) < 1e-9:
            return {k: v[i] for k, v in TABLE1.items() if k != "errors"}
    return None


def is_paper_system(system: "System") -> bool:
    """Whether Table 1 applies: one arm, the built-in ``puma560`` DH table (the PUMA 560 of
    the paper), ``task_space`` with the pose output (``orientation: zyx``).

    The table's numbers belong to that arm only; beside any other system they would read as a
    comparison that was never made.
    """
    return (len(system.arms) == 1 and system.arms[0].source == "dh:puma560"
            and system.controller.formulation == "task_space" and system.task.orientation == "zyx")


def table_lines(with_lq: dict, without: dict, paper: bool) -> list[str]:
    """The ``mac simulate --table`` table.

    Parameters
    ----------
    with_lq, without : dict of float to SimResult
        Runs by plant parameter error, with and without the LQ loop.
    paper : bool
        True for the paper's system (:func:`is_paper_system`): Table 1's columns beside
        mac's; otherwise mac's own columns (adding the ZYX angle error) and a line saying
        that the paper has no numbers for this system.

    Returns
    -------
    list of str
        Lines; errors in mm and mm/s (angles mrad), three significant digits.
    """
    f = lambda x: f"{x:8.3g}"
    if paper:
        lines = ["max errors along the trajectory; paper = Table 1 of paper 001 (one PUMA 560)",
                 f"{'error':>7} | {'position (mm)':^35} | {'velocity (mm/s)':^35}",
                 f"{'':>7} | {'LQ':>8} {'paper':>8} {'no LQ':>8} {'paper':>8} | "
                 f"{'LQ':>8} {'paper':>8} {'no LQ':>8} {'paper':>8}"]
        for p, a in with_lq.items():
            b = without[p]
            pr = table1_row(p) or {}
            g = lambda k: f(pr[k]) if k in pr else "       -"
            lines.append(f"{p:+7.0%} | {f(1e3 * a.max_position_error())} {g('position_with_lq_mm')} "
                         f"{f(1e3 * b.max_position_error())} {g('position_without_lq_mm')} | "
                         f"{f(1e3 * a.max_velocity_error())} {g('velocity_with_lq_mm_s')} "
                         f"{f(1e3 * b.max_velocity_error())} {g('velocity_without_lq_mm_s')}")
        return lines
    angles = any(r.max_orientation_error() is not None for r in with_lq.values())
    lines = ["no paper numbers for this system (Table 1 of paper 001 is one PUMA 560: the built-in "
             "puma560 table, task_space, zyx); mac's own columns, max errors along the trajectory",
             f"{'error':>7} | {'position (mm)':^17} | {'velocity (mm/s)':^17}"
             + (f" | {'angle (mrad)':^17} | {'angle rate (mrad/s)':^19}" if angles else ""),
             f"{'':>7} | {'LQ':>8} {'no LQ':>8} | {'LQ':>8} {'no LQ':>8}"
             + (f" | {'LQ':>8} {'no LQ':>8} | {'LQ':>9} {'no LQ':>9}" if angles else "")]
    for p, a in with_lq.items():
        b = without[p]
        row = (f"{p:+7.0%} | {f(1e3 * a.max_position_error())} {f(1e3 * b.max_position_error())} | "
               f"{f(1e3 * a.max_velocity_error())} {f(1e3 * b.max_velocity_error())}")
        if angles:
            row += (f" | {f(1e3 * a.max_orientation_error())} {f(1e3 * b.max_orientation_error())} | "
                    f" {f(1e3 * a.max_orientation_rate_error())}  {f(1e3 * b.max_orientation_rate_error())}")
        lines.append(row)
    return lines
