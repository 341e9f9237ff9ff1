"""``formulation: leader_follower``: two arms as distinguished arms in leader/follower mode
(001, eq. 24-31, Fig. 3); the feedback is in :mod:`.law`."""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..options import LeaderFollowerOptions
from ..protocol import Law

if TYPE_CHECKING:
    import numpy as np  # annotations only: NumPy is loaded where it is used


class LeaderFollower(Law):
    """Two arms: the leader tracks the references, the follower the leader's measured output
    plus an offset; with measured contact wrenches too (the follower's force outputs)."""
    name = "leader_follower"
    formulation = "leader_follower"
    options = LeaderFollowerOptions
    pairs = True
    tables = ("001 Table 2",)
    summary = ("two arms: the leader tracks the references, the follower the leader's measured "
               "output plus an offset (001, eq. 24-31)")
    runtime_parts = ("runtime.inc",)  # the channel hand-off of the leader's output to the follower

    def reference_rows(self, system) -> tuple[np.ndarray, np.ndarray]:
        # both arms' tips in file order, k rows each
        import numpy as np  # not at import (mac.laws.protocol)

        k = {"zyx": 6, "none": 3, "planar": 3}[system.task.orientation]
        la = [a.name for a in system.arms].index(system.controller.options.leader)
        return np.arange(la * k, (la + 1) * k), np.arange((1 - la) * k, (2 - la) * k)

    def read_options(self, rd, extra, context):
        # controller.leader, offset, coordinator (.keys)
        from .keys import read_pair

        read_pair(rd, extra, context)
        return super().read_options(rd, extra, context)

    def check_contact(self, rd, context) -> None:
        from .keys import check_follower_contact  # force feedback at the follower's hand only

        check_follower_contact(rd, context)


LAW = LeaderFollower()
LAW_CONTACT = type("LeaderFollowerContact", (LeaderFollower,), {"contact": True})()
