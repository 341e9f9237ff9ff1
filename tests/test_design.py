"""The linear design against closed forms: pole placement, Riccati (001, eq. 16), quintics."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from mac.design import QuinticMove, design_channel, quintic

from conftest import riccati_gain


def _mirror(p):
    """p(-s) of a Polynomial (ascending coefficients)."""
    c = p.coef.copy()
    c[1::2] *= -1
    return Polynomial(c)


def test_pole_placement_gains_and_poles():
    ch = design_channel(2, 0.7, 12.0, None)
    np.testing.assert_allclose(ch.k, [144.0, 2 * 0.7 * 12.0])  # k1 = wn^2, k2 = 2 zeta wn (eq. 9-10)
    poles = np.sort_complex(np.linalg.eigvals(ch.A_cl))
    expect = np.sort_complex(np.array([-0.7 * 12 + 12 * np.sqrt(1 - 0.49) * 1j, -0.7 * 12 - 12 * np.sqrt(1 - 0.49) * 1j]))
    np.testing.assert_allclose(poles, expect, rtol=1e-12)
    # the closed-loop characteristic polynomial against the designed one, coefficient by
    # coefficient (measured: exact for r = 2, 3e-15 relative for r = 3; bound 1e-12); r = 3 puts
    # the extra pole at -wn: (s^2 + 2 zeta wn s + wn^2)(s + wn)
    for r, zeta, wn in [(2, 0.7, 12.0), (3, 1.0, 5.0), (3, 0.6, 7.0)]:
        ch_r = design_channel(r, zeta, wn, None)
        designed = np.polymul([1.0, 2 * zeta * wn, wn ** 2], [1.0, wn] if r == 3 else [1.0])
        err = np.abs(np.poly(ch_r.A_cl) - designed).max() / np.abs(designed).max()
        assert err < 1e-12, (r, err)
    # no LQ correction through the LQ code itself (lq=None returns zeros before it): with Q = 0
    # and A_cl already stable, the Riccati solution is P = 0, steady state and finite horizon
    # (measured: exactly 0)
    for horizon in (None, 2.0):
        g = design_channel(2, 0.7, 12.0, {"q": 0.0, "r": 1.0, "horizon": horizon}).lq_gain
        assert len(g) == (1 if horizon is None else 201)
        np.testing.assert_allclose(g, 0, atol=1e-12)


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


def test_lq_closed_loop_characteristic_polynomial():
    """The LQ closed loop A_cl - b K against Kalman's return-difference identity: with the
    companion A_cl, (sI - A_cl)^-1 b = [1, s]' / D_o(s) and Q = q I, so the closed-loop polynomial
    D_c obeys D_c(s) D_c(-s) = D_o(s) D_o(-s) + (q / r) (1 - s^2) exactly (symmetric root locus),
    an independent check of the Riccati gain.  Measured 2.7e-14 of the largest coefficient;
    bound 1e-12."""
    b = np.array([[0.0], [1.0]])
    for zeta, wn, q, r in [(1.0, 10.0, 100.0, 0.01), (0.7, 20.0, 1e4, 0.01), (1.0, 3.0, 1.0, 1.0)]:
        ch = design_channel(2, zeta, wn, {"q": q, "r": r, "horizon": None})
        d_o = Polynomial(np.poly(ch.A_cl)[::-1])
        d_c = Polynomial(np.poly(ch.A_cl - b @ ch.lq_gain[:1])[::-1])
        lhs, rhs = d_c * _mirror(d_c), d_o * _mirror(d_o) + (q / r) * Polynomial([1.0, 0.0, -1.0])
        err = np.abs((lhs - rhs).coef).max() / np.abs(rhs.coef).max()
        assert err < 1e-12, (zeta, wn, q, r, err)
        assert np.all(np.linalg.eigvals(ch.A_cl - b @ ch.lq_gain[:1]).real < 0)  # D_c is the stable factor


def test_finite_horizon_riccati():
    """The tabulated gain at every time against an exact Hamiltonian propagation of the
    Riccati equation (conftest.riccati_gain); far from T it is the steady-state one."""
    lq = {"q": 100.0, "r": 0.01}
    steady = design_channel(2, 1.0, 10.0, {**lq, "horizon": None}).lq_gain[0]
    ch = design_channel(2, 1.0, 10.0, {**lq, "horizon": 12.0})
    assert ch.lq_times[0] == 0 and ch.lq_times[-1] == 12.0
    np.testing.assert_allclose(ch.lq_gain[-1], [0, 0], atol=1e-12)  # P(T) = S = 0
    # measured 2.9e-10 of the largest gain (LSODA at rtol 1e-10); bound 1e-9.  Near T the gain
    # changes within a few table steps, so the interior of the table is what this checks.
    for zeta, wn, q, r, T in [(1.0, 10.0, 100.0, 0.01, 12.0), (0.7, 20.0, 1e4, 0.01, 0.5)]:
        c = design_channel(2, zeta, wn, {"q": q, "r": r, "horizon": T})
        K = riccati_gain(zeta, wn, q, r, T, c.lq_times)
        err = np.abs(c.lq_gain - K).max() / np.abs(K).max()
        assert err < 1e-9, (T, err)
    # long horizon: converged to the algebraic Riccati solution (python-control's lqr), to the
    # integration tolerance rtol 1e-10 (measured 2.6e-13)
    np.testing.assert_allclose(ch.lq_gain[0], steady, rtol=1e-10)


def test_quintic_boundary_conditions_and_profile():
    """r(t) = L (10 u^3 - 15 u^4 + 6 u^5): rest to rest, peak speed 15/8 L/tf at tf/2 (001, eq. 36)."""
    assert quintic(0.0, 0.0, 2.0) == (0.0, 0.0, 0.0) and quintic(2.0, 0.0, 2.0) == (1.0, 0.0, 0.0)
    # those are the clipped branches; the boundary conditions of the polynomial branch itself:
    # fit a quintic in u to interior samples and read s, s', s'' at u = 0 and 1 (measured 2.7e-13
    # for s'' at u = 1, the fit's round-off; bound 2e-12), and s', s'' against its derivatives
    t0, tf = 0.5, 1.5
    ts = np.linspace(t0, tf, 41)[1:-1]
    vals = np.array([quintic(t, t0, tf) for t in ts])
    u, d = (ts - t0) / (tf - t0), tf - t0
    fit = np.poly1d(np.polyfit(u, vals[:, 0], 5))
    ends = [fit(0), fit.deriv()(0), fit.deriv(2)(0), fit(1) - 1, fit.deriv()(1), fit.deriv(2)(1)]
    np.testing.assert_allclose(ends, 0, atol=2e-12)
    np.testing.assert_allclose(vals[:, 1], fit.deriv()(u) / d, atol=2e-12)
    np.testing.assert_allclose(vals[:, 2], fit.deriv(2)(u) / d ** 2, atol=2e-12)
    # and continuous with the clipped branches: just inside, s ~ 10 u^3, s' ~ 30 u^2 / d, s'' ~ 60 u / d^2
    h = 1e-6
    for inside, held in ((quintic(t0 + h, t0, tf), (0.0, 0.0, 0.0)), (quintic(tf - h, t0, tf), (1.0, 0.0, 0.0))):
        np.testing.assert_allclose(inside, held, atol=61 * h / d ** 2)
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
