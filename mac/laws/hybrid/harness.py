"""The hybrid law's part of the harness: its campaign measures the force outputs' largest error
(N), beside every law's."""
from __future__ import annotations

from ...harness.lawharness import BASE_METRICS, FORCE_METRIC, LawHarness, Metric

__all__ = ["HARNESS"]


class HybridHarness(LawHarness):
    def metrics(self) -> tuple[Metric, ...]:
        return BASE_METRICS + (FORCE_METRIC,)


HARNESS = HybridHarness
