"""``formulation: task_space``: one or several independent arms, each tip pose an output
(001, eq. 3-6; 000, eq. 11-12); the feedback is in :mod:`.law`."""
from __future__ import annotations

from ..options import TaskSpaceOptions
from ..protocol import Law


class TaskSpace(Law):
    """Independent rigid arms driven by joint torques, each tip pose an output."""
    name = "task_space"
    formulation = "task_space"
    options = TaskSpaceOptions
    summary = "one or several independent arms, each tip pose an output"
    tables = ("001 Table 1",)


LAW = TaskSpace()
