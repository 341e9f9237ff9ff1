"""Adaptive sliding mode's part of the harness (003): the surface laws' (:mod:`mac.laws.
variable_structure.harness`), and its campaign measures how far the parameter estimates
beta_i travel from their start, the model's |alpha_i| (003 eq. 40-41)."""
from __future__ import annotations

import numpy as np

from ...harness.lawharness import Metric
from ..variable_structure.harness import SurfaceHarness

__all__ = ["HARNESS"]


def estimate_excursion(r) -> float | None:
    """max over the run and the estimates with a nonzero start of |beta_i(t) - beta_i(0)| /
    beta_i(0) (1: an estimate moved by its own size); None without the law's state.  The
    state's last entry is the force integral (:mod:`.law`), not an estimate."""
    st = getattr(r, "state", None)
    if st is None or len(st) == 0:
        return None
    beta = np.asarray(st, dtype=float)[:, :-1]
    start = beta[0]
    live = start > 0  # a parameter the model has at 0 stays within [0, bounds x 0]
    if not live.any():
        return 0.0
    return float((np.abs(beta[:, live] - start[live]) / start[live]).max())


class AdaptiveHarness(SurfaceHarness):
    def metrics(self) -> tuple[Metric, ...]:
        return super().metrics() + (Metric("estimates", "largest estimate excursion", "%", 100.0, "1",
                                           estimate_excursion),)


HARNESS = AdaptiveHarness
