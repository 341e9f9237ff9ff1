"""004's passivity-based law in the harness: its words in a run's status line, and a report
line with the Lyapunov function V of 004 Proposition 1 along the run (the rest -- free arms,
each tip pose an output, the flexible plant's lines -- is the defaults').  Holding an object
(the chain variant) the plant is the flexible closed chain's, the report adds the chain's lines
(:mod:`mac.laws.closed_chain.harness`) and the campaign the internal force error beside the
load's errors and the springs' deflection."""
from __future__ import annotations

import numpy as np

from ...harness.lawharness import BASE_METRICS, DEFLECTION_METRIC, LawHarness, Metric
from ...harness.simulate import scenario_reference
from ...model import build_model

__all__ = ["HARNESS", "INTERNAL_ERROR_METRIC", "internal_error"]


def internal_error(r) -> float | None:
    """The largest |(fx, fy)| error of arm 0's internal force against f_d over the run, N (the
    plant's internal force, from its constraint forces: the outputs after the load's pose, e
    = [x, y, yaw, fx, fy, mz]); None without those outputs."""
    e = np.asarray(r.e, dtype=float)
    if e.ndim != 2 or e.shape[1] != 6 or len(np.asarray(r.position_rows)) != 1:
        return None
    return float(np.max(np.linalg.norm(e[:, 3:5], axis=1)))


#: the chain variant's campaign metric beside the load's errors and the deflection
INTERNAL_ERROR_METRIC = Metric("internal_error", "max internal force error", "N", 1.0, "N", internal_error)


class PassivityHarness(LawHarness):
    def metrics(self) -> tuple[Metric, ...]:
        if self.law.holds_object:
            return BASE_METRICS + (INTERNAL_ERROR_METRIC, DEFLECTION_METRIC)
        return BASE_METRICS + (DEFLECTION_METRIC,)

    def report_lines(self, system, result) -> list[str]:
        """V = 1/2 s_q' M s_q + 1/2 s_m' Jr s_m + 1/2 z' K z at the start, at the end and its
        largest rise between recorded ticks, in the controller's model (the law's own function
        at the plant's states and the run's references: on a plant that differs from the model
        V is the model's, not a Lyapunov function of the plant)."""
        import casadi as ca  # CasADi: only when a run is reported

        if system.simulation is None or not len(result.t):
            return []
        lines = []
        if self.law.holds_object:
            from ..closed_chain.harness import report_lines

            lines = report_lines(system, result)
        f = self.law.build(system, build_model(system)).function()
        x = np.asarray(result.x, dtype=float)
        reference = scenario_reference(system, np.asarray(result.q[0], dtype=float), 4)
        refs = np.array([np.column_stack(reference(t)[:5]).ravel() for t in result.t])
        n = len(result.t)
        fm = f.map(n)
        st = getattr(result, "state", None)
        ns = int(f.size1_in(3))
        states = ca.DM(np.asarray(st, dtype=float).T) if st is not None and ns > 1 else ca.DM.zeros(ns, n)
        out = fm(x.T, refs.T, ca.DM.zeros(0, n), states)
        V = np.asarray(out[2 + list(f.name_out()[2:]).index("V")]).ravel()
        rise = float(np.max(np.diff(V), initial=0.0))
        return lines + [f"  Lyapunov V (004 Proposition 1, the model's): {V[0]:.3g} J at t = 0, {V[-1]:.3g} J at "
                        f"the end; largest rise between ticks {max(rise, 0.0):.3g} J"]


HARNESS = PassivityHarness
