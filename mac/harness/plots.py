"""Figures of closed-loop runs, one layout per law family, for ``mac simulate --plot`` and
``mac report``.

:func:`plot` draws a :class:`~mac.harness.simulate.SimResult` of any law whose outputs are
poses, forces and internal wrenches (task_space, closed_chain, voltage input, flexible joints,
hybrid position/force, leader/follower); :func:`surface_figure` the run of an object sliding on
a surface (variable_structure 002, adaptive_sliding_mode 003), whose outputs are the motion
coordinates on the surface and the normal force (``mac.laws.variable_structure.harness.figure`` gives it the
system's coordinate expressions, switching functions and true parameters).

Every figure follows the same rules:

- one column of panels per kind of quantity (positions, angles, forces, a coordinate's unit),
  response and reference first, then its error and its rate; the wide rows below carry what
  acts (joint torques, motor currents and voltages, spring deflections, internal wrenches,
  parameter estimates);
- every y label names the quantity and its unit; every panel with more than one line has a
  legend; a reference is dashed in its response's colour;
- ``result.window`` (``simulate.window``, the interval of the ``max_*`` errors) is a grey span
  in every panel (artist gid ``"window"``), ticks with a controller status bit are shaded in
  colour (gid ``"status"``);
- an error panel whose start transient would squash the rest clips its y-limits to the range
  seen from the window's start (or after the first 10 % of the run) and says so in the panel's
  right-hand title (:data:`CLIP_NOTE`);
- the title is the figure's suptitle under constrained layout (no overlap).

matplotlib is imported inside the functions only: ``import mac`` does not pay for it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import sympy as sp

from ..describe import parse_expression

__all__ = ["CLIP_NOTE", "Line", "Panel", "SurfaceInfo", "clip_time", "coordinate_unit", "panels", "plot",
           "surface_figure"]

#: the note of a clipped panel (its right-hand title), formatted with the clip time in s
CLIP_NOTE = "y clipped to t >= {:g} s; start transient off-scale"
#: a panel is clipped when its whole run reaches beyond the range after the clip time by more
#: than this fraction of that range
CLIP_MARGIN = 0.5
#: the share of the run treated as its start transient without a window
START_SHARE = 0.1
#: display scale and unit of an error in the SI unit of its quantity
_FINE = {"m": (1e3, "mm"), "rad": (1e3, "mrad")}


@dataclass
class Line:
    """One plotted series: values (K,), legend label, line style, colour (None: by order)."""
    v: np.ndarray
    label: str
    style: str = "-"
    color: str | None = None


@dataclass
class Panel:
    """One axes: its y label (quantity and unit), its lines, whether its y-limits may be
    clipped past the start transient (:func:`clip_time`; not for what acts: torques, currents,
    voltages, deflections, whose peaks matter), and a note (its left-hand title: a
    definition)."""
    ylabel: str
    lines: list[Line] = field(default_factory=list)
    clip: bool = False
    note: str = ""
    legend: str = "best"
    ncol: int = 0


# ----------------------------------------------------------------------------- helpers

def clip_time(t: np.ndarray, window) -> float:
    """The time from which an error panel's y-limits are taken: the window's start when the
    window starts after the run, else the first 10 % of the run."""
    if window is not None and window[0] > t[0] + 1e-12:
        return float(window[0])
    return float(t[0] + START_SHARE * (t[-1] - t[0]))


def _clip_limits(t: np.ndarray, lines: list[Line], t0: float) -> tuple[float, float] | None:
    """(lo, hi) y-limits from the samples at t >= t0 when the whole run goes beyond them by
    more than :data:`CLIP_MARGIN` of their range; None when nothing would be squashed."""
    on = t >= t0 - 1e-12
    if not lines or on.sum() < 2 or on.all():
        return None
    late = np.concatenate([np.asarray(ln.v, float)[on] for ln in lines])
    full = np.concatenate([np.asarray(ln.v, float) for ln in lines])
    late, full = late[np.isfinite(late)], full[np.isfinite(full)]
    if not late.size:
        return None
    lo, hi = float(late.min()), float(late.max())
    span = hi - lo if hi > lo else max(abs(hi), 1e-12)
    if full.min() >= lo - CLIP_MARGIN * span and full.max() <= hi + CLIP_MARGIN * span:
        return None
    pad = 0.08 * span
    return lo - pad, hi + pad


def _spans(t: np.ndarray, on: np.ndarray) -> list[tuple[float, float]]:
    """Time intervals where `on` holds (each sample covers up to the next one)."""
    out = []
    idx = np.flatnonzero(np.diff(np.r_[0, on.astype(int), 0]))
    dt = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    for a, b in zip(idx[::2], idx[1::2]):
        out.append((float(t[a]), float(t[b - 1]) + dt))
    return out


def _pairs(y, yd, rows, names, scale: float = 1.0) -> list[Line]:
    """Each row's response (solid) and its reference (dashed, the same colour)."""
    out = [Line(scale * y[:, j], names[j], "-", f"C{k % 10}") for k, j in enumerate(rows)]
    if yd is not None:
        out += [Line(scale * yd[:, j], f"{names[j]} ref", "--", f"C{k % 10}") for k, j in enumerate(rows)]
    return out


def _each(x, rows, names, scale: float = 1.0) -> list[Line]:
    return [Line(scale * x[:, j], names[j], "-", f"C{k % 10}") for k, j in enumerate(rows)]


def _short(name: str) -> str:
    """An output's axis without its arm or object prefix ("left x" -> "x")."""
    return name.split(" ")[-1]


def _tick_formatter():
    """A y tick formatter without an offset or multiplier text (which would sit where the
    panel's note is): as many decimals as the tick step needs, exponents below 1e-4 and from
    1e5."""
    from matplotlib.ticker import Formatter  # matplotlib: only when a figure is drawn

    class Ticks(Formatter):
        ticks = np.zeros(0)

        def set_locs(self, locs):
            self.ticks = np.asarray(locs, float)

        def __call__(self, x, pos=None):
            locs = self.ticks if self.ticks.size else np.array([x], float)
            steps = np.abs(np.diff(locs))
            step = float(steps[steps > 0].min()) if (steps > 0).any() else (abs(x) or 1.0)
            mag = float(np.abs(locs).max()) if locs.size else abs(x)
            if x == 0:
                return "0"
            if mag < 1e-4 or mag >= 1e5:
                digits = max(0, int(np.ceil(np.log10(mag / step) - 1e-9)))
                return f"{x:.{digits}e}"
            d = max(0, -int(np.floor(np.log10(step) + 1e-9)))
            while d < 12 and np.abs(np.round(locs, d) - locs).max() > 1e-6 * step:
                d += 1  # a step of 0.025 needs 3 decimals
            return f"{x:.{d}f}"
    return Ticks


def _render(t, columns: list[list[Panel]], rows: list[list[Panel]], *, title: str, window=None,
            status=None, path=None, notes: str = "", width: float | None = None, dpi: int = 100):
    """Lay the panels out (columns side by side, then full-width rows of panels), draw the
    window and status spans, clip the error panels, and save to `path` (when given)."""
    # matplotlib (~0.2 s): only when a figure is drawn, not by mac simulate without --plot
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    columns = [c for c in columns if c]
    rows = [r for r in rows if r]
    status = np.zeros(len(t), int) if status is None else np.asarray(status, dtype=int)
    shades = [("SINGULAR (damped)", status & 1, "tab:orange"),
              ("HELD / NONFINITE", status & (2 | 8 | 16 | 32), "tab:red"),
              ("SATURATED", status & 4, "tab:purple")]
    marks = [(lab, _spans(t, on != 0), col) for lab, on, col in shades if np.any(on)]
    handles = [Patch(color=col, alpha=0.3, label=f"status {lab}") for lab, _, col in marks]
    if window is not None:
        handles.insert(0, Patch(color="0.5", alpha=0.25, label=f"simulate.window {window[0]:g}-{window[1]:g} s "
                                                              "(where the max errors are taken)"))
    head = 1 if handles else 0  # a header row for the spans' key, under the title
    ntop = max((len(c) for c in columns), default=0)
    nrow = head + ntop + len(rows)
    width = width or (5.6 * max(len(columns), 1) + 1.0)
    fig = Figure(figsize=(width, 2.3 * (nrow - head) + 0.9 + 0.3 * head), layout="constrained")
    FigureCanvasAgg(fig)
    grid = 12  # divisible by 1, 2, 3, 4 and 6 panels side by side
    gs = fig.add_gridspec(nrow, grid, height_ratios=[0.1] * head + [1] * (nrow - head))
    placed = []
    for c, col in enumerate(columns):
        w = grid // len(columns)
        for r, p in enumerate(col):
            placed.append((gs[head + r, c * w:(c + 1) * w], p, r == len(col) - 1))
    for i, row in enumerate(rows):
        w = grid // len(row)
        for c, p in enumerate(row):
            placed.append((gs[head + ntop + i, c * w:(c + 1) * w], p, True))
    t0 = clip_time(t, window)
    ticks = _tick_formatter()
    first = None
    for spec, panel, last in placed:
        ax = fig.add_subplot(spec, sharex=first)
        first = first or ax
        for k, ln in enumerate(panel.lines):
            ax.plot(t, ln.v, ln.style, label=ln.label, color=ln.color or f"C{k % 10}",
                    lw=1.2 if ln.style == "-" else 1.0)
        if window is not None:
            ax.axvspan(window[0], window[1], color="0.5", alpha=0.12, lw=0, zorder=0, gid="window")
        for _, spans, col in marks:
            for a, b in spans:
                ax.axvspan(a, b, color=col, alpha=0.2, lw=0, gid="status")
        clipped = ""
        if panel.clip:
            lim = _clip_limits(t, panel.lines, t0)
            if lim is not None:
                ax.set_ylim(*lim)
                clipped = CLIP_NOTE.format(t0)
                ax.set_title(clipped, loc="right", fontsize=7, color="0.35")
        if panel.note:
            # the note on a line above the clip note where the two would not fit side by side
            # (about 0.055 in a character at 7.5 pt, 0.8 in of the panel's width for its y axis)
            chars = (width * (spec.colspan.stop - spec.colspan.start) / grid - 0.8) / 0.055
            two = clipped and len(panel.note) + len(clipped) + 6 > chars
            ax.set_title(panel.note + ("\n" if two else ""), loc="left", fontsize=7.5, color="0.2")
        ax.set_ylabel(panel.ylabel, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.set_xlim(t[0], t[-1])
        ax.tick_params(labelsize=8, labelbottom=last)
        ax.yaxis.set_major_formatter(ticks())
        if len(panel.lines) > 1:
            n = len(panel.lines)
            ax.legend(fontsize=7, ncol=panel.ncol or min(4, max(1, (n + 3) // 4)), loc=panel.legend, framealpha=0.75)
        if last and spec.rowspan.stop == nrow:
            ax.set_xlabel("time (s)", fontsize=9)
    if handles:  # the key of the shaded spans, in an axes of its own (created last: not a panel)
        key = fig.add_subplot(gs[0, :], label="key")
        key.axis("off")
        key.legend(handles=handles, loc="center", fontsize=8, ncol=len(handles), frameon=False)
    fig.suptitle(title or "closed-loop simulation", fontsize=11)
    if notes:
        fig.supxlabel(notes, fontsize=7.5, color="0.25", ha="left", x=0.01)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


# ----------------------------------------------------------------------------- SimResult

def _flat(rows) -> np.ndarray:
    if rows is None:
        return np.zeros(0, dtype=int)
    if isinstance(rows, np.ndarray):
        return rows.ravel().astype(int)
    return np.concatenate([np.asarray(r, dtype=int).ravel() for r in rows]) if len(rows) else np.zeros(0, int)


def _joints(result) -> tuple[list[str], list[str], np.ndarray]:
    """Joint names, each joint's arm ("" for one arm) and the revolute mask."""
    n = result.tau.shape[1]
    jn = list(result.joint_names) if len(result.joint_names) == n else [f"q{i + 1}" for i in range(n)]
    owner = [x.split(" ")[0] if " " in x else "" for x in jn]
    rev = result.revolute if result.revolute is not None and len(result.revolute) == n else np.ones(n, bool)
    return jn, owner, np.asarray(rev, bool)


def _per_arm(result, values, ylabel: str, note: str = "", scale: float = 1.0, joints=None) -> list[Panel]:
    """One panel per arm of a joint quantity (K, nq), the joints' names in the legend."""
    jn, owner, _ = _joints(result)
    joints = range(len(jn)) if joints is None else joints
    out = []
    for arm in dict.fromkeys(owner[i] for i in joints):
        idx = [i for i in joints if owner[i] == arm]
        out.append(Panel(f"{arm + ' ' if arm else ''}{ylabel}",
                         [Line(scale * values[:, i], jn[i].split(" ", 1)[-1] if arm else jn[i], "-", f"C{j % 10}")
                          for j, i in enumerate(idx)], note=note))
    return out


def _torque_row(result) -> list[Panel]:
    _, _, rev = _joints(result)
    note = {"voltage": "on the links: the motors' G kt i - G^2 B qd",
            "flexible": "on the links: the springs' K (theta - q)"}.get(result.actuation, "")
    return _per_arm(result, result.tau, "joint torque (N m)" if rev.all() else "joint torque (N m) / force (N)",
                    note)


def _actuator_rows(result) -> list[list[Panel]]:
    """Motor currents and voltages (voltage input), spring deflections (flexible joints: mrad
    for revolute joints, mm for prismatic ones)."""
    rows = []
    if result.current is not None:
        rows.append(_per_arm(result, result.current, "motor current (A)", "i, the armature currents"))
    if result.actuation == "voltage" and result.u is not None:
        rows.append(_per_arm(result, result.u, "armature voltage (V)", "u, the controller's input"))
    if len(rows) == 2 and len(rows[0]) == 1:  # one arm: currents and voltages side by side
        rows = [rows[0] + rows[1]]
    if result.theta is not None:
        _, _, rev = _joints(result)
        d = result.theta - result.q
        row = []
        if rev.any():
            row += _per_arm(result, d, "spring deflection (mrad)",
                            "theta - q of the revolute joints (motor / G - link)", 1e3, np.flatnonzero(rev))
        if (~rev).any():
            row += _per_arm(result, d, "spring deflection (mm)", "theta - q of the prismatic joints", 1e3,
                            np.flatnonzero(~rev))
        rows.append(row)
    return rows


def _internal_row(result) -> list[Panel]:
    """A closed chain's internal wrench at each tip (world axes), force and moment apart."""
    w = result.internal
    if w is None or w.ndim != 2 or not w.shape[1]:
        return []
    _, owner, _ = _joints(result)
    arms = [a for a in dict.fromkeys(owner)] or ["arm"]
    per = w.shape[1] // len(arms)
    fnames, mnames = (["fx", "fy"], ["mz"]) if per == 3 else (["fx", "fy", "fz"], ["mx", "my", "mz"])
    styles = ["-", "--", ":", "-."]
    force, moment = [], []
    for a, arm in enumerate(arms):
        for k, n in enumerate(fnames + mnames):
            ln = Line(w[:, per * a + k], f"{arm} {n}", styles[a % 4], f"C{(k % len(fnames)) % 10}")
            (force if k < len(fnames) else moment).append(ln)
    note = "each tip's internal wrench, world axes"
    return [Panel("internal force (N)", force, clip=True, note=note),
            Panel("internal moment (N m)", moment, clip=True, note=note)]


def plot(result, path=None, title: str = "", *, dpi: int = 100):
    """The figure of one closed-loop run (:class:`~mac.harness.simulate.SimResult`).

    Columns (each: response and reference, error, rate error):

    - positions y, y_d (m), position error (mm), its rate (mm/s): the arm's tip, the object's
      pose for a closed chain (``object ...``), the leader's for leader/follower;
    - angles y, y_d (rad), angle error (mrad), its rate (mrad/s);
    - hybrid position/force: the contact force f and its reference f_d (N: the force rows of
      y, n k d, the spring force in contact), the force error (N) and its rate (N/s);
    - leader/follower: the leader's y, y_d and error, then the relative error e_rel =
      y_follower - y_leader - d the coordinator regulates (mm, mrad) and its rate (mm/s,
      mrad/s); a follower's force error (N) and its rate;
    - a flexible chain's internal-wrench outputs and their command (N, N m) and errors.

    Rows below, one panel per arm: motor currents (A) and armature voltages (V) for voltage
    input; spring deflections theta - q for flexible joints (mrad for revolute joints, mm for
    prismatic ones, in separate panels); a closed chain's internal force (N) and moment (N m)
    at each tip; the joint torques on the links (N m; N for a prismatic joint).  The window,
    status shading, clipping and legends follow the module's rules.  An object on a surface
    goes to :func:`surface_figure` (without the system: coordinates r_p1, ... in their
    coordinate units).

    Parameters
    ----------
    result : SimResult
    path : str or Path or None
        Where to save (format from the suffix); None only builds the figure.
    title : str
    dpi : int

    Returns
    -------
    matplotlib.figure.Figure
        The figure (Agg canvas; no pyplot state).
    """
    if result.normal_force is not None:
        return surface_figure(result, path=path, title=title, dpi=dpi)
    r = result
    ny = r.e.shape[1]
    names = list(r.names) if len(r.names) == ny else [f"y{j}" for j in range(ny)]
    pos = _flat(r.position_rows)
    ang = np.concatenate(r.angle_rows()) if r.angle_rows() else np.zeros(0, dtype=int)
    lf = r.rel is not None
    frows = _flat(r.force_rows)
    hybrid = frows if not lf else np.zeros(0, int)
    used = set(pos) | set(ang) | set(hybrid)
    internal_out = [j for j in range(ny) if j not in used and "internal" in names[j]]
    closed = r.internal is not None and r.internal.ndim == 2 and r.internal.shape[1] > 0
    who = "object " if closed else ("leader " if lf else "")
    y, yd = r.y, r.yd
    if y is not None and yd is not None and ang.size:
        # y_d + the wrapped error: the measured angle without the 2 pi jumps of atan2
        y = y.copy()
        y[:, ang] = yd[:, ang] + r.e[:, ang]
    what = {"object ": "the object's pose", "leader ": "the leader's tip"}.get(who, "")
    columns: list[list[Panel]] = []
    col = []
    if y is not None:
        col.append(Panel(f"{who}position y, y_d (m)", _pairs(y, yd, pos, names), clip=True, note=what))
    col.append(Panel(f"{who}position error (mm)", _each(r.e, pos, names, 1e3), clip=True, note="y - y_d"))
    col.append(Panel(f"{who}position rate error (mm/s)", _each(r.ed, pos, names, 1e3), clip=True,
                     note="y' - y_d'"))
    columns.append(col)
    if ang.size:
        col = []
        if y is not None:
            col.append(Panel(f"{who}angles y, y_d (rad)", _pairs(y, yd, ang, names), clip=True,
                             note="yaw" if ang.size == 1 else "ZYX Euler angles"))
        col.append(Panel(f"{who}angle error (mrad)", _each(r.e, ang, names, 1e3), clip=True, note="y - y_d, wrapped"))
        col.append(Panel(f"{who}angle rate error (mrad/s)", _each(r.ed, ang, names, 1e3), clip=True,
                         note="y' - y_d'"))
        columns.append(col)
    if hybrid.size:
        fn = [(n.rsplit(" ", 1)[0] + " " if " " in n else "") + "f" + _short(n) for n in names]
        col = []
        if y is not None:
            col.append(Panel("contact force f, f_d (N)", _pairs(y, yd, hybrid, fn), clip=True,
                             note="the force rows of y: n k d, the contact's spring force"))
        col.append(Panel("force error (N)", _each(r.e, hybrid, fn), clip=True, note="f - f_d"))
        col.append(Panel("force rate error (N/s)", _each(r.ed, hybrid, fn), clip=True, note="f' - f_d'"))
        columns.append(col)
    if internal_out:  # a flexible chain's outputs: arm 0's internal wrench, object axes
        col, yi = [], (y if y is not None else r.e)
        for unit, lead in (("N", "f"), ("N m", "m")):
            rows_u = [j for j in internal_out if _short(names[j]).startswith(lead)]
            if rows_u:
                col.append(Panel(f"internal wrench y, y_d ({unit})", _pairs(yi, yd, rows_u, names), clip=True,
                                 note="an output (object axes) and its command"))
        columns.append(col)
    if lf:  # the leader's rate errors give way to the relative errors the coordinator regulates
        rp = _flat(r.rel_positions)
        leader = names[0].split(" ")[0] if " " in names[0] else "leader"
        _, owner, _ = _joints(r)
        followers = [o for o in dict.fromkeys(owner) if o and o != leader] or ["follower"]
        follower = followers[0] if len(followers) == 1 else "follower"
        nf = r.rel.shape[1] // len(names)  # several followers: their columns k apart, named
        rn = ([_short(n) for n in names] if nf == 1 else
              [f"{f} {_short(n)}" for f in (followers if len(followers) == nf else map(str, range(nf))) for n in names])
        rel = f"e_rel = y_{follower} - y_{leader} - d, what the coordinator regulates"
        columns[0][-1:] = [Panel("relative position error (mm)", _each(r.rel, rp, rn, 1e3), clip=True, note=rel),
                           Panel("relative velocity error (mm/s)", _each(r.rel_rate, rp, rn, 1e3), clip=True,
                                 note="e_rel'")]
        if ang.size:
            ra = np.concatenate([ang + j * len(names) for j in range(nf)])
            columns[1][-1:] = [Panel("relative angle error (mrad)", _each(r.rel, ra, rn, 1e3), clip=True,
                                     note=rel.split(",")[0] + ", wrapped"),
                               Panel("relative angle rate error (mrad/s)", _each(r.rel_rate, ra, rn, 1e3),
                                     clip=True, note="e_rel'")]
        if frows.size:
            fn = [f"{follower} f{_short(n)}" for n in names] * nf
            columns.append([Panel(f"{follower} force error (N)", _each(r.rel, frows, fn), clip=True,
                                  note="f - f_d: the follower's force loop"),
                            Panel(f"{follower} force rate (N/s)", _each(r.rel_rate, frows, fn), clip=True,
                                  note="f'")])
    rows = _actuator_rows(r)
    if closed and not internal_out:  # (with internal-wrench outputs: their column)
        rows.append(_internal_row(r))
    rows.append(_torque_row(r))
    return _render(r.t, columns, rows, title=title, window=r.window, status=r.status, path=path, dpi=dpi)


# ----------------------------------------------------------------------------- surface

_LENGTH = ("x", "y", "z")
_ANGLE = ("yaw", "pitch", "roll")
_NUM = "number"


def _dim(e):
    """(length power, angle power) of a SymPy expression in the pose names, ``_NUM`` for a
    pure number (which takes any unit it is added to), None when it cannot be known."""
    if e.is_number:
        return _NUM
    if isinstance(e, sp.Symbol):
        return (Fraction(1), Fraction(0)) if e.name in _LENGTH else \
            (Fraction(0), Fraction(1)) if e.name in _ANGLE else None
    args = [_dim(a) for a in e.args]
    if any(a is None for a in args):
        return None
    known = [a for a in args if a is not _NUM]
    dimensionless = lambda a: a is _NUM or a[0] == 0  # an angle is a pure number too
    if isinstance(e, sp.Add):
        if not known:
            return _NUM
        return known[0] if all(a == known[0] for a in known) else None
    if isinstance(e, sp.Mul):
        if not known:
            return _NUM
        return (sum(a[0] for a in known), sum(a[1] for a in known))
    if isinstance(e, sp.Pow):
        base, ex = args
        if ex is _NUM and e.args[1].is_Rational:
            p = Fraction(int(e.args[1].p), int(e.args[1].q))
            return _NUM if base is _NUM else (base[0] * p, base[1] * p)
        return (Fraction(0), Fraction(0)) if dimensionless(base) and dimensionless(ex) else None
    if isinstance(e, sp.atan2):
        a, b = args
        return (Fraction(0), Fraction(1)) if a is _NUM or b is _NUM or a == b else None
    if isinstance(e, (sp.asin, sp.acos, sp.atan)):
        return (Fraction(0), Fraction(1)) if dimensionless(args[0]) else None
    if isinstance(e, sp.Abs):
        return args[0]
    if isinstance(e, (sp.sin, sp.cos, sp.tan, sp.sinh, sp.cosh, sp.tanh, sp.exp, sp.log)):
        return (Fraction(0), Fraction(0)) if all(dimensionless(a) for a in args) else None
    return None


def coordinate_unit(expr) -> str | None:
    """The SI unit of an expression in the pose names (x, y, z in m; yaw, pitch, roll in rad):
    ``"m"`` (a length; a radius times an angle is an arc length), ``"rad"``, ``"m^2"``,
    ``"1"`` (a ratio), or None where the expression mixes units or the dimension is not one
    of these (the plot then says "coordinate units").

    Parameters
    ----------
    expr : str or sympy.Expr
    """
    if isinstance(expr, str):
        expr = parse_expression(expr, _LENGTH + _ANGLE)
    d = _dim(expr)
    if d is _NUM:
        return "1"
    if d is None:
        return None
    length, angle = d
    if length == 1 and angle in (0, 1):
        return "m"
    if length == 0 and angle == 1:
        return "rad"
    if length == 0 and angle == 0:
        return "1"
    if length == 2 and angle == 0:
        return "m^2"
    return None


@dataclass
class SurfaceInfo:
    """What the system tells the surface figure beyond the SimResult.

    Attributes
    ----------
    expressions : list of str
        The motion coordinates' expressions (``object.constraint.coordinates``).
    units : list of str or None
        Their units (:func:`coordinate_unit`; None: unknown).
    phi : str, phi_unit : str or None
        The surface Phi and its unit (for s_f, a rate of Phi).
    s : (K, k) or (K, k - 1) or None
        The switching functions per tick (002: [s_f; s_p], 003: s_p).
    estimates : dict or None
        003 (``mac.laws.variable_structure.harness.estimates``): {"names": (n,), "alpha0": (n,) the model's
        |alpha| (beta's start), "true": (n,) the plant's |alpha| or None}.
    """
    expressions: list
    units: list
    phi: str = "Phi"
    phi_unit: str | None = None
    s: np.ndarray | None = None
    estimates: dict | None = None


def _group_label(unit):
    return "coordinate units" if unit is None else unit


def surface_figure(result, info: SurfaceInfo | None = None, path=None, title: str = "", *, dpi: int = 100):
    """The figure of an object sliding on a surface (002's Figs. 3-10, and 003's estimates).

    Columns: per unit of the motion coordinates (m, rad, or "coordinate units" where the
    expression does not tell), the coordinates r_p1, r_p2, ... and their references r_pd (the
    expressions in the legends and the footnote), the motion error r_p - r_pd (mm, mrad) and
    the sliding variables s_p = e_p' + Lambda e_p (mm/s, mrad/s); the force column: f_n and
    f_nd (N), the force error (N), and 002's s_f = K1 int(f_n - f_nd) dt (Phi's unit per
    second).  Rows below: 003's estimates beta of |alpha| (the object's mass in kg and inertia
    in kg m^2 beside the plant's true values, and the link parameters that moved by more than
    1 % as beta / beta(0) beside the plant's ratio), and each arm's joint torques.  The
    window, status shading, clipping and legends follow the module's rules.

    Parameters
    ----------
    result : SimResult
        A run on the surface plant (``normal_force`` set; y = [r_p..., f_n]).
    info : SurfaceInfo or None
        The system's coordinates, s and estimates (``mac.laws.variable_structure.harness.figure`` builds it);
        None: coordinates r_p1, ... (rad where the result marks an angle, else coordinate
        units), no s, the estimates as beta / beta(0).
    path, title, dpi
        As :func:`plot`'s.

    Returns
    -------
    matplotlib.figure.Figure
    """
    r = result
    k = r.y.shape[1]
    # the normal forces: the last nf outputs (f_n; f_n1 ... f_nk with k constraints)
    nf = k - len(info.expressions) if info is not None else max(1, len(np.atleast_1d(r.force_rows))
                                                                 if r.force_rows is not None else 1)
    m = k - nf
    fr = k - 1
    mask = r.angles if r.angles is not None and len(r.angles) == k else np.zeros(k, bool)
    if info is None:
        info = SurfaceInfo(expressions=[f"r_p{i + 1}" for i in range(m)],
                           units=["rad" if mask[i] else None for i in range(m)], phi="")
    cn = [f"r_p{i + 1}" for i in range(m)]
    legend = [f"{n} = {e}" if e != n else n for n, e in zip(cn, info.expressions)]
    s = info.s
    sf = s is not None and s.shape[1] == k  # 002: s = [s_f; s_p]
    s_p = None if s is None else (s[:, nf:] if sf else s)
    columns = []
    for unit in dict.fromkeys(info.units):
        idx = [i for i in range(m) if info.units[i] == unit]
        scale, fine = _FINE.get(unit, (1.0, _group_label(unit)))
        col = [Panel(f"r_p, r_pd ({_group_label(unit)})",
                     [Line(r.y[:, i], legend[i], "-", f"C{j}") for j, i in enumerate(idx)]
                     + [Line(r.yd[:, i], f"{cn[i]} ref (r_pd)", "--", f"C{j}") for j, i in enumerate(idx)],
                     clip=True, note="motion coordinates on the surface"),
               Panel(f"motion error ({fine})", [Line(scale * r.e[:, i], cn[i], "-", f"C{j}")
                                                for j, i in enumerate(idx)], clip=True, note="e_p = r_p - r_pd")]
        if s_p is not None:
            col.append(Panel(f"s_p ({fine}/s)", [Line(scale * s_p[:, i], f"s_p{i + 1}", "-", f"C{j}")
                                                 for j, i in enumerate(idx)],
                             clip=True, note="sliding variable s_p = e_p' + \u039b e_p"))
        columns.append(col)
    if nf == 1:
        col = [Panel("f_n, f_nd (N)", [Line(r.y[:, fr], "f_n (plant)", "-", "C3"),
                                       Line(r.yd[:, fr], "f_nd", "--", "C3")],
                     clip=True, note="normal force on the surface"),
               Panel("force error (N)", [Line(r.e[:, fr], "f_n - f_nd", "-", "C3")], clip=True, note="f_n - f_nd")]
    else:  # one line per constraint's normal force
        fn = [f"f_n{j + 1}" for j in range(nf)]
        col = [Panel("f_n, f_nd (N)", [Line(r.y[:, m + j], f"{fn[j]} (plant)", "-", f"C{3 + j}") for j in range(nf)]
                     + [Line(r.yd[:, m + j], f"{fn[j]}d", "--", f"C{3 + j}") for j in range(nf)],
                     clip=True, note="normal forces on the constraints"),
               Panel("force error (N)", [Line(r.e[:, m + j], f"{fn[j]} - {fn[j]}d", "-", f"C{3 + j}")
                                         for j in range(nf)], clip=True, note="f_n - f_nd")]
    if sf:
        scale, fine = _FINE.get(info.phi_unit, (1.0, _group_label(info.phi_unit)))
        col.append(Panel(f"s_f ({fine}/s)", [Line(scale * s[:, j], "s_f" if nf == 1 else f"s_f{j + 1}", "-",
                                                  f"C{3 + j}") for j in range(nf)], clip=True,
                         note="s_f = K1 \u222b(f_n - f_nd) dt (002 eq. 22)"))
    elif r.state is not None and r.state.ndim == 2 and r.state.shape[1] > nf:
        # 003: the state's last entry, the force error's integral (the K_I term)
        col.append(Panel("force error integral (N s)", [Line(r.state[:, -1], "int", "-", "C3")], clip=True,
                         note="\u222b(f_n - f_nd) dt: the K_I term"))
    columns.append(col)
    rows = []
    if r.state is not None and r.state.ndim == 2 and r.state.shape[1] > nf:  # 003's estimates (002: nf integrals)
        rows.append(_estimate_row(r, info.estimates))
    rows.append(_torque_row(r))
    notes = "; ".join(([f"the surface Phi = {info.phi} = 0"] if info.phi else [])
                      + [f"{n} = {e} ({_group_label(u)})" for n, e, u in zip(cn, info.expressions, info.units)])
    return _render(r.t, columns, rows, title=title or "object on a surface", window=r.window, status=r.status,
                   path=path, notes=notes, dpi=dpi)


#: names of the 10 standard parameters of a body (mac.regressor.link_parameters' order)
PARAMETER_NAMES = ("m", "m cx", "m cy", "m cz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: the link estimates drawn (the largest relative changes)
MOVED_SHOWN = 6


def _estimate_row(r, est: dict | None) -> list[Panel]:
    """003's estimates: the object's mass (kg) and inertia (kg m^2) beside the plant's, and
    the link parameters that moved by more than 1 % as beta / beta(0)."""
    beta = r.state[:, :-1]
    n = beta.shape[1]
    names = list(est["names"]) if est else [f"beta{i}" for i in range(n)]
    true = None if est is None else est.get("true")
    b0 = beta[0]
    panels = []
    links = list(range(n))
    if est is not None and n >= 10:
        links = list(range(n - 10))
        for what, unit, sel in (("mass", "kg", [0]), ("inertia", "kg m^2", [4, 6, 9])):
            cand = [n - 10 + j for j in sel]
            # the parameters that moved or whose plant value differs from the model's
            idx = [i for i in cand if np.ptp(beta[:, i]) > 1e-3 * max(beta[0, i], 1e-12)
                   or (true is not None and abs(true[i] - beta[0, i]) > 1e-9 * max(true[i], 1.0))] or cand[-1:]
            lines = [Line(beta[:, i], f"beta {names[i].split(' ', 1)[-1]}", "-", f"C{j}") for j, i in enumerate(idx)]
            if true is not None:
                lines += [Line(np.full(len(r.t), true[i]), f"plant |{names[i].split(' ', 1)[-1]}|", "--", f"C{j}")
                          for j, i in enumerate(idx)]
            if lines:
                panels.append(Panel(f"object {what} beta ({unit})", lines,
                                    note=f"estimate of the object's |{what}|, and the plant's"))
    on = b0 > 0
    rel = np.full(beta.shape, np.nan)
    rel[:, on] = beta[:, on] / b0[on]
    change = np.array([np.nanmax(np.abs(rel[:, i] - 1)) if on[i] else 0.0 for i in range(n)])
    moved = sorted((i for i in links if change[i] > 0.01), key=lambda i: -change[i])
    shown = moved[:MOVED_SHOWN]
    lines = [Line(rel[:, i], names[i], "-", f"C{j % 10}") for j, i in enumerate(shown)]
    if true is not None and shown:
        ratios = np.unique(np.round(np.asarray(true)[links][on[links]] / b0[links][on[links]], 6))
        for v in ratios[:2]:
            lines.append(Line(np.full(len(r.t), v), f"plant |alpha| / beta(0) = {v:g}", ":", "k"))
    more = f"; {len(moved) - len(shown)} more not drawn" if len(moved) > len(shown) else ""
    panels.append(Panel("link estimates beta / beta(0) (1)", lines, legend="upper left", ncol=2,
                        note=f"{len(moved)} of {len(links)} moved > 1 %{more}"))
    return panels


def panels(fig) -> list:
    """The panels of a figure of this module (its axes without the key of the shaded spans)."""
    return [ax for ax in fig.axes if ax.get_label() != "key"]
