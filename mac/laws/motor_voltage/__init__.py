"""``formulation: task_space`` with ``controller.input: voltage``: arms driven by DC motors,
armature voltages in (001, eq. 2 and 20-23); the feedback is in :mod:`.law`."""
from __future__ import annotations

from ...keys import Key
from ..task_space import TaskSpace


class MotorVoltage(TaskSpace):
    """The task-space law of voltage-driven arms (relative degree 3)."""
    name = "motor_voltage"
    actuation = "voltage"
    summary = "task_space with controller.input voltage: DC motors, armature voltages in"
    keys = TaskSpace.keys + (
        Key("sampled", "bool", "The voltage law designed for the zero-order hold it runs under: "
            "each motor's electrical dynamics discretized exactly over controller.period, the held "
            "voltage taking the current to the continuous law's value at the tick's end (back EMF "
            "along the tick included). controller.input voltage with inductance only; call the "
            "step once per controller.period; not with hold_compensation.",
            default=False, when=("input", "voltage"), example=True),
    )


LAW = MotorVoltage()
