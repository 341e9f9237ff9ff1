"""The harness's half of a law's protocol: what a run, its report, its plots and its
campaign ask of the law (:class:`mac.laws.protocol.Law` is the compile's half).

A law overrides what differs in ``mac/laws/<name>/harness.py`` (a ``HARNESS`` class deriving
from :class:`LawHarness`); a law without one takes the harness of the law its spec derives
from (e.g. the flexible closed chain the closed chain's), else the defaults below.  The
harness calls :func:`harness_of` and never names a formulation.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from ..laws import Law, law_of
from ..model import closure
from .plants import make_plant
from .plots import plot
from .reference import PinocchioSystem

if TYPE_CHECKING:
    from ..describe import Simulation, System

__all__ = ["CURRENT_METRIC", "DEFLECTION_METRIC", "FORCE_METRIC", "BASE_METRICS", "LawHarness", "Metric", "harness_of"]


@dataclass(frozen=True)
class Metric:
    """One number a campaign measures per run (``mac campaign``, the report's campaign section).

    Attributes
    ----------
    key : str
        Its name in the results (``runs[i].metrics[lq|nolq][key]``).
    label : str
        Its words in tables and histograms.
    unit, scale : str, float
        The unit it is shown in and the factor from SI (``mm``, 1e3).
    si : str
        Its SI unit (the JSON's ``units``).
    value : callable
        ``value(result) -> float or None`` of a :class:`mac.harness.loop.SimResult` (SI; None:
        the run has no such output, e.g. no orientation with ``orientation: none``).
    """
    key: str
    label: str
    unit: str
    scale: float
    si: str
    value: Callable[[Any], float | None]

    def describe(self) -> dict:
        """What a saved campaign keeps of it (all but `value`)."""
        return {"key": self.key, "label": self.label, "unit": self.unit, "scale": self.scale, "si": self.si}


def _peak_torque(r) -> float:
    tau = np.asarray(r.tau, dtype=float)
    return float(np.max(np.abs(tau))) if tau.size else 0.0


def _orientation(r) -> float | None:
    v = r.max_orientation_error()
    return None if v is None else float(v)


#: every law's metrics: the output errors and the peak torque
BASE_METRICS = (Metric("position", "max position error", "mm", 1e3, "m", lambda r: float(r.max_position_error())),
                Metric("orientation", "max orientation error", "mrad", 1e3, "rad", _orientation),
                Metric("velocity", "max velocity error", "mm/s", 1e3, "m/s", lambda r: float(r.max_velocity_error())),
                Metric("torque", "peak |torque|", "N m", 1.0, "N m", _peak_torque))


def _first(peak) -> float | None:
    return None if peak is None else float(peak[0])


#: the metrics a law family adds to :data:`BASE_METRICS` (its harness's :meth:`LawHarness.metrics`)
FORCE_METRIC = Metric("force", "max force error", "N", 1.0, "N", lambda r: r.max_force_error())
CURRENT_METRIC = Metric("current", "peak current", "A", 1.0, "A", lambda r: _first(r.peak_current()))
DEFLECTION_METRIC = Metric("deflection", "peak spring deflection", "mrad", 1e3, "rad",
                           lambda r: _first(r.peak_deflection()))


class LawHarness:
    """The defaults: free arms, each tip pose an output.

    Parameters
    ----------
    law : Law
        The law this harness serves (its attributes: ``holds_object``, ``on_surface``, ...).
    """

    #: the paper's figures the run's figure reproduces ("" for none)
    figure_source = ""

    def __init__(self, law: Law):
        self.law = law

    def plant_note(self, system: "System") -> str:
        """Words for the run's headline about a plant that differs from the model ("" for none)."""
        return ""

    def figure(self, system: "System", result: Any, path=None, *, title: str = "",
               perturbation: float | None = None):
        """The figure of one run (:func:`mac.harness.plots.plot`, one layout per law family);
        written to `path` when given, returned either way."""
        return plot(result, path, title)

    def start_joints(self, system: "System", sim: "Simulation") -> np.ndarray:
        """The joint angles a run starts from (nq,): ``simulate.q0``, or for a held object the
        closure's solution at ``simulate.object_pose`` from that guess."""
        if not self.law.holds_object:
            return np.asarray(sim.q0, dtype=float)
        return closure(system, sim.object_pose, sim.q0)

    def start_output(self, system: "System", q0: np.ndarray) -> np.ndarray:
        """The outputs at the start (NY,), where ``simulate.offset`` and ``move`` begin: the
        tips' poses (Pinocchio), the held object's pose; force rows (``task.force``) start at
        the contact model's n_c k d(q0), negative above the surface."""
        if self.law.holds_object:
            return np.asarray(system.simulation.object_pose, dtype=float)
        if system.task.force:
            return make_plant(system).measure(np.asarray(q0, float), np.zeros(len(q0)))[0]
        return PinocchioSystem(system).output(q0)

    def report_lines(self, system: "System", result: Any) -> list[str]:
        """The law's own lines of ``mac simulate``'s report of one run (after the common ones)."""
        return []

    def metrics(self) -> tuple[Metric, ...]:
        """What a campaign measures of each run (:data:`BASE_METRICS` and the law's own)."""
        return BASE_METRICS


@lru_cache(maxsize=None)
def _harness_class(law_type: type) -> type:
    for cls in law_type.__mro__:
        name = getattr(cls, "name", "")
        if not name or not issubclass(cls, Law):
            continue
        try:
            mod = importlib.import_module(f"mac.laws.{name}.harness")
        except ModuleNotFoundError as exc:
            if exc.name != f"mac.laws.{name}.harness":
                raise
            continue
        return mod.HARNESS
    return LawHarness


def harness_of(system_or_law: "System | Law") -> LawHarness:
    """The harness of a system's law (:func:`mac.laws.law_of`) or of a law."""
    law = system_or_law if isinstance(system_or_law, Law) else law_of(system_or_law)
    return _harness_class(type(law))(law)
