"""The linear design against closed forms: pole placement, Riccati (001, eq. 16), quintics."""
from __future__ import annotations

import numpy as np
import pytest

from mac.design import QuinticMove, design_channel, quintic


def test_pole_placement_gains_and_poles():
    ch = design_channel(2, 0.7, 12.0, None)
    np.testing.assert_allclose(ch.k, [144.0, 2 * 0.7 * 12.0])  # k1 = wn^2, k2 = 2 zeta wn (eq. 9-10)
    poles = np.sort_complex(np.linalg.eigvals(ch.A_cl))
    expect = np.sort_complex(np.array([-0.7 * 12 + 12 * np.sqrt(1 - 0.49) * 1j, -0.7 * 12 - 12 * np.sqrt(1 - 0.49) * 1j]))
    np.testing.assert_allclose(poles, expect, rtol=1e-12)
    assert np.all(ch.lq_gain == 0)
    ch3 = design_channel(3, 1.0, 5.0, None)
    np.testing.assert_allclose(np.linalg.eigvals(ch3.A_cl).real, [-5, -5, -5], atol=1e-4)


def test_steady_state_lq_matches_seed_001_eq_16():
    """The algebraic Riccati equation of the 2x2 channel solved by hand (001, eq. 16):
    with A = [[0, 1], [-k1, -k2]], b = [0, 1], Q = q I, R = r:
    p12 = r (-k1 + sqrt(k1^2 + q / r)),  p22 = r (-k2 + sqrt(k2^2 + 2 p12 / r + q / r)),
    K = [p12, p22] / r."""
    for zeta, wn, q, r in [(1.0, 10.0, 100.0, 0.01), (0.7, 20.0, 1e4, 0.01), (1.0, 3.0, 1.0, 1.0)]:
        ch = design_channel(2, zeta, wn, {"q": q, "r": r, "horizon": None})
        k1, k2 = wn ** 2, 2 * zeta * wn
        p12 = r * (-k1 + np.sqrt(k1 ** 2 + q / r))
        p22 = r * (-k2 + np.sqrt(k2 ** 2 + 2 * p12 / r + q / r))
        np.testing.assert_allclose(ch.lq_gain[0], [p12 / r, p22 / r], rtol=1e-9)


def test_finite_horizon_riccati():
    """P(T) = 0 gives a zero gain at T; far from T the gain is the steady-state one."""
    lq = {"q": 100.0, "r": 0.01}
    steady = design_channel(2, 1.0, 10.0, {**lq, "horizon": None}).lq_gain[0]
    ch = design_channel(2, 1.0, 10.0, {**lq, "horizon": 12.0})
    assert ch.lq_times[0] == 0 and ch.lq_times[-1] == 12.0
    np.testing.assert_allclose(ch.lq_gain[-1], [0, 0], atol=1e-12)
    np.testing.assert_allclose(ch.lq_gain[0], steady, rtol=1e-6)


def test_quintic_boundary_conditions_and_profile():
    """r(t) = L (10 u^3 - 15 u^4 + 6 u^5): rest to rest, peak speed 15/8 L/tf at tf/2 (001, eq. 36)."""
    assert quintic(0.0, 0.0, 2.0) == (0.0, 0.0, 0.0) and quintic(2.0, 0.0, 2.0) == (1.0, 0.0, 0.0)
    s, sd, sdd = quintic(1.0, 0.0, 2.0)
    assert s == pytest.approx(0.5) and sd == pytest.approx(15 / 8 / 2) and sdd == pytest.approx(0.0, abs=1e-15)
    move = QuinticMove(np.zeros(2), np.array([1.0, -2.0]), 0.5, 1.5)
    h = 1e-6
    for t in (0.6, 0.9, 1.3):
        y0, v0, a0 = move(t)
        yp, vp, _ = move(t + h)
        ym, vm, _ = move(t - h)
        np.testing.assert_allclose(v0, (yp - ym) / (2 * h), rtol=1e-7)
        np.testing.assert_allclose(a0, (vp - vm) / (2 * h), rtol=1e-6)
