"""``formulation: leader_follower``: two arms as distinguished arms in leader/follower mode
(001, "coordinated control of distinguished arms", eq. 24-31, Fig. 3 loops 1 and 2).

Each arm is linearized and decoupled on its own, exactly as ``task_space`` does it: after the
nonlinear feedback every output of arm a (the leader) and of arm b (the follower) is a double
integrator ``y'' = v`` (eq. 24-26).  Both are stabilized by the same PD gains (eq. 27).  The
leader tracks the planned trajectory with its PD and LQ loops; the follower's target is the
leader's *measured* output plus the constant offset d (eq. 28), so the relative error
``e = y_b - y_a - d`` obeys ``e'' = v_b - v_a`` (eq. 29), and the optimal coordinator
``dv_b = -R^-1 b' P(t) [e, e']`` (eq. 30-31; P(T) = S = 0, or the steady state) acts on the
PD-closed relative-error channel like the single arm's LQ correction.  The runtime computes
the leader's v first and hands it to the follower's channels (``ControlLaw.follow``).

With ``task.force`` on the follower (loop 2 of Fig. 3), its force axis is the hybrid law's
contact-force output (:mod:`mac.laws.hybrid`, measured at its wrist) with the constant
target of its offset entry (N); the surface may be one the leader holds (``held_by``), the
two arms then one decoupling block.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ...describe import System
from ...model import Model
from ...schema import FORCE_AXES
from ..hybrid import law as hybrid
from ..task_space import law as task_space
from ..base import ControlLaw, LQTable

__all__ = ["build", "channels", "lq_tables"]


def channels(system: System) -> tuple[np.ndarray, np.ndarray]:
    """``follow`` and ``offset`` of :class:`~mac.laws.base.ControlLaw` (NV,): -1 on the
    leader's channels, -2 on a follower's force output, else the leader channel a follower
    channel tracks; and each follower channel's offset d (N on a force output)."""
    o = system.controller.options
    k = {"zyx": 6, "none": 3, "planar": 3}[system.task.orientation]
    names = [a.name for a in system.arms]
    la = names.index(o.leader)
    follow = np.full(k * len(names), -1, dtype=int)
    offset = np.zeros(k * len(names))
    j = 0  # the follower's index: its block of the offset (k * followers,)
    for i, name in enumerate(names):
        if i != la:
            follow[i * k:(i + 1) * k] = np.arange(la * k, (la + 1) * k)
            offset[i * k:(i + 1) * k] = o.offset[j * k:(j + 1) * k]
            j += 1
            ax = system.task.force_axis(name)
            if ax is not None:
                follow[i * k + FORCE_AXES.index(ax)] = -2
    return follow, offset


def lq_tables(system: System, plan: bool) -> list[LQTable]:
    """The follower channels' LQ tables: the optimal coordinator on [e_rel, e_rel'] (loop 1,
    001 eq. 30-31; zeros without one), and with ``follower: plan`` (`plan`) loop 3 of Fig. 3,
    the follower's own corrector on [e_b, e_b'] (``MAC_C3_ON`` 0 and zeros without one)."""
    o = system.controller.options
    co = LQTable("CO", o.coordinator)  # described by the follower block's comment before it
    if not plan:
        return [co]
    return [co, LQTable("C3", o.corrector, switch=True,
                        doc="follower: plan, loop 3 of 001 Fig. 3: the follower's own LQ corrector R^-1 b' P(t)\n"
                            "on [e_b, e_b'], rows in time (zeros: off)")]


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """Both arms' task-space laws (the hybrid law with a follower's force output or sensor;
    one decoupling block each unless a surface couples them) and the follower's channels."""
    contact = bool(system.task.force or system.sensors)
    law = (hybrid if contact else task_space).build(system, model, warn)
    law.follow, law.offset = channels(system)
    law.follow_plan = system.controller.options.follower == "plan"  # 001 Fig. 3
    law.lq_tables = lq_tables(system, law.follow_plan)
    return law
