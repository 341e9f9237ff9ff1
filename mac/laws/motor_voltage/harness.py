"""The motor_voltage law's part of the harness: its campaign measures the motors' peak armature
current (A), beside every law's."""
from __future__ import annotations

from ...harness.lawharness import BASE_METRICS, CURRENT_METRIC, LawHarness, Metric

__all__ = ["HARNESS"]


class MotorVoltageHarness(LawHarness):
    def metrics(self) -> tuple[Metric, ...]:
        return BASE_METRICS + (CURRENT_METRIC,)


HARNESS = MotorVoltageHarness
