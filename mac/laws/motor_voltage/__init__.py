"""``formulation: task_space`` with ``controller.input: voltage``: arms driven by DC motors,
armature voltages in (001, eq. 2 and 20-23); the feedback is in :mod:`.law`."""
from __future__ import annotations

from ..task_space import TaskSpace


class MotorVoltage(TaskSpace):
    """The task-space law of voltage-driven arms (relative degree 3)."""
    name = "motor_voltage"
    actuation = "voltage"
    summary = "task_space with controller.input voltage: DC motors, armature voltages in"


LAW = MotorVoltage()
