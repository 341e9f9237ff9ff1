"""The keys of ``formulation: leader_follower`` (``controller.leader``, ``offset``,
``coordinator``: 001, eq. 28-31) and where its contact keys may be, read for
:class:`~mac.laws.leader_follower.LeaderFollower` when a file is described.

Loaded by the spec's hooks when a file is read, not when the registry is imported (the spec
stays light); describe is loaded by then.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ... import schema as _schema
from ...describe.controller import _lq_block
from ...describe.text import _show

if TYPE_CHECKING:
    from ...describe.reader import _Reader
    from ...describe.system import OptionsContext

__all__ = ["check_follower_contact", "read_pair"]


def read_pair(rd: "_Reader", extra: dict[str, Any], context: "OptionsContext") -> None:
    """Two arms or more, the leader named by ``controller.leader`` and every other arm its
    follower; the offset d (one entry per output of one arm, for every follower, or each
    follower's in file order: stored (k * followers,)) and the coordinator's weights (001, eq. 28-31)."""
    S = _schema.key
    arms, task, controller = context.arms, context.task, context.controller
    if len(arms) < 2:
        raise rd.fail("arms", f"controller.formulation leader_follower needs two arms or more (a leader "
                      f"and its followers); got {len(arms)}")
    names = [a.name for a in arms]
    if extra.get("leader") is None:
        raise rd.fail("controller.leader", f"leader_follower needs the leader arm's name (one of "
                      f"{', '.join(names)})")
    lead = extra["leader"]
    if not isinstance(lead, str) or lead not in names:
        raise rd.fail("controller.leader", f"expected one of the arms ({', '.join(names)}); got {_show(lead)}")
    extra["leader"] = lead
    k = {"zyx": 6, "none": 3, "planar": 3}[task.orientation]
    off = extra.get("offset")
    # one d for every follower, or each follower's, in file order (as simulate.q0 lists joints)
    nf = len(arms) - 1
    d = np.zeros(k) if off is None else rd.values(off, "controller.offset", S("controller.offset"),
                                                  tuple(dict.fromkeys((k, k * nf))))
    extra["offset"] = np.tile(d, nf) if len(d) == k else d
    co: Any = {"q": S("controller.coordinator.q").default, "r": S("controller.coordinator.r").default,
               "horizon": None}
    if "coordinator" in extra and extra["coordinator"] is None:
        co = None
    elif "coordinator" in extra:
        if extra["coordinator"] is False:
            raise rd.fail("controller.coordinator", "expected a mapping {q, r, horizon}; write "
                          "'coordinator: null' to switch the coordinator off")
        co = _lq_block(rd, extra["coordinator"], "controller.coordinator")
    extra["coordinator"] = co
    # 001 Fig. 3: the follower on the leader's measured output or on its plan; loop 3
    fol = extra.get("follower")
    extra["follower"] = "measured" if fol is None else rd.choice(fol, "controller.follower", ("measured", "plan"))
    cor = extra.get("corrector")
    if cor is False:
        raise rd.fail("controller.corrector", "expected a mapping {q, r, horizon}; write "
                      "'corrector: null' (or leave it out) to switch loop 3 off")
    cor = None if cor is None else _lq_block(rd, cor, "controller.corrector")
    if cor is not None and extra["follower"] != "plan":
        raise rd.fail("controller.corrector", "expected follower: plan with a corrector (loop 3): a "
                      "measured follower's tracking error is the relative error, which the coordinator "
                      "(loop 1) acts on; set controller.follower: plan or remove the corrector")
    extra["corrector"] = cor
    if controller.lq is not None and controller.lq.get("integral"):
        raise rd.fail("controller.lq.integral", "not for leader_follower (its follower channels, "
                      "which the coordinator's relative error drives, are of degree 2: no integral "
                      "state); remove the key")
    if controller.input != "torque" or any(a.joint_stiffness is not None for a in arms):
        raise rd.fail("controller.formulation", "leader_follower drives rigid arms by joint torques "
                      "(input: torque, no joint_stiffness)")


def check_follower_contact(rd: "_Reader", context: "OptionsContext") -> None:
    """Force outputs, planes and sensors on the follower only."""
    task, env, sensors = context.task, context.environment, context.sensors
    # 001 Fig. 3 loop 2: force feedback at the follower's hand; the leader's outputs are
    # the references' and the follower's targets, poses only
    lead = context.controller.options.leader
    for i, (arm, _) in enumerate(task.force):
        if arm == lead:
            raise rd.fail(f"task.force.{arm}", "expected force outputs on the follower only: "
                          "the leader's outputs are poses, which the follower's track (001 Fig. 3 loop 2)")
    for key, items in (("environment", env), ("sensors", sensors)):
        for i, e in enumerate(items):
            if e.arm == lead:
                raise rd.fail(f"{key}[{i}].arm", "expected the follower: with leader_follower the "
                              "force feedback is at the follower's hand (001 Fig. 3 loop 2)")
