"""The flexible_joint law's part of the harness: its campaign measures the springs' peak
deflection |theta - q| (mrad), beside every law's."""
from __future__ import annotations

from ...harness.lawharness import BASE_METRICS, DEFLECTION_METRIC, LawHarness, Metric

__all__ = ["HARNESS"]


class FlexibleJointHarness(LawHarness):
    def metrics(self) -> tuple[Metric, ...]:
        return BASE_METRICS + (DEFLECTION_METRIC,)


HARNESS = FlexibleJointHarness
