"""``formulation: task_space`` with ``controller.input: voltage``: arms driven by DC motors,
armature voltages in (001, eq. 2 and 20-23); the feedback is in :mod:`.law`."""
from __future__ import annotations

from ...keys import Key
from ..task_space import TaskSpace


class MotorVoltage(TaskSpace):
    """The task-space law of voltage-driven arms (relative degree 3)."""
    name = "motor_voltage"
    runtime_parameters = False  # its model is built of constants (only task_space's takes them)
    joint_friction = False  # its model has no link-side friction: arms[].friction is refused
    actuation = "voltage"
    summary = "task_space with controller.input voltage: DC motors, armature voltages in"
    # controller.sampled: this law's and flexible_joint's (one key of formulation task_space;
    # describe refuses it for rigid torque-driven arms, mac.describe.system)
    keys = TaskSpace.keys + (
        Key("sampled", "bool", "The law designed for the zero-order hold it runs under, over "
            "controller.period: each motor's dynamics, linear given the links' motion, discretized "
            "exactly over the tick, the held input taking the motor's current (controller.input "
            "voltage, inductance > 0) or its rate (arms with joint_stiffness) to the continuous "
            "law's value at the tick's end. Call the step once per controller.period; not with "
            "hold_compensation.", default=False, example=True),
    )


LAW = MotorVoltage()
