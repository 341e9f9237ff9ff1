"""Robustness campaigns: the closed loop under drawn plant parameters (issue 12, section 3).

A campaign compiles the system's controller twice (with and without the LQ corrector), draws
``samples`` plant parameter sets, runs the closed loop of the system's ``simulate:`` block (or
:func:`mac.harness.simulate.default_simulation`'s) on each with both controllers, and reports
percentiles (50/90/99/max) of the largest position, orientation and velocity errors and of
the peak torque, with the worst samples' parameters, so that each can be rerun alone.

What is drawn (:func:`draw_params`), for sample ``i`` of seed ``S``, from the generator
``numpy.random.default_rng(numpy.random.SeedSequence(S, spawn_key=(i,)))`` -- the ``i``-th
child of ``SeedSequence(S).spawn``, whatever the number of samples, workers or their order:

* every link of every arm, independently: its mass x (1 + d_m), each component of its centre
  of mass (link frame) x (1 + d_c) (three draws; a zero component stays zero), its rotational
  inertia about the centre of mass x (1 + d_I) (one draw, so that the tensor stays physical:
  positive definite and within the triangle inequality);
* a closed chain's object: mass, centre of mass and inertia the same way;
* friction, when asked for (``viscous`` = B, ``coulomb`` = F > 0): every joint of every arm,
  independently, a viscous coefficient b in [0, B] (N m s/rad) and a Coulomb level fc in
  [0, F] (N m), the plants' :func:`mac.harness.plants.joint_friction` (fc tanh(qd / 0.05)),
  which the controller does not model.  Each is B (F) times a fraction f in [0, 1]: uniform
  (``uniform``) or |z| / 3 with z standard normal truncated at 3 (``normal``); drawn after
  the links' parameters, so a campaign without friction draws what it drew before.  The
  voltage plant's own viscous B stays exact;
* elastic joints' springs, when asked for (``stiffness`` = S > 0, arms with
  ``joint_stiffness``): every joint's K x (1 + d_K), d_K a relative error of the same
  distribution on [-S, S], drawn after the friction;
* DC motors' constants, when asked for (``motor`` = E_m > 0, voltage-driven arms): every
  joint's kt, ke, R and L x (1 + d), each d of the same distribution on [-E_m, E_m], drawn
  after the springs;
* the joints' friction that the law compensates, when asked for (``friction_error`` = E_f > 0,
  arms with ``arms[].friction``): every joint's b and fc x (1 + d), two draws of the same
  distribution on [-E_f, E_f], drawn after the motors: the plant's friction, of which the
  controller knows the file's.  Not with ``viscous`` / ``coulomb``, which draw it anew.

Each relative error d is, with ``E = param_error`` in [0, 1):

* ``uniform``: uniform on [-E, E];
* ``normal``: normal with mean 0 and standard deviation E/3, truncated at +-E (a draw beyond
  3 sigma, 0.27 % of them, is drawn again), so that E is the largest error either way.

The runs go to a process pool (all cores by default), or to a Dask cluster
(``scheduler=ADDRESS``, the optional extra ``mac[campaign]``).  Each sample's result depends on
its index alone, so a campaign's results are equal bit for bit whatever the workers.

Python entry points: :func:`run_campaign` -> :class:`CampaignResult` (``.table()``,
``.to_json()``, ``.percentiles``, ``.worst``, ``.samples``), :func:`rerun` (one sample again),
:func:`draw_params`.
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import multiprocessing as mp
import os
import pickle
import shutil
import socket
import struct
import sys
import tarfile
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from .build import Controller
from .errors import MissingPrerequisite
from .files import write_atomic
from .harness.lawharness import BASE_METRICS, Metric, harness_of
from .harness.plants import FRICTION_FIELDS, MOTOR_FIELDS, nominal_params as plant_nominal
from .harness.simulate import (DEGRADED, PlannedEndError, check_planned_end, default_simulation, scenario_reference,
                               simulate, with_stiffness)
from .laws import actuation, law_of
from .model import build_model

if TYPE_CHECKING:
    from .describe import System

__all__ = ["CONTROLLERS", "DISTRIBUTIONS", "METRICS", "PERCENTILES", "CampaignError",
           "CampaignResult", "SampleResult", "WorstCase", "draw_params", "loop_name",
           "nominal_params", "rerun", "run_campaign"]

#: the relative errors' distributions (see the module docstring)
DISTRIBUTIONS = ("uniform", "normal")
#: the two controllers of a campaign: with the LQ corrector and without it
CONTROLLERS = ("lq", "nolq")
#: per run: (key, label, unit, scale from SI to the unit)
#: the metrics every law's campaign has, as (key, label, unit, scale from SI); a law adds its own
#: (:meth:`mac.harness.lawharness.LawHarness.metrics`, ``CampaignResult.metrics``)
METRICS = tuple((m.key, m.label, m.unit, m.scale) for m in BASE_METRICS)
#: the reported percentiles (100 = max)
PERCENTILES = (50, 90, 99, 100)


class CampaignError(ValueError):
    """Bad campaign input: `option` (``--samples``, ...) and what was expected."""

    def __init__(self, option: str, message: str) -> None:
        super().__init__(f"{option}: {message}")
        self.option = option
        self.message = message


# ----------------------------------------------------------------------------- parameters

def nominal_params(system: "System") -> dict[str, dict[str, np.ndarray]]:
    """The plant's nominal parameters: ``{arm: {"mass": (n,), "com": (n, 3), "inertia":
    (n, 3, 3)}, "object": {...}}`` (absolute link values, kg, m, kg m^2 about the centre of
    mass), :func:`mac.harness.plants.nominal_params`'."""
    return {k: {kk: np.array(vv, dtype=float) for kk, vv in v.items()} for k, v in plant_nominal(system).items()}


def _generator(seed: int, index: int) -> np.random.Generator:
    """Sample `index`'s generator: the `index`-th child of ``SeedSequence(seed).spawn``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


def _errors(rng: np.random.Generator, shape, param_error: float, distribution: str) -> np.ndarray:
    if distribution == "uniform":
        return rng.uniform(-param_error, param_error, size=shape)
    return _truncated_normal(rng, shape) * (param_error / 3.0)


def _truncated_normal(rng: np.random.Generator, shape) -> np.ndarray:
    z = rng.standard_normal(size=shape)
    bad = np.abs(z) > 3.0
    while bad.any():  # truncation at 3 sigma by redrawing, in a fixed order
        z[bad] = rng.standard_normal(size=int(bad.sum()))
        bad = np.abs(z) > 3.0
    return z


def _fractions(rng: np.random.Generator, shape, distribution: str) -> np.ndarray:
    """Fractions in [0, 1] of a friction maximum: uniform, or |z| / 3 (z truncated at 3)."""
    if distribution == "uniform":
        return rng.uniform(0.0, 1.0, size=shape)
    return np.abs(_truncated_normal(rng, shape)) / 3.0


def draw_params(system: "System", param_error: float, seed: int, index: int,
                distribution: str = "uniform", nominal: dict | None = None, *,
                viscous: float = 0.0, coulomb: float = 0.0, stiffness: float = 0.0, motor: float = 0.0,
                friction_error: float = 0.0
                ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, np.ndarray]]]:
    """Sample `index`'s plant parameters (module docstring).

    Returns
    -------
    params : dict
        Absolute values in :func:`nominal_params`' layout.
    errors : dict
        The relative errors drawn: ``{arm: {"mass": (n,), "com": (n, 3), "inertia": (n,)}}``
        (and ``"object"``), params = nominal x (1 + error); with friction also ``"viscous"``
        and ``"coulomb"`` (n,) per arm: the fractions of `viscous` / `coulomb` drawn (params
        has the coefficients, N m s/rad and N m); with `stiffness` ``"joint_stiffness"`` (n,)
        per arm: d_K (params has K (1 + d_K), N m/rad); with `motor` ``"torque_constant"``,
        ``"back_emf"``, ``"resistance"``, ``"inductance"`` (n,) per arm: their d; with
        `friction_error` ``"viscous"`` and ``"coulomb"`` (n,) per arm: their d (params has the
        file's b, fc x (1 + d)).
    """
    _check(param_error, distribution)
    _check_friction(viscous, coulomb)
    nominal = nominal_params(system) if nominal is None else nominal
    rng = _generator(seed, index)
    params, errors = {}, {}
    for key in [a.name for a in system.arms] + (["object"] if "object" in nominal else []):
        nom = nominal[key]
        m, c, inertia = (np.asarray(nom[k], dtype=float) for k in ("mass", "com", "inertia"))
        d_m = _errors(rng, m.shape, param_error, distribution)
        d_c = _errors(rng, c.shape, param_error, distribution)
        d_i = _errors(rng, m.shape, param_error, distribution)
        params[key] = {"mass": m * (1 + d_m), "com": c * (1 + d_c),
                       "inertia": inertia * (1 + d_i)[..., None, None]}
        errors[key] = {"mass": d_m, "com": d_c, "inertia": d_i}
    for a in system.arms:  # after every link's draw: the friction-free campaign is unchanged
        for kind, top in (("viscous", viscous), ("coulomb", coulomb)):
            if top > 0:
                f = _fractions(rng, (a.nq,), distribution)
                params[a.name][kind], errors[a.name][kind] = top * f, f
    if stiffness > 0:  # after the friction: campaigns without it draw what they drew before
        for a in system.arms:
            if a.joint_stiffness is None:
                raise CampaignError("--stiffness-error", f"expected arms with joint_stiffness; arm {a.name} "
                                    "has rigid joints")
            d = _errors(rng, (a.nq,), stiffness, distribution)
            k = np.broadcast_to(np.asarray(a.joint_stiffness, dtype=float), (a.nq,))
            params[a.name]["joint_stiffness"], errors[a.name]["joint_stiffness"] = k * (1 + d), d
    if motor > 0:  # after the springs: campaigns without it draw what they drew before
        for a in system.arms:
            for f in MOTOR_FIELDS:
                d = _errors(rng, (a.nq,), motor, distribution)
                v = np.broadcast_to(np.asarray(getattr(a.motors, f), dtype=float), (a.nq,))
                params[a.name][f], errors[a.name][f] = v * (1 + d), d
    if friction_error > 0:  # after the motors: campaigns without it draw what they drew before
        for a in system.arms:
            if a.friction is None:
                continue
            for f, nominal_f in zip(FRICTION_FIELDS, a.friction):
                d = _errors(rng, (a.nq,), friction_error, distribution)
                params[a.name][f], errors[a.name][f] = np.asarray(nominal_f, float) * (1 + d), d
    return params, errors


def _check_relative(option: str, value: float, example: str) -> None:
    """A relative error option: a number in [0, 1) (`example` shows one, e.g. '0.1 = +-10 %')."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and 0 <= value < 1):
        raise CampaignError(option, f"expected a relative error in [0, 1) ({example}); got {value!r}")


def _check_motor(motor: float, system: "System | None" = None) -> None:
    _check_relative("--motor-error", motor, "0.1 = +-10 %")
    if motor and system is not None and actuation(system) != "voltage":
        raise CampaignError("--motor-error", "expected voltage-driven arms (controller.input: voltage: the "
                            "motor constants it draws); these arms are driven by torque")


def _check_friction_error(friction_error: float, viscous: float, coulomb: float,
                          system: "System | None" = None) -> None:
    _check_relative("--friction-error", friction_error, "0.5 = +-50 %")
    if friction_error and (viscous or coulomb):
        raise CampaignError("--friction-error", "expected it without --viscous and --coulomb, which draw "
                            "the joints' friction anew instead of around the file's")
    if friction_error and system is not None and all(a.friction is None for a in system.arms):
        raise CampaignError("--friction-error", "expected arms with arms[].friction (the friction the law "
                            "compensates, which it draws around); these joints have none")


def _check_stiffness(stiffness: float) -> None:
    _check_relative("--stiffness-error", stiffness, "0.2 = +-20 %")


def _check_friction(viscous: float, coulomb: float) -> None:
    for option, v in (("--viscous", viscous), ("--coulomb", coulomb)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 <= v <= 1e4:
            raise CampaignError(option, f"expected a friction maximum in [0, 10000] (N m s/rad, N m); got {v!r}")


def _check(param_error: float, distribution: str) -> None:
    if not (isinstance(param_error, (int, float)) and math.isfinite(param_error)
            and 0 <= param_error < 1):
        raise CampaignError("--param-error", f"expected a relative error in [0, 1) (0.3 = +-30 %); "
                                             f"got {param_error!r}")
    if distribution not in DISTRIBUTIONS:
        raise CampaignError("--distribution", f"expected one of {', '.join(DISTRIBUTIONS)}; "
                                              f"got {distribution!r}")


# ----------------------------------------------------------------------------- one run

@dataclass
class SampleResult:
    """One sample: its index, drawn parameters and each controller's metrics.

    Attributes
    ----------
    index : int
    params, errors : dict
        :func:`draw_params`' absolute values and relative errors.
    metrics : dict
        ``{"lq": {...}, "nolq": {...}}``, each ``{"position": m, "orientation": rad or None,
        "velocity": m/s, "torque": N m, "status": OR of the ticks' status bits,
        "error": None, or the reason the run is lost: the message of a run that raised, or
        "diverged: " and why, for a run that diverged, "diverged": None or why the run diverged
        (:meth:`mac.harness.loop.SimResult.diverged`), "loop": "compiled" or "python"}``
        (the two loops agree to rounding, not bit for bit).
    """
    index: int
    params: dict
    errors: dict
    metrics: dict

    def to_dict(self) -> dict:
        return {"index": self.index, "params": _lists(self.params), "errors": _lists(self.errors),
                "metrics": self.metrics}


def _lists(d):
    if isinstance(d, dict):
        return {k: _lists(v) for k, v in d.items()}
    return np.asarray(d).tolist()


def loop_name(samples: Sequence | None = None) -> str:
    """Which closed loop a campaign runs: the compiled one (:class:`mac.harness.fastsim.CompiledLoop`,
    Pinocchio's aba generated for the arm) where it covers the system, else the Python loop;
    with `samples`, the one their runs say they took."""
    ran = {s.metrics[c].get("loop") for s in samples or () for c in CONTROLLERS}
    if ran == {"python"}:
        return "Python (mac.harness.simulate.simulate: the compiled loop does not cover this system), per-link params"
    return ("compiled (mac.harness.fastsim.CompiledLoop; the Python loop, mac.harness.simulate.simulate, "
            "where it does not cover the system), per-link params")


@dataclass
class _Scenario:
    """What every run of a campaign shares: the system (with its run), start and reference."""
    system: Any
    q0: np.ndarray
    qd0: np.ndarray
    reference: Any


def _scenario(system: "System", controller) -> _Scenario:
    """:func:`mac.harness.simulate.run_scenario`'s start and reference."""
    sim = system.simulation
    q0, qd0 = harness_of(system).start_joints(system, sim), np.asarray(sim.qd0, dtype=float)
    order = max(getattr(controller, "relative_degree", None) or (2,))
    return _Scenario(system, q0, qd0, scenario_reference(system, q0, order))


def _metrics(r, metrics: Sequence[Metric]) -> dict:
    status = int(np.bitwise_or.reduce(np.asarray(r.status, dtype=np.int64))) if len(r.status) else 0
    return {**{m.key: m.value(r) for m in metrics}, "status": status, "error": None, "diverged": None}


def _lost(m: dict) -> str | None:
    """Why a run's metrics `m` are left out of the percentiles (it raised or diverged), or None."""
    return m["error"] or (f"diverged: {m['diverged']}" if m.get("diverged") else None)


def _failed(metrics: Sequence[Metric]) -> dict:
    """The metrics of a run that raised: inf everywhere (left out of the percentiles)."""
    return {**{m.key: math.inf for m in metrics}, "status": 0, "diverged": None}


def _run(controller, sc: _Scenario, loop, params: dict, metrics: Sequence[Metric] = BASE_METRICS) -> dict:
    """One closed loop of `controller` on the plant with `params` (`loop`: its
    :class:`CompiledLoop`, or None for the Python loop); the metrics.  A run that raises or
    that diverged (:meth:`mac.harness.loop.SimResult.diverged`: states not finite, or a position
    error beyond the move itself) keeps what it measured and says why in ``diverged``; neither
    enters the percentiles (:class:`CampaignResult` counts them)."""
    sim = getattr(sc.system, "simulation", None)
    # the simulate: block's actuator gain, springs and interval of the max errors, as run_scenario's
    extra = {} if sim is None or sim.torque_scale == 1.0 else {"torque_scale": sim.torque_scale}
    if sim is not None and sim.plant_stiffness:
        params = with_stiffness(sc.system, params, sim.plant_stiffness)
    try:
        if loop is not None:
            r = loop.run(params=params, **extra)
        else:
            r = simulate(controller, sc.system, sc.reference, sc.q0, sc.qd0, duration=sim.duration, dt=sim.dt,
                         rate=sim.rate, params=params, measurement=sim.measurement, **extra)
    except (ValueError, RuntimeError, FloatingPointError, np.linalg.LinAlgError) as exc:
        return {**_failed(metrics), "error": f"{type(exc).__name__}: {exc}", "loop": "python" if loop is None else "compiled"}
    if sim is not None and sim.window is not None:
        r.window = sim.window
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged run's norms overflow: it says so
        out = _metrics(r, metrics)
        out["diverged"] = r.diverged()
    if out["diverged"]:  # the JSON's contract: `error` is the reason string of any run left out
        out["error"] = f"diverged: {out['diverged']}"
    out["loop"] = "python" if loop is None else "compiled"
    return out


def _loop(controller, sc: _Scenario):
    """The compiled loop of `controller` on the scenario, or None where it does not cover it
    or cannot be built here (each run's ``loop`` says which ran)."""
    # the compiled loop's module loads mac.emit, python-control, matplotlib (~0.6 s): not by import mac.campaign
    from .harness.fastsim import CompiledLoop

    sim = sc.system.simulation
    try:
        return CompiledLoop(controller, sc.system, sc.reference, sc.q0, sc.qd0, duration=sim.duration,
                            dt=sim.dt, rate=sim.rate)
    except NotImplementedError:
        return None
    except MissingPrerequisite as exc:
        print(f"mac: the compiled loop cannot be built here ({exc}); the Python loop runs", file=sys.stderr,
              flush=True)
        return None


# ----------------------------------------------------------------------------- workers

def _pack(folder: Path) -> bytes:
    """A compiled controller folder as a tar (the workers of a cluster may not share a disk)."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                info = tar.gettarinfo(str(p), arcname=str(p.relative_to(folder)))
                info.mtime = 0
                with open(p, "rb") as f:
                    tar.addfile(info, f)
    return buf.getvalue()


@dataclass
class _Job:
    """Everything a worker needs, picklable: the systems, packed controllers and the draw."""
    systems: dict            # "lq" / "nolq" -> System (with its simulation)
    packs: dict              # "lq" / "nolq" -> tar bytes of the compiled folder
    param_error: float
    seed: int
    distribution: str
    viscous: float = 0.0     # friction maxima (draw_params)
    coulomb: float = 0.0
    stiffness: float = 0.0   # the springs' largest relative error (draw_params)
    motor: float = 0.0       # the motor constants' largest relative error (draw_params)
    friction_error: float = 0.0  # the compensated friction's largest relative error (draw_params)
    key: str = ""            # a digest of the above, to cache the loaded state per process

    @property
    def one(self) -> bool:
        """Whether "lq" and "nolq" are one controller (no LQ corrector): each sample runs once."""
        return self.packs["lq"] == self.packs["nolq"]

    def __post_init__(self):
        if not self.key:
            h = hashlib.sha256()
            for c in CONTROLLERS:
                h.update(self.packs[c])
            h.update(repr((self.param_error, self.seed, self.distribution, self.viscous, self.coulomb,
                           self.stiffness, self.motor, self.friction_error)).encode())
            self.key = h.hexdigest()[:16]


#: per thread (a Dask worker may run tasks in threads; a Controller's work buffer is its own)
_LOCAL = threading.local()


def _state(job: _Job):
    """(controllers, scenarios, compiled loops, nominal) of `job`, loaded once per process."""
    cache = getattr(_LOCAL, "cache", None)
    if cache is None:
        cache = _LOCAL.cache = {}
    got = cache.get(job.key)
    if got is not None:
        return got
    root = Path(tempfile.gettempdir()) / f"mac-campaign-{os.getuid() if hasattr(os, 'getuid') else 0}"
    ctrls, scs, loops = {}, {}, {}
    for c in CONTROLLERS:
        if c != "lq" and job.one:
            ctrls[c], scs[c], loops[c] = ctrls["lq"], scs["lq"], loops["lq"]
            continue
        digest = hashlib.sha256(job.packs[c]).hexdigest()[:16]
        folder = root / digest
        if not (folder / "controller.json").is_file():
            root.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(dir=root))
            with tarfile.open(fileobj=io.BytesIO(job.packs[c])) as tar:
                tar.extractall(tmp, filter="data")
            try:
                os.replace(tmp, folder)
            except OSError:  # another process got there first
                shutil.rmtree(tmp, ignore_errors=True)
        ctrls[c] = Controller(folder)
        scs[c] = _scenario(job.systems[c], ctrls[c])
        loops[c] = _loop(ctrls[c], scs[c])
    got = (ctrls, scs, loops, nominal_params(job.systems["lq"]))
    cache.clear()
    cache[job.key] = got
    return got


def _sample(job: _Job, index: int) -> SampleResult:
    ctrls, scs, loops, nominal = _state(job)
    params, errors = draw_params(job.systems["lq"], job.param_error, job.seed, index,
                                 job.distribution, nominal, viscous=job.viscous, coulomb=job.coulomb,
                                 stiffness=job.stiffness, motor=job.motor, friction_error=job.friction_error)
    law_metrics = harness_of(job.systems["lq"]).metrics()
    metrics = {}
    for c in CONTROLLERS:
        metrics[c] = dict(metrics["lq"]) if c != "lq" and job.one else _run(ctrls[c], scs[c], loops[c], params,
                                                                              law_metrics)
    return SampleResult(index, params, errors, metrics)


def _chunk(job: _Job, indices: Sequence[int]) -> list[SampleResult]:
    return [_sample(job, i) for i in indices]


# ----------------------------------------------------------------------------- results

@dataclass(frozen=True)
class WorstCase:
    """The sample with the largest value of one metric for one controller."""
    metric: str
    controller: str
    index: int
    value: float
    params: dict
    errors: dict


@dataclass
class CampaignResult:
    """A campaign's samples and summaries.

    Attributes
    ----------
    system : str
        The system's name.
    samples : list of SampleResult
        In index order.
    param_error, seed, distribution :
        The draw.
    viscous, coulomb : float
        The friction maxima (0: no friction drawn).
    duration, dt, rate :
        The closed loop (s, s, Hz or None).
    loop : str
        :func:`loop_name` of the workers' loop.
    workers : int
        How many ran it (``0`` when a Dask cluster did; `scheduler` names it).
    scheduler : str or None
    elapsed : float
        Wall time of the runs, s (the compiles excluded).
    percentiles : dict
        ``{controller: {metric: {50: v, 90: v, 99: v, 100: v}}}`` in SI units (m, rad, m/s,
        N m), ``numpy.percentile`` (linear) over the samples that ran to the end without
        diverging; None for a metric a system has not (orientation with ``orientation:
        none``) or where no sample is left.  A run that raised or diverged is counted
        (:meth:`lost`), not an inf percentile.
    worst : list of WorstCase
        Per controller and metric, the worst sample.
    metrics : tuple of Metric
        What each run measured (the law's, :meth:`mac.harness.lawharness.LawHarness.metrics`).
    one : bool
        The system has no LQ corrector (a direct law, or ``lq: null``): one controller, run once
        per sample, its metrics in both columns.
    """
    system: str
    samples: list
    param_error: float
    seed: int
    distribution: str
    duration: float
    dt: float
    rate: float | None
    loop: str = ""
    workers: int = 1
    scheduler: str | None = None
    elapsed: float = 0.0
    viscous: float = 0.0
    coulomb: float = 0.0
    stiffness: float = 0.0
    motor: float = 0.0
    friction_error: float = 0.0
    metrics: tuple = BASE_METRICS
    one: bool = False
    percentiles: dict = field(init=False)
    worst: list = field(init=False)

    def __post_init__(self) -> None:
        self.percentiles, self.worst = {}, []
        for c in CONTROLLERS:
            self.percentiles[c] = {}
            kept = [s for s in self.samples if not _lost(s.metrics[c])]
            for m in (x.key for x in self.metrics):
                v = self.values(c, m, kept)
                if v is None or not len(v):
                    self.percentiles[c][m] = None
                    continue
                p = np.percentile(v, PERCENTILES)
                self.percentiles[c][m] = {q: float(x) for q, x in zip(PERCENTILES, p)}
                k = int(np.argmax(v))
                s = kept[k]
                self.worst.append(WorstCase(m, c, s.index, float(v[k]), s.params, s.errors))

    def values(self, controller: str, metric: str, samples: Sequence | None = None) -> np.ndarray | None:
        """Every sample's `metric` for `controller` (SI units), in index order (of `samples`,
        default all); None when the system has no such output."""
        v = [s.metrics[controller][metric] for s in (self.samples if samples is None else samples)]
        if not v or all(x is None for x in v):
            return None
        return np.array([math.inf if x is None else x for x in v], dtype=float)

    @property
    def failed(self) -> list[int]:
        """Indices of the samples whose run raised, diverged or left the exact law (status bits
        other than SATURATED) for either controller."""
        return [s.index for s in self.samples
                if any(_lost(s.metrics[c]) or s.metrics[c]["status"] & DEGRADED for c in CONTROLLERS)]

    def lost(self, controller: str) -> list[tuple[int, str]]:
        """(index, why) of every sample whose run with `controller` raised or diverged, in
        index order: they are counted here, not in the percentiles."""
        return [(s.index, why) for s in self.samples if (why := _lost(s.metrics[controller]))]

    def table(self) -> str:
        """The percentile table, with and without LQ, and the worst samples."""
        head = "  ".join(f"{'p' + str(q) if q < 100 else 'max':>8}" for q in PERCENTILES)
        w = 30
        lines = [f"{self.system}: {len(self.samples)} samples, parameter error +-{self.param_error:g} "
                 f"({self.distribution}{', sd E/3 truncated at E' if self.distribution == 'normal' else ''}; "
                 f"seed {self.seed}){self._friction_words()}, {self.duration:g} s at "
                 f"{'continuous control' if self.rate is None else f'{self.rate:g} Hz'}, "
                 f"RK4 dt {1e3 * self.dt:g} ms",
                 *(["no LQ corrector (a direct law, or lq: null): one controller, run once per sample, in both "
                    "columns"] if self.one else []),
                 f"{'':{w}}  {'with LQ':^{len(head)}}  |  {'without LQ':^{len(head)}}",
                 f"{'':{w}}  {head}  |  {head}"]
        for m, label, unit, scale in ((x.key, x.label, x.unit, x.scale) for x in self.metrics):
            cells = []
            for c in CONTROLLERS:
                p = self.percentiles[c][m]
                cells.append("  ".join(f"{'-':>8}" if p is None else f"{scale * p[q]:8.3g}"
                                       for q in PERCENTILES))
            if all(self.percentiles[c][m] is None for c in CONTROLLERS):
                continue
            lines.append(f"{label + ' (' + unit + ')':<{w}}  {cells[0]}  |  {cells[1]}")
        words = {"lq": "with LQ", "nolq": "without LQ"}
        units = {x.key: (x.unit, x.scale) for x in self.metrics}
        for c in CONTROLLERS:
            parts = []
            for wc in self.worst:
                if wc.controller == c:
                    u, s = units[wc.metric]
                    parts.append(f"{wc.metric} {s * wc.value:.3g} {u} (sample {wc.index})")
            lines.append(f"worst {words[c]}: " + (", ".join(parts) or "- (no sample ran to the end)"))
        for c in CONTROLLERS:
            lost = self.lost(c)
            if lost:
                i, why = lost[0]
                lines.append(f"{len(lost)} of {len(self.samples)} samples {words[c]} diverged or failed, "
                             f"left out of the percentiles (first: sample {i}, {why})")
        bad = self.failed
        lines.append(f"{len(bad)} of {len(self.samples)} samples left the exact law, diverged or failed"
                     + (f" (first: {', '.join(map(str, bad[:10]))})" if bad else ""))
        return "\n".join(lines)

    def _friction_words(self) -> str:
        words = [f"{w} friction up to {v:g} {u}" for w, v, u in (("viscous", self.viscous, "N m s/rad"),
                                                                ("Coulomb", self.coulomb, "N m")) if v > 0]
        if self.stiffness:
            words.append(f"springs x (1 +- {self.stiffness:g})")
        if self.motor:
            words.append(f"motor constants x (1 +- {self.motor:g})")
        if self.friction_error:
            words.append(f"the compensated friction x (1 +- {self.friction_error:g})")
        return (", " + " and ".join(words) + " per joint") if words else ""

    def to_dict(self) -> dict:
        return {"system": self.system, "samples": len(self.samples),
                "param_error": self.param_error, "seed": self.seed,
                "distribution": self.distribution,
                "distribution_note": ("relative errors uniform on [-E, E]" if self.distribution == "uniform"
                                      else "relative errors normal, sd E/3, truncated at +-E"),
                "drawn": "per link: mass, centre of mass (3 components), inertia (one factor); "
                         "the object's too for a closed chain; "
                         + (f"per joint: viscous friction in [0, {self.viscous:g}] N m s/rad, Coulomb in "
                            f"[0, {self.coulomb:g}] N m" if self.viscous or self.coulomb else "no friction"),
                "viscous": self.viscous, "coulomb": self.coulomb, "stiffness_error": self.stiffness,
                "motor_error": self.motor, "friction_error": self.friction_error,
                "duration": self.duration, "dt": self.dt, "rate": self.rate, "loop": self.loop,
                "workers": self.workers, "scheduler": self.scheduler, "elapsed": self.elapsed,
                "one_controller": self.one,
                "units": {x.key: x.si for x in self.metrics},
                "metrics": [x.describe() for x in self.metrics],
                "percentiles": {c: {m: None if p is None else {str(q): v for q, v in p.items()}
                                    for m, p in d.items()} for c, d in self.percentiles.items()},
                "worst": [{"metric": w.metric, "controller": w.controller, "index": w.index,
                           "value": w.value} for w in self.worst],
                "lost": {c: [{"index": i, "why": why} for i, why in self.lost(c)] for c in CONTROLLERS},
                "runs": [s.to_dict() for s in self.samples]}

    def to_json(self, path: str | os.PathLike | None = None) -> str:
        """The JSON text of :meth:`to_dict` (non-finite values as null); written to `path`
        when given."""
        text = json.dumps(_finite(self.to_dict()), indent=1, allow_nan=False)
        if path is not None:
            write_atomic(Path(path), text)
        return text


def _finite(d):
    if isinstance(d, dict):
        return {k: _finite(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_finite(v) for v in d]
    if isinstance(d, float) and not math.isfinite(d):
        return None
    return d


# ----------------------------------------------------------------------------- campaign

class _Progress:
    """A one-line progress bar with rate and ETA on stderr (only on a terminal)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.enabled = enabled and sys.stderr.isatty()
        self.last = 0.0

    def update(self, n: int) -> None:
        self.done += n
        now = time.perf_counter()
        if not self.enabled or (now - self.last < 0.2 and self.done < self.total):
            return
        self.last = now
        el = now - self.t0
        rate = self.done / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        fill = int(30 * self.done / self.total)
        eta_s = "?" if not math.isfinite(eta) else time.strftime("%H:%M:%S", time.gmtime(eta))
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (30 - fill)}] {self.done}/{self.total} samples, "
                         f"{rate:.2f}/s, ETA {eta_s} ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def prepare(system: "System", *, duration: float | None = None) -> "System":
    """The system with its closed-loop run: the ``simulate:`` block, else
    :func:`mac.harness.simulate.default_simulation`'s; `duration` (s) replaces its length."""
    sim = system.simulation
    if sim is None:
        sim = default_simulation(system, build_model(system))
    if duration is not None:
        if not (math.isfinite(duration) and 0 < duration <= 1e4):
            raise CampaignError("--duration", f"expected a simulated time in (0, 10000] s; got {duration!r}")
        sim = dataclasses.replace(sim, duration=float(duration))
    law_of(system).check_simulation(system, sim, CampaignError)
    return dataclasses.replace(system, simulation=sim)


def _check_run_length(system: "System", pack: bytes, duration: float | None) -> None:
    """Refuse a run that ends before its planned move, as ``mac simulate`` does
    (:func:`mac.harness.simulate.check_planned_end`): the reference of the run (`system`
    prepared), its order the compiled controller's relative degrees (``controller.json`` of
    `pack`), as every sample builds it.

    Raises
    ------
    CampaignError
        At ``--duration`` when it set the run's length, else at ``simulate.duration``.
    """
    with tarfile.open(fileobj=io.BytesIO(pack)) as tar:
        meta = json.load(tar.extractfile("controller.json"))
    order = max(meta["relative_degree"] or (2,))
    q0 = harness_of(system).start_joints(system, system.simulation)
    try:
        check_planned_end(system, scenario_reference(system, q0, order))
    except PlannedEndError as exc:
        raise CampaignError("simulate.duration" if duration is None else "--duration", exc.why) from None


#: packed controllers compiled in this process, by a digest of the system without its run
_COMPILED: dict[str, dict] = {}


def _compile_both(system: "System", outdir, log) -> tuple[dict, dict]:
    """Both controllers compiled once: ``outdir`` and ``outdir_nolq`` (default a temporary
    folder, and once per process for the same system); returns (systems, packs)."""
    # mac.compiler loads python-control and matplotlib (~0.6 s): not by import mac.campaign
    from .compiler import compile_stages

    systems = {"lq": system, "nolq": dataclasses.replace(
        system, controller=dataclasses.replace(system.controller, lq=None))}
    key = hashlib.sha256(pickle.dumps(dataclasses.replace(system, simulation=None))).hexdigest()
    if outdir is None and key in _COMPILED:
        return systems, _COMPILED[key]
    packs = {}
    with tempfile.TemporaryDirectory(prefix="mac-campaign-") as tmp:
        base = Path(outdir) if outdir is not None else Path(tmp) / system.name
        for c in CONTROLLERS:
            if c != "lq" and system.controller.lq is None:  # no corrector (a direct law, lq: null): one controller
                packs[c] = packs["lq"]
                continue
            out = base if c == "lq" else base.with_name(base.name + "_nolq")
            compile_stages(systems[c], out, log=log)
            _warm(systems[c], out)
            packs[c] = _pack(out)
    _COMPILED[key] = packs
    return systems, packs


def _warm(system: "System", folder: Path) -> None:
    """Build what the compiled loop builds on its first run (its own C++, the plant's generated
    dynamics, the controller's library for it) once, here, so that the pack carries the
    controller's and the workers do not race for the rest."""
    ctrl = Controller(folder)
    loop = _loop(ctrl, dataclasses.replace(_scenario(system, ctrl), system=dataclasses.replace(
        system, simulation=dataclasses.replace(system.simulation, duration=system.simulation.dt))))
    if loop is not None:
        loop.run()


def run_campaign(system: "System", samples: int, param_error: float, seed: int = 0, *,
                 distribution: str = "uniform", workers: int | None = None,
                 scheduler: str | Any | None = None, duration: float | None = None,
                 viscous: float = 0.0, coulomb: float = 0.0, stiffness: float = 0.0, motor: float = 0.0,
                 friction_error: float = 0.0,
                 outdir: str | os.PathLike | None = None, progress: bool = False,
                 chunk: int | None = None, log: Callable[[str], None] = lambda s: None
                 ) -> CampaignResult:
    """Run a robustness campaign (module docstring).

    Parameters
    ----------
    system : System
        ``mac.describe.load_system(...)``; its ``simulate:`` block (or the default run) is
        the closed loop of every sample.
    samples : int
        Number of parameter sets, >= 1; sample indices 0 .. samples - 1.
    param_error : float
        E in [0, 1): the largest relative error of a parameter.
    seed : int
        In [0, 2**32 - 1].
    distribution : {"uniform", "normal"}
    workers : int or None
        Processes of the local pool (None: every core, ``os.cpu_count()``; 1: this process).
    scheduler : str or distributed.Client or None
        A Dask scheduler's address (``tcp://host:8786``) or a ``distributed.Client``: the
        samples run on that cluster instead (`workers` is ignored).
    duration : float or None
        Replaces the run's simulated time, s.
    viscous, coulomb : float
        Joint friction the controller does not model, drawn per joint in [0, viscous]
        N m s/rad and [0, coulomb] N m (module docstring); 0: none.
    stiffness : float
        S in [0, 1): the elastic joints' springs K x (1 + d_K), d_K within +-S (arms with
        joint_stiffness); 0: the model's.
    motor : float
        E_m in [0, 1): the DC motors' kt, ke, R, L x (1 + d), d within +-E_m per joint
        (voltage-driven arms); 0: the model's.
    friction_error : float
        E_f in [0, 1): the plant's joint friction is the file's (``arms[].friction``, which the
        law compensates) with b, fc x (1 + d), d within +-E_f per joint; 0: the file's.
    outdir : path or None
        Where to compile the two controllers (``outdir`` and ``outdir_nolq``; default a
        temporary folder); a system without an LQ corrector compiles one, ``outdir``.
    progress : bool
        A progress bar on stderr (only when stderr is a terminal).
    chunk : int or None
        Samples per task (default: about 4 tasks per worker, at most 50 samples).

    Returns
    -------
    CampaignResult
    """
    _check(param_error, distribution)
    _check_friction(viscous, coulomb)
    _check_stiffness(stiffness)
    if stiffness and not any(a.joint_stiffness is not None for a in system.arms):
        raise CampaignError("--stiffness-error", "expected arms with joint_stiffness (the springs it draws); "
                            "these joints are rigid")
    _check_motor(motor, system)
    _check_friction_error(friction_error, viscous, coulomb, system)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 1 <= samples <= 10_000_000:
        raise CampaignError("--samples", f"expected a whole number in [1, 10000000]; got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= 2 ** 32 - 1:
        raise CampaignError("--seed", f"expected a whole number in [0, 4294967295]; got {seed!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
                                or not 1 <= workers <= 4096):
        raise CampaignError("--workers", f"expected a whole number in [1, 4096]; got {workers!r}")
    if scheduler is not None:
        try:
            from distributed import Client  # Dask's distributed: optional (mac campaign --scheduler)
        except ImportError:
            raise CampaignError("--scheduler", "needs Dask's distributed (pip install 'mac[campaign]')") from None
        if not isinstance(scheduler, Client):
            probe_scheduler(scheduler)  # before compiling: an address that is no scheduler fails now
    system = prepare(system, duration=duration)
    systems, packs = _compile_both(system, outdir, log)
    _check_run_length(system, packs["lq"], duration)
    job = _Job(systems, packs, float(param_error), int(seed), distribution, float(viscous), float(coulomb),
               float(stiffness), float(motor), float(friction_error))
    n = int(samples)
    bar = _Progress(n, progress)
    t0 = time.perf_counter()
    results: list[SampleResult] = []
    if scheduler is not None:
        results, nw = _on_dask(job, n, scheduler, chunk, bar), 0
    else:
        nw = workers or os.cpu_count() or 1
        nw = min(nw, n)
        if nw == 1:
            for i in range(n):
                results.append(_sample(job, i))
                bar.update(1)
        else:
            results = _on_pool(job, n, nw, chunk, bar)
    bar.close()
    elapsed = time.perf_counter() - t0
    results.sort(key=lambda s: s.index)
    sim = system.simulation
    return CampaignResult(system.name, results, float(param_error), int(seed), distribution,
                          sim.duration, sim.dt, sim.rate, loop=loop_name(results), workers=nw,
                          scheduler=None if scheduler is None else str(getattr(scheduler, "scheduler", scheduler)),
                          elapsed=elapsed, viscous=float(viscous), coulomb=float(coulomb),
                          stiffness=float(stiffness), motor=float(motor), friction_error=float(friction_error),
                          metrics=harness_of(system).metrics(), one=job.one)


def _chunks(n: int, nw: int, chunk: int | None) -> list[range]:
    size = chunk or max(1, min(50, math.ceil(n / (4 * nw))))
    return [range(a, min(a + size, n)) for a in range(0, n, size)]


#: the pool worker's job, given once when the worker starts (:func:`_on_pool`)
_POOL_JOB: list = []


def _start_worker(job: _Job) -> None:
    _POOL_JOB[:] = [job]


def _pool_chunk(indices: Sequence[int]) -> list[SampleResult]:
    return _chunk(_POOL_JOB[0], indices)


def _on_pool(job: _Job, n: int, nw: int, chunk: int | None, bar: _Progress) -> list[SampleResult]:
    # fork where there is one: the workers inherit the imported modules (spawn costs each
    # worker seconds of imports); the results do not depend on the start method.  The job (its
    # packed controllers) goes to each worker once, not with every task
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else None)
    out: list[SampleResult] = []
    with ProcessPoolExecutor(max_workers=nw, mp_context=ctx, initializer=_start_worker, initargs=(job,)) as pool:
        futures = [pool.submit(_pool_chunk, list(r)) for r in _chunks(n, nw, chunk)]
        for f in as_completed(futures):
            got = f.result()
            out.extend(got)
            bar.update(len(got))
    return out


#: Seconds the --scheduler probe waits to connect and for the scheduler's handshake.
PROBE_TIMEOUT = 5.0


def probe_scheduler(address: str, timeout: float = PROBE_TIMEOUT) -> None:
    """Refuse (CampaignError at ``--scheduler``) an address that is not a Dask scheduler's,
    before anything is compiled: a TCP address (``tcp://HOST:PORT`` or ``HOST:PORT``) is
    connected to and must send, within `timeout` s, what a Dask scheduler sends first on every
    connection: an 8-byte frame length of at most 1 MiB and a handshake naming its
    ``pickle-protocol`` (an HTTP server sends nothing, another server something else; a
    Dask client would wait for ever or allocate what the first 8 bytes say).  Other schemes
    (tls://, ucx://, inproc://) are left to Dask's client."""
    fail = lambda m: CampaignError("--scheduler", f"expected the address of a running Dask scheduler "
                                                  f"(tcp://HOST:8786); {address!r}: {m}")
    if not isinstance(address, str):
        raise fail(f"expected a string or a distributed.Client; got {type(address).__name__}")
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme != "tcp":
        return
    rest = rest.rstrip("/")
    host, colon, port_text = rest.rpartition(":")
    if not colon or "]" in port_text:  # no port: Dask's default
        host, port_text = rest, "8786"
    host = host.strip("[]")
    if not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise fail("expected HOST:PORT with a port in 1..65535")
    try:
        sock = socket.create_connection((host, int(port_text)), timeout=timeout)
    except OSError as exc:
        raise fail(f"cannot connect: {exc.strerror or exc}") from None

    def read(n: int) -> bytes:
        got = b""
        while len(got) < n:
            chunk = sock.recv(n - len(got))
            if not chunk:
                raise fail(f"the server closed the connection after {len(got)} of the handshake's "
                           "bytes (not a Dask scheduler?)")
            got += chunk
        return got

    with sock:
        sock.settimeout(timeout)
        try:
            (size,) = struct.unpack("<Q", read(8))
            if not 0 < size <= 1 << 20:
                raise fail(f"its first 8 bytes announce a frame of {size} bytes; a Dask scheduler's "
                           "handshake is a few hundred (not a Dask scheduler)")
            if b"pickle-protocol" not in read(size):
                raise fail("its first message is not a Dask handshake (not a Dask scheduler)")
        except (socket.timeout, TimeoutError):
            raise fail(f"no Dask handshake within {timeout:g} s (an HTTP or other server?)") from None
        except OSError as exc:
            raise fail(f"reading its handshake failed: {exc.strerror or exc}") from None


def _on_dask(job: _Job, n: int, scheduler, chunk: int | None, bar: _Progress) -> list[SampleResult]:
    try:
        from distributed import Client, as_completed  # Dask's distributed: optional (--scheduler)
    except ImportError:
        raise CampaignError("--scheduler", "needs Dask's distributed (pip install 'mac[campaign]')") from None
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout="10s") if own else scheduler
    except Exception as exc:  # noqa: BLE001 - whatever the address gave (MemoryError included)
        raise CampaignError("--scheduler", f"expected the address of a running Dask scheduler "
                                           f"(tcp://HOST:8786); {scheduler!r}: {type(exc).__name__}: {exc}") from None
    try:
        nw = max(1, sum(client.nthreads().values()))
        jf = client.scatter(job, broadcast=True)
        futures = [client.submit(_chunk, jf, list(r), pure=False) for r in _chunks(n, nw, chunk)]
        out: list[SampleResult] = []
        for f in as_completed(futures):
            got = f.result()
            out.extend(got)
            bar.update(len(got))
        return out
    finally:
        if own:
            client.close()


def rerun(system: "System", index: int, param_error: float, seed: int = 0, *,
          distribution: str = "uniform", duration: float | None = None, viscous: float = 0.0,
          coulomb: float = 0.0, stiffness: float = 0.0, motor: float = 0.0, friction_error: float = 0.0,
          outdir: str | os.PathLike | None = None,
          log: Callable[[str], None] = lambda s: None) -> SampleResult:
    """Sample `index` of the campaign (`param_error`, `seed`, `distribution`, `duration`,
    `viscous`, `coulomb`, `stiffness`, `motor`, `friction_error`) again, alone: the same parameters and, on the same
    machine, the same metrics exactly."""
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise CampaignError("--rerun", f"expected a sample index >= 0; got {index!r}")
    _check(param_error, distribution)
    _check_friction(viscous, coulomb)
    _check_stiffness(stiffness)
    _check_motor(motor, system)
    _check_friction_error(friction_error, viscous, coulomb, system)
    system = prepare(system, duration=duration)
    systems, packs = _compile_both(system, outdir, log)
    _check_run_length(system, packs["lq"], duration)
    return _sample(_Job(systems, packs, float(param_error), int(seed), distribution, float(viscous), float(coulomb),
                        float(stiffness), float(motor), float(friction_error)), int(index))
