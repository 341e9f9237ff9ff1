"""controller.sampled for flexible joints (compiles C): the motor on its spring, Jr theta_dd +
K (theta - q) = u, is linear in theta given the links' motion, and the held u takes each motor's
rate exactly to the continuous law's end-of-tick value.  The references are independent of
mac.laws.flexible_joint: the tick's exact discretization by scipy.linalg.expm, the continuous
law's motor acceleration from its own compiled controller, and the links' jet (qdd, q''', the
snap) from the Pinocchio plant."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

import mac
from mac.harness.plants.flexible import FlexiblePlant

from conftest import EXAMPLES

H = 1e-3  # the example's controller.period
EPS = np.finfo(float).eps
Q0 = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # the example's start


@pytest.fixture(scope="module")
def pair(example_controller):
    system = mac.load_system(EXAMPLES / "ur5_flexible_1khz.yaml")
    return example_controller("ur5_flexible"), example_controller("ur5_flexible_1khz"), FlexiblePlant(system)


def _row(K: float, Jr: float, h: float) -> np.ndarray:
    """d'(h) as a row over [d, d', p0, p1, p2] for d'' = -(K / Jr) d + p0 + p1 s + p2 s^2 / 2
    (d = theta - q, p the forcing u / Jr - q''(s)): one matrix exponential of the augmented chain."""
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1, 0], A[1, 2] = -K / Jr, 1.0
    A[2, 3] = A[3, 4] = 1.0
    return expm(A * h)[1]


def _flow(plant, x, u, t, steps=8):
    """The plant's state after t (negative: before) under u held, RK4."""
    dt = t / steps
    s = x.copy()
    for _ in range(steps):
        k1 = plant.derivative(s, u)
        k2 = plant.derivative(s + dt / 2 * k1, u)
        k3 = plant.derivative(s + dt / 2 * k2, u)
        k4 = plant.derivative(s + dt * k3, u)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def _jet(plant, x, u, eps):
    """q''' and q'''' of the links at x under u (central differences of qdd along the flow)."""
    n = plant.nq
    acc = lambda s: plant.derivative(s, u)[n:2 * n]
    fwd, back = _flow(plant, x, u, eps), _flow(plant, x, u, -eps)
    return (acc(fwd) - acc(back)) / (2 * eps), (acc(fwd) - 2 * acc(x) + acc(back)) / eps ** 2


def test_the_held_torque_is_the_exact_discretization_of_the_motor(pair, rng):
    """At sample states: the sampled u solves d'(h) = d' + h d''_c (d''_c = theta_dd - qdd of
    the continuous law's u_c, the law's snap w being the links' under u_c, as the continuous
    law is exact) in the expm discretization with q''(s) = qdd + q''' s + w s^2 / 2.

    Tolerance: round-off, n eps s for each controller (n = 3.4e3 SX instructions of u, s the
    largest term |K d|, |u|) with u_c's entering through d''_c scaled by Jr h / C0 <= 1.01 (at
    W h <= 0.18): 2 n eps s; plus the finite differences of q''' and w, whose error is
    bounded by Richardson's estimate (eps and eps / 2: the central differences are second
    order, so the error of the eps / 2 one is |D(eps) - D(eps / 2)| / 3, and the extrapolated
    value used here is better still) times their gains Jr C1 / C0 and Jr C2 / C0 (< Jr h / 2 and
    Jr h^2 / 6, 1.01 margin for the same W h).  The links ring on their springs at up to ~700
    rad/s, so the snap at a deflected sample state is large (1e5-1e7 rad/s^4)."""
    cont, samp, plant = pair
    n = plant.nq
    for _ in range(4):
        q = Q0 + rng.uniform(-0.3, 0.3, n)
        qd = rng.uniform(-0.5, 0.5, n)
        x = np.r_[q, qd, q + rng.uniform(-2e-3, 2e-3, n), qd + rng.uniform(-0.5, 0.5, n)]
        ref = np.zeros((6, 5))
        ref[:, 0] = [0.3, 0.2, 0.4, 0.5, -0.1, 0.2]
        ref[:, 1:] = rng.uniform(-0.2, 0.2, (6, 4))
        u_c, u_s = cont.step_x(0.0, x, ref), samp.step_x(0.0, x, ref)
        assert cont.last_status == 0 and samp.last_status == 0
        d, dd = x[2 * n:3 * n] - q, x[3 * n:] - qd
        qdd = plant.derivative(x, u_c)[n:2 * n]
        d2 = (u_c - plant.K * d) / plant.Jr - qdd
        (q3, w), (q3h, wh) = _jet(plant, x, u_c, 1e-5), _jet(plant, x, u_c, 5e-6)
        q3x, wx = (4 * q3h - q3) / 3, (4 * wh - w) / 3  # Richardson: error O(eps^4)
        want = np.empty(n)
        for j in range(n):
            e = _row(plant.K[j], plant.Jr[j], H)
            want[j] = plant.Jr[j] * (qdd[j] + (dd[j] + H * d2[j] - e[0] * d[j] - e[1] * dd[j]
                                               + e[3] * q3x[j] + e[4] * wx[j]) / e[2])
        scale = np.max(np.abs(np.r_[plant.K * d, u_c, u_s, want]))
        fd = 1.01 * plant.Jr * (H / 2 * np.abs(q3 - q3h) / 3 + H ** 2 / 6 * np.abs(w - wh) / 3)
        tol = 2 * 3400 * EPS * scale + fd
        assert np.all(np.abs(u_s - want) <= tol), (u_s - want, tol)
        assert np.max(np.abs(u_c - want)) > 1e3 * np.max(tol)  # another torque: the test tells


def test_a_tick_too_long_for_the_motor_is_refused(tmp_path):
    """W h = sqrt(K / Jr) h >= pi / 2: the design's C0 = sin(W h) / W would not resolve it."""
    import dataclasses
    system = mac.load_system(EXAMPLES / "ur5_flexible_1khz.yaml")
    slow = dataclasses.replace(system, controller=dataclasses.replace(system.controller, options=dataclasses.replace(
        system.controller.options, period=0.01)))  # W h = 1.71
    with pytest.raises(mac.describe.DescribeError, match="pi / 2") as err:
        mac.compile(slow, tmp_path / "out", log=lambda m: None)
    assert err.value.key == "controller.sampled"


def test_the_gains_are_the_oscillators():
    """sampled_gains against the trigonometric closed forms, and their h -> 0 limits (K h / 2:
    the spring at the tick's middle; Jr; Jr h / 2; Jr h^2 / 6)."""
    from mac.laws.flexible_joint.law import sampled_gains

    K, Jr = np.array([3e4, 8e3]), np.array([1.0201, 0.30603])
    W = np.sqrt(K / Jr)
    for h in (2e-4, 1e-3, 5e-3):
        c0 = np.sin(W * h) / W
        closed = (Jr * (1 - np.cos(W * h)) / c0, Jr * h / c0, Jr * (1 - np.cos(W * h)) / W ** 2 / c0,
                  Jr * (h - np.sin(W * h) / W) / W ** 2 / c0)
        # the closed forms cancel: 1 - cos and h - sin / W lose digits as eps / (W h)^2
        for got, ref in zip(sampled_gains(K, Jr, h), closed):
            assert np.allclose(got, ref, rtol=64 * EPS / (W * h) ** 2, atol=0)
    h = 1e-8
    A1, A2, A3, A4 = sampled_gains(K, Jr, h)
    y = (W * h) ** 2  # the next terms of the series are relative (W h)^2
    assert np.allclose(A1, K * h / 2, rtol=y, atol=0) and np.allclose(A2, Jr, rtol=y, atol=0)
    assert np.allclose(A3, Jr * h / 2, rtol=y, atol=0) and np.allclose(A4, Jr * h ** 2 / 6, rtol=y, atol=0)
