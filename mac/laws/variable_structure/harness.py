"""The surface laws' part of the harness (002, 003): a run's outputs start at the motion
coordinates of the object's start pose on the surface and f_n = 0, its figure is 002's.

Closed-loop runs of an object on a surface: the sliding law on the surface plant, the exact-linearization closed-chain law on the same plant for comparison,
and the figures of 002's simulation (its Figs. 3-10).

The comparison law knows no surface: it is ``formulation: closed_chain`` on the same arms and
the same (wrong) object, its outputs the object pose, its reference the pose on the surface
whose motion coordinates are the sliding law's reference (:func:`pose_reference`).  Its
normal force is whatever the plant's constraint makes of its torques; it has no force loop.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ...describe import Controller, System
from ...laws import ClosedChainOptions, formulation
from ...model import build_model, closure, pose_transform, surface_function
from ...regressor import _standard, closed_chain_parameters
from ...harness.lawharness import BASE_METRICS, LawHarness, Metric
from ...harness.plants import surface_coordinates
from ...harness.plots import PARAMETER_NAMES, SurfaceInfo, coordinate_unit, surface_figure
from ...harness.simulate import scenario_reference, simulate

__all__ = ["HARNESS", "SurfaceHarness", "VariableStructureHarness", "SurfaceRun", "closed_chain_twin", "compare", "estimates", "figure", "plant_note", "plot",
           "pose_reference", "summary_lines", "surface_run", "switching"]


def closed_chain_twin(system: System) -> System:
    """The same arms, object (the controller's estimate) and surface under ``formulation:
    closed_chain`` with the default pole placement (omega_n = 10 rad/s, zeta = 1) and LQ loop:
    mac's exact-linearization law, to run on the surface plant beside the sliding law."""
    o = system.controller.options
    opts = ClosedChainOptions(load_weights=o.load_weights, internal_wrench=o.internal_wrench)
    ctrl = Controller(formulation="closed_chain", lq={"q": 100.0, "r": 0.01, "horizon": None}, options=opts)
    return dataclasses.replace(system, name=f"{system.name}_exact", controller=ctrl)


class pose_reference:
    """The object pose on the surface whose motion coordinates follow `reference` (the
    sliding law's, rows r_p..., f_n): rho(y) = [0; r_pd] solved by Newton from the last pose,
    y' = J^-1 [0; r_pd'], y'' = J^-1 ([0; r_pd''] - J' y') with J = drho/dy.

    Parameters
    ----------
    system : System
        With ``object.constraint``.
    reference : callable
        t -> (y_d, y_d', y_d''), each (k,) (motion coordinates, then f_n).
    pose0 : (k,)
        The start pose (planar [x, y, yaw]; ZYX [x, y, z, yaw, pitch, roll]).

    One static surface only (k = 1, no t): ValueError otherwise.
    """

    def __init__(self, system: System, reference, pose0) -> None:
        c = system.object.constraint
        if c.k > 1 or c.timed:  # the target below is [Phi = 0; r_p] of one static surface
            raise ValueError(f"the pose reference takes one static surface (object.constraint.surface, no t); "
                             f"got {c.k} constraint(s){', one moving' if c.timed else ''}")
        k = len(pose0)
        y, yd = ca.SX.sym("y", k), ca.SX.sym("yd", k)
        p, R = pose_transform(y)
        r = surface_function(system)(p, ca.vec(R))
        J = ca.jacobian(r, y)
        Jd = ca.jtimes(J, y, yd)
        self._f = ca.Function("pose", [y, yd], [r, J, Jd])
        self.reference, self.y = reference, np.asarray(pose0, dtype=float)

    def __call__(self, t: float):
        rows = self.reference(t)
        target = np.r_[0.0, np.asarray(rows[0], float)[:-1]]
        y = self.y
        for _ in range(20):
            r, J, _ = (np.array(v) for v in self._f(y, np.zeros(len(y))))
            step = np.linalg.solve(J, target - r.ravel())
            y = y + step
            if np.abs(step).max() < 1e-14:
                break
        self.y = y
        _, J, _ = (np.array(v) for v in self._f(y, np.zeros(len(y))))
        yd = np.linalg.solve(J, np.r_[0.0, np.asarray(rows[1], float)[:-1]])
        Jd = np.array(self._f(y, yd)[2])
        ydd = np.linalg.solve(J, np.r_[0.0, np.asarray(rows[2], float)[:-1]] - Jd @ yd)
        return y, yd, ydd


@dataclass
class SurfaceRun:
    """One closed-loop run on the surface plant, in the sliding law's coordinates.

    Attributes
    ----------
    name : str
    t : (K,)
    r_p, r_pd : (K, k - 1)      the plant object's motion coordinates and their reference
    f_n, f_nd : (K,)             its normal force (N) and the reference
    tau : (K, nq)                the joint torques
    q : (K, nq)                  the joint angles
    phi : (K,)                   the drift off the surface
    s : (K, k) or None           the switching functions (the sliding law's, recomputed)
    """
    name: str
    t: np.ndarray
    r_p: np.ndarray
    r_pd: np.ndarray
    f_n: np.ndarray
    f_nd: np.ndarray
    tau: np.ndarray
    q: np.ndarray
    phi: np.ndarray
    s: np.ndarray | None = None

    def max_errors(self, after: float = 0.0) -> tuple[np.ndarray, float]:
        """Max |r_p - r_pd| per coordinate and max |f_n - f_nd| (N) over t >= after."""
        on = self.t >= after - 1e-12
        return np.abs(self.r_p - self.r_pd)[on].max(axis=0), float(np.abs(self.f_n - self.f_nd)[on].max())


def surface_run(result, reference, system: System, name: str | None = None, s=None) -> SurfaceRun:
    """A :class:`SurfaceRun` of a simulation on the surface plant (its recorded ``r`` and
    ``normal_force``) against `reference` (the sliding law's rows)."""
    c = system.object.constraint
    m, nc = len(c.coordinates), c.k
    name = name or system.controller.formulation
    rows = [reference(t) for t in result.t]
    r_pd = np.array([np.asarray(r[0], float)[:m] for r in rows])
    f_nd = np.array([np.asarray(r[0], float)[m:] for r in rows])
    one = (lambda a: a[:, 0]) if nc == 1 else (lambda a: a)  # (K,) with one constraint, else (K, nc)
    return SurfaceRun(name=name, t=result.t, r_p=result.r[:, nc:], r_pd=r_pd, f_n=one(result.normal_force),
                      f_nd=one(f_nd), tau=result.tau, q=result.q, phi=one(result.phi), s=s)


def compare(system: System, workdir: str | Path, *, log=lambda m: None) -> tuple[SurfaceRun, SurfaceRun]:
    """The sliding law of `system` and its :func:`closed_chain_twin`, each compiled into
    `workdir` and run on the surface plant of ``simulate:`` (the true object of
    ``simulate.plant.object``), along the same reference."""
    # mac.compile: mac.compiler loads python-control and matplotlib (~0.6 s), only for a comparison
    import mac

    sim = system.simulation
    workdir = Path(workdir)
    q0 = closure(system, sim.object_pose, sim.q0)
    ref = scenario_reference(system, q0)
    kw = dict(duration=sim.duration, dt=sim.dt, rate=sim.rate)
    ctrl = mac.compile(system, workdir / system.name, log=log)
    sliding = simulate(ctrl, system, ref, q0, **kw)
    twin = closed_chain_twin(system)
    exact = mac.compile(twin, workdir / twin.name, log=log)
    # the twin keeps the surface and the simulate block: the same plant, its outputs the pose
    lin = simulate(exact, twin, pose_reference(system, ref, sim.object_pose), q0, **kw)
    return (surface_run(sliding, ref, system, s=switching(system, sliding, ref)),
            surface_run(lin, ref, system, "exact linearization (closed_chain)"))


def switching(system: System, result, reference) -> np.ndarray:
    """The sliding law's s per tick (its ``s`` diagnostic at the recorded state and force)."""
    law = formulation(system).build(system, build_model(system))
    F = law.function()
    names = list(law.diagnostics)
    i = 2 + names.index("s")
    out, state = [], law.state0.copy()
    for t, x, f in zip(result.t, result.x, result.normal_force):
        rows = reference(t)
        ref = np.array([np.asarray(r, float) for r in rows[:3]]).T
        res = F(x, ref.ravel(), f, state, *([t] if law.t is not None else []))
        out.append(np.array(res[i]).ravel())
        state = np.array(res[1]).ravel()
    return np.array(out)


def figure(system: System, result, path=None, title: str = "", *, perturbation: float | None = None,
           dpi: int = 100):
    """The figure of one :func:`mac.harness.simulate.simulate` run of `system`'s sliding law
    (:func:`mac.harness.plots.surface_figure`): the motion coordinates r_p1, r_p2, ... (their
    expressions in the legends and the footnote, their units from the expressions), their
    errors and sliding variables, f_n with f_nd, the force error, 002's s_f, 003's estimates
    beside the plant's true values, each arm's torques.  `perturbation`: the plant's link
    error the run had (default ``simulate.perturbation``; the estimates' true values).
    `path` None: the figure is only built (returned either way)."""
    import sympy as sp  # (a moving surface's unit, taken at t = 0)

    c = system.object.constraint
    ref = scenario_reference(system, result.q[0])
    info = SurfaceInfo(expressions=list(c.coordinates), units=[coordinate_unit(e) for e in c.coordinates],
                       phi=c.surface if c.k == 1 else " = 0, ".join(c.surfaces),
                       phi_unit=coordinate_unit(c.all_expressions()[0][0].subs(sp.Symbol("t", real=True), 0) if c.timed
                                                 else c.surface),
                       s=switching(system, result, ref))
    if getattr(system.controller.options, "adaptation", None) is not None:  # 003's estimates (its law alone adapts)
        info.estimates = estimates(system, perturbation)
    return surface_figure(result, info, path, title=title, dpi=dpi)


def estimates(system: System, perturbation: float | None = None) -> dict:
    """003's estimates beta of |alpha| (:mod:`mac.laws.adaptive_sliding_mode`): their names
    (``arm1 link2 m cx``, ..., ``object m``), the model's |alpha| (their start), the plant's
    true |alpha| (the links' x (1 + perturbation), the object's ``simulate.plant.object`` where
    given)."""
    sim = system.simulation
    p = (sim.perturbation if sim is not None else 0.0) if perturbation is None else perturbation
    alpha0 = np.abs(closed_chain_parameters(system))
    names = [f"{a.name} link{j + 1} {n}" for a in system.arms for j in range(a.nq) for n in PARAMETER_NAMES]
    names += [f"object {n}" for n in PARAMETER_NAMES]
    true = alpha0 * (1 + p)
    obj = system.object
    given = sim.plant_object if sim is not None and sim.plant_object is not None else (None, None)
    mass = given[0] if given[0] is not None else obj.mass * (1 + p)
    inertia = given[1] if given[1] is not None else np.asarray(obj.inertia, float) * (1 + p)
    true[-10:] = np.abs(_standard(mass, obj.com, inertia))
    return {"names": names, "alpha0": alpha0, "true": true}


def plant_note(system: System) -> str:
    """"; the object 40 kg, the model's 20 kg" where ``simulate.plant.object`` gives the
    plant another mass (for the run's headline), else ""."""
    sim = system.simulation
    if sim is None or sim.plant_object is None or sim.plant_object[0] is None:
        return ""
    return f"; the object {sim.plant_object[0]:g} kg, the model's {system.object.mass:g} kg"


def summary_lines(runs: "tuple[SurfaceRun, ...]", names: "list[str]", after: float = 0.0) -> list[str]:
    """One line per run: the largest motion and force errors over t >= `after`."""
    lines = [f"{'law':36s} " + " ".join(f"{'max |e| ' + n:>18s}" for n in names) + f" {'max |f_n - f_nd|':>18s}"]
    for run in runs:
        e, ef = run.max_errors(after)
        lines.append(f"{run.name:36s} " + " ".join(f"{v:18.3e}" for v in e) + f" {ef:16.3f} N")
    return lines


def plot(runs: "tuple[SurfaceRun, ...]", names: "list[str]", path, title: str = ""):
    """002's Figs. 3-10 for each run side by side: the motion coordinates and their
    references (Figs. 3-4), their errors (5), f_n and f_nd (6), the force error (7), the
    switching functions (8), and each arm's joint torques (9-10).  Written to `path` (a PNG);
    None: the matplotlib figure is returned."""
    import matplotlib  # matplotlib (~0.2 s): only when 002's figures are drawn
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: only when 002's figures are drawn

    k = runs[0].r_p.shape[1] + 1
    rows = k + 5
    fig, ax = plt.subplots(rows, 1, figsize=(8, 2.0 * rows), sharex=True)
    for run, ls in zip(runs, ("-", "--")):
        for i in range(k - 1):
            ax[i].plot(run.t, run.r_p[:, i], ls, label=f"{run.name}")
            if run is runs[0]:
                ax[i].plot(run.t, run.r_pd[:, i], ":", color="k", label="reference")
            ax[i].set_ylabel(names[i])
        ax[k - 1].plot(run.t, run.r_p - run.r_pd, ls)
        ax[k - 1].set_ylabel("e (r_p)")
        ax[k].plot(run.t, run.f_n, ls, label=run.name)
        if run is runs[0]:
            ax[k].plot(run.t, run.f_nd, ":", color="k", label="f_nd")
        ax[k].set_ylabel("f_n (N)")
        ax[k + 1].plot(run.t, run.f_n - run.f_nd, ls)
        ax[k + 1].set_ylabel("f_n - f_nd (N)")
        if run.s is not None:
            ax[k + 2].plot(run.t, run.s, ls)
            ax[k + 2].set_ylabel("s")
        n = run.tau.shape[1] // 2
        ax[k + 3].plot(run.t, run.tau[:, :n], ls)
        ax[k + 3].set_ylabel("tau arm 1 (N m)")
        ax[k + 4].plot(run.t, run.tau[:, n:], ls)
        ax[k + 4].set_ylabel("tau arm 2 (N m)")
    ax[0].legend(fontsize=7)
    ax[k].legend(fontsize=7)
    ax[-1].set_xlabel("t (s)")
    for a in ax:
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    if path is None:
        return fig
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return None


def _surface_drift(r) -> float | None:
    phi = getattr(r, "phi", None)
    return None if phi is None else float(np.abs(np.asarray(phi, dtype=float)).max())


class SurfaceHarness(LawHarness):
    figure_source = "002's Figs. 3-10"

    def metrics(self) -> tuple[Metric, ...]:
        # the normal force's error |f_n - f_nd| (its output row) and the object's drift off the surface
        return BASE_METRICS + (Metric("force", "max normal force error", "N", 1.0, "N", lambda r: r.max_force_error()),
                               Metric("phi", "max |Phi| off the surface", "mm", 1e3, "m", _surface_drift))

    def plant_note(self, system) -> str:
        return plant_note(system)

    def figure(self, system, result, path=None, *, title="", perturbation=None):
        # motion, force, their errors, s, 003's estimates, torques (002's Figs. 3-10)
        return figure(system, result, path, title=title, perturbation=perturbation)

    def start_output(self, system, q0) -> np.ndarray:
        # the motion coordinates of the start pose, and f_n = 0 (its offset is the force's start)
        nc = system.object.constraint.k  # (k constraints: k normal forces, each from 0)
        return np.r_[surface_coordinates(system, system.simulation.object_pose)[nc:], np.zeros(nc)]


class VariableStructureHarness(SurfaceHarness):
    """002's harness: the surface laws', and the reaching-time bound of 002 eq. 26-28 in the
    run's report (003, which subclasses :class:`SurfaceHarness`, has no such bound)."""

    def report_lines(self, system, result) -> list[str]:
        from .reaching import reaching_lines, start_bound

        model = build_model(system)
        bound = start_bound(system, model, formulation(system).build(system, model))
        return [] if bound is None else reaching_lines(bound)


HARNESS = VariableStructureHarness
