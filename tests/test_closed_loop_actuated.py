"""Closed loop of the actuated single-arm laws on the Pinocchio plants (compiles C): the
exactness proofs of issue 11, section 4.

The plant equals the model (perturbation 0), the controller runs at every RK4 stage
(rate=None, dt = 1 ms) and the output error is measured with Pinocchio's kinematics by the
harness.  From rest in a consistent state (qd = 0 and the motors' jet at rest: the holding
current i0 = g(q0) / (G kt), or the springs' holding deflection theta0 = q0 + K^-1 g(q0),
theta_d0 = 0) every derivative of the output starts at 0, so with a constant reference
y_d = y(q0) + delta the linearized channel e^(r) + a_{r-1} e^(r-1) + ... + a0 e = 0 gives
the error e(t) = -delta p(t) exactly; with zeta = 1 the channel polynomial is (s + wn)^r and

    r = 2:  p = (1 + wn t) exp(-wn t)
    r = 3:  p = (1 + wn t + (wn t)^2 / 2) exp(-wn t)
    r = 4:  p = (1 + wn t + (wn t)^2 / 2 + (wn t)^3 / 6) exp(-wn t).

RK4 at dt = 1 ms on these channels is exact to about (wn dt)^4 = 1e-8 per unit time; the
measured deviations are 1.1e-10 of delta (6.7e-12 at dt = 0.5 ms: RK4's dt^4) for the voltage
laws, and 1.1e-10 (UR5) and 1.0e-8 (PUMA 560) for the flexible ones, where the rounding of
the stiff springs sets the floor, not dt (see PUMA_FLEX_Q0); benchmarks/third_order_response.py
plots the third-order PUMA's.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm

import mac
from mac.design import RestToRest, design_channel
from mac.harness.plants import make_plant
from mac.harness.reference import PinocchioSystem
from mac.harness.simulate import simulate, wrap_angles
from mac.model import output_layout

from conftest import EXAMPLES
from rk4_order import rk4_response

#: the initial output offset, m (x, y, z) and rad (yaw, pitch, roll)
DELTA = np.array([0.02, -0.015, 0.01, 0.03, -0.02, 0.025])
#: tests/test_closed_loop.py's joint states (sigma_min / sigma_max of dy/dq 0.13 and 0.17)
PUMA_Q0 = [0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, np.pi / 2]
UR5_Q0 = [0.3, -1.2, 1.5, -0.8, 1.2, 0.4]
#: the flexible PUMA starts nearer q = 0 (conditioning 0.075): its wrist springs (K = 5e3 N m/rad)
#: on the wrist links' small inertias amplify the rounding of K (theta - q), which grows with
#: |q| (its ulp); at PUMA_Q0 the pitch deviates by 2.3e-7 of delta, at every dt (2, 1, 0.5 ms:
#: not the integrator), ten times more with K x 10, 3e-6 with the wrist angles shifted by
#: 16 pi (the same geometry); here 1e-8.
PUMA_FLEX_Q0 = [0.1, 0.5, -0.5, 0.2, 0.6, 0.3]
QUIET = dict(log=lambda m: None)


def load(example: str, *, lq: bool = False, poles=None, inductance=None) -> mac.System:
    """An example system with its LQ corrector off (unless `lq`), explicit `poles`, or every
    motor's inductance replaced by `inductance` (0: the current algebraic, r = 2)."""
    s = mac.load_system(EXAMPLES / f"{example}.yaml")
    c = s.controller if lq else dataclasses.replace(s.controller, lq=None)
    if poles is not None:
        c = dataclasses.replace(c, poles=tuple(poles))
    s = dataclasses.replace(s, controller=c)
    if inductance is not None:
        arms = tuple(dataclasses.replace(a, motors=dataclasses.replace(
            a.motors, inductance=np.full_like(np.asarray(a.motors.inductance, float), inductance)))
            for a in s.arms)
        s = dataclasses.replace(s, arms=arms)
    return s


_BUILT: dict = {}


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    """build(key, system) -> the compiled controller, once per key in this module."""
    def get(key: str, system: mac.System):
        if key not in _BUILT:
            _BUILT[key] = mac.compile(system, tmp_path_factory.mktemp(key) / "out", **QUIET)
        return _BUILT[key]
    yield get
    _BUILT.clear()


def rest_state(system: mac.System, q0: np.ndarray, nx: int) -> np.ndarray:
    """The consistent state at rest, from the links' gravity alone (Pinocchio): [q0, 0, i0]
    with G kt i0 = g(q0) (voltage), [q0, 0] (L = 0), [q0, 0, q0 + K^-1 g(q0), 0] (flexible)."""
    n = len(q0)
    g = PinocchioSystem(system).gravity(q0)
    if nx == 2 * n:
        return np.r_[q0, np.zeros(n)]
    m = system.arms[0].motors
    if nx == 3 * n:
        return np.r_[q0, np.zeros(n), g / (np.asarray(m.gear, float) * np.asarray(m.torque_constant, float))]
    K = np.broadcast_to(np.asarray(system.arms[0].joint_stiffness, float), (n,))
    return np.r_[q0, np.zeros(n), q0 + g / K, np.zeros(n)]


def offset_run(ctrl, system, q0, duration=1.0):
    """The offset case: constant y_d = y(q0) + DELTA from the consistent rest state."""
    q0 = np.asarray(q0, float)
    r = max(ctrl.relative_degree)
    yd = PinocchioSystem(system).output(q0) + DELTA
    rows = [yd] + [np.zeros_like(yd)] * r
    x0 = rest_state(system, q0, ctrl.nx)
    return simulate(ctrl, system, lambda t: rows, q0, duration=duration, dt=1e-3, rate=None, x0=x0)


def designed(t: np.ndarray, wn: float, r: int) -> np.ndarray:
    """p(t) of the module docstring: sum_{k < r} (wn t)^k / k! exp(-wn t)."""
    x = wn * t
    return sum(x ** k / math.factorial(k) for k in range(r)) * np.exp(-x)


def companion(poles) -> np.ndarray:
    """A of the channel [e, ..., e^(r-1)]' = A [e, ..., e^(r-1)] with characteristic
    polynomial prod(s - p_k)."""
    c = np.real(np.poly(poles))            # s^r + c1 s^(r-1) + ... + cr
    r = len(poles)
    A = np.zeros((r, r))
    A[:-1, 1:] = np.eye(r - 1)
    A[-1] = -c[1:][::-1]                   # e^(r) = -cr e - ... - c1 e^(r-1)
    return A


def rk4_designed(res, A) -> np.ndarray:
    """-delta p(t) per output as RK4 at the run's dt integrates the channel A (the law
    linearizes exactly at every stage, so its distance from the exact p is RK4's own error)."""
    x0 = np.zeros(len(A))
    return np.array([rk4_response(A, np.r_[-d, x0[1:]], res.t[1] - res.t[0], res.t) for d in DELTA]).T


def roundoff_bound(system, q0, res, A) -> np.ndarray:
    """Per output, what round-off can add over the run (to the run's distance from the
    RK4-integrated response, or to the error of an exact feedforward):

    * every step leaves each joint off by a rounding of the largest state (eps/2 of max|q|,
      which the law's sums mix into all joints; twice that for the margin: eps); output i sees
      a joint offset through |J_i|_1 (Pinocchio's dy/dq at q0), and the channel gives it back
      at most once (p(t) <= 1): N eps max|q| |J_i|_1 over N steps;
    * with joint springs, every evaluation of K (theta - q) loses an ulp of theta and of q
      (eps max(|theta|, |q|) of K), an acceleration |J M^-1| K eps max(|theta|, |q|) on the
      outputs (M, J from Pinocchio at q0) that enters the channel at e' (y'' = J q'' + ...):
      at most that rate times the L1 norm of the channel's response to a unit e' (RK4's).
    """
    eps, n = np.finfo(float).eps, len(q0)
    q0 = np.asarray(q0, float)
    pin = PinocchioSystem(system)
    J, _ = pin.output_jacobian_and_drift(q0, np.zeros(n))
    N, dt = len(res.t) - 1, res.t[1] - res.t[0]
    bound = N * eps * np.abs(res.q).max() * np.abs(J).sum(axis=1)
    if res.theta is not None:
        K = np.broadcast_to(np.asarray(system.arms[0].joint_stiffness, float), (n,))
        rate = np.abs(J @ np.linalg.inv(pin.mass_matrix(q0))) @ (
            K * eps * np.maximum(np.abs(res.theta), np.abs(res.q)).max(axis=0))
        kick = np.zeros(len(A))
        kick[1] = 1.0
        bound = bound + rate * np.abs(rk4_response(A, kick, dt, res.t)).sum() * dt
    return bound


EXACT = [  # (id, example, q0, inductance override, relative degree)
    ("puma560_voltage", "puma560_voltage", PUMA_Q0, None, 3),
    ("ur5_voltage", "ur5_voltage", UR5_Q0, None, 3),
    ("ur5_flexible", "ur5_flexible", UR5_Q0, None, 4),
    ("puma560_flexible", "puma560_flexible", PUMA_FLEX_Q0, None, 4),
    ("puma560_voltage_L0", "puma560_voltage", PUMA_Q0, 0.0, 2),
]


@pytest.mark.parametrize("key, example, q0, inductance, r", EXACT, ids=[c[0] for c in EXACT])
@pytest.mark.exactness("motor_voltage", "flexible_joint")
def test_error_follows_the_designed_response(build, key, example, q0, inductance, r):
    """Exact plant, LQ off: every output's error is -delta p(t) of its relative degree as RK4
    integrates it, to round-off (roundoff_bound), status 0 throughout."""
    system = load(example, inductance=inductance)
    ctrl = build(key, system)
    assert ctrl.relative_degree == (r,) * 6
    assert ctrl.nx == {2: 12, 3: 18, 4: 24}[r]
    # the harness's default start (plants.initial_state at qd0 = 0) is this consistent state
    n = len(q0)
    # both are g(q0) from Pinocchio's recursion divided by G kt (or K): a few ulp of the state
    # at most (8 eps max|x|) if the two routes' recursions round differently; measured equal
    x_rest = rest_state(system, np.asarray(q0, float), ctrl.nx)
    np.testing.assert_allclose(make_plant(system).initial_state(np.asarray(q0, float), np.zeros(n)),
                               x_rest, rtol=0, atol=8 * np.finfo(float).eps * np.abs(x_rest).max())
    res = offset_run(ctrl, system, q0)
    # the consistent start: the output's derivatives are 0 (y' from Pinocchio; y'', y''' via z);
    # y' = Jy qd with qd = 0 is exactly 0 (measured 0)
    assert np.all(res.ed[0] == 0), res.ed[0]
    assert set(res.status.tolist()) == {0}
    # the designed response as RK4 integrates it; the exact -delta p(t) is 1.1e-10 (r = 3),
    # 9.7e-11 (r = 2), 4.5e-11 (r = 4) of delta from it, RK4's own error, computed
    A = companion([-system.controller.omega_n] * r)
    off = np.abs(res.e - rk4_designed(res, A)).max(axis=0)
    # what is left is round-off (roundoff_bound): measured 9e-15 .. 7.2e-13 for the voltage
    # laws against bounds 2.6e-13 .. 2.1e-12 (at most 0.59 of them); the flexible UR5
    # 1.9e-13 .. 2.1e-12 against 5.1e-13 .. 3.6e-12 (0.61), the flexible PUMA (its springs'
    # rounding) 3.2e-14 .. 3.0e-10 against 1.3e-13 .. 5.9e-10 (0.88, its z)
    bound = roundoff_bound(system, q0, res, A)
    assert np.all(off < bound), (off, bound)
    # and the response really moved: the error at 1 s is delta p(1) (0.28 % of delta for
    # r = 3, 1.0 % for r = 4, 0.05 % for r = 2), within twice that
    p1 = designed(np.array([1.0]), system.controller.omega_n, r)[0]
    assert np.all(np.abs(res.e[-1]) < 2 * p1 * np.abs(DELTA)), (res.e[-1], p1)


def poles_response(t: np.ndarray, poles) -> np.ndarray:
    """The solution of the channel ODE prod(d/dt - p_k) e = 0 from e(0) = 1, e'(0) = ... = 0:
    the first entry of expm(A t) e_1, A the companion matrix of the pole polynomial."""
    c = np.real(np.poly(poles))            # s^r + c1 s^(r-1) + ... + cr
    r = len(poles)
    A = np.zeros((r, r))
    A[:-1, 1:] = np.eye(r - 1)
    A[-1] = -c[1:][::-1]                   # e^(r) = -cr e - ... - c1 e^(r-1)
    x0 = np.zeros(r)
    x0[0] = 1.0
    return np.array([(expm(A * tk) @ x0)[0] for tk in t])


def test_explicit_poles_response(build):
    """controller.poles = (-8, -10, -12) on the third-order PUMA: the error from rest is the
    analytic response of (s + 8)(s + 10)(s + 12), computed with scipy's matrix exponential."""
    poles = (-8.0, -10.0, -12.0)
    system = load("puma560_voltage", poles=poles)
    assert system.controller.poles == poles
    ctrl = build("puma560_voltage_poles", system)
    res = offset_run(ctrl, system, PUMA_Q0)
    assert set(res.status.tolist()) == {0}
    p = poles_response(res.t, poles)
    # the analytic response is not the zeta = 1 one (so the poles reached the controller)
    assert np.abs(p - designed(res.t, 10.0, 3)).max() > 1e-2
    # the response as RK4 integrates it (1.0e-10 of delta from the exact one), to round-off
    # (roundoff_bound: measured 5.4e-14 .. 6.7e-13 against 3.5e-13 .. 2.1e-12, 0.55 of them)
    A = companion(poles)
    off = np.abs(res.e - rk4_designed(res, A)).max(axis=0)
    bound = roundoff_bound(system, PUMA_Q0, res, A)
    assert np.all(off < bound), (off, bound)


TRACK = [("puma560_voltage", PUMA_Q0, 3), ("ur5_flexible", UR5_Q0, 4)]


@pytest.mark.parametrize("example, q0, r", TRACK, ids=[c[0] for c in TRACK])
def test_rest_to_rest_tracking_with_lq(build, example, q0, r):
    """LQ loop on, exact plant, a rest-to-rest move of order r (y_d^(r) continuous) from the
    rest output: the feedforward with r derivatives of the reference is exact, so the error
    stays at RK4's level (computed from a run at dt / 2) and round-off's."""
    system = load(example, lq=True)
    assert system.controller.lq is not None
    ctrl = build(f"{example}_lq", system)
    q0 = np.asarray(q0, float)
    y0 = PinocchioSystem(system).output(q0)
    move = np.array([0.06, -0.04, 0.05, 0.15, -0.1, 0.12])
    ref = RestToRest(y0, y0 + move, 0.1, 0.9, order=r)
    run = lambda dt: simulate(ctrl, system, lambda t: list(ref.at(t)), q0, duration=1.0, dt=dt,
                              rate=None, x0=rest_state(system, q0, ctrl.nx))
    res, half = run(1e-3), run(5e-4)
    assert set(res.status.tolist()) == {0}
    # the move happened: past its end (0.9 s) the reference is y0 + move, as computed (measured
    # bit-equal; an ulp of it allowed)
    np.testing.assert_allclose(res.yd[-1], y0 + move, rtol=np.finfo(float).eps, atol=0)
    # the law keeps e' = A e at every stage from e = 0, so what the run shows is RK4's error in
    # the plant's nonlinear coordinates, which halving dt divides by 16 (Richardson: 16/15 of
    # the change), and round-off (roundoff_bound, for both runs): |e| <= 16/15 |e - e_half|
    # + (1 + 16/15) R + 16/15 R_half.  Measured: the PUMA's 7.1e-13 .. 3.1e-12 is RK4's
    # (1.9e-13 at 0.5 ms), 0.55 of the bound at most; the flexible UR5's 9.1e-13 .. 4.5e-12
    # is its springs' rounding (1.1e-11 at 0.5 ms), 0.43 of the bound at most
    ch = design_channel(r, system.controller.zeta, system.controller.omega_n, system.controller.lq)
    A = ch.A_cl - np.outer(np.eye(r)[-1], ch.lq_gain[0])
    rich = 16 / 15 * np.abs(res.e - half.e[::2]).max(axis=0)
    bound = rich + (1 + 16 / 15) * roundoff_bound(system, q0, res, A) + 16 / 15 * roundoff_bound(system, q0, half, A)
    e = np.abs(res.e).max(axis=0)
    assert np.all(e < bound), (e, bound)
    # y' likewise, its round-off wn times the position's (the channel turns an offset into a
    # rate at most wn |p'| <= wn): measured 8.3e-11 .. 3.1e-10 (the PUMA, RK4's: 0.89 of the
    # bound at most), 1.5e-11 .. 5.6e-11 (the flexible UR5: 0.41)
    rich_d = 16 / 15 * np.abs(res.ed - half.ed[::2]).max(axis=0)
    bound_d = rich_d + system.controller.omega_n * (bound - rich)
    ed = np.abs(res.ed).max(axis=0)
    assert np.all(ed < bound_d), (ed, bound_d)


FEEDBACK = [("puma560_voltage", PUMA_Q0), ("ur5_voltage", UR5_Q0), ("ur5_flexible", UR5_Q0),
            ("puma560_flexible", PUMA_FLEX_Q0)]


def jet_step(plant, x: np.ndarray) -> float:
    """output_jet's central-difference step, 1e-4 / max|f| (f the plant's vector field at x, u = 0)."""
    f = plant.derivative(plant.initial_state(None, None, x), np.zeros(plant.nq))
    return 1e-4 / max(1.0, np.abs(f).max())


def output_jet(system, x: np.ndarray, r: int, h_scale: float = 1.0) -> np.ndarray:
    """(ny, r): y, y', ..., y^(r-1) at the plant state x, from Pinocchio alone: y and
    y' = Jy qd from the harness's kinematics, y'' = Jy qdd + (dJy/dt) qd with qdd the plant's
    forward dynamics (aba), y''' (flexible joints) by central differences of y''(x) along the
    plant's vector field (y'' does not depend on the input: relative degree 4), step
    h_scale x jet_step."""
    plant = make_plant(system)
    n = plant.nq
    s = plant.initial_state(None, None, x)
    u0 = np.zeros(n)

    def y2(s_):
        q, qd = plant.links(s_)
        Jy, drift = plant.output_jacobian_and_drift(q, qd)
        return Jy @ plant.derivative(s_, u0)[n:2 * n] + drift

    y, yd = plant.measure_state(s)
    jet = [y, yd, y2(s)]
    if r == 4:
        f = plant.derivative(s, u0)
        h = h_scale * jet_step(plant, x)
        jet.append((y2(plant.advance(s, h * f)) - y2(plant.advance(s, -h * f))) / (2 * h))
    return np.column_stack(jet[:r])


def drift_b(system, x: np.ndarray, r: int) -> np.ndarray:
    """b of y^(r) = Jy w + b at x (w = q^(r), the law's generalized input), from Pinocchio
    alone: y'' = Jy qdd + (dJy/dt) qd differentiated r - 2 times along the joint jet with
    w = 0, by central differences (qdd, and q''' with springs, from the plant's vector field,
    which the input reaches only at q^(r)).  A scale for round-off: its few digits suffice."""
    plant = make_plant(system)
    n = plant.nq
    s = plant.initial_state(None, None, x)
    u0 = np.zeros(n)
    f = plant.derivative(s, u0)
    q, qd, qdd = x[:n], x[n:2 * n], f[n:2 * n]
    q3 = np.zeros(n)
    if r == 4:
        h = jet_step(plant, x)
        q3 = (plant.derivative(plant.advance(s, h * f), u0)[n:2 * n]
              - plant.derivative(plant.advance(s, -h * f), u0)[n:2 * n]) / (2 * h)

    def y2(t):
        Jy, drift = plant.output_jacobian_and_drift(q + qd * t + qdd * t ** 2 / 2 + q3 * t ** 3 / 6,
                                                    qd + qdd * t + q3 * t ** 2 / 2)
        return Jy @ (qdd + q3 * t) + drift

    h = 1e-3 / max(1.0, np.abs(np.r_[qd, qdd, q3]).max())
    if r == 3:
        return (y2(h) - y2(-h)) / (2 * h)
    return (y2(h) - 2 * y2(0.0) + y2(-h)) / h ** 2


def y2_rounding(system, x: np.ndarray) -> np.ndarray:
    """Per output, what rounding the state adds to output_jet's y'' (Pinocchio, u = 0): with
    springs each of theta and q is off by an ulp in the advanced state (eps max(|theta|, |q|)),
    K (theta - q) by K eps max(|theta|, |q|), an acceleration |Jy M^-1| of that on y''; and the
    solve for qdd, backward-stable, n eps cond(M) |Jy| |qdd|."""
    plant = make_plant(system)
    n, eps = plant.nq, np.finfo(float).eps
    s = plant.initial_state(None, None, x)
    q, qd = plant.links(s)
    M = plant.mass_matrix(q)
    Jy, _ = plant.output_jacobian_and_drift(q, qd)
    qdd = plant.derivative(s, np.zeros(n))[n:2 * n]
    out = n * eps * np.linalg.cond(M) * np.abs(Jy) @ np.abs(qdd)
    if len(x) == 4 * n:
        out = out + np.abs(Jy @ np.linalg.inv(M)) @ (plant.K * eps * np.maximum(np.abs(x[2 * n:3 * n]), np.abs(q)))
    return out


def channel_coefficients(system: mac.System, r: int) -> np.ndarray:
    """a_0, ..., a_{r-1} of the channel polynomial s^r + a_{r-1} s^{r-1} + ... + a_0,
    zeta = 1: (s + wn)^r."""
    c = system.controller
    assert c.zeta == 1.0 and c.poles is None
    return np.real(np.poly([-c.omega_n] * r))[1:][::-1]


@pytest.mark.parametrize("example, q0", FEEDBACK, ids=[c[0] for c in FEEDBACK])
def test_feedback_x_is_the_step_and_z_the_output_jet(build, rng, example, q0):
    """At states off rest (random rates, currents, spring deflections near q0), LQ off:

    * u = step_x(...) is affine in the reference's top derivative with slope beta of
      feedback_x: ref[:, r] + e_j changes u by beta[:, j];
    * u = alpha + beta v with v = y_d^(r) - sum_k a_k (z_k - y_d^(k)), the pole placement of
      the designed polynomial on feedback_x's z;
    * z = T(x) is the output jet y, y', ..., y^(r-1) computed from Pinocchio (y'' from aba,
      y''' by central differences along the plant's vector field).
    """
    system = load(example)
    ctrl = build(example, system)
    r = ctrl.relative_degree[0]
    n, ny = ctrl.nq, ctrl.ny
    q0 = np.asarray(q0, float)
    mask, _ = output_layout(system)
    a = channel_coefficients(system, r)
    eps = np.finfo(float).eps
    plant = make_plant(system)
    worst_z, worst_u, worst_du = np.zeros(r), 0.0, 0.0
    for k in range(4):
        x0 = rest_state(system, q0 + rng.uniform(-0.05, 0.05, n), ctrl.nx)
        x = x0.copy()
        x[n:2 * n] = rng.uniform(-0.3, 0.3, n)
        if ctrl.nx == 3 * n:                                         # currents: holding +- 20 %
            x[2 * n:] *= 1 + rng.uniform(-0.2, 0.2, n)
            x[2 * n:] += rng.uniform(-0.1, 0.1, n)
        elif ctrl.nx == 4 * n:                                       # deflections, motor rates
            x[2 * n:3 * n] += rng.uniform(-2e-5, 2e-5, n)
            x[3 * n:] = x[n:2 * n] + rng.uniform(-0.02, 0.02, n)
        alpha, beta, z = ctrl.feedback_x(x)
        assert ctrl.last_status == 0
        assert alpha.shape == (n,) and beta.shape == (n, ny) and z.shape == (r * ny,)
        Z = z.reshape(ny, r)                                       # row i: y_i, ..., y_i^(r-1)

        # z against the plant's output jet, per output; round-off of sums of products over the
        # n joints (4 n eps of their terms' magnitudes: a few roundings each, factor 2 on top):
        # y's transforms have entries <= 1 (rotations) or ~1 m (offsets), y' = Jy qd, y'' adds
        # the solve for qdd (backward-stable: cond(M) on it).  y''' is output_jet's central
        # difference D(h): its truncation ~h^2, estimated from D(2h) by Richardson (|D(h) -
        # D(2h)| / 3, factor 2), its rounding y2_rounding / h (the springs' K eps |theta|)
        jet = output_jet(system, x, r)
        diff = Z - jet
        diff[:, 0] = wrap_angles(diff[:, 0], mask)
        Jy, drift = plant.output_jacobian_and_drift(x[:n], x[n:2 * n])
        qdd = plant.derivative(plant.initial_state(None, None, x), np.zeros(n))[n:2 * n]
        kM = np.linalg.cond(plant.mass_matrix(x[:n]))
        bound = 4 * n * eps * np.column_stack([
            np.maximum(1.0, np.abs(jet[:, 0])), np.abs(Jy) @ np.abs(x[n:2 * n]),
            kM * np.abs(Jy) @ np.abs(qdd) + np.abs(drift), np.zeros(ny)][:r])
        if r == 4:
            rich = np.abs(jet[:, 3] - output_jet(system, x, r, h_scale=2.0)[:, 3]) / 3
            bound[:, 3] = 2 * rich + y2_rounding(system, x) / jet_step(plant, x) + 4 * n * eps * kM * np.abs(jet[:, 3])
        worst_z = np.maximum(worst_z, (np.abs(diff) / bound).max(axis=0))

        # the step's u is alpha + beta v
        ref = np.column_stack([Z[:, 0] + rng.uniform(-0.01, 0.01, ny)]
                              + [rng.uniform(-0.2, 0.2, ny) for _ in range(r)])
        ctrl.reset()
        u = ctrl.step_x(0.0, x, ref)
        assert ctrl.last_status == 0
        err = Z - ref[:, :r]
        err[:, 0] = wrap_angles(err[:, 0], mask)
        v = ref[:, r] - err @ a
        # round-off: feedback_x forms beta's columns as u(w_j) - u(0) (the input map at
        # w_j = A^-1 e_j and at w = 0: csrc/mac_linearizing.inc, mac_feedback), two values of
        # size d0 = |u(0)| = |alpha + beta b| <= |alpha| + |beta| |b| (b, y^(r)'s drift, from
        # Pinocchio: drift_b) whose difference is the small slope, so each entry is off by
        # about an ulp of each, 2 eps d0 (x 2 for the margin: 4 eps d0), and beta v by that
        # times |v|_1; u and alpha add an ulp of d0 each
        d0 = (np.abs(alpha) + np.abs(beta) @ np.abs(drift_b(system, x, r))).max()
        worst_u = max(worst_u, np.abs(u - (alpha + beta @ v)).max() / (4 * eps * d0 * (1 + np.abs(v).sum())))
        # a large bump (u is affine in ref[:, r]): the slope's rounding is beta's (4 eps d0) and
        # the difference's, 2 eps (|u| + bump |beta|) / bump
        bump = 1e3
        for j in range(ny):
            bumped = ref.copy()
            bumped[j, r] += bump
            ctrl.reset()
            u_b = ctrl.step_x(0.0, x, bumped)
            assert ctrl.last_status == 0
            tol = 4 * eps * d0 + 2 * eps * (np.abs(u_b).max() + np.abs(u).max()) / bump
            worst_du = max(worst_du, np.abs((u_b - u) / bump - beta[:, j]).max() / tol)
    # measured, as fractions of these bounds: u 0.04-0.11 and the bump 0.12-0.22 (every law);
    # z: y 0.03-0.08, y' 0.04-0.22, y'' 0.03-0.04 (the flexible UR5 3e-3, the flexible PUMA
    # 6e-5: cond(M) = 8e4 of its light wrist is the backward-stable worst case, which the two
    # routes' solves of the same M do not reach), y''' 0.24 (UR5) and 0.09 (PUMA: 1.8e-7 of
    # its scale, the springs' rounding over h)
    assert worst_u < 1 and worst_du < 1, (worst_u, worst_du)
    assert np.all(worst_z < 1), worst_z
