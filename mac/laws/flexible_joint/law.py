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

``controller.sampled: true`` makes U the law for the zero-order hold over the tick h =
``controller.period``.  The motor equation is linear in theta given q: per joint the deflection
d = theta - q obeys d'' = -W^2 d + u / Jr - q''(s) (W^2 = K / Jr), with the links' q''(s) =
qdd + q''' s + w s^2 / 2 over the tick (the state's jet and the law's snap).  The held u takes
the motor rate exactly to the continuous law's end-of-tick value, d'(h) = d' + h K^-1 tau'':

    u = K d + Jr qdd + (Jr / C0) [(1 - cos W h) d' + h K^-1 tau'' + C1 q''' + C2 w],

C0 = sin(W h) / W, C1 = (1 - cos W h) / W^2, C2 = (h - sin(W h) / W) / W^2 (:func:`sampled_gains`;
the continuous law as h -> 0).  Matching the deflection itself instead leaves the motor rate
off every tick and drifts (docs/laws/flexible_joint.md, "Sampled data").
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

__all__ = ["build", "flexible_samples", "raw_flexible", "sampled_gains"]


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


def sampled_gains(K: np.ndarray, Jr: np.ndarray, h: float) -> tuple[np.ndarray, ...]:
    """(A1, A2, A3, A4) per joint of the sampled law u = K d + Jr qdd + A1 d' + A2 K^-1 tau'' +
    A3 q3 + A4 w over a tick h (see the module; q3 the links' jerk): Jr / C0 times
    (1 - cos W h), h, C1, C2, from the series of sin, cos and their integrals in (W h)^2 (no
    cancellation as h -> 0).  W h must stay below pi / 2 (C0 > 0 with margin): the caller
    checks it."""
    W = np.sqrt(np.asarray(K, dtype=float) / np.asarray(Jr, dtype=float))
    y = -(W * h) ** 2
    fact = np.cumprod(np.concatenate([[1.0], np.arange(1.0, 60.0)]))  # 0!, ..., 59!

    def s(k: int) -> np.ndarray:  # sum_m (-(W h)^2)^m / (2m + k)!
        return sum(y ** m / fact[2 * m + k] for m in range(25))
    C0, one_minus_cos = h * s(1), -y * s(2)
    C1, C2 = h ** 2 * s(2), h ** 3 * s(3)
    g = np.asarray(Jr, dtype=float) / C0
    return g * one_minus_cos, g * h, g * C1, g * C2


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
    if getattr(system.controller.options, "sampled", False):
        # the held torque over controller.period (the module's docstring): T, A, b unchanged
        h = float(system.controller.options.period)
        Wh = float(np.max(np.sqrt(K / Jr))) * h
        if Wh >= np.pi / 2:
            raise DescribeError(where, "controller.sampled", "expected controller.period below pi / 2 over "
                                "the fastest motor's sqrt(K / (G^2 Jm)) (a tick that resolves the motor "
                                f"on its spring); got W h = {Wh:.3g}")
        A1, A2, A3, A4 = sampled_gains(K, Jr, h)
        U = K * (th - q) + Jr * a + A1 * (thd - qd) + A2 * tau2 / K + A3 * j + A4 * w
    names = state_names(n, ("q", "qd", "theta", "theta_d"))
    return ControlLaw(q, qd, lin.A, lin.b, lin.T, lin, U=U, w=w, aux=aux, aux_val=aux_val,
                      xe=ca.vertcat(th, thd), state_names=names,
                      input_doc="link-side motor torques u (N m, N for prismatic joints)",
                      state_doc="x = [q, qd, theta, theta_d] (link angles, rad; rates, rad/s; motor "
                                "angles / G, rad; their rates, rad/s)")
