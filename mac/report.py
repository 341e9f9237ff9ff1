"""``mac report``: one self-contained HTML file about a system and its controller.

The report is a stage after the harness: it compiles the system into a temporary folder and
runs, section by section, what ``mac verify``, ``mac simulate`` (and ``--table``), ``mac
bench`` and ``mac compile --target cortex-m4f`` print, plus the robustness campaign of
:mod:`mac.campaign` when asked for, and writes them into one HTML file that opens offline:
inline CSS, no script, every figure a base64 PNG drawn by matplotlib (Agg, no pyplot state),
no external URL.  The file is written to a temporary file beside the destination and renamed
into place, so a failed or interrupted report leaves no half-written file.

Sections (:data:`SECTIONS`, in order; each has an ``<h2 id=KEY>``):

``system``
    The arms with their joints (kind, mass, limits, motors), the object and grasps, the task
    and outputs, the controller settings, the actuation and law module, the relative degrees
    and the measured state.
``verify``
    The model against Pinocchio at random states (:func:`mac.harness.verify_model`, the
    numbers of ``mac verify``'s table, same formatting).
``simulate``
    One closed-loop run (the ``simulate:`` block or ``mac simulate``'s default): the summary
    lines of :func:`mac.harness.simulate.report` and the figure of
    :func:`mac.harness.simulate.plot` (response beside reference, errors, currents /
    spring deflections where the law has them, torques, status events shaded).
``paper``
    Table 1 of paper 001 beside mac's numbers for the paper's PUMA 560
    (:func:`mac.harness.paper.is_paper_system` and a ``simulate.table``), with a figure;
    Table 2 beside mac's relative errors for its two PUMA 560 in leader/follower mode
    (:func:`mac.harness.paper.is_table2_system`); for any other system a line saying that no
    published table applies.
``campaign``
    The robustness campaign (:func:`mac.campaign.run_campaign`, or a result saved with
    ``CampaignResult.to_json``): histograms, the percentile table, the worst cases; without
    one, how to add it.
``bench``
    The tick time and callgrind instruction count (:func:`mac.harness.bench.bench`; the
    Pinocchio reference beside it on request).
``footprint``
    Flash and RAM on the Cortex-M4F (:func:`mac.build.cross_compile`) when
    ``arm-none-eabi-gcc`` is installed; otherwise a line saying it is absent.
"""
from __future__ import annotations

import base64
import dataclasses
import datetime
import html
import io
import json
import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, Sequence

from . import __version__
from .errors import DescribeError
from .files import check_output_file, write_atomic
from .laws import actuation, formulation, law_of

if TYPE_CHECKING:
    from .describe import System

__all__ = ["SECTIONS", "ReportResult", "build_report", "check_output_path", "check_output_file", "write_atomic"]

#: section key -> heading, in the report's order
SECTIONS: dict[str, str] = {
    "system": "System",
    "verify": "Model check against Pinocchio",
    "simulate": "Closed loop",
    "paper": "Paper table",
    "campaign": "Robustness campaign",
    "bench": "Tick time",
    "footprint": "Cortex-M4F footprint",
}

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;margin:0 auto;
max-width:1200px;padding:1em 2em;color:#222;line-height:1.4}
h1{border-bottom:2px solid #446;padding-bottom:.2em}h2{border-bottom:1px solid #99a;margin-top:2em}
h3{margin-bottom:.3em}
table{border-collapse:collapse;margin:.5em 0 1em 0;font-size:90%}
th,td{border:1px solid #ccd;padding:.2em .6em;text-align:right;vertical-align:top}
th{background:#eef} td.l,th.l{text-align:left}
tr.fail td{background:#fdd} .ok{color:#070;font-weight:bold} .bad{color:#b00;font-weight:bold}
pre{background:#f6f6f9;border:1px solid #dde;padding:.6em;overflow-x:auto;font-size:85%}
img{max-width:100%;height:auto;border:1px solid #dde;margin:.5em 0}
nav ol{columns:2} .note{color:#555;font-size:90%} code{background:#f0f0f4;padding:0 .2em}
dl.kv{display:grid;grid-template-columns:max-content auto;gap:.1em 1em} dl.kv dt{font-weight:bold}
dl.kv dd{margin:0}
"""


@dataclass
class ReportResult:
    """What :func:`build_report` wrote.

    Attributes
    ----------
    path : Path
        The HTML file.
    timings : dict of str to float
        Seconds per section, and ``compile`` (the temporary compile, when a section needed it).
    ok : bool
        False when the model check failed or the closed loop left the exact law (the report
        is written either way; ``mac report`` then exits 1).
    verdicts : list of str
        One line per check (model check, closed loop, paper table).
    figures : int
        Embedded images.
    """
    path: Path
    timings: dict[str, float] = field(default_factory=dict)
    ok: bool = True
    verdicts: list[str] = field(default_factory=list)
    figures: int = 0


# ----------------------------------------------------------------------------- input checks

def check_output_path(out: str | os.PathLike, file: str = "<memory>") -> Path:
    """Refuse an output path that cannot be written, before any work (DescribeError at
    ``-o``): it must end in .html (or .htm), lie in an existing writable folder (a probe file
    is written there and removed) and not be a folder, a device or a read-only file."""
    fail = lambda m: DescribeError(file, "-o", m)
    if Path(out).suffix.lower() not in (".html", ".htm"):
        raise fail(f"expected a file name ending in .html; got '{out}'")
    return check_output_file(out, fail)


def _read_campaign_json(path: str | os.PathLike, file: str) -> Any:
    """The campaign file's JSON (DescribeError at ``--campaign-json`` when it is not one)."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise DescribeError(file, "--campaign-json", f"expected a readable file written by "
                            f"CampaignResult.to_json(); {exc.strerror or exc}: '{path}'") from None
    try:
        return json.loads(text)
    except ValueError as exc:
        raise DescribeError(file, "--campaign-json", f"expected JSON (CampaignResult.to_json()); "
                            f"'{path}' is not: {exc}") from None


# ----------------------------------------------------------------------------- HTML helpers

def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _num(x: Any, fmt: str = ".4g") -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return _e(x)
    return format(v, fmt) if math.isfinite(v) else str(v)


def _vec(v: Any, fmt: str = ".4g") -> str:
    import numpy as np  # NumPy: loaded by the sections, not by import mac.report (mac report checks -o first)

    a = np.asarray(v, dtype=float).ravel()
    return "[" + ", ".join(_num(x, fmt) for x in a) + "]"


def _table(header: Sequence[str], rows: Iterable[Sequence[Any]], *, left: int = 1,
           classes: Sequence[str] | None = None) -> str:
    """An HTML table; the first `left` columns left-aligned; cells are escaped strings."""
    out = ["<table><thead><tr>"]
    out += [f"<th class='l'>{_e(h)}</th>" if i < left else f"<th>{_e(h)}</th>" for i, h in enumerate(header)]
    out.append("</tr></thead><tbody>")
    for k, row in enumerate(rows):
        cls = f" class='{classes[k]}'" if classes and classes[k] else ""
        out.append(f"<tr{cls}>" + "".join(
            f"<td class='l'>{_e(c)}</td>" if i < left else f"<td>{_e(c)}</td>"
            for i, c in enumerate(row)) + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def _kv(items: Iterable[tuple[str, Any]]) -> str:
    return "<dl class='kv'>" + "".join(f"<dt>{_e(k)}</dt><dd>{_e(v)}</dd>" for k, v in items) + "</dl>"


def _pre(text: str) -> str:
    return f"<pre>{_e(text)}</pre>"


def _p(text: str, cls: str = "") -> str:
    return f"<p{f' class={chr(39)}{cls}{chr(39)}' if cls else ''}>{_e(text)}</p>"


def _png(fig, alt: str, dpi: int = 90) -> str:
    """A matplotlib figure as an embedded PNG <img>."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    return f"<img alt='{_e(alt)}' src='data:image/png;base64,{data}'>"


def _figure(width: float, height: float):
    # matplotlib (~0.2 s): only when a section draws a figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


# ----------------------------------------------------------------------------- the run

@dataclass
class _Context:
    """What the sections share: the system, its compile (into a temporary folder, on first
    use: a report of the campaign alone compiles nothing here) and the options."""
    system: "System"
    tmp: Path
    log: Callable[[str], None]
    options: dict
    timings: dict = field(default_factory=dict)
    ok: bool = True
    verdicts: list[str] = field(default_factory=list)
    figures: int = 0
    _compiled: Any = None

    @property
    def outdir(self) -> Path:
        """The compiled controller's folder (compiled on first use)."""
        self.compiled  # noqa: B018 (the compile)
        return self.tmp / self.system.name

    @property
    def compiled(self):
        """:func:`mac.compiler.compile_stages`' results for the system."""
        if self._compiled is None:
            # mac.compiler (CasADi, python-control, matplotlib; ~1 s): on the first section that needs it
            from .compiler import compile_stages

            t = time.perf_counter()
            self._compiled = compile_stages(self.system, self.tmp / self.system.name, log=self.log)
            self.timings["compile"] = time.perf_counter() - t
        return self._compiled

    def img(self, fig, alt: str) -> str:
        self.figures += 1
        return _png(fig, alt)


def build_report(system: "System | str | os.PathLike", out: str | os.PathLike, *,
                 sections: Sequence[str] | None = None, states: int = 200, seed: int = 0,
                 duration: float | None = None, bench: bool = True, reference: bool = False,
                 iterations: int = 200000, campaign: int | None = None,
                 campaign_json: str | os.PathLike | None = None, param_error: float | None = None,
                 workers: int | None = None, log: Callable[[str], None] | None = None) -> ReportResult:
    """Write the HTML report of `system` to `out`.

    Parameters
    ----------
    system : System or path
        The system (or its YAML file).
    out : path
        The HTML file (ends in .html, in an existing writable folder); written to a
        temporary file beside it and renamed into place.
    sections : sequence of str or None
        Keys of :data:`SECTIONS` to include (default: all, in their order).
    states, seed : int
        Random states of the model check (``mac verify --states --seed``), and the seed the
        campaign is given.
    duration : float or None
        Simulated time of the closed-loop section's run, s (default: the ``simulate:``
        block's, or ``mac simulate``'s default run).  The paper table always runs the file's
        trajectory.
    bench : bool
        Time the tick and count its instructions (:func:`mac.harness.bench.bench`, a few
        seconds); False writes the section with a note (``--no-bench``).
    reference : bool
        Also run the Pinocchio reference beside the tick (it is built on first use, a few
        minutes once; rigid torque-driven laws only).
    iterations : int
        Ticks per timed batch.
    campaign : int or None
        Samples of a robustness campaign run now (:func:`mac.campaign.run_campaign`, with
        `duration` as its runs' simulated time when given).
    campaign_json : path or None
        A campaign saved with ``CampaignResult.to_json()`` (instead of running one).
    param_error : float or None
        The campaign's largest relative parameter error (:data:`DEFAULT_PARAM_ERROR` when None).
    workers : int or None
        The campaign's processes (None: every core).
    log : callable or None
        Progress lines (default: none).

    Returns
    -------
    ReportResult

    Raises
    ------
    DescribeError
        Bad input (the system file, `out`, an option, the campaign file); nothing is written.
    """
    # mac.describe loads NumPy and SymPy: after the checks of -o and the options
    from .describe import System, load_system

    log = log or (lambda m: None)
    file = str(system.path if isinstance(system, System) and system.path else
               system if not isinstance(system, System) else "<memory>")
    keys = list(SECTIONS) if sections is None else list(sections)
    unknown = [k for k in keys if k not in SECTIONS]
    if unknown:
        raise DescribeError(file, "--sections", f"expected keys among {', '.join(SECTIONS)}; got "
                            f"{', '.join(unknown)}")
    keys = [k for k in SECTIONS if k in keys]  # the report's order
    out = check_output_path(out, file)
    if not 1 <= int(states) <= 100_000:
        raise DescribeError(file, "--states", f"expected a whole number in [1, 100000]; got {states}")
    if duration is not None and not (math.isfinite(duration) and 0 < duration <= 3600):
        raise DescribeError(file, "--duration", f"expected a time in (0, 3600] s; got {duration:g}")
    if campaign is not None and not 1 <= int(campaign) <= 10_000_000:
        raise DescribeError(file, "--campaign", f"expected a number of samples in [1, 10000000]; got {campaign}")
    if campaign is not None and campaign_json is not None:
        raise DescribeError(file, "--campaign-json", "expected either --campaign N or --campaign-json FILE, not both")
    saved = (_check_campaign_data(_read_campaign_json(campaign_json, file), file, f"'{campaign_json}'")
             if campaign_json is not None else None)
    if param_error is not None and not (math.isfinite(param_error) and 0 <= param_error < 1):
        raise DescribeError(file, "--param-error", f"expected a relative error in [0, 1); got {param_error:g}")
    if not isinstance(system, System):
        system = load_system(system)

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mac-report-") as tmp:
        ctx = _Context(system, Path(tmp), log, dict(
            states=int(states), seed=int(seed), duration=duration, bench=bench, reference=reference,
            iterations=int(iterations), campaign=campaign, campaign_json=campaign_json, saved=saved,
            param_error=param_error, workers=workers, file=file))
        body = []
        for k in keys:
            t, before = time.perf_counter(), ctx.timings.get("compile", 0.0)
            log(f"report: {SECTIONS[k].lower()}...")
            body.append(f"<section><h2 id='{k}'>{keys.index(k) + 1}. {_e(SECTIONS[k])}</h2>"
                        + _SECTION_FUNCS[k](ctx) + "</section>")
            # a section's time without the compile it triggered (reported as its own entry)
            timings[k] = time.perf_counter() - t - (ctx.timings.get("compile", 0.0) - before)
        if "compile" in ctx.timings:
            timings = {"compile": ctx.timings["compile"], **timings}
    total = time.perf_counter() - t0
    page = _page(system, keys, body, ctx, timings, total)
    write_atomic(out, page)
    return ReportResult(out, timings, ctx.ok, ctx.verdicts, ctx.figures)


def _page(system, keys, body, ctx: _Context, timings, total) -> str:
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    toc = "".join(f"<li><a href='#{k}'>{_e(SECTIONS[k])}</a></li>" for k in keys)
    verdicts = "".join(f"<li>{_e(v)}</li>" for v in ctx.verdicts)
    times = ", ".join(f"{k} {v:.1f} s" for k, v in timings.items())
    src = system.path or "<memory>"
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>mac report: {_e(system.name)}</title><style>{_CSS}</style></head><body>"
            f"<h1>mac report: {_e(system.name)}</h1>"
            f"<p class='note'>{_e(src)} (digest {_e(system.digest[:12])}); mac {_e(__version__)}; "
            f"written {_e(now)} in {total:.1f} s ({_e(times)})</p>"
            f"<p><b>Verdicts</b></p><ul>{verdicts}</ul>"
            f"<nav><b>Contents</b><ol>{toc}</ol></nav>" + "".join(body)
            + "<hr><p class='note'>Generated by <code>mac report</code>; self-contained (inline CSS, "
              "embedded PNG figures, no script, no external resource).</p></body></html>\n")


# ----------------------------------------------------------------------------- 1. system

def _system_section(ctx: _Context) -> str:
    # NumPy and the harness (CasADi, Pinocchio): loaded by the sections, not by import mac.report
    import numpy as np
    from .harness.simulate import output_names

    s = ctx.system
    c = s.controller
    act = actuation(s)
    form = formulation(s)
    meta = json.loads((ctx.outdir / "controller.json").read_text())
    parts = []
    parts.append(_kv([
        ("name", s.name), ("file", s.path or "<memory>"), ("gravity", f"{_vec(s.gravity)} m/s^2"),
        ("arms", len(s.arms)), ("joints nq", s.nq), ("outputs ny", meta["ny"]),
        ("states nx", meta["nx"]), ("inputs nu", meta["nu"]), ("real type", s.codegen.real)]))
    for a in s.arms:
        parts.append(f"<h3>arm {_e(a.name)}</h3>")
        items = [("source", a.source)]
        if a.file is not None:
            what = a.file_format.upper()
            items += [(what, a.file), ("tip", a.urdf_tip), ("root", a.urdf_root or f"(the {what}'s root)")]
        items += [("base", _pose(a.base)), ("tool", _pose(a.tool))]
        if a.motors is not None:
            items.append(("motors", a.motors.source))
        if a.joint_stiffness is not None:
            items.append(("joint stiffness", f"{_vec(a.joint_stiffness)} N m/rad"))
        parts.append(_kv(items))
        m = a.motors
        head = ["#", "joint", "kind", "mass (kg)", "com (m)", "inertia diag (kg m^2)", "armature", "limits"]
        mcols = []
        if m is not None:
            for key, lab in (("gear", "gear"), ("rotor_inertia", "Jm (kg m^2)"), ("viscous", "B"),
                             ("torque_constant", "kt (N m/A)"), ("back_emf", "ke (V s/rad)"),
                             ("resistance", "R (ohm)"), ("inductance", "L (H)")):
                v = getattr(m, key)
                if v is not None:
                    mcols.append((lab, np.asarray(v, dtype=float)))
        rows = []
        for i, j in enumerate(a.joints):
            lim = "-" if j.qlim is None else f"[{_num(j.qlim[0])}, {_num(j.qlim[1])}]"
            rows.append([i + 1, j.name, j.kind, _num(j.mass), _vec(j.com), _vec(np.diag(j.inertia)),
                         _num(j.armature), lim] + [_num(v[i]) for _, v in mcols])
        parts.append(_table(head + [lab for lab, _ in mcols], rows, left=3))
    if s.object is not None:
        o = s.object
        parts.append("<h3>object</h3>")
        parts.append(_kv([("mass", f"{_num(o.mass)} kg"), ("com", f"{_vec(o.com)} m"),
                          ("inertia diag", f"{_vec(np.diag(o.inertia))} kg m^2")]
                         + [(f"grasp {k}", _pose(v)) for k, v in o.grasps.items()]))
    parts.append("<h3>task and controller</h3>")
    names = output_names(s)
    items = [("formulation", c.formulation), ("actuation", f"{act} (controller.input {c.input})"),
             ("law module", f"mac.laws.{form.name}"),
             ("task.orientation", s.task.orientation), ("outputs y", ", ".join(names))]
    if c.poles is not None:
        items.append(("poles", ", ".join(_pole(p) for p in c.poles) + " rad/s"))
    else:
        items.append(("poles", f"zeta {_num(c.zeta)}, omega_n {_num(c.omega_n)} rad/s"))
    items.append(("LQ corrector", "off" if c.lq is None else
                  ", ".join(f"{k} {v}" for k, v in dict(c.lq).items())))
    for f in dataclasses.fields(c.options):
        v = getattr(c.options, f.name)
        items.append((f"options.{f.name}", v if not isinstance(v, np.ndarray) else _vec(v)))
    items.append(("hold compensation", meta.get("hold_compensation", False)))
    parts.append(_kv(items))
    r = list(meta["relative_degree"])
    parts.append("<h3>relative degrees and channel designs</h3>")
    parts.append(_table(["output", "relative degree r"], [[n, k] for n, k in zip(names, r)]))
    rows = []
    for deg, ch in sorted(ctx.compiled.channels.items()):
        poles = "-" if ch.poles is None else ", ".join(_pole(p) for p in ch.poles)
        lq = "off" if not np.any(ch.lq_gain) else (
            f"{_vec(ch.lq_gain[0])} (steady)" if len(ch.lq_times) == 1 else
            f"table of {len(ch.lq_times)} rows to {_num(ch.lq_times[-1])} s")
        rows.append([deg, _vec(ch.k), poles, lq])
    parts.append(_table(["r", "pole-placement gains k", "poles (rad/s)", "LQ gain on [e, e', ...]"], rows, left=0))
    parts.append(_p("measured state x: " + ", ".join(meta["state_names"]), "note"))
    counts = ctx.compiled.model.instruction_counts()
    parts.append(_p("SX instructions: " + ", ".join(f"{k} {v}" for k, v in counts.items())
                    + "; controller " + ", ".join(f"{k} {meta['instructions'][k]}" for k in ("lin", "u")
                                                  if k in meta["instructions"]), "note"))
    return "".join(parts)


def _pose(T) -> str:
    # NumPy and mac.model (CasADi): loaded by the sections, not by import mac.report
    import numpy as np
    from .model import euler_zyx

    T = np.asarray(T, dtype=float)
    if np.allclose(T, np.eye(4)):
        return "identity"
    return f"xyz {_vec(T[:3, 3])} m, ZYX {_vec(euler_zyx(T[:3, :3]))} rad"


def _pole(p) -> str:
    if isinstance(p, (tuple, list)):
        p = complex(p[0], p[1])
    p = complex(p)
    return _num(p.real) if abs(p.imag) < 1e-12 else f"{_num(p.real)}{'+' if p.imag >= 0 else '-'}{_num(abs(p.imag))}j"


# ----------------------------------------------------------------------------- 2. verify

def _verify_section(ctx: _Context) -> str:
    from .harness import verify_model  # mac.harness (CasADi, Pinocchio): loaded by the sections

    o = ctx.options
    rep = verify_model(ctx.compiled.model, n=o["states"], seed=o["seed"])
    rows, classes = [], []
    for k in rep.abs_err:
        bad = rep.rel_err[k] > rep.tolerance
        rows.append([k, f"{rep.abs_err[k]:.3e}", f"{rep.rel_err[k]:.3e}", "FAIL" if bad else "ok"])
        classes.append("fail" if bad else "")
    verdict = (f"model check: {rep.states} random states (seed {o['seed']}), tolerance "
               f"{rep.tolerance:g} relative: " + ("ok" if rep.ok else "FAILED"))
    ctx.verdicts.append(verdict)
    ctx.ok &= rep.ok
    return (_p("The symbolic model (the expressions the controller is generated from) against "
               "Pinocchio at random joint states and rates: mass matrix, bias, gravity, tip poses, "
               "outputs, output Jacobian and drift, geometric Jacobians and drifts; the numbers "
               f"of mac verify {Path(str(ctx.system.path or 'SYSTEM')).name} --states {o['states']} "
               f"--seed {o['seed']}.")
            + _table(["quantity", "max abs error", "max rel error", "check"], rows, classes=classes)
            + f"<p class='{'ok' if rep.ok else 'bad'}'>{_e(verdict)}</p>")


# ----------------------------------------------------------------------------- 3. simulate

def _sim_system(ctx: _Context):
    """The system with the run of ``mac simulate``: its simulate: block, or the default choice
    (with its description); a DescribeError where mac simulate gives one."""
    # the harness's simulate (CasADi, Pinocchio): loaded by the sections, not by import mac.report
    from .harness.simulate import NoDefaultError, check_contact_stiffness, choose_default

    s = ctx.system
    file = ctx.options["file"]
    note = ""
    if s.simulation is None:
        try:
            choice = choose_default(s, ctx.compiled.model)
        except NoDefaultError as exc:
            raise DescribeError(file, "simulate", str(exc)) from None
        s = dataclasses.replace(s, simulation=choice.simulation)
        note = choice.describe(s)
    sim = s.simulation
    law_of(s).check_simulation(s, sim, lambda key, why: DescribeError(file, key, why))
    check_contact_stiffness(s, sim, lambda key, why: DescribeError(file, key, why))  # as mac simulate refuses
    return s, note


def _scenario(ctx: _Context, ctrl, system, perturbation: float, *, fast: bool = False):
    """:func:`mac.harness.simulate.run_scenario` of `system`'s simulate: block; `fast` runs the
    same loop compiled (:func:`mac.harness.fastsim.simulate_fast`, one call per run, equal to
    the Python loop to round-off) where it is importable and covers the system (free arms)."""
    # the harness's simulate (CasADi, Pinocchio): loaded by the sections, not by import mac.report
    from .harness.simulate import PlannedEndError, check_planned_end, run_scenario, scenario_reference

    try:
        law = law_of(system)
        if fast and not (law.holds_object and not law.on_surface):  # (the chains: the Python loop)
            try:  # the compiled loop's module loads mac.emit, python-control and matplotlib (~0.6 s)
                from .harness.fastsim import simulate_fast  # only for a fast run
            except ImportError:
                simulate_fast = None
            if simulate_fast is not None:
                sim = system.simulation
                order = max(getattr(ctrl, "relative_degree", None) or (2,))
                extra = {} if sim.torque_scale == 1.0 else {"torque_scale": sim.torque_scale}
                ref = scenario_reference(system, sim.q0, order)
                check_planned_end(system, ref)  # (as run_scenario refuses)
                r = simulate_fast(ctrl, system, ref, sim.q0,
                                  sim.qd0, duration=sim.duration, dt=sim.dt, rate=sim.rate,
                                  perturbation=perturbation, **extra)
                r.window = sim.window  # the interval of the max errors, as run_scenario's
                return r
        return run_scenario(ctrl, system, perturbation=perturbation)
    except PlannedEndError as exc:  # (at --duration when that replaced the file's)
        key = exc.key if ctx.options.get("duration") is None else "--duration"
        raise DescribeError(ctx.options["file"], key, exc.why) from None
    except ValueError as exc:
        if str(exc).startswith("closure:"):
            raise DescribeError(ctx.options["file"], "simulate.object_pose",
                                f"expected a pose every arm can reach; {exc}") from None
        raise


def _simulate_section(ctx: _Context) -> str:
    # mac.build (NumPy) and the harness (CasADi, Pinocchio): loaded by the sections, not by import mac.report
    from .build import Controller
    from .harness.lawharness import harness_of
    from .harness.plots import CLIP_NOTE, panels as axes
    from .harness.simulate import reference_summary, report, status_summary

    s, note = _sim_system(ctx)
    sim = s.simulation
    if ctx.options["duration"] is not None:
        sim = dataclasses.replace(sim, duration=float(ctx.options["duration"]))
        s = dataclasses.replace(s, simulation=sim)
    ctrl = Controller(ctx.outdir)
    p = sim.perturbation
    t = time.perf_counter()
    r = _scenario(ctx, ctrl, s, p)
    wall = time.perf_counter() - t
    mode = "continuous control" if sim.rate is None else f"{sim.rate:g} Hz"
    motors = {"voltage": ", DC motors (voltage input; motor constants exact)",
              "flexible": ", flexible joints (springs and rotors exact)"}.get(r.actuation, "")
    lh = harness_of(s)
    motors += lh.plant_note(s)
    head = (f"simulated {r.t[-1]:g} s ({mode}, RK4 dt {1e3 * sim.dt:g} ms, plant masses and inertias "
            f"x {1 + p:g}{motors}) in {wall:.1f} s of wall time:")
    line = reference_summary(s, r.q[0], max(getattr(ctrl, "relative_degree", None) or (2,)))
    if line is not None:  # a planned move or a reference file, named as mac simulate names it
        head += "\n" + line
    text, degraded = status_summary(r.status, lh.law.status_words)
    ctx.verdicts.append("closed loop: " + ("left the exact law on some ticks: " if degraded else "") + text)
    ctx.ok &= not degraded
    # the figures of mac simulate --plot (mac.harness.plots: one layout per law family)
    src = f" ({lh.figure_source})" if lh.figure_source else ""
    fig = lh.figure(s, r, None, perturbation=p, title=f"{s.name}: {r.t[-1]:g} s at {mode}, plant x {1 + p:g}"
                                                      f"{lh.plant_note(s)}{src}")
    panels = ", ".join(a.get_ylabel() for a in axes(fig))
    parts = []
    if note:
        parts.append(_p(note, "note"))
    parts.append(_p("The compiled C controller on Pinocchio's plant (the run of mac simulate "
                    f"{Path(str(s.path or 'SYSTEM')).name}"
                    + (f", shortened to {sim.duration:g} s" if ctx.options['duration'] is not None else "")
                    + "). Errors are measured with Pinocchio's kinematics, independently of the controller."))
    parts.append(_pre(head + "\n" + "\n".join(report(r, s))))
    parts.append(ctx.img(fig, f"closed-loop response of {s.name}"))
    parts.append(_p(f"Panels: {panels}. Dashed lines are the references; "
                    + (f"the grey span is simulate.window ({r.window[0]:g}-{r.window[1]:g} s, where the max errors "
                       "are taken); " if r.window is not None else "")
                    + "coloured spans are ticks with a status bit set (orange SINGULAR, red HELD / NONFINITE, purple "
                    "SATURATED); a panel whose start transient would squash the rest is clipped and says so ('"
                    + CLIP_NOTE.replace("{:g}", "t0") + "').", "note"))
    return "".join(parts)


# ----------------------------------------------------------------------------- 4. paper

def _paper_section(ctx: _Context) -> str:
    # NumPy, mac.compiler (python-control, matplotlib) and the harness: not loaded by import mac.report
    import numpy as np
    from .build import Controller
    from .compiler import compile_stages
    from .harness.fastsim import choose_loop
    from .harness.paper import CELLS, PLUS_P, TABLE1, band, cells, is_paper_system, table1_row
    from .harness.simulate import status_summary

    s = ctx.system
    from .harness.paper import is_table2_system
    if is_table2_system(s):  # two PUMA 560 in leader/follower mode: Table 2 (its own section)
        return _paper2_section(ctx)
    if not is_paper_system(s):
        return _p("No published table applies to this system: Table 1 of paper 001 (Bejczy & Tarn) "
                  "is one PUMA 560 (the built-in puma560 DH table, task_space, orientation zyx), "
                  "e.g. examples/puma560_table1.yaml. mac simulate --table SYSTEM prints mac's own "
                  "parameter-error table for any system; the robustness campaign below generalizes it.")
    s, _ = _sim_system(ctx)
    sim = s.simulation
    errors = tuple(sim.table)
    runs: dict[bool, dict[float, Any]] = {True: {}, False: {}}
    fast, not_fast = choose_loop()
    t = time.perf_counter()
    for lq_on in (True, False):
        if lq_on:
            ctrl = Controller(ctx.outdir)
            sys_i = s
        else:
            sys_i = dataclasses.replace(s, controller=dataclasses.replace(s.controller, lq=None))
            compile_stages(sys_i, ctx.outdir.with_name(ctx.outdir.name + "_nolq"), log=lambda m: None)
            ctrl = Controller(ctx.outdir.with_name(ctx.outdir.name + "_nolq"))
        for p in errors:
            runs[lq_on][p] = _scenario(ctx, ctrl, sys_i, p, fast=fast)
    wall = time.perf_counter() - t
    loop = ("the compiled loop of mac.harness.fastsim" if fast
            else f"the Python loop of mac.harness.simulate ({not_fast})")
    rows = []
    f = lambda x: f"{x:.3g}"
    for p in errors:
        mine = cells(runs[True][p], runs[False][p])
        pr = table1_row(p)
        row = [f"{p:+.0%}" + (f" ({PLUS_P * p + 0.0:+.0%})" if pr else "")]
        for (k, _, _), m in zip(CELLS, mine):
            row += [f(m), f(pr[k]), f"{m / pr[k]:.2f}"] if pr else [f(m), "-", "-"]
        rows.append(row)
    status = np.concatenate([r.status for d in runs.values() for r in d.values()])
    text, degraded = status_summary(status)
    ctx.verdicts.append(f"paper table: {2 * len(errors)} runs of {sim.duration:g} s; status {text}")
    ctx.ok &= not degraded
    # figure: max position / velocity error against the parameter error, mac and the paper
    fig = _figure(11, 3.6)
    order = np.argsort(errors)
    es = np.array(errors)[order] * 100
    paper_e = np.array(TABLE1["errors"]) * 100 * PLUS_P  # the paper's column p is the plant's PLUS_P p
    po = np.argsort(paper_e)
    for ax, (kind, unit, key_lq, key_no) in zip(
            fig.subplots(1, 2), (("position", "mm", "position_with_lq_mm", "position_without_lq_mm"),
                                  ("velocity", "mm/s", "velocity_with_lq_mm_s", "velocity_without_lq_mm_s"))):
        get = (lambda r: 1e3 * r.max_position_error()) if kind == "position" else (lambda r: 1e3 * r.max_velocity_error())
        ax.plot(es, [get(runs[True][errors[i]]) for i in order], "o-", color="C0", label="mac, LQ")
        ax.plot(es, [get(runs[False][errors[i]]) for i in order], "s-", color="C1", label="mac, no LQ")
        ax.plot(paper_e[po], np.array(TABLE1[key_lq])[po], "o--", color="C0", mfc="none", label="paper, LQ")
        ax.plot(paper_e[po], np.array(TABLE1[key_no])[po], "s--", color="C1", mfc="none", label="paper, no LQ")
        ax.set_xlabel("plant parameter error (%)")
        ax.set_ylabel(f"max {kind} error ({unit})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Table 1 of paper 001 beside mac")
    predicted = any(table1_row(p) is not None and p != 0 for p in errors)
    note = (f"ratio = mac / paper. The file's unknowns were fitted (benchmarks/paper_tables.py) on the 0 % "
            f"column (control rate, LQ weights) and on two relations the paper prints (the trajectory time "
            f"on its velocity / position ratio, omega_n on its position error per parameter error at "
            f"+-30 %, docs/verification.md); the cells are not fitted one by one, each of the nonzero "
            f"columns within a factor {band(runs[True], runs[False]):.3g} of the paper's."
            if predicted else "ratio = mac / paper.")
    return (_p("Table 1 of paper 001 (Bejczy & Tarn, Robot control as a system control problem): one "
               "PUMA 560 along a planned trajectory, plant masses and inertias x (1 + error) (in brackets the "
               f"paper's column beside it, {PLUS_P:+.0f} x error: the sign reading of docs/verification.md), max errors "
               "along the trajectory with and without the optimal error-correcting (LQ) loop; mac's "
               f"columns are {2 * len(errors)} closed-loop runs of this file's simulate: block "
               f"({sim.duration:g} s at {sim.rate:.4g} Hz"
               + (f", errors over {sim.window[0]:g}-{sim.window[1]:g} s" if sim.window else "")
               + f", {loop}, {wall:.1f} s of wall time).")
            + _table(["error"] + [h for _, lab, unit in CELLS for h in (f"{lab} ({unit})", "paper", "ratio")],
                     rows)
            + (_p(note, "note") if note else "")
            + ctx.img(fig, "max errors against the parameter error, mac and paper 001"))


def _paper2_section(ctx: _Context) -> str:
    """Table 2 of 001 (two PUMA 560, leader/follower) beside mac's relative errors, with and
    without the optimal coordinator, per [leader, follower] column of ``simulate.table``."""
    # NumPy and the harness: not loaded by import mac.report
    import numpy as np
    from .harness.paper import CELLS2, PLUS_P, band2, cells2, run_table2, table2_column
    from .harness.simulate import status_summary

    s, _ = _sim_system(ctx)
    sim, o = s.simulation, s.controller.options
    t = time.perf_counter()
    with_co, without = run_table2(s, ctx.outdir.with_name(ctx.outdir.name + "_table2"))
    wall = time.perf_counter() - t
    f = lambda x: f"{x:.3g}"
    rows = []
    pct = lambda a, b: f"{a + 0.0:+.0%} / {b + 0.0:+.0%}"
    for pair, r in with_co.items():
        mine, col = cells2(r, without[pair]), table2_column(pair)
        # the plant's errors, and the paper's column they are set beside (PLUS_P x them)
        row = [pct(*pair), pct(PLUS_P * pair[0], PLUS_P * pair[1]) if col else "-"]
        for (k, _, _), m in zip(CELLS2, mine):
            row += [f(m), f(col[k]), f"{m / col[k]:.2f}"] if col else [f(m), "-", "-"]
        rows.append(row)
    status = np.concatenate([x.status for d in (with_co, without) for x in d.values()])
    text, degraded = status_summary(status)
    ctx.verdicts.append(f"paper table 2: {2 * len(with_co)} runs of {sim.duration:g} s; status {text}")
    ctx.ok &= not degraded
    # figure: max relative position / velocity error per column, mac and the paper
    fig = _figure(11, 3.6)
    labels = [f"{a:+.0%}/{b:+.0%}" for a, b in with_co]  # the plant's
    x = np.arange(len(labels))
    for ax, (kind, unit, i) in zip(fig.subplots(1, 2), (("position", "mm", 0), ("velocity", "mm/s", 2))):
        mine = np.array([cells2(with_co[p], without[p]) for p in with_co])
        paper = np.array([[np.nan] * 4 if table2_column(p) is None else
                          [table2_column(p)[k] for k, _, _ in CELLS2] for p in with_co])
        ax.semilogy(x, mine[:, i], "o-", color="C0", label="mac, coordinator")
        ax.semilogy(x, mine[:, i + 1], "s-", color="C1", label="mac, none")
        ax.semilogy(x, paper[:, i], "o--", color="C0", mfc="none", label="paper, coordinator")
        ax.semilogy(x, paper[:, i + 1], "s--", color="C1", mfc="none", label="paper, none")
        ax.set_xticks(x, labels)
        ax.set_xlabel("plant parameter error, leader / follower")
        ax.set_ylabel(f"max relative {kind} error ({unit})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Table 2 of paper 001 beside mac")
    predicted = any(table2_column(p) is not None and any(p) for p in with_co)
    note = (f"ratio = mac / paper; every column but 0/0 is a prediction, each cell within a factor "
            f"{band2(with_co, without):.3g} of the paper's (the file's header lists its assumptions)."
            if predicted else "ratio = mac / paper.")
    reading = ("the leader's desired output plus the offset (follower: plan, 001 Fig. 3)" if o.follower == "plan"
               else "the leader's measured output plus the offset (follower: measured)")
    return (_p("Table 2 of paper 001 (Bejczy & Tarn): two PUMA 560 in leader/follower mode, plant masses "
               "and inertias of the leader / follower x (1 + error), beside the paper's column "
               f"{PLUS_P:+.0f} x error (Table 1's sign, mac.harness.paper.PLUS_P), max relative errors y_b - y_a - d "
               "along the trajectory with and without the optimal coordinator; the follower tracks "
               f"{reading}. mac's columns are {2 * len(with_co)} closed-loop runs of this file's simulate: "
               f"block ({sim.duration:g} s at {sim.rate:.4g} Hz"
               + (f", errors over {sim.window[0]:g}-{sim.window[1]:g} s" if sim.window else "")
               + f", {wall:.1f} s of wall time).")
            + _table(["leader / follower", "paper's column"] + [h for _, lab, unit in CELLS2
                                              for h in (f"{lab} ({unit})", "paper", "ratio")], rows)
            + _p(note, "note")
            + ctx.img(fig, "max relative errors per column, mac and paper 001"))


# ----------------------------------------------------------------------------- 5. campaign

_HOWTO = ("Add it with mac report SYSTEM --campaign N (N samples run now by mac.campaign.run_campaign, "
          "with --param-error E, default 0.3, and --seed S) or --campaign-json FILE (a result saved "
          "by mac campaign SYSTEM --samples N --param-error E --out FILE, or CampaignResult.to_json()).")

#: a saved campaign's metrics where its file does not list them (written before campaigns kept
#: ``metrics``): every law's and leader/follower's relative error; key, label, unit, scale from SI
_METRICS = (("position", "max position error", "mm", 1e3),
            ("orientation", "max orientation error", "mrad", 1e3),
            ("velocity", "max velocity error", "mm/s", 1e3),
            ("torque", "peak |torque|", "N m", 1.0),
            ("relative", "max relative error", "mm", 1e3))


def _campaign_metrics(data: dict) -> list[tuple[str, str, str, float]]:
    """(key, label, unit, scale) of each metric of a campaign's JSON: its own ``metrics``
    (the law's, :meth:`mac.harness.lawharness.LawHarness.metrics`), else :data:`_METRICS`."""
    out = []
    for m in data.get("metrics") or ():
        try:
            out.append((str(m["key"]), str(m["label"]), str(m["unit"]), float(m["scale"])))
        except (TypeError, KeyError, ValueError):
            continue  # a hand-edited entry: left out of the tables, not a crash
    return out or list(_METRICS)
_CONTROLLERS = {"lq": "with LQ", "nolq": "without LQ"}
#: the default parameter error of a campaign the report runs (issue 12's example)
DEFAULT_PARAM_ERROR = 0.3


def _check_campaign_data(data: Any, file: str, where: str) -> dict:
    """The JSON of ``CampaignResult.to_json()``: a mapping with percentiles and runs."""
    if not isinstance(data, dict) or not isinstance(data.get("percentiles"), dict) \
            or not isinstance(data.get("runs"), list):
        raise DescribeError(file, "--campaign-json", f"expected the JSON of CampaignResult.to_json() "
                            f"(a mapping with 'percentiles' and 'runs'); {where} is not")
    return data


def _campaign_section(ctx: _Context) -> str:
    o = ctx.options
    if o["campaign"] is None and o["saved"] is None:
        return _p("No campaign in this report. " + _HOWTO)
    if o["saved"] is not None:
        return _render_campaign(ctx, o["saved"], f"read from {o['campaign_json']}")
    try:
        import mac.campaign as camp  # the harness (CasADi, Pinocchio): only when a campaign runs here
    except ImportError as exc:
        return _p(f"--campaign {o['campaign']} was asked for, but mac.campaign is not importable here "
                  f"({type(exc).__name__}: {exc}). " + _HOWTO)
    e = DEFAULT_PARAM_ERROR if o["param_error"] is None else float(o["param_error"])
    t = time.perf_counter()
    try:
        res = camp.run_campaign(ctx.system, int(o["campaign"]), e, o["seed"], duration=o["duration"],
                                workers=o["workers"])
    except camp.CampaignError as exc:
        opt = {"--samples": "--campaign", "--duration": "--duration"}.get(exc.option, exc.option)
        raise DescribeError(o["file"], opt, exc.message) from None
    wall = time.perf_counter() - t
    data = json.loads(res.to_json())
    return _render_campaign(ctx, data, f"{o['campaign']} samples run now ({wall:.1f} s with the two "
                                       f"compiles)", res.table())


def _render_campaign(ctx: _Context, data: dict, origin: str, text: str | None = None) -> str:
    import numpy as np  # NumPy: loaded by the sections, not by import mac.report (mac report checks -o first)

    METRICS = _campaign_metrics(data)
    runs = data.get("runs", [])
    rate = data.get("rate")
    parts = [_p(f"{data.get('system', ctx.system.name)}: {data.get('samples', len(runs))} plant parameter "
                f"sets, relative errors within +-{data.get('param_error', '?')} "
                f"({data.get('distribution_note', data.get('distribution', ''))}; seed {data.get('seed', '?')}); "
                f"drawn: {data.get('drawn', '?')}; each run {_num(data.get('duration'))} s at "
                + ("continuous control" if rate is None else f"{_num(rate)} Hz")
                + f", with and without the LQ corrector; {origin}.")]
    if data.get("system") not in (None, ctx.system.name):
        parts.append(_p(f"Note: the campaign is of system {data['system']}, not {ctx.system.name}.", "bad"))
    # histograms: one panel per metric, both controllers
    panels = []
    for m, label, unit, scale in METRICS:
        vals = {}
        for c in _CONTROLLERS:
            v = [r.get("metrics", {}).get(c, {}).get(m) for r in runs]
            v = np.array([x for x in v if isinstance(x, (int, float))], dtype=float) * scale
            if v.size:
                vals[c] = v[np.isfinite(v)]
        if vals:
            panels.append((label, unit, vals))
    if panels:
        fig = _figure(4.3 * len(panels), 3.2)
        axes = np.atleast_1d(fig.subplots(1, len(panels)))
        for ax, (label, unit, vals) in zip(axes, panels):
            hi = max((float(v.max()) for v in vals.values() if v.size), default=1.0)
            lo = min((float(v.min()) for v in vals.values() if v.size), default=0.0)
            if hi - lo <= 1e-6 * max(abs(hi), abs(lo), 1e-300):  # every sample the same value
                lo, hi = (lo - 0.01 * abs(lo), hi + 0.01 * abs(hi)) if lo else (-1.0, 1.0)
            n = max(len(v) for v in vals.values())
            bins = np.linspace(lo, hi, min(40, max(6, int(np.sqrt(n)) + 1)))
            ax.ticklabel_format(axis="x", useOffset=False)
            for k, (c, v) in enumerate(vals.items()):
                ax.hist(v, bins=bins, alpha=0.55, color=f"C{k}", label=_CONTROLLERS[c])
                if v.size:
                    ax.axvline(np.percentile(v, 90), color=f"C{k}", ls="--", lw=1)
            ax.set_xlabel(f"{label} ({unit})")
            ax.set_ylabel("samples")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7, title="dashed: p90", title_fontsize=7)
        fig.suptitle(f"campaign: {len(runs)} samples")
        parts.append(ctx.img(fig, "campaign histograms"))
    else:
        parts.append(_p("The campaign data holds no per-sample metrics (no histograms).", "note"))
    # percentile table
    pct = data["percentiles"]
    qs = ("50", "90", "99", "100")
    head = ["quantity"] + [f"{w} {'max' if q == '100' else 'p' + q}" for w in _CONTROLLERS.values() for q in qs]
    rows = []
    for m, label, unit, scale in METRICS:
        cells = []
        for c in _CONTROLLERS:
            p = (pct.get(c) or {}).get(m)
            cells += ["-" if not p or p.get(q) is None else f"{scale * float(p[q]):.3g}" for q in qs]
        if any(x != "-" for x in cells):
            rows.append([f"{label} ({unit})", *cells])
    parts.append("<h3>percentiles</h3>" + _table(head, rows))
    worst = data.get("worst") or []
    if worst:
        units = {m: (u, sc) for m, _, u, sc in METRICS}
        file = Path(str(ctx.system.path or "SYSTEM")).name
        wrows = []
        for w in worst:
            u, sc = units.get(w.get("metric"), ("", 1.0))
            v = w.get("value")
            wrows.append([w.get("metric"), _CONTROLLERS.get(w.get("controller"), w.get("controller")),
                          w.get("index"), "-" if v is None else f"{sc * float(v):.3g} {u}"])
        parts.append("<h3>worst samples</h3>" + _table(["metric", "controller", "sample", "value"], wrows, left=2))
        parts.append(_p(f"Rerun one: mac campaign {file} --rerun INDEX --param-error "
                        f"{data.get('param_error', 'E')} --seed {data.get('seed', 0)} --distribution "
                        f"{data.get('distribution', 'uniform')}"
                        + (f" --duration {_num(data['duration'])}" if data.get("duration") else ""), "note"))
    failed = [r.get("index") for r in runs if any(
        (r.get("metrics", {}).get(c) or {}).get("error") or (r.get("metrics", {}).get(c) or {}).get("diverged")
        or int((r.get("metrics", {}).get(c) or {}).get("status") or 0) & ~4 for c in _CONTROLLERS)]
    for c, lost in (data.get("lost") or {}).items():
        if lost:
            parts.append(_p(f"{len(lost)} of {len(runs)} samples {_CONTROLLERS.get(c, c)} diverged or failed and "
                            f"are left out of the percentiles (first: sample {lost[0].get('index')}, "
                            f"{lost[0].get('why')}).", "note"))
    parts.append(_p(f"{len(failed)} of {len(runs)} samples left the exact law, diverged or failed"
                    + (f" (first: {', '.join(map(str, failed[:10]))})" if failed else "") + ".", "note"))
    if text:
        parts.append("<h3>as mac campaign prints it</h3>" + _pre(text))
    return "".join(parts)


# ----------------------------------------------------------------------------- 6. bench

def _bench_section(ctx: _Context) -> str:
    o = ctx.options
    if not o["bench"]:
        return _p("Skipped (--no-bench). mac bench SYSTEM times the tick (median of batches, "
                  "-O3 -march=native) and counts its instructions with callgrind.")
    from .harness.bench import bench  # the compiler and the harness (~1 s): only when the tick is timed

    notes: list[str] = []
    r = bench(ctx.system, iterations=o["iterations"], anchor=o["reference"], log=notes.append)
    rows = [["timed function", f"{ctx.system.name}_{r.entry} ({r.real})"],
            ["tick time", f"{r.step_us:.3f} us (median of batches of {o['iterations']} ticks, -O3 -march=native)"],
            ["instructions per tick", f"{r.instructions:,.0f} (callgrind, without -march=native)"
             if r.instructions is not None else "valgrind not installed"]]
    if r.anchor_us is not None:
        rows += [["Pinocchio reference", f"{r.anchor_us:.3f} us per tick (csrc/reference, same flags)"],
                 ["ratio Pinocchio / mac", f"{r.ratio:.2f}x"]]
    elif r.no_reference:
        rows.append(["Pinocchio reference", f"none: {r.no_reference}"])
    else:
        rows.append(["Pinocchio reference", "not run (--bench-reference runs it; built on first use, "
                                            "a few minutes once)"])
    rows.append(["compile stages", ", ".join(f"{k} {v:.2f} s" for k, v in r.stages.items())])
    return (_table(["", ""], rows) + "".join(_p(n, "note") for n in notes if n)
            + _p(r.summary(), "note"))


# ----------------------------------------------------------------------------- 7. footprint

def _footprint_section(ctx: _Context) -> str:
    from .build import MissingTool, check_cross_toolchain, cross_compile  # mac.build loads NumPy

    try:
        check_cross_toolchain("cortex-m4f")
    except MissingTool as exc:
        return _p(f"The cross compiler is absent ({exc.file}: {exc.expected}); mac compile SYSTEM "
                  "--target cortex-m4f reports flash and RAM where it is installed.")
    r = cross_compile(ctx.outdir, "cortex-m4f")
    name = ctx.system.name
    rows = [[obj, s["text"], s["rodata"], s["data"], s["bss"]] for obj, s in r["objects"].items()]
    return (_p(f"arm-none-eabi-gcc {' '.join(r['flags'])}: the controller ({name}_control.o and "
               f"{name}_runtime.o) takes {r['flash']} B of flash (.text + .rodata) and {r['ram']} B of "
               f"RAM (.data + .bss + the {r['work']} B work struct); {name}_model.o (model functions "
               f"for checks only) {r['model_flash']} B.")
            + _table(["object", ".text", ".rodata", ".data", ".bss"], rows)
            + _kv([("controller flash", f"{r['flash']} B ({r['flash'] / 1024:.1f} KiB)"),
                   ("controller RAM", f"{r['ram']} B ({r['ram'] / 1024:.2f} KiB)")]))


_SECTION_FUNCS: dict[str, Callable[[_Context], str]] = {
    "system": _system_section, "verify": _verify_section, "simulate": _simulate_section,
    "paper": _paper_section, "campaign": _campaign_section, "bench": _bench_section,
    "footprint": _footprint_section,
}
