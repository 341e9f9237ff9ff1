"""``formulation: task_space`` with ``joint_stiffness``: arms with elastic joints (004),
link-side motor torques in; the feedback is in :mod:`.law`."""
from __future__ import annotations

from ..task_space import TaskSpace


class FlexibleJoint(TaskSpace):
    """The task-space law of flexible-joint arms (relative degree 4)."""
    name = "flexible_joint"
    runtime_parameters = False  # its model is built of constants (only task_space's takes them)
    joint_friction = False  # its model has no link-side friction: arms[].friction is refused
    actuation = "flexible"
    summary = "task_space with joint_stiffness: elastic joints, motor torques in"


LAW = FlexibleJoint()
