"""``formulation: task_space`` with ``joint_stiffness``: arms with elastic joints (004; the
elastic-joint model of Spong 1987), link-side motor torques in.

Per joint a spring of stiffness K couples the link angle q to the motor angle theta (link
side of the gear, theta = motor angle / G); the rotor inertia reflected through the gear is
Jr = G^2 Jm:

    M(q) qdd + C(q, qd) qd + g(q) = K (theta - q)                        (004, eq. 1)
    Jr theta_dd + K (theta - q) = u

The measured state is x = [q, qd, theta, theta_d] and every output has relative degree 4:
z = [y, y', y'', y'''].  The generalized input is the link snap w = q'''': y'''' = Jy w + b(x).
The link jet comes from the state by the link equation and its derivative,

    qdd = M^-1 (K (theta - q) - tau(q, qd, 0)),
    q''' = M^-1 (K (theta_d - qd) - D1),  D1 = dtau/dq qd + dtau/dqd qdd  (tau at q''' = 0),

with tau(q, qd, qdd) = M qdd + C qd + g the links' Newton-Euler recursion; differentiating
K (theta - q) = tau twice gives theta_dd = qdd + K^-1 d^2 tau/dt^2 and

    u = Jr (qdd + K^-1 d^2/dt^2 tau(q, qd, qdd)) + K (theta - q),

d^2 tau / dt^2 being the second directional derivative of the recursion along the jet
(q, qd, qdd, q''', w), affine in w.  The engine linearizes the raw system (M^-1 in its drift,
in MX) with fourth-order Lie derivatives and checks T, A and b at sample states.
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ...describe import DescribeError, System
from ...model import Model
from ..base import ControlLaw, sample_states
from ..jets import (engine_checked, flexible_constants, flexible_jet, inverse_dynamics, jet_derivative,
                   output_jet, trig_rates, state_names)

__all__ = ["build", "flexible_samples", "raw_flexible"]


def flexible_samples(system: System, n: int = 24, seed: int = 2) -> list[np.ndarray]:
    """Sample states [q, qd, theta, theta_d] for the engine's checks (spring deflections up to
    0.05 rad, motor rates up to 1 rad/s)."""
    rng = np.random.default_rng(seed)
    out = []
    for x0 in sample_states(system, n):
        nq = len(x0) // 2
        out.append(np.concatenate([x0, x0[:nq] + rng.uniform(-0.05, 0.05, nq), rng.uniform(-1, 1, nq)]))
    return out


def raw_flexible(model: Model, K: np.ndarray, Jr: np.ndarray) -> tuple[ca.MX, ca.MX, ca.MX]:
    """The raw system of 004 eq. 1 in MX for the engine: x' = f(x) + g(x) u."""
    n = model.nq
    xs = ca.MX.sym("x", 4 * n)
    q, qd, th, thd = xs[:n], xs[n:2 * n], xs[2 * n:3 * n], xs[3 * n:]
    spring = K * (th - q)
    qdd = ca.solve(model.functions["mass_matrix"](q), spring - model.functions["bias"](q, qd))
    f = ca.vertcat(qd, qdd, thd, -spring / Jr)
    g = ca.vertcat(ca.MX.zeros(3 * n, n), ca.MX(ca.DM(np.diag(1 / Jr))))
    return xs, f, g


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """The flexible-joint task-space law of :mod:`mac.laws.flexible_joint` (see there)."""
    where = system.path or "<memory>"
    K, Jr = flexible_constants(system)
    s, n = model.sym, model.nq
    if model.ny != n:
        raise DescribeError(where, "task.orientation", f"the flexible-joint law needs as many outputs as "
                            f"joints ({model.ny} outputs, {n} joints)")
    q, qd = s.q, s.qd
    th, thd = ca.SX.sym("theta", n), ca.SX.sym("theta_d", n)
    a, j, w, cs = ca.SX.sym("qdd", n), ca.SX.sym("q3", n), ca.SX.sym("w", n), ca.SX.sym("cs", 2 * n)
    qdd, q3 = flexible_jet(system, model, K, th, thd, inverse_dynamics(system, model, q, qd, a), a)
    ys = output_jet(model, 4, [q, qd, a, j])
    sub = lambda e: ca.substitute(ca.substitute(e, j, q3), a, qdd)
    T = ca.vec(ca.horzcat(ys[0], ys[1], sub(ys[2]), sub(ys[3])).T)  # z = [y, y', y'', y''']
    b = sub(ys[4])
    # d^2/dt^2 tau along the jet (q, qd, qdd, q''', w); cos/sin of q, qdd and q''' from lin
    tau_cs = inverse_dynamics(system, model, q, qd, a, cs)
    dcs = trig_rates(cs, qd)
    tau1 = jet_derivative(tau_cs, [q, cs, qd, a], [qd, dcs, a, j])
    tau2 = jet_derivative(tau1, [q, cs, qd, a, j], [qd, dcs, a, j, w])
    U = Jr * (a + tau2 / K) + K * (th - q)  # (004, eq. 1): theta_dd = qdd + K^-1 tau''
    aux, aux_val = ca.vertcat(cs, a, j), ca.vertcat(ca.cos(q), ca.sin(q), qdd, q3)
    xs, f_raw, g_raw = raw_flexible(model, K, Jr)
    lin = engine_checked(model, ca.vertcat(q, qd, th, thd), T, s.Jy, b, U, w, aux, aux_val, xs, f_raw, g_raw,
                         flexible_samples(system), warn)
    names = state_names(n, ("q", "qd", "theta", "theta_d"))
    return ControlLaw(q, qd, lin.A, lin.b, lin.T, lin, U=U, w=w, aux=aux, aux_val=aux_val,
                      xe=ca.vertcat(th, thd), state_names=names,
                      input_doc="link-side motor torques u (N m, N for prismatic joints)",
                      state_doc="x = [q, qd, theta, theta_d] (link angles, rad; rates, rad/s; motor "
                                "angles / G, rad; their rates, rad/s)")
