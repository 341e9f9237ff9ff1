"""``formulation: task_space`` with ``controller.input: voltage``: arms driven by DC motors
through gears, armature voltages in (001, eq. 2 and 20-23).

Per joint, with diagonal gear G, rotor inertia Jm, viscous friction B, torque constant kt,
back EMF ke, resistance R and inductance L:

    (M(q) + G^2 Jm) qdd + C(q, qd) qd + g(q) + G^2 B qd = G kt i         (001, eq. 1-2)
    L di/dt = u - R i - ke G qd

With L > 0 the measured state is x = [q, qd, i] and every output has relative degree 3 (001,
eq. 20: alpha, beta and T from third-order Lie derivatives; z = [y, y', y'']).  The generalized
input is the joint jerk w = q''': y''' = Jy w + b(x), and the input map differentiates the
inverse dynamics once along the jet, ``G kt di/dt = d/dt tau(q, qd, qdd)``, so

    u = L (G kt)^-1 [dtau/dq qd + dtau/dqd qdd + Mt w] + R i + ke G qd,

with qdd = Mt^-1 (G kt i - tau(q, qd, 0)) from one LDL' of Mt = M + G^2 Jm.  With L = 0 (every
joint) the current is algebraic, i = (u - ke G qd) / R: relative degree 2, x = [q, qd], and
``u = R (G kt)^-1 tau(q, qd, w) + ke G qd`` (001, eq. 2-3: the E matrix is R^-1 G kt).

The engine linearizes the raw system (M^-1 in its drift, in MX: evaluated, never emitted) and
checks T, A and b of this closed form at sample states.

``controller.sampled: true`` (with inductance) makes U the law for the zero-order hold it runs
under, over the tick h = ``controller.period``: the electrical dynamics are linear per joint, so
with a = R / L and qd(s) = qd + qdd s over the tick (qdd of the measured state), the held u
brings the current exactly to the continuous law's i + h di/dt at the tick's end,

    i(h) = e^{-a h} i + (1 - e^{-a h}) (u - ke G qd) / R - (ke G qdd / L) int_0^h e^{-a (h - s)} s ds,

    u = R h / (1 - e^{-a h}) (G kt)^-1 dtau/dt + R i + ke G (qd + c qdd),  c = h / (1 - e^{-a h}) - 1 / a

(:func:`sampled_gains`; the continuous law is the limit h -> 0: R h / (1 - e^{-a h}) -> L,
c -> h / 2, the back EMF at the tick's middle).  T, A and b are the continuous law's, checked
as without the key (docs/laws/motor_voltage.md, "Sampled data").
"""
from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from ...describe import DescribeError, System
from ...model import Model
from ..base import ControlLaw, sample_states
from ..jets import (block_solve, engine_checked, inverse_dynamics, jet_derivative, motor_arrays, output_jet,
                   trig_rates, state_names)

__all__ = ["build", "motor_constants", "sampled_gains"]


def motor_constants(system: System) -> dict[str, np.ndarray]:
    """G, Jm, B, kt, ke, R, L stacked over the arms' joints, checked complete."""
    m = motor_arrays(system)
    where = system.path or "<memory>"
    missing = [k for k, v in m.items() if v is None]
    if missing:
        raise DescribeError(where, "arms[].motors", "controller.input: voltage needs every arm's motors with "
                            + ", ".join(missing))
    for a in system.arms:
        if any(j.armature for j in a.joints):
            raise DescribeError(where, "arms[].armature", f"arm '{a.name}' has an armature: with motors the "
                                "rotor inertia is the motors' G^2 Jm (it would count twice)")
    L = m["inductance"]
    if np.any(L > 0) and np.any(L == 0):
        raise DescribeError(where, "arms[].motors.inductance", "expected every joint's inductance > 0 (the "
                            "third-order model) or every one 0 (the current algebraic); got both")
    return m


def sampled_gains(R: np.ndarray, L: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(L_h, c) of the sampled law over a tick h (s), per joint: the held u = L_h (G kt)^-1 dtau/dt
    + R i + ke G (qd + c qdd) makes the current's end-of-tick value i + h di/dt exactly (see the
    module).  L_h = R h / (1 - e^{-a h}) = L / phi_1(-a h) and c = h / (1 - e^{-a h}) - 1 / a =
    h phi_2(-a h) / phi_1(-a h), a = R / L, with phi_1(z) = (e^z - 1) / z, phi_2(z) = (phi_1(z) -
    1) / z summed as their series where |z| is small (no cancellation as h -> 0)."""
    z = -np.asarray(R, dtype=float) / np.asarray(L, dtype=float) * h
    small = np.abs(z) < 0.5
    k = np.arange(24)
    fact = np.cumprod(np.concatenate([[1.0], np.arange(1.0, 26.0)]))  # 0!, 1!, ..., 25!
    zs = np.where(small, z, 0.0)[:, None] ** k
    phi1 = np.where(small, (zs / fact[k + 1]).sum(axis=1), np.expm1(z) / np.where(small, 1.0, z))
    phi2 = np.where(small, (zs / fact[k + 2]).sum(axis=1), (phi1 - 1) / np.where(small, 1.0, z))
    return np.asarray(L, dtype=float) / phi1, h * phi2 / phi1


def build(system: System, model: Model, warn: Callable[[str], None] | None = None) -> ControlLaw:
    """The voltage-driven task-space law of :mod:`mac.laws.motor_voltage` (see there)."""
    where = system.path or "<memory>"
    mc = motor_constants(system)
    G, Jm, B, kt, ke, R, L = (mc[k] for k in ("gear", "rotor_inertia", "viscous", "torque_constant",
                                              "back_emf", "resistance", "inductance"))
    s, n = model.sym, model.nq
    if model.ny != n:
        raise DescribeError(where, "task.orientation", f"the voltage law needs as many outputs as joints "
                            f"({model.ny} outputs, {n} joints)")
    q, qd = s.q, s.qd
    Gkt, GJ, GB = G * kt, G ** 2 * Jm, G ** 2 * B
    w, cs, a = ca.SX.sym("w", n), ca.SX.sym("cs", 2 * n), ca.SX.sym("qdd", n)
    Mt = s.M + ca.diag(ca.DM(GJ))
    # tau(q, qd, qdd) of the rigid motor-link system, with cos/sin of q as symbols for u
    tau_cs = inverse_dynamics(system, model, q, qd, a, cs) + GJ * a + GB * qd
    tau0 = s.bias + GB * qd  # tau at qdd = 0
    rng = np.random.default_rng(1)
    # the raw system in MX for the engine: M^-1 appears only there
    Mf, bf = model.functions["mass_matrix"], model.functions["bias"]
    if np.all(L == 0):
        if getattr(system.controller.options, "sampled", False):
            raise DescribeError(where, "controller.sampled", "expected motors with inductance > 0: with "
                                "every inductance 0 the current is algebraic and there is no electrical "
                                "state to discretize (remove the key)")
        # (001, eq. 2-3) the current is algebraic: Mt qdd + tau0 + G kt ke G qd / R = G kt u / R
        xs = ca.MX.sym("x", 2 * n)
        qm, qdm = xs[:n], xs[n:]
        Mtm = Mf(qm) + ca.diag(ca.DM(GJ))
        drift = ca.solve(Mtm, -(bf(qm, qdm) + GB * qdm + Gkt * ke * G / R * qdm))
        f_raw = ca.vertcat(qdm, drift)
        g_raw = ca.vertcat(ca.MX.zeros(n, n), ca.solve(Mtm, ca.MX(ca.DM(np.diag(Gkt / R)))))
        T = ca.vec(ca.horzcat(s.y, s.ydot).T)
        U = R / Gkt * inverse_dynamics(system, model, q, qd, w, cs) + R / Gkt * (GJ * w + GB * qd) + ke * G * qd
        aux, aux_val = cs, ca.vertcat(ca.cos(q), ca.sin(q))
        lin = engine_checked(model, ca.vertcat(q, qd), T, s.Jy, s.Jy_drift, U, w, aux, aux_val, xs, f_raw, g_raw,
                             sample_states(system), warn)
        return ControlLaw(q, qd, lin.A, lin.b, lin.T, lin, U=U, w=w, aux=aux, aux_val=aux_val,
                          input_doc="armature voltages u (V), one per joint",
                          state_doc="x = [q, qd] (rad; rad/s): the motors' inductance is 0")
    i = ca.SX.sym("i", n)
    qdd = block_solve(model, system, Mt, Gkt * i - tau0)  # (001, eq. 1-2)
    ys = output_jet(model, 3, [q, qd, a])
    sub = lambda e: ca.substitute(e, a, qdd)
    T = ca.vec(ca.horzcat(ys[0], ys[1], sub(ys[2])).T)  # z = [y, y', y''] per output (001, eq. 20)
    b = sub(ys[3])
    # G kt di/dt = d/dt tau(q, qd, qdd), qddd = w; cos/sin of q and qdd come from lin
    tau_dot = jet_derivative(tau_cs, [q, cs, qd, a], [qd, trig_rates(cs, qd), a, w])
    U = L / Gkt * tau_dot + R * i + ke * G * qd
    aux, aux_val = ca.vertcat(cs, a), ca.vertcat(ca.cos(q), ca.sin(q), qdd)
    xs = ca.MX.sym("x", 3 * n)
    qm, qdm, im = xs[:n], xs[n:2 * n], xs[2 * n:]
    Mtm = Mf(qm) + ca.diag(ca.DM(GJ))
    f_raw = ca.vertcat(qdm, ca.solve(Mtm, Gkt * im - bf(qm, qdm) - GB * qdm), (-R * im - ke * G * qdm) / L)
    g_raw = ca.vertcat(ca.MX.zeros(2 * n, n), ca.MX(ca.DM(np.diag(1 / L))))
    samples = [np.concatenate([x0, rng.uniform(-2, 2, n)]) for x0 in sample_states(system)]
    lin = engine_checked(model, ca.vertcat(q, qd, i), T, s.Jy, b, U, w, aux, aux_val, xs, f_raw, g_raw, samples, warn)
    if getattr(system.controller.options, "sampled", False):
        # the held voltage over controller.period (the module's docstring): T, A, b unchanged
        Lh, c = sampled_gains(R, L, float(system.controller.options.period))
        U = Lh / Gkt * tau_dot + R * i + ke * G * (qd + c * a)
    names = state_names(n, ("q", "qd", "i"))
    return ControlLaw(q, qd, lin.A, lin.b, lin.T, lin, U=U, w=w, aux=aux, aux_val=aux_val, xe=i,
                      state_names=names, input_doc="armature voltages u (V), one per joint",
                      state_doc="x = [q, qd, i] (rad; rad/s; motor currents, A)")
