"""``formulation: task_space`` with ``task.force`` or wrist ``sensors``: hybrid
position/force outputs (001, eq. 17-19; 000 sec. 4); the feedback is in :mod:`.law`."""
from __future__ import annotations

from ..task_space import TaskSpace


class Hybrid(TaskSpace):
    """The task-space law with measured contact wrenches."""
    name = "hybrid"
    runtime_parameters = False  # its model is built of constants (only task_space's takes them)
    contact = True
    summary = "task_space with task.force or sensors: mixed pose/force outputs"


LAW = Hybrid()
