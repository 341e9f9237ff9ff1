"""``formulation: leader_follower``: two arms as distinguished arms in leader/follower mode
(001, eq. 24-31, Fig. 3); the feedback is in :mod:`.law`."""
from __future__ import annotations

from typing import TYPE_CHECKING

from ...keys import MAX_LENGTH, Key, Range, _lq_defaults, _lq_keys
from ..options import LeaderFollowerOptions
from ..protocol import Law

if TYPE_CHECKING:
    import numpy as np  # annotations only: NumPy is loaded where it is used


class LeaderFollower(Law):
    """Two arms or more: the leader tracks the references, every other arm (a follower) the
    leader's measured output or its plan plus its offset (001 Fig. 3); with measured contact
    wrenches too (a follower's force outputs)."""
    name = "leader_follower"
    formulation = "leader_follower"
    options = LeaderFollowerOptions
    pairs = True
    tables = ("001 Table 2",)
    keys = (
        Key("leader", "identifier", "The leader arm: it tracks the references; every other arm "
            "(a follower) tracks the leader's output plus its offset; required there.",
            example="left"),
        Key("offset", "numbers", "The constant d of the follower's target, componentwise in "
            "the output's coordinates: e_rel = y_follower - y_leader - d (001, eq. 28); with several "
            "followers one d for all, or each follower's d in file order (k numbers each).",
            unit="m, rad", sizes=("ny",), range=Range(hi=MAX_LENGTH), message_unit="",
            default_text="zeros", example=[2, 0, 0]),
        _lq_defaults(Key("coordinator", "mapping", "The optimal coordinator on the relative error "
                         "(001, eq. 29-31): an LQ loop dv = -R^-1 b' P(t) [e_rel, e_rel'] per channel; "
                         "null: the follower's PD alone.", nullable=True,
                         children=_lq_keys("[e_rel, e_rel']", "Finite horizon of the Riccati table "
                                           "(P(T) = 0)", 6.0))),
        Key("follower", "choice", "What the follower's own target is (001 Fig. 3): measured: the "
            "leader's measured output plus the offset (its rate the leader's, its acceleration the "
            "leader's v); plan: the leader's desired output (the references) plus the offset, with "
            "its derivatives, the coordinator acting on the measured relative error.",
            choices=("measured", "plan"), default="measured", example="plan"),
        Key("corrector", "mapping", "Loop 3 of 001 Fig. 3: the follower's own optimal "
            "error corrector, an LQ loop dv = -R^-1 b' P(t) [e_b, e_b'] per channel on its "
            "tracking error e_b = y_follower - y_leader,desired - d (eq. 14-16 as the "
            "leader's lq); null: none. Needs follower: plan.", nullable=True, default=None,
            default_text="null (no loop 3)",
            children=_lq_keys("[e_b, e_b']", "Finite horizon of the Riccati table (P(T) = 0)", 6.0)),
    )
    summary = ("two arms or more: the leader tracks the references, each follower the leader's "
               "measured output or plan plus its offset (001, eq. 24-31, Fig. 3)")
    runtime_parts = ("runtime.inc",)  # the channel hand-off of the leader's output to the follower

    def runtime(self, built):
        # follower: plan has its own channel part (the leader's references, loops 1 and 3);
        # measured keeps runtime.inc, so its controllers' C is unchanged
        parts = super().runtime(built)
        if not getattr(built, "follow_plan", False):
            return parts
        own = parts[2].parent
        return tuple(own / "runtime_plan.inc" if p == own / "runtime.inc" else p for p in parts)

    def reference_rows(self, system) -> tuple[np.ndarray, np.ndarray]:
        # both arms' tips in file order, k rows each
        import numpy as np  # not at import (mac.laws.protocol)

        # (the followers' rows, each arm's k in file order; y_follower - y_leader tiles the leader's)
        k = {"zyx": 6, "none": 3, "planar": 3}[system.task.orientation]
        la = [a.name for a in system.arms].index(system.controller.options.leader)
        fo = [i for i in range(len(system.arms)) if i != la]
        return np.arange(la * k, (la + 1) * k), np.concatenate([np.arange(i * k, (i + 1) * k) for i in fo])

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
#: the registry's laws of this package (mac.laws.PACKAGES): without and with contact
LAWS = (LAW, LAW_CONTACT)
