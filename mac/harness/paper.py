"""Published numbers the harness prints beside its own, and the calibration of Table 1's setup.

Table 1 of seed 001 (Bejczy & Tarn, *Robot control as a system control problem*): one PUMA
560 along a planned trajectory, dynamic-model parameter errors 0 to 30 %, max position and
velocity errors with and without the optimal error-correcting (LQ) loop.  The OCR of the
table is rough: the column order of the signs follows the header as printed
(0, -5, +5, -10, +10, -20, +20, -30, +30 %), the value read as "3.~O" is 3.10 and
"o1.6ol .1 .65" is 4.64, 4.65 (consistent with the errors growing linearly with the
parameter error, as every other column does).

The paper leaves the trajectory, the gains, the LQ weights, the initial offset, the
controller's rate and the sign of its columns unstated.  The kept reading (D of
docs/verification.md) fits them on no cell of their own: the trajectory time on the velocity
/ position ratio the paper prints (:func:`fit_move_time`), omega_n on its position error per
parameter error (:func:`fit_omega_n`, the +-30 % no-LQ pair), the control rate and the LQ
weights on the 0 % column (:func:`calibrate_table1`), the sign by :data:`PLUS_P`; every other
cell is a prediction (:func:`run_table1`; :func:`run_reading` runs another reading).  The
assumptions are listed in ``examples/puma560_table1.yaml`` and docs/verification.md.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping, Sequence

import numpy as np

from ..laws import law_of
from .plants import scaled_params
from .simulate import SimResult, run_scenario

if TYPE_CHECKING:
    from ..describe import System

__all__ = ["TABLE1", "TABLE2", "CELLS", "CELLS2", "PLUS_P", "Calibration", "band", "band2", "calibrate_table1",
           "RATIO_COLUMNS", "fit_move_time", "fit_omega_n", "paper_velocity_position_ratio", "velocity_position_ratio",
           "with_move_time", "run_reading",
           "calibrate_table2", "cells", "cells2", "is_paper_system", "is_table2_system", "ratios", "ratios2",
           "run_table1", "run_table2", "table1_row", "table2_column", "table2_lines", "table_lines",
           "with_coordinator", "with_design", "READINGS2", "KEPT2", "Reading2", "TABLE2_TIME", "one_way",
           "there_and_back", "table2_plant_columns", "with_reading", "readings2_lines"]

TABLE1 = {
    "errors": (0.0, -0.05, 0.05, -0.10, 0.10, -0.20, 0.20, -0.30, 0.30),
    "position_with_lq_mm": (0.008, 0.23, 0.23, 0.46, 0.46, 0.91, 0.91, 1.37, 1.37),
    "position_without_lq_mm": (0.027, 0.77, 0.77, 1.55, 1.55, 3.10, 3.10, 4.64, 4.65),
    "velocity_with_lq_mm_s": (0.024, 0.099, 0.084, 0.19, 0.17, 0.36, 0.35, 0.54, 0.53),
    "velocity_without_lq_mm_s": (0.053, 0.32, 0.30, 0.61, 0.61, 1.21, 1.21, 1.81, 1.82),
}


#: The kept reading of the sign of Table 1's columns (docs/verification.md, "Readings"): the
#: paper's "+p" column is the plant whose masses and inertias are x (1 + PLUS_P p), i.e. the
#: nominal model in the law p above the "real" arm.  With -1 the paper's -p velocity cells are
#: the larger ones, as mac's +p plant runs' are (the 0 % column's own error adds to the
#: parameter error's on one side and subtracts on the other); +1 (the plant p above the model)
#: gives the opposite asymmetry.  Position cells are symmetric in the sign either way.
PLUS_P = -1.0


def table1_row(error: float, plus_p: float | None = None) -> dict | None:
    """The paper's numbers beside mac's run of plant parameter error `error` (masses and
    inertias x (1 + error)): the paper's column ``plus_p * error`` (None when the paper has no
    such column); `plus_p` None: :data:`PLUS_P`."""
    col = (PLUS_P if plus_p is None else plus_p) * error
    for i, e in enumerate(TABLE1["errors"]):
        if abs(e - col) < 1e-9:
            return {k: v[i] for k, v in TABLE1.items() if k != "errors"}
    return None


#: Table 1's rows in the order of :func:`cells`: (key of TABLE1, label, unit)
CELLS = (("position_with_lq_mm", "position LQ", "mm"), ("position_without_lq_mm", "position no LQ", "mm"),
         ("velocity_with_lq_mm_s", "velocity LQ", "mm/s"), ("velocity_without_lq_mm_s", "velocity no LQ", "mm/s"))


def is_paper_system(system: "System") -> bool:
    """Whether Table 1 applies: one arm, ``task_space``, and the PUMA 560 of the paper: the
    built-in ``puma560_3dof`` table (its first three joints, as the paper simulates it) with
    the position output (``orientation: none``), or the six-joint ``puma560`` with the pose
    output (``orientation: zyx``).

    The table's numbers belong to that arm only; beside any other system they would read as a
    comparison that was never made.
    """
    if len(system.arms) != 1 or "001 Table 1" not in law_of(system).tables:
        return False
    pair = (system.arms[0].source, system.task.orientation)
    return pair in (("dh:puma560_3dof", "none"), ("dh:puma560", "zyx"))


def cells(with_lq: "SimResult", without: "SimResult") -> np.ndarray:
    """mac's four Table 1 cells of one column, in :data:`CELLS` order: max position error
    with and without LQ (mm), max velocity error with and without LQ (mm/s), each over the
    run's ``window`` (:attr:`SimResult.window`)."""
    return np.array([1e3 * with_lq.max_position_error(), 1e3 * without.max_position_error(),
                     1e3 * with_lq.max_velocity_error(), 1e3 * without.max_velocity_error()])


def _ratios(with_: dict, without: dict, paper: Callable, mine: Callable, keys: Sequence) -> dict:
    """mac / paper per cell of every column the paper has: `paper(column)` its numbers (or
    None), `mine(with, without)` mac's cells in the order of `keys` (:data:`CELLS`, ...)."""
    out = {}
    for col, a in with_.items():
        row = paper(col)
        if row is not None:
            out[col] = mine(a, without[col]) / np.array([row[k] for k, _, _ in keys])
    return out


def _band(r: dict, nonzero: bool) -> float:
    """max over the cells of max(ratio, 1 / ratio); `nonzero`: without the calibrated column
    (0 %, 0/0)."""
    v = np.array([x for col, x in r.items() if np.any(col) or not nonzero])
    return float(np.max(np.maximum(v, 1.0 / v)))


def ratios(with_lq: dict, without: dict) -> dict:
    """mac / paper per cell: {error: (4,) in :data:`CELLS` order} for the errors the paper has."""
    return _ratios(with_lq, without, table1_row, cells, CELLS)


def band(with_lq: dict, without: dict, *, nonzero: bool = True) -> float:
    """The factor every cell lies within: max over the cells of max(ratio, 1 / ratio)
    (`nonzero`: the predicted columns only, the 0 % column being the calibrated one)."""
    return _band(ratios(with_lq, without), nonzero)


def with_design(system: "System", *, omega_n: float | None = None, rate: float | None = None,
                q: float | None = None, q_rate: float | None = None, lq: bool = True) -> "System":
    """`system` with the calibrated unknowns replaced (None keeps the file's); ``lq=False``
    switches the LQ loop off (the table's second controller)."""
    c, sim = system.controller, system.simulation
    if omega_n is not None:
        c = dataclasses.replace(c, omega_n=float(omega_n))
    if not lq:
        c = dataclasses.replace(c, lq=None)
    elif q is not None or q_rate is not None:
        w = dict(c.lq or {"q": 100.0, "r": 0.01, "horizon": None})
        w.update({k: float(v) for k, v in (("q", q), ("q_rate", q_rate)) if v is not None})
        c = dataclasses.replace(c, lq=w)
    if rate is not None:
        sim = dataclasses.replace(sim, rate=float(rate))
    return dataclasses.replace(system, controller=c, simulation=sim)


def run_table1(system: "System", outdir: str | Path, errors: Sequence[float] | None = None, *,
               fast: bool = True, log: Callable[[str], None] | None = None,
               lowered_torque: bool = False) -> tuple[dict, dict]:
    """Table 1's runs: the file's controller with and without the LQ loop (compiled into
    `outdir` and ``outdir_nolq``), the ``simulate:`` block at every plant parameter error.

    Parameters
    ----------
    system : System
        With a ``simulate:`` block (``window``: where the errors are taken).
    outdir : path
    errors : sequence of float or None
        Relative plant parameter errors (None: ``simulate.table``).
    fast : bool
        The compiled loop (:mod:`mac.harness.fastsim`).
    lowered_torque : bool
        The other reading of 001's "available control torque ... set lower than the assumed
        nominal value by a given percent": each column's actuators deliver (1 - |error|) x the
        commanded torque (``simulate.torque_scale`` per column), on top of the parameter error.

    Returns
    -------
    with_lq, without : dict of float to SimResult
    """
    # mac.compiler loads python-control and matplotlib (~0.6 s): only for a table's runs
    from ..compiler import compile as compile_system

    outdir = Path(outdir)
    errors = tuple(system.simulation.table if errors is None else errors)
    quiet = log or (lambda m: None)
    out = []
    for on in (True, False):
        s = system if on else with_design(system, lq=False)
        ctrl = compile_system(s, outdir if on else outdir.with_name(outdir.name + "_nolq"), log=quiet)
        scaled = lambda p: dataclasses.replace(s, simulation=dataclasses.replace(
            s.simulation, torque_scale=1.0 - abs(p))) if lowered_torque and p else s
        out.append({p: run_scenario(ctrl, scaled(p), p, fast=fast) for p in errors})
    return out[0], out[1]


@dataclass
class Calibration:
    """:func:`calibrate_table1`'s result.

    Attributes
    ----------
    omega_n : float
        rad/s, the poles' natural frequency (zeta as the file's).
    rate : float
        Hz, the control rate (zero-order hold), 1 / (k dt).
    q, q_rate : float
        LQ weights (r as the file's).
    zero : (4,) ndarray
        mac's 0 % column with these values, :data:`CELLS` order (mm, mm/s).
    log : list of str
        One line per evaluation of the fit.
    """
    omega_n: float
    rate: float
    q: float
    q_rate: float
    zero: np.ndarray
    log: list[str] = field(default_factory=list)

    def ratios(self) -> np.ndarray:
        """mac / paper of the 0 % column, (4,)."""
        return self.zero / np.array([TABLE1[k][0] for k, _, _ in CELLS])


def _misfit(mine: Sequence[float], paper: Sequence[float]) -> float:
    """Sum of squared log ratios (a non-finite or unstable run: infinity)."""
    mine = np.asarray(mine, dtype=float)
    if not np.all(np.isfinite(mine)) or np.any(mine <= 0):
        return math.inf
    return float(np.sum(np.log(mine / np.asarray(paper, dtype=float)) ** 2))


def calibrate_table1(system: "System", workdir: str | Path, *,
                     omegas: Sequence[float] = (10.0, 12.5, 15.0, 17.5, 20.0, 22.5, 25.0, 30.0),
                     periods: Sequence[int] = tuple(range(1, 21)),
                     omega_n: float | None = None, lq_ratio: bool = False,
                     print_: Callable[[str], None] | None = None) -> Calibration:
    """Fit Table 1's unknown gains and rate on its 0 % column (the exact plant) only.

    Two stages, each on the two cells it alone determines (sum of squared log ratios
    mac / paper):

    1. without LQ (position 0.027 mm, velocity 0.053 mm/s): the poles' omega_n (zeta fixed
       by the file) and the control rate 1 / (k dt), k in `periods` (the zero-order hold is
       what leaves an error on the exact plant: its torque is up to one period old); a grid
       over `omegas` x `periods`, then omega_n refined by a bounded scalar search at the best
       rate (`omega_n` given: that value kept, the rate alone fitted);
    2. with LQ (0.008 mm, 0.024 mm/s), omega_n and the rate fixed: the LQ weights q and
       q_rate (Q = diag(q, q_rate), r as the file's; 001 eq. 14 leaves Q free), Nelder-Mead
       on (log10 q, log10(1 + q_rate)); with `lq_ratio`, on the column's relations LQ / no LQ
       instead (0.008 / 0.027 in position, 0.024 / 0.053 in velocity: what the LQ loop removes,
       whatever the level the no-LQ cells reached in stage 1).

    The nonzero columns are not read.

    Parameters
    ----------
    system : System
        The table's system file (its ``simulate:`` block: trajectory, offset, window, dt).
    workdir : path
        Where the trial controllers are compiled (one folder per design).
    omegas : sequence of float
        rad/s, the grid of stage 1.
    periods : sequence of int
        Control periods in RK4 steps (rate = 1 / (k dt)).
    omega_n : float or None
        rad/s: keep this omega_n (set elsewhere, e.g. :func:`fit_omega_n`) and fit the rate only.
    lq_ratio : bool
        Stage 2 on the ratios LQ / no LQ of the 0 % column rather than on its LQ cells.
    print_ : callable or None
        Receives one line per evaluation.

    Returns
    -------
    Calibration
    """
    # scipy.optimize: only for a calibration
    from scipy.optimize import minimize, minimize_scalar

    # mac.compiler loads python-control and matplotlib (~0.6 s): only for a table's runs
    from ..compiler import compile as compile_system

    workdir = Path(workdir)
    say = print_ or (lambda m: None)
    log: list[str] = []
    dt = system.simulation.dt
    paper = np.array([TABLE1[k][0] for k, _, _ in CELLS])
    built: dict[tuple, object] = {}

    def controller(s: "System", key: tuple):
        if key not in built:
            built[key] = compile_system(s, workdir / f"c{len(built)}", log=lambda m: None)
        return built[key]

    def zero(w: float, k: int, q: float | None = None, qr: float | None = None) -> np.ndarray:
        """mac's cells at 0 %: (pos, vel) without LQ, or with LQ (q, qr given)."""
        on = q is not None
        s = with_design(system, omega_n=w, rate=1.0 / (k * dt), q=q, q_rate=qr, lq=on)
        r = run_scenario(controller(s, (w, q, qr)), s, 0.0, fast=True)
        v = np.array([1e3 * r.max_position_error(), 1e3 * r.max_velocity_error()])
        line = (f"omega_n {w:7.4g} rad/s, rate {1.0 / (k * dt):7.4g} Hz"
                + (f", q {q:9.4g}, q_rate {qr:9.4g}" if on else ", no LQ")
                + f": position {v[0]:.3g} mm, velocity {v[1]:.3g} mm/s")
        log.append(line)
        say(line)
        return v

    # stage 1: omega_n and the rate, on the no-LQ cells
    best = (math.inf, None, None)
    for w in (omegas if omega_n is None else (float(omega_n),)):
        for k in periods:
            m = _misfit(zero(w, k), paper[[1, 3]])
            if m < best[0]:
                best = (m, w, k)
    _, w0, k0 = best
    if omega_n is None:
        lo, hi = min(omegas), max(omegas)
        res = minimize_scalar(lambda lw: _misfit(zero(math.exp(lw), k0), paper[[1, 3]]),
                              bounds=(math.log(max(lo, 0.8 * w0)), math.log(min(hi, 1.25 * w0))),
                              method="bounded", options={"xatol": 1e-3})
        w_fit = float(f"{math.exp(res.x):.3g}")
    else:
        w_fit = float(omega_n)
    # stage 2: the LQ weights, on the LQ cells
    lqw = lambda x: (10.0 ** x[0], max(10.0 ** x[1] - 1.0, 0.0))
    if lq_ratio:
        base = zero(w_fit, k0)
        target, scale = paper[[0, 2]] / paper[[1, 3]], base
    else:
        target, scale = paper[[0, 2]], np.ones(2)
    res2 = minimize(lambda x: _misfit(zero(w_fit, k0, *lqw(x)) / scale, target), x0=np.array([6.0, 3.0]),
                    method="Nelder-Mead", options={"xatol": 0.02, "fatol": 1e-4, "maxfev": 40})
    q_fit, qr_fit = (float(f"{v:.2g}") for v in lqw(res2.x))
    with_cells = zero(w_fit, k0, q_fit, qr_fit)
    without_cells = zero(w_fit, k0)
    zero_col = np.array([with_cells[0], without_cells[0], with_cells[1], without_cells[1]])
    return Calibration(omega_n=w_fit, rate=1.0 / (k0 * dt), q=q_fit, q_rate=qr_fit, zero=zero_col, log=log)


#: the columns the velocity / position relation is read on: the largest errors, where the 0 %
#: column's own error (which adds on one sign's side and subtracts on the other's) weighs least
RATIO_COLUMNS = (-0.30, 0.30)


def paper_velocity_position_ratio() -> float:
    """1/s: Table 1's velocity cells over its position cells at +-30 %, both controllers
    ((0.54 + 0.53 + 1.81 + 1.82) / (1.37 + 1.37 + 4.64 + 4.65) = 0.391).

    For errors linear in the parameter error (a disturbance p d(t) through the error channel,
    quasi-static e = p d / a0) the ratio is |d'| / |d|: the trajectory's, not the gains'."""
    i = [TABLE1["errors"].index(p) for p in RATIO_COLUMNS]
    vel = sum(TABLE1[k][j] for k in ("velocity_with_lq_mm_s", "velocity_without_lq_mm_s") for j in i)
    pos = sum(TABLE1[k][j] for k in ("position_with_lq_mm", "position_without_lq_mm") for j in i)
    return vel / pos


def velocity_position_ratio(with_lq: dict, without: dict) -> float:
    """1/s: mac's :func:`paper_velocity_position_ratio` (runs keyed by plant error, both signs
    of :data:`RATIO_COLUMNS`)."""
    c = [cells(with_lq[p], without[p]) for p in RATIO_COLUMNS]
    return float(sum(x[2] + x[3] for x in c) / sum(x[0] + x[1] for x in c))


def with_move_time(system: "System", seconds: float) -> "System":
    """`system` with its move lasting `seconds`: ``move_time`` (t0, t0 + seconds), the run and
    the ``window`` ending with it (the hold before t0 kept)."""
    sim = system.simulation
    t0 = sim.move_time[0]
    t1 = t0 + float(seconds)
    w = (sim.window[0], t1) if sim.window else None
    return dataclasses.replace(system, simulation=dataclasses.replace(
        sim, move_time=(t0, t1), duration=t1, window=w))


def fit_move_time(system: "System", workdir: str | Path, *, rtol: float = 0.01,
                  print_: Callable[[str], None] | None = None) -> float:
    """Table 1's trajectory time (blank in the scan) from the relation the paper prints: mac's
    velocity / position ratio at +-30 % (:func:`velocity_position_ratio`) equal to the paper's
    (:func:`paper_velocity_position_ratio`), the file's gains, path and everything else kept.

    The ratio falls about as 1 / T (|d'| / |d| of a disturbance that follows the move), so a
    secant on (log T, log ratio) from the file's T; 2 significant digits.

    Returns
    -------
    float
        s, the move's duration.
    """
    # mac.compiler loads python-control and matplotlib (~0.6 s): only for a fit
    from ..compiler import compile as compile_system

    workdir = Path(workdir)
    say = print_ or (lambda m: None)
    ctrl = {on: compile_system(s, workdir / ("lq" if on else "nolq"), log=lambda m: None)
            for on, s in ((True, system), (False, with_design(system, lq=False)))}
    target = paper_velocity_position_ratio()

    def ratio(T: float) -> float:
        runs = {on: {p: run_scenario(ctrl[on], with_move_time(s, T), p, fast=True) for p in RATIO_COLUMNS}
                for on, s in ((True, system), (False, with_design(system, lq=False)))}
        r = velocity_position_ratio(runs[True], runs[False])
        say(f"move time {T:.4g} s: velocity / position {r:.4g} /s (paper {target:.4g} /s)")
        return r

    T0 = system.simulation.move_time[1] - system.simulation.move_time[0]
    pts = [(math.log(T0), math.log(ratio(T0)))]
    T1 = T0 * math.exp(pts[0][1] - math.log(target))  # ratio ~ 1 / T
    pts.append((math.log(T1), math.log(ratio(T1))))
    for _ in range(6):
        (x0, y0), (x1, y1) = pts[-2], pts[-1]
        if abs(y1 - math.log(target)) < rtol or y1 == y0:
            break
        x2 = x1 + (math.log(target) - y1) * (x1 - x0) / (y1 - y0)
        pts.append((x2, math.log(ratio(math.exp(x2)))))
    return float(f"{math.exp(pts[-1][0]):.2g}")


def fit_omega_n(system: "System", workdir: str | Path, *, rtol: float = 0.002,
                print_: Callable[[str], None] | None = None) -> float:
    """omega_n from the relation the paper prints between its position errors and the parameter
    error: the max position error without LQ is linear in it, p |J M^-1 g| / omega_n^2 (the
    gravity the nominal law leaves uncancelled, held by the loop's stiffness; the trajectory's
    acceleration adds to J M^-1 g), so omega_n is where mac's slope at +-30 % equals the
    paper's (4.64 and 4.65 mm).  One number for the row, not a cell each: the other no-LQ
    position cells, all velocity and all LQ cells stay predictions of it.

    Fixed-point iteration omega <- omega sqrt(mac / paper) (geometric mean of the two cells),
    the file's rate and trajectory; 3 significant digits.
    """
    # mac.compiler loads python-control and matplotlib (~0.6 s): only for a fit
    from ..compiler import compile as compile_system

    workdir = Path(workdir)
    say = print_ or (lambda m: None)
    w = system.controller.omega_n
    paper = np.array([TABLE1["position_without_lq_mm"][TABLE1["errors"].index(p)] for p in RATIO_COLUMNS])
    for i in range(8):
        s = with_design(system, omega_n=w, lq=False)
        ctrl = compile_system(s, workdir / f"w{i}", log=lambda m: None)
        mine = np.array([1e3 * run_scenario(ctrl, s, PLUS_P * p, fast=True).max_position_error()
                         for p in RATIO_COLUMNS])
        r = float(np.exp(np.mean(np.log(mine / paper))))
        say(f"omega_n {w:.5g} rad/s: no-LQ position at +-30 % {mine[0]:.4g}, {mine[1]:.4g} mm "
            f"(paper {paper[0]:.3g}, {paper[1]:.3g}), mac / paper {r:.4f}")
        if abs(r - 1) < rtol:
            break
        w *= math.sqrt(r)
    return float(f"{w:.3g}")


def run_reading(system: "System", outdir: str | Path, plant_of: Callable[[float], float], *,
                fast: bool = True) -> dict:
    """One reading of Table 1 side by side with the paper: for every column p of the paper, mac's
    run of plant error ``plant_of(p)`` (masses and inertias x (1 + plant_of(p))).

    Returns
    -------
    dict of float to (cells, ratios)
        By the paper's column: mac's four cells (:data:`CELLS` order, mm and mm/s) and mac / paper.
    """
    plant = {p: plant_of(p) for p in TABLE1["errors"]}
    with_lq, without = run_table1(system, outdir, sorted(set(plant.values())), fast=fast)
    out = {}
    for i, p in enumerate(TABLE1["errors"]):
        mine = cells(with_lq[plant[p]], without[plant[p]])
        out[p] = (mine, mine / np.array([TABLE1[k][i] for k, _, _ in CELLS]))
    return out


# ----------------------------------------------------------------------------- Table 2

#: Table 2 of 001: two PUMA 560 in leader/follower mode, (a, b) parameter errors per column,
#: max relative errors with and without the optimal coordinator; total trajectory time 6 s
TABLE2_TIME = 6.0  # s, Table 2's "total trajectory time" (printed for every column)
TABLE2 = {
    "errors": ((0.0, 0.0), (0.10, 0.10), (-0.10, 0.10), (-0.20, 0.20), (0.30, 0.30)),
    "position_with_mm": (0.008, 0.42, 0.76, 1.52, 1.25),
    "position_without_mm": (0.023, 1.20, 2.20, 4.50, 3.60),
    "velocity_with_mm_s": (0.045, 0.23, 0.20, 0.45, 0.65),
    "velocity_without_mm_s": (0.137, 0.63, 0.61, 1.20, 1.80),
}

#: Table 2's rows in the order of :func:`cells2`: (key of TABLE2, label, unit)
CELLS2 = (("position_with_mm", "position coord.", "mm"), ("position_without_mm", "position none", "mm"),
          ("velocity_with_mm_s", "velocity coord.", "mm/s"), ("velocity_without_mm_s", "velocity none", "mm/s"))


def table2_column(pair: Sequence[float], plus_p: float | None = None) -> dict | None:
    """The paper's Table 2 numbers beside mac's run of plant errors `pair` (the leader's and the
    follower's masses and inertias x (1 + a), (1 + b)): the paper's column ``plus_p * pair``
    (None: no such column); `plus_p` None: :data:`PLUS_P`, Table 1's sign carried over."""
    s = PLUS_P if plus_p is None else plus_p
    col = (s * pair[0], s * pair[1])
    for i, e in enumerate(TABLE2["errors"]):
        if abs(e[0] - col[0]) < 1e-9 and abs(e[1] - col[1]) < 1e-9:
            return {k: v[i] for k, v in TABLE2.items() if k != "errors"}
    return None


def table2_plant_columns(plus_p: float | None = None) -> tuple:
    """The plant errors (a, b) of Table 2's columns in the paper's order (``simulate.table`` of
    examples/two_puma560_table2.yaml): the paper's column over `plus_p` (None: :data:`PLUS_P`)."""
    s = PLUS_P if plus_p is None else plus_p
    return tuple((s * a + 0.0, s * b + 0.0) for a, b in TABLE2["errors"])


def is_table2_system(system: "System") -> bool:
    """Whether Table 2 applies: ``leader_follower`` with two of the paper's 3-joint PUMA 560
    (``puma560_3dof``, position output)."""
    return ("001 Table 2" in law_of(system).tables and system.task.orientation == "none"
            and all(a.source == "dh:puma560_3dof" for a in system.arms))


def cells2(with_co: "SimResult", without: "SimResult") -> np.ndarray:
    """mac's four Table 2 cells of one column (:data:`CELLS2` order): the max relative position
    error with and without the coordinator (mm), the max relative velocity error (mm/s), over
    the run's window."""
    return np.array([1e3 * with_co.max_relative_error(), 1e3 * without.max_relative_error(),
                     1e3 * with_co.max_relative_velocity_error(), 1e3 * without.max_relative_velocity_error()])


def ratios2(with_co: dict, without: dict, plus_p: float | None = None) -> dict:
    """mac / paper per cell: {(a, b) plant errors: (4,) in :data:`CELLS2` order} for the
    paper's columns (:func:`table2_column`, `plus_p` its sign)."""
    return _ratios(with_co, without, lambda pair: table2_column(pair, plus_p), cells2, CELLS2)


def band2(with_co: dict, without: dict, *, nonzero: bool = True, plus_p: float | None = None) -> float:
    """max over the cells of max(ratio, 1 / ratio) (`nonzero`: the predicted columns, all but 0/0)."""
    return _band(ratios2(with_co, without, plus_p), nonzero)


def with_coordinator(system: "System", *, q: float | None = None, q_rate: float | None = None,
                     on: bool = True) -> "System":
    """`system` (leader_follower) with the coordinator's weights replaced (None keeps the
    file's); ``on=False`` switches the coordinator off (Table 2's second controller)."""
    o = system.controller.options
    co = None
    if on:
        co = dict(o.coordinator or {"q": 100.0, "r": 0.01, "horizon": None})
        co.update({k: float(v) for k, v in (("q", q), ("q_rate", q_rate)) if v is not None})
    c = dataclasses.replace(system.controller, options=dataclasses.replace(o, coordinator=co))
    return dataclasses.replace(system, controller=c)


@dataclass(frozen=True)
class Reading2:
    """One reading of Table 2 (:data:`READINGS2`): how 001 Fig. 3 and the unprinted setup are read.

    Attributes
    ----------
    what : str
        The reading in one line.
    follower : str
        ``controller.follower``: 'plan' (the leader's desired output plus d) or 'measured'.
    coordinator : dict
        ``controller.coordinator``: q, q_rate, r, horizon (001 eq. 30-31).
    omega_n : float
        rad/s, both arms' poles (zeta as the file's).
    rate : float
        Hz, the control rate.
    lq : tuple of float
        (q, q_rate) of both arms' ``controller.lq`` (r as the file's).
    plus_p : float
        The sign of the columns: the paper's column p is the plant x (1 + plus_p p) (:data:`PLUS_P`).
    there_and_back : bool
        Table 2's 6 s "total trajectory time" read as Table 1's path out and back (3 s a leg,
        ``simulate.plan.via`` at half time) rather than one 6 s move along it.
    """
    what: str
    follower: str
    coordinator: dict
    omega_n: float
    rate: float
    lq: tuple
    plus_p: float
    there_and_back: bool


_LQ_A, _LQ_D = (1.6e6, 1.8), (3.2e6, 1.4e4)  # Table 1's readings A and D (benchmarks/paper_tables.py)
_co = lambda q: {"q": q[0], "q_rate": q[1], "r": 1.0, "horizon": None}

#: Table 2's readings, side by side (benchmarks/paper_tables.py --table 2 --readings).  None is
#: fitted on a nonzero column; "plan-D-back" is examples/two_puma560_table2.yaml (kept).
READINGS2 = {
    "measured": Reading2("follower on the leader's measured output; Table 1's reading A design (one 6 s "
                         "move, omega_n 19.7, 83.3 Hz, LQ 1.6e6 / 1.8), coordinator fitted on the 0/0 column "
                         "(calibrate_table2); plant x (1 + p)",
                         "measured", _co((2.0e5, 26.0)), 19.7, 1000 / 12, _LQ_A, 1.0, False),
    "plan-A": Reading2("follower on the leader's plan (001 Fig. 3); Table 1's reading A design, coordinator "
                       "= the leader's LQ weights; plant x (1 + p)",
                       "plan", _co(_LQ_A), 19.7, 1000 / 12, _LQ_A, 1.0, False),
    "plan-A-back": Reading2("as plan-A; the 6 s total: Table 1's path out and back, 3 s a leg",
                            "plan", _co(_LQ_A), 19.7, 1000 / 12, _LQ_A, 1.0, True),
    "plan-D": Reading2("as plan-A with Table 1's reading D design (omega_n 24.9, 166.7 Hz, LQ 3.2e6 / 1.4e4, "
                       "plant x (1 - p)); one 6 s move",
                       "plan", _co(_LQ_D), 24.9, 1000 / 6, _LQ_D, -1.0, False),
    "plan-D-back": Reading2("as plan-D; the 6 s total: Table 1's path out and back, 3 s a leg (kept)",
                            "plan", _co(_LQ_D), 24.9, 1000 / 6, _LQ_D, -1.0, True),
}
#: the reading examples/two_puma560_table2.yaml keeps
KEPT2 = "plan-D-back"


def one_way(system: "System", seconds: float) -> "System":
    """`system` moving once along its path (the leg of a there-and-back plan) in `seconds`."""
    sim = system.simulation
    leg = sim.plan.via[0] if sim.plan is not None and sim.plan.via.size else sim.move
    return with_move_time(dataclasses.replace(system, simulation=dataclasses.replace(
        sim, move=np.array(leg, float), plan=None)), seconds)


def there_and_back(system: "System", seconds: float) -> "System":
    """`system` moving along its path and back in `seconds` in all: the path's end a via point at
    half time (``simulate.plan.via``, the planner's spline: rest at both ends, 001 eq. 36-37 per
    leg in kind) and the goal the start."""
    from ..describe.data import Plan

    s = one_way(system, seconds)
    sim = s.simulation
    plan = Plan(orientation="euler", via=np.array(sim.move, float).reshape(1, -1), fractions=(0.5,))
    return dataclasses.replace(s, simulation=dataclasses.replace(sim, plan=plan, move=np.zeros_like(sim.move)))


def with_reading(system: "System", reading: str) -> "System":
    """`system` (Table 2's, leader_follower) under one reading of :data:`READINGS2`: follower,
    coordinator, poles, rate, LQ weights, trajectory (6 s in all, Table 2's) and ``simulate.table``
    (the paper's columns as plant errors, its sign)."""
    r = READINGS2[reading]
    s = with_design(system, omega_n=r.omega_n, rate=r.rate, q=r.lq[0], q_rate=r.lq[1])
    s = (there_and_back if r.there_and_back else one_way)(s, TABLE2_TIME)
    o = dataclasses.replace(s.controller.options, follower=r.follower, coordinator=dict(r.coordinator))
    return dataclasses.replace(s, controller=dataclasses.replace(s.controller, options=o),
                               simulation=dataclasses.replace(s.simulation, table=table2_plant_columns(r.plus_p)))


def readings2_lines(runs: "Mapping[str, tuple[dict, dict]]") -> list[str]:
    """Table 2 of 001 beside mac under several readings, cell by cell: the paper's number, and
    per reading mac's and the ratio mac / paper; `runs` maps a reading's name (:data:`READINGS2`)
    to its :func:`run_table2` (with, without) on :func:`with_reading`'s system."""
    names = list(runs)
    w = max(9, *(len(n) for n in names))
    lines = ["Table 2 of paper 001 under the readings " + ", ".join(names) + " (mac.harness.paper.READINGS2); "
             "ratio = mac / paper",
             f"{'a / b':>11} | {'cell':<22} | {'paper':>6} | " + " | ".join(f"{n:>{w}} {'ratio':>6}" for n in names)]
    for col_i, pair in enumerate(TABLE2["errors"]):
        col = {k: v[col_i] for k, v in TABLE2.items() if k != "errors"}
        mine = {}
        for n in names:
            s = READINGS2[n].plus_p
            plant = (s * pair[0] + 0.0, s * pair[1] + 0.0)
            mine[n] = cells2(runs[n][0][plant], runs[n][1][plant])
        for i, (k, lab, unit) in enumerate(CELLS2):
            lines.append(f"{f'{pair[0]:+.0%} / {pair[1]:+.0%}':>11} | {lab + ' (' + unit + ')':<22} | "
                         f"{col[k]:6.3g} | " + " | ".join(f"{mine[n][i]:{w}.3g} {mine[n][i] / col[k]:6.2f}"
                                                         for n in names))
    for n in names:
        s = READINGS2[n].plus_p
        lines.append(f"{n}: {READINGS2[n].what}: every predicted cell (all but 0/0) within a factor "
                     f"{band2(*runs[n], plus_p=s):.3g} of the paper's; opposite / same sign, position without "
                     f"the coordinator: {_opposite_same(runs[n][1], s):.2f} (paper "
                     f"{TABLE2['position_without_mm'][2] / TABLE2['position_without_mm'][1]:.2f})")
    return lines


def _opposite_same(without: dict, plus_p: float | None = None) -> float:
    """The paper's -10/+10 column's relative position error over its +10/+10 one's (no
    coordinator; runs keyed by plant errors, `plus_p` their sign)."""
    s = PLUS_P if plus_p is None else plus_p
    return (without[(-0.1 * s + 0.0, 0.1 * s + 0.0)].max_relative_error()
            / without[(0.1 * s + 0.0, 0.1 * s + 0.0)].max_relative_error())


def run_table2(system: "System", outdir: str | Path, columns: Sequence[Sequence[float]] | None = None, *,
               fast: bool = True, log: Callable[[str], None] | None = None) -> tuple[dict, dict]:
    """Table 2's runs: the file's controller with and without the coordinator (compiled into
    `outdir` and ``outdir_nocoord``), the ``simulate:`` block on the plant with the leader's
    and the follower's masses and inertias times (1 + a), (1 + b) per column.

    Returns
    -------
    with_co, without : dict of (a, b) to SimResult
    """
    # mac.compiler loads python-control and matplotlib (~0.6 s): only for a table's runs
    from ..compiler import compile as compile_system

    outdir = Path(outdir)
    columns = tuple(tuple(c) for c in (system.simulation.table if columns is None else columns))
    quiet = log or (lambda m: None)
    o = system.controller.options
    followers = [a.name for a in system.arms if a.name != o.leader]  # b: every follower's
    out = []
    for on in (True, False):
        s = system if on else with_coordinator(system, on=False)
        ctrl = compile_system(s, outdir if on else outdir.with_name(outdir.name + "_nocoord"), log=quiet)
        out.append({(a, b): run_scenario(ctrl, s, 0.0, fast=fast,
                                         params=scaled_params(s, {o.leader: a, **{f: b for f in followers}}))
                    for a, b in columns})
    return out[0], out[1]


def calibrate_table2(system: "System", workdir: str | Path, *,
                     print_: Callable[[str], None] | None = None) -> tuple[float, float, np.ndarray, list[str]]:
    """Fit the coordinator's weights q, q_rate (Q = diag(q, q_rate), r as the file's) on Table
    2's 0/0 column *with* the coordinator (0.008 mm, 0.045 mm/s), the exact plant, everything
    else as the file has it (Table 1's fit); Nelder-Mead on (log10 q, log10(1 + q_rate)), as
    Table 1's LQ weights.  The other cells are not read.

    Returns
    -------
    q, q_rate : float
    zero : (4,) ndarray
        mac's 0/0 column with them (:data:`CELLS2` order).
    log : list of str
    """
    # scipy.optimize: only for a calibration
    from scipy.optimize import minimize

    # mac.compiler loads python-control and matplotlib (~0.6 s): only for a table's runs
    from ..compiler import compile as compile_system

    workdir = Path(workdir)
    say = print_ or (lambda m: None)
    log: list[str] = []
    paper = np.array([TABLE2[k][0] for k, _, _ in CELLS2])
    n = [0]

    def run(s: "System"):
        n[0] += 1
        return run_scenario(compile_system(s, workdir / f"c{n[0]}", log=lambda m: None), s, 0.0, fast=True)

    def zero(q: float, qr: float) -> np.ndarray:
        r = run(with_coordinator(system, q=q, q_rate=qr))
        v = np.array([1e3 * r.max_relative_error(), 1e3 * r.max_relative_velocity_error()])
        line = f"coordinator q {q:9.4g}, q_rate {qr:9.4g}: relative position {v[0]:.3g} mm, velocity {v[1]:.3g} mm/s"
        log.append(line)
        say(line)
        return v

    w = lambda x: (10.0 ** x[0], max(10.0 ** x[1] - 1.0, 0.0))
    res = minimize(lambda x: _misfit(zero(*w(x)), paper[[0, 2]]), x0=np.array([6.0, 0.5]),
                   method="Nelder-Mead", options={"xatol": 0.02, "fatol": 1e-4, "maxfev": 40})
    q_fit, qr_fit = (float(f"{v:.2g}") for v in w(res.x))
    with_co = run(with_coordinator(system, q=q_fit, q_rate=qr_fit))
    without = run(with_coordinator(system, on=False))
    return q_fit, qr_fit, cells2(with_co, without), log


def table2_lines(with_co: dict, without: dict, paper: bool) -> list[str]:
    """The ``mac simulate --table`` table of a leader/follower system: per (a, b) column of plant
    errors the relative errors with and without the coordinator; beside Table 2 of 001 (its
    column :data:`PLUS_P` x (a, b), :func:`table2_column`) with the ratio mac / paper per cell for
    the paper's system (:func:`is_table2_system`)."""
    f = lambda x: f"{x:8.3g}"
    pct = lambda pair: f"{pair[0] + 0.0:+.0%} / {pair[1] + 0.0:+.0%}"
    head = " | ".join(f"{lab + ' (' + unit + ')':^{22 if paper else 8}}" for _, lab, unit in CELLS2)
    lines = [("max relative errors y_b - y_a - d along the trajectory, with and without the coordinator; "
              "paper = Table 2 of paper 001 (two PUMA 560); ratio = mac / paper; a / b = the plant's masses "
              "and inertias x (1 + a), (1 + b), beside the paper's column "
              f"{PLUS_P:+.0f} x (a, b) (mac.harness.paper.PLUS_P)") if paper else
             ("no paper numbers for this system (Table 2 of paper 001 is two puma560_3dof arms, "
              "leader_follower, orientation none); mac's own columns, max relative errors along the trajectory"),
             f"{'a / b':>11} {'paper':>11} | {head}".rstrip() if paper else f"{'a / b':>11} | {head}".rstrip()]
    if paper:
        lines.append(f"{'':>23} | " + " | ".join(f"{'mac':>8} {'paper':>6} {'ratio':>6}" for _ in CELLS2))
    for pair, r in with_co.items():
        mine = cells2(r, without[pair])
        col = table2_column(pair) if paper else None
        parts = [f"{f(m)} {col[k]:6.3g} {m / col[k]:6.2f}" if col else
                 (f"{f(m)} {'-':>6} {'-':>6}" if paper else f(m)) for (k, _, _), m in zip(CELLS2, mine)]
        label = f"{pct(pair):>11}"
        if paper:
            label += f" {pct((PLUS_P * pair[0], PLUS_P * pair[1])) if col else '-':>11}"
        lines.append(f"{label} | " + " | ".join(parts))
    if paper and any(table2_column(p) is not None and any(p) for p in with_co):
        lines.append(f"predicted columns (all but 0/0): every cell within a factor "
                     f"{band2(with_co, without):.3g} of the paper's")
    return lines


def table_lines(with_lq: dict, without: dict, paper: bool) -> list[str]:
    """The ``mac simulate --table`` table.

    Parameters
    ----------
    with_lq, without : dict of float to SimResult
        Runs by plant parameter error, with and without the LQ loop.
    paper : bool
        True for the paper's system (:func:`is_paper_system`): per cell of Table 1 mac's
        number, the paper's and the ratio mac / paper; otherwise mac's own columns (adding
        the ZYX angle error) and a line saying that the paper has no numbers for this system.

    Returns
    -------
    list of str
        Lines; errors in mm and mm/s (angles mrad), three significant digits.
    """
    f = lambda x: f"{x:8.3g}"
    if paper:
        head = " | ".join(f"{lab + ' (' + unit + ')':^22}" for _, lab, unit in CELLS)
        lines = ["max errors along the trajectory; paper = Table 1 of paper 001 (one PUMA 560); "
                 "ratio = mac / paper; error = the plant's masses and inertias x (1 + error), beside "
                 f"the paper's column {PLUS_P:+.0f} x error (mac.harness.paper.PLUS_P)",
                 f"{'error':>7} {'paper':>5} | {head}".rstrip(),
                 f"{'':>13} | " + " | ".join(f"{'mac':>8} {'paper':>6} {'ratio':>6}" for _ in CELLS)]
        for p, a in with_lq.items():
            mine = cells(a, without[p])
            pr = table1_row(p)
            parts = []
            for (k, _, _), m in zip(CELLS, mine):
                if pr is None:
                    parts.append(f"{f(m)} {'-':>6} {'-':>6}")
                else:
                    parts.append(f"{f(m)} {pr[k]:6.3g} {m / pr[k]:6.2f}")
            col = f"{PLUS_P * p + 0.0:+.0%}" if pr is not None else "-"
            lines.append(f"{p:+7.0%} {col:>5} | " + " | ".join(parts))
        if any(table1_row(p) is not None and p != 0 for p in with_lq):
            lines.append(f"predicted columns (all but 0 %): every cell within a factor "
                         f"{band(with_lq, without):.3g} of the paper's")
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
