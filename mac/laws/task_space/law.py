"""``formulation: task_space``: one or several independent arms, each tip pose an output
(001, eq. 3-6; 000, eq. 11-12 for a redundant arm's null-space term).

The engine linearizes the mechanical system after the preliminary feedback
``tau = M(q) w + C qd + G`` (feedback equivalence), which leaves ``A(x) = dy/dq`` free of M^-1;
the input map is one Newton-Euler pass with ``qdd = w`` that reuses cos/sin of q.
"""
from __future__ import annotations

from typing import Callable

import casadi as ca

from ...describe import DescribeError, System
from ...linearize import linearize, mechanical_system
from ...model import Model, rnea
from ..base import ControlLaw, sample_states

__all__ = ["build", "input_map"]


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """Linearize the arms' task-space outputs and express the feedback in (q, qd)."""
    s = model.sym
    where = system.path or "<memory>"
    if model.ny > model.nq:
        # advice that fits the file: 'none'/'planar' only help arms of 3 to 5 joints
        o, k = system.task.orientation, model.ny // len(system.arms)
        short = [a for a in system.arms if a.nq < k]
        if o == "zyx" and all(a.nq >= 3 for a in short):
            advice = "use orientation 'none' (position) or 'planar' (x, y, yaw) for arms of 3 to 5 joints"
        else:
            advice = f"orientation '{o}' has {k} outputs per arm and needs at least {k} joints in each"
        raise DescribeError(where, "task.orientation",
                            f"{model.ny} outputs for {model.nq} joints ("
                            + ", ".join(f"arm '{a.name}' has {a.nq}" for a in short)
                            + f"): the outputs cannot be decoupled; {advice}")
    H = AH = None
    if model.ny < model.nq:
        # redundant arm: damp the self-motion, H = -k qd in joint accelerations, and
        # A H = Jy (-k qd) = -k ydot, the rates lin computes for z (000, eq. 12)
        H = -float(system.controller.options.null_damping) * s.qd
        AH = -float(system.controller.options.null_damping) * s.ydot
    aff = mechanical_system(s.q, s.qd, s.M, s.bias, s.y, Jy=s.Jy, Jy_drift=s.Jy_drift, ydot=s.ydot, null=H,
                            params=model.params if model.params.n else None)
    lin = linearize(aff, sample_states(system), warn=warn)
    U, w, cs = input_map(system, model)
    return ControlLaw(s.q, s.qd, lin.A, lin.b, lin.T, lin, U=U, w=w, H=H, AH=AH,
                      aux=cs, aux_val=ca.vertcat(ca.cos(s.q), ca.sin(s.q)))


def input_map(system: System, model: Model) -> tuple[ca.SX, ca.SX, ca.SX]:
    """tau = M w + C qd + G as one Newton-Euler pass per arm with qdd = w, reusing cos/sin of
    q: returns (U, w, cs), U in (q, qd, w, cs) with cs = [cos q; sin q] (aux)."""
    s = model.sym
    n = model.nq
    w, cs = ca.SX.sym("w", n), ca.SX.sym("cs", 2 * n)
    U = []
    for a in system.arms:
        sl = model.arm_slice(a.name)
        idx = list(range(sl.start, sl.stop))
        cs_arm = ca.vertcat(cs[idx], cs[[n + i for i in idx]])
        U.append(rnea(a, s.q[sl], s.qd[sl], w[sl], system.gravity, cs=cs_arm))
    return ca.vertcat(*U), w, cs
