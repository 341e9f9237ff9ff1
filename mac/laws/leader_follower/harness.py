"""Leader/follower's part of the harness (001, eq. 24-31): its campaign measures the relative
error e_rel = y_follower - y_leader - d that the coordinator regulates, beside every law's."""
from __future__ import annotations

from ...harness.lawharness import BASE_METRICS, FORCE_METRIC, LawHarness, Metric

__all__ = ["HARNESS"]


def _relative(r) -> float | None:
    return None if getattr(r, "rel", None) is None else float(r.max_relative_error())


def _final_relative(r) -> float | None:
    # the max is the start's offset when the follower starts off it (the example's 9.8 mm):
    # the end says what the wrong model leaves
    return None if getattr(r, "rel", None) is None else float(r.final_relative_error())


class LeaderFollowerHarness(LawHarness):
    def metrics(self) -> tuple[Metric, ...]:
        # (the follower's force error with contact: the table leaves out a metric no run has)
        return BASE_METRICS + (Metric("relative", "max relative error", "mm", 1e3, "m", _relative),
                               Metric("relative_final", "final relative error", "mm", 1e3, "m", _final_relative),
                               FORCE_METRIC)


HARNESS = LeaderFollowerHarness
