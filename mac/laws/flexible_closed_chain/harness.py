"""The flexible closed chain's part of the harness: the rigid chain's report lines and campaign
metrics (:mod:`mac.laws.closed_chain.harness`), and the springs' peak deflection."""
from __future__ import annotations

from ...harness.lawharness import BASE_METRICS, DEFLECTION_METRIC, Metric
from ..closed_chain.harness import CHAIN_METRICS, ClosedChainHarness

__all__ = ["HARNESS"]


class FlexibleClosedChainHarness(ClosedChainHarness):
    def metrics(self) -> tuple[Metric, ...]:
        return BASE_METRICS + CHAIN_METRICS + (DEFLECTION_METRIC,)


HARNESS = FlexibleClosedChainHarness
