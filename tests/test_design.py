"""The linear design against closed forms: pole placement, Riccati (001, eq. 16), quintics."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from mac.design import (LQ_TABLE_MAX_POINTS, LQ_TABLE_MIN_POINTS, LQ_TABLE_TOL, QuinticMove,
                        RestToRest, design_channel, parse_poles, quintic, rest_to_rest,
                        rest_to_rest_coefficients)

from conftest import riccati_gain, riccati_gain_chain
from ref_numeric import EPS, char_poly_roundoff, eig_roundoff, hamiltonian_roundoff, lsoda_riccati_error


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
    # LAPACK's balanced QR (ref_numeric.eig_roundoff: 1.6e-14) and expect's roundings (a few eps
    # of wn); measured 1.8e-15
    np.testing.assert_allclose(poles, expect, rtol=0, atol=eig_roundoff(ch.A_cl) + 4 * EPS * 12.0)
    # the closed-loop characteristic polynomial against the designed one, coefficient by
    # coefficient, to np.poly's round-off (ref_numeric.char_poly_roundoff: the eigenvalues'
    # backward error through adj(sI - A), and the products'; measured: exact for r = 2, at most
    # 0.48 of the bound for r = 3, the triple root of zeta = 1); r = 3 puts the extra pole at
    # -wn: (s^2 + 2 zeta wn s + wn^2)(s + wn), whose expansion here rounds by r eps of |.|'s
    for r, zeta, wn in [(2, 0.7, 12.0), (3, 1.0, 5.0), (3, 0.6, 7.0)]:
        ch_r = design_channel(r, zeta, wn, None)
        designed = np.polymul([1.0, 2 * zeta * wn, wn ** 2], [1.0, wn] if r == 3 else [1.0])
        tol = char_poly_roundoff(ch_r.A_cl) + r * EPS * np.abs(designed)
        assert np.all(np.abs(np.poly(ch_r.A_cl) - designed) <= tol), (r, np.poly(ch_r.A_cl) - designed, tol)
    # no LQ correction through the LQ code itself (lq=None returns zeros before it): with Q = 0
    # and A_cl already stable, the Riccati solution is P = 0, steady state and finite horizon:
    # P = 0 solves both exactly (0 A + A' 0 - 0 + 0 = 0), and the solvers return it exactly
    for horizon in (None, 2.0):
        g = design_channel(2, 0.7, 12.0, {"q": 0.0, "r": 1.0, "horizon": horizon}).lq_gain
        assert len(g) == (1 if horizon is None else 201)
        np.testing.assert_array_equal(g, 0)


def test_steady_state_lq_matches_seed_001_eq_16():
    """The algebraic Riccati equation of the 2x2 channel solved by hand (001, eq. 16):
    with A = [[0, 1], [-k1, -k2]], b = [0, 1], Q = q I, R = r:
    p12 = r (-k1 + sqrt(k1^2 + q / r)),  p22 = r (-k2 + sqrt(k2^2 + 2 p12 / r + q / r)),
    K = [p12, p22] / r.  To lqr's error (ref_numeric.care_gain_error: the residual over the closed
    loop's Lyapunov separation) and the closed form's own, a few eps of -k + sqrt(...)'s terms
    over its cancelled value (p12's 1300 eps for k1 = 9, q / r = 1): measured 8.5e-15 .. 2.8e-14
    relative, 4e-4 .. 0.017 of the bound, the a posteriori bound's worst case (lqr's P is nearer
    the solution than its residual alone can show)."""
    from ref_numeric import care_gain_error

    for zeta, wn, q, r in [(1.0, 10.0, 100.0, 0.01), (0.7, 20.0, 1e4, 0.01), (1.0, 3.0, 1.0, 1.0)]:
        ch = design_channel(2, zeta, wn, {"q": q, "r": r, "horizon": None})
        k1, k2 = wn ** 2, 2 * zeta * wn
        s12 = np.sqrt(k1 ** 2 + q / r)
        p12 = r * (-k1 + s12)
        s22 = np.sqrt(k2 ** 2 + 2 * p12 / r + q / r)
        p22 = r * (-k2 + s22)
        K = np.array([p12 / r, p22 / r])
        e12 = 4 * EPS * (k1 + s12) / K[0]                      # relative, K1's
        e22 = 4 * EPS * (k2 + s22) / K[1] + e12 * K[0] / (s22 * K[1])   # and K1's carried into K2
        tol = np.array([e12, e22]) * np.abs(K) + care_gain_error(ch.A_cl, q, r, ch.lq_gain[0]) * np.abs(K).max()
        assert np.all(np.abs(ch.lq_gain[0] - K) <= tol), (ch.lq_gain[0] - K, tol)


def test_lq_closed_loop_characteristic_polynomial():
    """The LQ closed loop A_cl - b K against Kalman's return-difference identity: with the
    companion A_cl, (sI - A_cl)^-1 b = [1, s]' / D_o(s) and Q = q I, so the closed-loop polynomial
    D_c obeys D_c(s) D_c(-s) = D_o(s) D_o(-s) + (q / r) (1 - s^2) exactly (symmetric root locus),
    an independent check of the Riccati gain, to _return_difference_bound (np.poly's and the
    products' round-off, and the gain's error as far as ref_numeric.care_gain_error bounds it):
    measured 1.7e-16 .. 2.1e-14 of the largest coefficient, 1e-4 .. 0.009 of the bound (without
    the gain's share, 0.007 .. 0.026: the a posteriori CARE bound is the loose part)."""
    from ref_numeric import care_gain_error

    b = np.array([[0.0], [1.0]])
    for zeta, wn, q, r in [(1.0, 10.0, 100.0, 0.01), (0.7, 20.0, 1e4, 0.01), (1.0, 3.0, 1.0, 1.0)]:
        ch = design_channel(2, zeta, wn, {"q": q, "r": r, "horizon": None})
        d_o = Polynomial(np.poly(ch.A_cl)[::-1])
        d_c = Polynomial(np.poly(ch.A_cl - b @ ch.lq_gain[:1])[::-1])
        lhs, rhs = d_c * _mirror(d_c), d_o * _mirror(d_o) + (q / r) * Polynomial([1.0, 0.0, -1.0])
        err = np.abs((lhs - rhs).coef).max() / np.abs(rhs.coef).max()
        dK = care_gain_error(ch.A_cl, q, r, ch.lq_gain[0]) * np.abs(ch.lq_gain[0]).max()
        assert err <= _return_difference_bound(ch, q, r, dK), (zeta, wn, q, r, err)
        assert np.all(np.linalg.eigvals(ch.A_cl - b @ ch.lq_gain[:1]).real < 0)  # D_c is the stable factor



def _at_horizon(gain, r):
    """The table's row at T against P(T) = S = 0: not the initial value itself but LSODA's
    dense output at its first node (scipy evaluates t_eval by interpolation), within its
    tolerance on P's entries, atol 1e-12 + rtol 1e-10 |P|, over r (K = r^-1 b' P)."""
    return 1e-12 / r + 1e-10 * np.abs(gain).max()

def test_finite_horizon_riccati():
    """The tabulated gain at every time against an exact Hamiltonian propagation of the
    Riccati equation (conftest.riccati_gain); far from T it is the steady-state one."""
    lq = {"q": 100.0, "r": 0.01}
    steady = design_channel(2, 1.0, 10.0, {**lq, "horizon": None}).lq_gain[0]
    # today's 201-row table (the default size is chosen by test_lq_table_interpolation_error)
    ch = design_channel(2, 1.0, 10.0, {**lq, "horizon": 12.0}, table_points=201)
    assert ch.lq_times[0] == 0 and ch.lq_times[-1] == 12.0
    # P(T) = S = 0 (measured 8.3e-13, 5e-5 of _at_horizon: LSODA's first step is tiny)
    np.testing.assert_allclose(ch.lq_gain[-1], [0, 0], atol=_at_horizon(ch.lq_gain, lq["r"]))
    # the error is LSODA's at design's rtol 1e-10, atol 1e-12: its constant measured on the same
    # problem by ref_numeric.lsoda_riccati_error (an independent solve at those tolerances against
    # one 1000x tighter), x 2 for design's own step sequence (other roundings of the right-hand
    # side pick other steps), plus the reference's round-off; measured 2.9e-10 and 1.2e-10 of the
    # largest gain, 0.29 and 0.50 of the bound.  Near T the gain changes within a few table
    # steps, so the interior of the table is what this checks.
    for zeta, wn, q, r, T in [(1.0, 10.0, 100.0, 0.01, 12.0), (0.7, 20.0, 1e4, 0.01, 0.5)]:
        c = design_channel(2, zeta, wn, {"q": q, "r": r, "horizon": T}, table_points=201)
        K = riccati_gain(zeta, wn, q, r, T, c.lq_times)
        err = np.abs(c.lq_gain - K).max() / np.abs(K).max()
        bound = 2 * lsoda_riccati_error(c.A_cl, q, r, T, c.lq_times).max() + hamiltonian_roundoff(T)
        assert err < bound, (T, err, bound)
    # long horizon: converged to the algebraic Riccati solution (python-control's lqr): the
    # slowest LQ pole's decay over T = 12 s, exp(-2 |Re p| T) (P - P_ss decays at twice the
    # closed loop's rate; 2.5e-15), and LSODA's error as above (x 2) where the gain has
    # converged, the table's first half (at one row it depends on where the last steps fell:
    # 1.5e-13 at t = 0 in the independent solve, 1.7e-12 in design's; the half's worst 4.8e-11):
    # measured 1.7e-12 of the gain, 0.018 of the bound
    A_lq = ch.A_cl - np.array([[0.0], [1.0]]) @ steady[None, :]
    decay = np.exp(-2 * np.abs(np.linalg.eigvals(A_lq).real).min() * 12.0)
    lsoda = 2 * lsoda_riccati_error(ch.A_cl, lq["q"], lq["r"], 12.0, ch.lq_times)[:len(ch.lq_times) // 2].max()
    assert np.abs(ch.lq_gain[0] - steady).max() <= (lsoda + decay) * np.abs(steady).max()


def test_quintic_boundary_conditions_and_profile():
    """r(t) = L (10 u^3 - 15 u^4 + 6 u^5): rest to rest, peak speed 15/8 L/tf at tf/2 (001, eq. 36)."""
    assert quintic(0.0, 0.0, 2.0) == (0.0, 0.0, 0.0) and quintic(2.0, 0.0, 2.0) == (1.0, 0.0, 0.0)
    # those are the clipped branches; the boundary conditions of the polynomial branch itself:
    # fit a quintic in u to interior samples and read s, s', s'' at u = 0 and 1 (measured 4.3e-13
    # for s'' at u = 1, the fit's round-off; bound 2e-12), and s', s'' against its derivatives.
    # Not derived: the least-squares perturbation bound (cond 2800 after polyfit's column
    # scaling, the samples' rounding and the solve's) gives 3e-9 at s''(1), 7000x the measured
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
    # u = 1/2: every operation of quintic is exact in binary, so are 1/2, 15/16 and 0
    assert (s, sd, sdd) == (0.5, 15 / 8 / 2, 0.0)
    # the move against eq. 36's polynomial and its derivatives in exact rational arithmetic:
    # only round-off between them, at most 8 roundings (eps each, u's two and the factors') of
    # each value and u's rounding carried by its u-derivative, 8 eps (|s^(k)| + u |s^(k+1)|)
    # |dy| / d^k (measured 0 .. 0.09 of that, up to 1.1e-15 absolute)
    from fractions import Fraction as F

    dy = np.array([1.0, -2.0])
    move = QuinticMove(np.zeros(2), dy, 0.5, 1.5)
    for t in (0.5000001, 0.6, 0.9, 1.3, 1.4999):
        d = F(1.5) - F(0.5)
        u = (F(t) - F(0.5)) / d
        jet = [10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5, 30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4,
               60 * u - 180 * u ** 2 + 120 * u ** 3, 60 - 360 * u + 360 * u ** 2]
        for k, got in enumerate(move(t)):
            exact = np.array([float(jet[k] * F(x) / d ** k) for x in dy])
            bound = 8 * np.finfo(float).eps * float((abs(jet[k]) + u * abs(jet[k + 1])) / d ** k) * np.abs(dy)
            assert np.all(np.abs(got - exact) <= bound), (t, k, got - exact, bound)


# --- any relative degree (issue 11) -----------------------------------------------------------

def _companion_poly(ch):
    """s^r + k_r s^(r-1) + ... + k_1, descending coefficients."""
    return np.r_[1.0, ch.k[::-1]]


@pytest.mark.parametrize("r", [1, 2, 3, 4, 5, 6])
def test_pole_placement_any_r(r):
    """{zeta, omega_n} places (s^2 + 2 zeta wn s + wn^2)(s + wn)^(r-2) (r = 1: s + wn): the gains
    against its exact rational expansion, as NumPy's from its roots and the characteristic
    polynomial of A_cl, each to its round-off (measured at most 0.07, 0.04 and 0.30 of the
    bounds), and the eigenvalues against the roots: those of an m-fold root are only good to
    ~eps^(1/m) (an m-fold root moves as the m-th root of the backward error), to that
    perturbation computed from the coefficients' (below)."""
    from fractions import Fraction as F
    from math import factorial

    for zeta, wn in [(1.0, 10.0), (0.7, 12.0), (0.3, 2.5), (2.0, 0.5)]:
        ch = design_channel(r, zeta, wn)
        if r == 1:
            roots = np.array([-wn], complex)
        else:
            pair = np.roots([1.0, 2 * zeta * wn, wn ** 2]).astype(complex)
            roots = np.r_[pair, np.full(r - 2, -wn)]
            assert zeta != 1.0 or np.all(pair == -wn)
        designed = np.real(np.poly(roots))
        assert ch.k.shape == (r,) and ch.A_cl.shape == (r, r)
        # the polynomial in exact rational arithmetic from the same zeta, wn: design's float
        # expansion is r products' sums off, r eps of the |coefficients|' expansion (exact here
        # too, all terms positive); NumPy's from the roots adds the roots' error (eig_roundoff of
        # the quadratic's companion; zeta = 1's double root is off by sqrt(eps) but its pair's
        # sum and product are not: char_poly_roundoff's argument) and np.poly(A_cl) its own
        exact = [F(1), F(2) * F(zeta) * F(wn), F(wn) ** 2] if r >= 2 else [F(1), F(wn)]
        for _ in range(r - 2):
            exact = [a + F(wn) * b for a, b in zip(exact + [F(0)], [F(0)] + exact)]
        exact = np.array([float(x) for x in exact])
        quad = np.array([[0.0, 1.0], [-wn ** 2, -2 * zeta * wn]])
        tol = 2 * r * EPS * np.abs(exact)
        assert np.all(np.abs(_companion_poly(ch) - exact) <= tol), (r, zeta, _companion_poly(ch) - exact)
        tol_np = tol.copy()
        if r >= 2:   # the pair's quadratic off by char_poly_roundoff(quad), times (s + wn)^(r-2)
            tol_np += np.convolve(np.abs(np.poly(np.full(r - 2, -wn))), char_poly_roundoff(quad))
        assert np.all(np.abs(designed - exact) <= tol_np), (r, zeta, designed - exact, tol_np)
        tol_a = tol + char_poly_roundoff(ch.A_cl)
        assert np.all(np.abs(np.poly(ch.A_cl) - exact) <= tol_a), (r, zeta, np.poly(ch.A_cl) - exact, tol_a)
        np.testing.assert_array_equal(ch.A_cl[-1], -ch.k)            # e^(r) = -sum k_j e^(j-1)
        np.testing.assert_array_equal(ch.A_cl[:-1, 1:], np.eye(r - 1))
        # each eigenvalue near its root lam of multiplicity m: the eigenvalues are exact for a
        # polynomial whose coefficients are off by char_poly_roundoff's dc, so (Puiseux's first
        # term) |dlam| <= (m! |dp(lam)| / |p^(m)(lam)|)^(1/m), dp(lam) = sum dc_k |lam|^k
        # (measured at most 0.37 of that; 1e-5 relative for the 3-fold root of r = 3, zeta = 1)
        dc = char_poly_roundoff(ch.A_cl)
        for p in np.linalg.eigvals(ch.A_cl):
            lam = roots[np.argmin(np.abs(roots - p))]
            m = int(np.sum(np.abs(roots - lam) <= 1e-9 * wn))
            dp = np.sum(dc * np.abs(lam) ** np.arange(r, -1, -1))
            tol = (factorial(m) * dp / abs(np.polyval(np.polyder(designed, m), lam))) ** (1 / m)
            # the pair's own roots' error, np.roots' (zeta = 1: -wn twice, exactly, asserted)
            tol += eig_roundoff(quad) if r >= 2 and zeta != 1.0 else 0.0
            assert abs(p - lam) <= tol, (r, zeta, wn, p, lam, tol)
        assert len(ch.poles) == r and np.all(ch.poles.real < 0)
    if r == 2:  # today's numbers, bit for bit: k1 = wn^2, k2 = 2 zeta wn
        np.testing.assert_array_equal(design_channel(2, 0.7, 12.0, None).k, [144.0, 2 * 0.7 * 12.0])


def test_explicit_poles_representations():
    """An explicit pole list: the gains of prod (s - p_i), in every accepted spelling."""
    ch = design_channel(3, poles=[-8, -10, -12])
    np.testing.assert_array_equal(ch.k, [960.0, 296.0, 30.0])   # (s+8)(s+10)(s+12) = s^3 + 30 s^2 + 296 s + 960
    # LAPACK's balanced QR, ref_numeric.eig_roundoff (measured 1.9e-13, 0.07 of it)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(ch.A_cl).real), [-12, -10, -8], rtol=0,
                               atol=eig_roundoff(ch.A_cl))
    # complex pairs: [re, im] (YAML), Python complex, NumPy arrays; (s^2 + 8 s + 25)(s + 10)
    expect = np.polymul([1.0, 8.0, 25.0], [1.0, 10.0])[1:][::-1]
    for spelling in ([[-4, 3], [-4, -3], -10], [-4 + 3j, -4 - 3j, -10.0], [-10, [-4, -3], [-4.0, 3.0]],
                     np.array([-4 + 3j, -10, -4 - 3j]), (np.float64(-10), -4 - 3j, -4 + 3j)):
        c = design_channel(3, poles=spelling)
        # prod (s - p_i) of small integers and Gaussian integers: exact products and sums in
        # binary, so the gains exactly; the poles are the given numbers parsed (measured: equal)
        np.testing.assert_array_equal(c.k, expect)
        np.testing.assert_array_equal(c.poles, [-10, -4 - 3j, -4 + 3j])
    # the {zeta, omega_n} form as poles, as a mapping, positionally and by keyword: one design
    for r in (2, 3, 4):
        zeta, wn = 0.6, 7.0
        pair = [-zeta * wn, wn * np.sqrt(1 - zeta ** 2)]
        explicit = design_channel(r, poles=[pair, [pair[0], -pair[1]]] + [-wn] * (r - 2))
        # the pair given to round-off (-zeta wn one rounding, wn sqrt(1 - zeta^2) three): its
        # quadratic's s and 1 coefficients off by 2 eps |re| and 2 eps re^2 + 6 eps im^2, times
        # (s + wn)^(r-2), and each side's products 2r eps of (s + |p|)^r's (all |p| = wn);
        # measured at most 0.08 of that
        re, im = abs(pair[0]), abs(pair[1])
        dq = np.array([0.0, 2 * EPS * re, 2 * EPS * re ** 2 + 6 * EPS * im ** 2])
        tol = (np.convolve(np.abs(np.poly(np.full(r - 2, -wn))), dq)
               + 2 * r * EPS * np.abs(np.poly(np.full(r, -wn))))[1:][::-1]
        for c in (design_channel(r, zeta, wn), design_channel(r, zeta=zeta, omega_n=wn),
                  design_channel(r, poles={"zeta": zeta, "omega_n": wn})):
            assert np.all(np.abs(c.k - explicit.k) <= tol), (r, c.k - explicit.k, tol)
    # r = 4 of a flexible joint, a pole pair very lightly damped but stable
    c = design_channel(4, poles=[[-0.01, 30], [-0.01, -30], -5, -6])
    assert np.all(np.linalg.eigvals(c.A_cl).real < 0)
    # a conjugate given to round-off (e.g. from np.roots) is accepted and made exact
    p = parse_poles([-1 + 2j, -1 - 2j * (1 + 1e-13)], 2)
    assert p[0] == np.conj(p[1])


@pytest.mark.parametrize("kwargs, match", [
    ({"r": 3, "poles": [-1, -2]}, "expected 3 poles"),
    ({"r": 2, "poles": [-1, -2, -3]}, "expected 2 poles"),
    ({"r": 2, "poles": [-1, 0.0]}, "open left half-plane"),
    ({"r": 2, "poles": [-1, 2]}, "open left half-plane"),
    ({"r": 2, "poles": [[0, 1], [0, -1]]}, "open left half-plane"),
    ({"r": 3, "poles": [[-1, 1], [-1, 1], -2]}, "conjugate"),
    ({"r": 3, "poles": [[-1, 1], [-2, -1], -2]}, "conjugate"),
    ({"r": 2, "poles": [-1 - 1j, -3]}, "conjugate"),
    ({"r": 2, "poles": [-1, "x"]}, "expected a number"),
    ({"r": 2, "poles": [-1, True]}, "expected a number"),
    ({"r": 2, "poles": [-1, [-1, 2, 3]]}, "expected a number"),
    ({"r": 2, "poles": [-1, float("nan")]}, "not finite"),
    ({"r": 2, "poles": "-1, -2"}, "list of 2 poles"),
    ({"r": 2, "poles": -1.0}, "list of 2 poles"),
    ({"r": 2, "zeta": 1.0, "omega_n": 10.0, "poles": [-1, -2]}, "not both"),
    ({"r": 2, "zeta": 1.0, "poles": {"zeta": 1.0, "omega_n": 2.0}}, "not both"),
    ({"r": 2, "poles": {"zeta": 1.0, "wn": 2.0}}, "unknown keys"),
    ({"r": 2}, "needs zeta and omega_n"),
    ({"r": 2, "zeta": 1.0}, "needs zeta and omega_n"),
    ({"r": 2, "zeta": 0.0, "omega_n": 10.0}, "must be > 0"),
    ({"r": 2, "zeta": 1.0, "omega_n": -1.0}, "must be > 0"),
    ({"r": 0, "zeta": 1.0, "omega_n": 1.0}, "relative degree"),
    ({"r": 2.0, "zeta": 1.0, "omega_n": 1.0}, "relative degree"),
    ({"r": 2, "zeta": 1.0, "omega_n": 1.0, "lq": {"q": 1.0, "r": 1.0, "horizon": 1.0},
      "table_points": 1}, "table_points"),
    ({"r": 2, "zeta": 1.0, "omega_n": 1.0, "lq_grid": "cubic"}, "lq_grid"),
])
def test_design_channel_refuses(kwargs, match):
    with pytest.raises(ValueError, match=match):
        design_channel(**kwargs)


def _return_difference_error(ch, q, r):
    """Kalman's identity for a companion A_cl with b = e_n and Q = q I_n: (sI - A_cl)^-1 b =
    [1, s, ..., s^(n-1)]' / D_o(s), so D_c(s) D_c(-s) = D_o(s) D_o(-s) + (q / r) sum_i (-1)^i s^(2i);
    the relative coefficient error."""
    n = ch.r
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    d_o = Polynomial(np.poly(ch.A_cl)[::-1])
    d_c = Polynomial(np.poly(ch.A_cl - b @ ch.lq_gain[:1])[::-1])
    w = np.zeros(2 * n - 1)
    w[0::2] = [(-1) ** i for i in range(n)]
    lhs, rhs = d_c * _mirror(d_c), d_o * _mirror(d_o) + (q / r) * Polynomial(w)
    return np.abs((lhs - rhs).coef).max() / np.abs(rhs.coef).max()



def _return_difference_bound(ch, q, r, dK):
    """_return_difference_error's round-off, relative: np.poly's of D_o and D_c
    (char_poly_roundoff), D_c's coefficients also off by the gain's error dK (the companion's
    last row: D_c = D_o + K's entries), each carried through the products D D(-s) to first
    order (2 |dD| * |D|), and the products' own rounding (2n eps |D| * |D|)."""
    n = ch.r
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    A_c = ch.A_cl - b @ ch.lq_gain[:1]
    d_o, d_c = np.abs(np.poly(ch.A_cl)), np.abs(np.poly(A_c))
    e_o = char_poly_roundoff(ch.A_cl)
    e_c = char_poly_roundoff(A_c) + np.r_[0.0, np.full(n, dK)]
    tot = (2 * np.convolve(e_c, d_c) + 2 * np.convolve(e_o, d_o)
           + 2 * n * EPS * (np.convolve(d_c, d_c) + np.convolve(d_o, d_o)))
    w = np.zeros(2 * n - 1)
    w[0::2] = [(-1) ** i for i in range(n)]
    rhs = (Polynomial(np.poly(ch.A_cl)[::-1]) * _mirror(Polynomial(np.poly(ch.A_cl)[::-1])) + (q / r) * Polynomial(w)).coef
    return float((tot.max() + EPS * q / r) / np.abs(rhs).max())

@pytest.mark.parametrize("r", [1, 3, 4, 5])
def test_steady_state_lq_any_r(r):
    """The steady-state gain of the r-dimensional channel (Q = q I_r, R = r, b = e_r, the
    pole-placed A_cl) against SciPy's CARE solver and python-control's care (independent of the
    lqr call design uses), the Riccati residual, and Kalman's return-difference identity.
    Without slycot, python-control's lqr and care are scipy's solve_continuous_are on the same
    A, b, Q, R: the same P, and K = R^-1 b' P formed in another order, 4 eps of |K| (measured
    at most 1 ulp, 2.2e-16); with slycot (SB02MD, another algorithm) they differ by CARE's
    forward error, ref_numeric.care_gain_error.  The identity to _return_difference_bound with
    the gain's error bounded by care_gain_error: measured 1.7e-16 .. 4e-13 of the largest
    coefficient, at most 0.8 of the bound (r = 1, where the gain's share is all of it); that
    bound is vacuous at r = 5, q / r = 1e6 (0.84: the closed loop's poles span -1000 .. -3.3,
    the Lyapunov operator's smallest singular value 2e-6).
    Not derived: the residual's 1e-8 |P A| (the Schur method is not backward stable, its
    residual grows with cond(U11); measured 2e-12 of |P A| at most)."""
    import control
    from scipy.linalg import solve_continuous_are

    from ref_numeric import care_gain_error

    try:
        import slycot  # noqa: F401
        same = False
    except ImportError:
        same = True

    for zeta, wn, q, rw in [(1.0, 10.0, 100.0, 0.01), (0.7, 20.0, 1e4, 0.01), (1.0, 3.0, 1.0, 1.0)]:
        ch = design_channel(r, zeta, wn, {"q": q, "r": rw, "horizon": None})
        A = ch.A_cl
        b = np.zeros((r, 1))
        b[-1, 0] = 1.0
        P = solve_continuous_are(A, b, q * np.eye(r), np.array([[rw]]))
        K = (b.T @ P).ravel() / rw
        assert ch.lq_gain.shape == (1, r)
        dK = care_gain_error(A, q, rw, K) * np.abs(K).max()
        tol = 4 * EPS * np.abs(K).max() if same else dK
        np.testing.assert_allclose(ch.lq_gain[0], K, rtol=0, atol=tol)
        X, _, G = control.care(A, b, q * np.eye(r), np.array([[rw]]))
        np.testing.assert_allclose(ch.lq_gain[0], np.asarray(G).ravel(), rtol=0, atol=tol)
        res = P @ A + A.T @ P - P @ b @ b.T @ P / rw + q * np.eye(r)
        assert np.abs(res).max() < 1e-8 * max(1.0, np.abs(P @ A).max())
        assert _return_difference_error(ch, q, rw) <= _return_difference_bound(ch, q, rw, dK)
        assert np.all(np.linalg.eigvals(A - b @ ch.lq_gain[:1]).real < 0)


def _steady_decay(A_cl, steady, T):
    """What remains of P(t) - P_ss at t = 0 relative to P_ss: it decays backward from P(T) = 0
    at twice the LQ closed loop's slowest rate, exp(-2 |Re p| T)."""
    b = np.zeros((len(A_cl), 1))
    b[-1, 0] = 1.0
    return float(np.exp(-2 * np.abs(np.linalg.eigvals(A_cl - b @ np.atleast_2d(steady)).real).min() * T))



def _riccati_offset(A_cl, q, r, T):
    """P(0) - P_ss of the finite-horizon Riccati equation in closed form, as the gain's offset
    b' (P(0) - P_ss) / r, and the condition of the solve it takes: with D = P - P_ss and the LQ
    closed loop A_K, -D' = A_K' D + D A_K - D b b' D / r, whose solution from D(T) = -P_ss is
    D = e^{A_K' s} (-P_ss^-1 + W(s))^-1 e^{A_K s}, s = T - t, W(s) = W_inf - e^{A_K s} W_inf
    e^{A_K' s} the Gramian of b b' / r (A_K W_inf + W_inf A_K' + b b' / r = 0); exact, and
    well behaved where the Hamiltonian's expm is not (stiff q / r)."""
    from scipy.linalg import expm, solve_continuous_are, solve_continuous_lyapunov

    n = len(A_cl)
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    P = solve_continuous_are(A_cl, b, q * np.eye(n), np.array([[r]]))
    A_K = A_cl - b @ b.T @ P / r
    W_inf = solve_continuous_lyapunov(A_K, -b @ b.T / r)
    E = expm(A_K * T)
    X = -np.linalg.inv(P) + W_inf - E @ W_inf @ E.T
    D = E.T @ np.linalg.solve(X, E)
    return (b.T @ D).ravel() / r, float(np.linalg.cond(X))

@pytest.mark.parametrize("r", [3, 4])
def test_finite_horizon_riccati_any_r(r):
    """The finite-horizon table of r = 3, 4 against the exact Hamiltonian propagation of the
    Riccati equation (conftest.riccati_gain_chain) at every row, uniform and log grids, to
    LSODA's error (measured 7e-11 .. 2.7e-10 of the largest gain, 0.50 .. 0.67 of the bound);
    P(T) = 0; far from T it is the steady gain."""
    lq = {"q": 100.0, "r": 0.01}
    for zeta, wn, T in [(1.0, 10.0, 3.0), (0.7, 5.0, 0.5)]:
        for grid in ("uniform", "log"):
            ch = design_channel(r, zeta, wn, {**lq, "horizon": T}, lq_grid=grid, table_points=201)
            assert ch.lq_gain.shape == (201, r) and ch.lq_times[0] == 0 and ch.lq_times[-1] == T
            K = riccati_gain_chain(ch.A_cl, lq["q"], lq["r"], T, ch.lq_times)
            err = np.abs(ch.lq_gain - K).max() / np.abs(K).max()
            # LSODA's error at design's tolerances, as in test_finite_horizon_riccati
            bound = 2 * lsoda_riccati_error(ch.A_cl, lq["q"], lq["r"], T, ch.lq_times).max() + hamiltonian_roundoff(T, n=r)
            assert err < bound, (r, T, grid, err, bound)
            assert np.abs(ch.lq_gain[-1]).max() <= _at_horizon(ch.lq_gain, lq["r"])   # P(T) = S = 0, as above
    steady = design_channel(r, 1.0, 10.0, {**lq, "horizon": None}).lq_gain[0]
    long = design_channel(r, 1.0, 10.0, {**lq, "horizon": 20.0}, lq_grid="log")
    # converged to the ARE's gain: what remains of P(T) = 0 (_steady_decay, 5e-43), and LSODA's
    # error, here its worst over the table (x 2, 3.3e-10 and 1.7e-9): loose, that worst is near
    # T and 20 s of the contracting backward flow leave 1e-4 of it at t = 0 (measured 2.1e-14 and
    # 8.8e-14, lqr's own round-off among it)
    lsoda = 2 * lsoda_riccati_error(long.A_cl, lq["q"], lq["r"], 20.0, long.lq_times).max()
    np.testing.assert_allclose(long.lq_gain[0], steady, rtol=lsoda + _steady_decay(long.A_cl, steady, 20.0))
    # a stiff channel at the schema's largest q / r (1e12; LSODA takes zero-length steps there,
    # and the Hamiltonian reference loses X's conditioning): 12 s before T, the steady gain plus
    # the slow mode's remaining decay (3.8e-9 of it for r = 3, 2.9e-7 for r = 4), which
    # _riccati_offset gives exactly; design's K(0) against that to LSODA's error where the gain
    # has converged (ref_numeric.lsoda_riccati_error, x 2, the first half of 25 times) and the
    # closed form's solve (cond(X) eps of the offset), and lqr's steady gain's few eps: measured
    # 4.8e-11 and 6.0e-11 of the gain, 0.15 and 0.09 of the bound.  P(T) = 0, the log grid
    # within its tolerance (168, 208 rows)
    stiff = {"q": 1e10, "r": 1e-2}
    steady = design_channel(r, 1.0, 10.0, {**stiff, "horizon": None}).lq_gain[0]
    A_s = design_channel(r, 1.0, 10.0, None).A_cl
    offset, cond_x = _riccati_offset(A_s, stiff["q"], stiff["r"], 12.0)
    lsoda_s = 2 * lsoda_riccati_error(A_s, stiff["q"], stiff["r"], 12.0, np.linspace(0.0, 12.0, 25))[:12].max()
    tol_s = (lsoda_s + 4 * r * EPS) * np.abs(steady).max() + cond_x * EPS * np.abs(offset).max()
    for grid in ("uniform", "log"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)   # the uniform table is capped
            ch = design_channel(r, 1.0, 10.0, {**stiff, "horizon": 12.0}, lq_grid=grid)
        assert np.isfinite(ch.lq_gain).all()
        np.testing.assert_allclose(ch.lq_gain[0], steady + offset, rtol=0, atol=tol_s)
        # P(T) = S = 0 to _at_horizon, rtol's share here (measured 1e-5, 0.04 of it)
        assert np.abs(ch.lq_gain[-1]).max() <= _at_horizon(ch.lq_gain, stiff["r"])
        assert grid == "uniform" or ch.lq_table_error <= LQ_TABLE_TOL


def _midpoint_errors(ch, zeta, wn, q, rw, T):
    """The worst error of ch.gain_at (the runtime's interpolation) at the midpoints and quarter
    points of every table interval (in the grid's own variable), against the independent
    riccati_gain_chain, over the largest gain."""
    n = len(ch.lq_times)
    sg = np.concatenate([(np.arange(n - 1) + f) / (n - 1) for f in (0.25, 0.5, 0.75)])
    if ch.lq_warp:
        L = np.log1p(T / ch.lq_warp)
        ts = T - ch.lq_warp * np.expm1((1 - sg) * L)
    else:
        ts = sg * T
    K = riccati_gain_chain(ch.A_cl, q, rw, T, ts)
    got = np.array([ch.gain_at(t) for t in ts])
    return np.abs(got - K).max() / np.abs(ch.lq_gain).max()


def test_lq_table_interpolation_error():
    """The review's finding and its fix (omega_n = 10, zeta = 1, q = 100, r = 0.01): the worst
    error of the interpolated gain (gain_at, the runtime's interpolation) at the quarter, mid and
    three-quarter points of every row interval, against the independent Riccati propagation, as
    a fraction of the largest gain.  Measured, midpoints only (all three points where different):

    =====  ======================  ============================  ========================
    T (s)  201 rows (today)        uniform, rows from tolerance  log grid (lq_grid='log')
    =====  ======================  ============================  ========================
    1      2.7e-2                  9.1e-4 (1268 rows)            9.0e-4 (62 rows)
    2      1.1e-1                  1.4e-3 (2000 rows, capped)    9.6e-4 (67 rows)
    12     4.9e-1 (6.7e-1)         4.1e-2 (2000 rows, capped)    9.1e-4 (88 rows)
    =====  ======================  ============================  ========================

    (At t = 0.999 T: 1.9e-2, 7.2e-2, 6.6e-1 with 201 rows; 6.6e-4, 5.1e-6, 1.2e-4 uniform;
    1.3e-4, 8.0e-5, 7.5e-4 log.)  r = 3, 4 on the log grid at T = 12: 102 and 128 rows, 9.1e-4.
    """
    zeta, wn, q, rw = 1.0, 10.0, 100.0, 0.01
    lq = lambda T: {"q": q, "r": rw, "horizon": T}
    for T, old_lo, capped in [(1.0, 2e-2, False), (2.0, 0.1, True), (12.0, 0.4, True)]:
        # design's lq_table_error is the same worst interpolation error against its own LSODA
        # dense output: the two worsts differ by at most the references' difference, LSODA's
        # error (x 2, as in test_finite_horizon_riccati) and the Hamiltonian's round-off
        # (measured 9e-14 .. 2e-11, 3e-4 .. 0.02 of that: LSODA's error is the table's worst,
        # the worst interpolation point sees less of it)
        ref_tol = 2 * lsoda_riccati_error(design_channel(2, zeta, wn, None).A_cl, q, rw, T,
                                          np.linspace(0.0, T, 201)).max() + hamiltonian_roundoff(T)
        old = design_channel(2, zeta, wn, lq(T), table_points=201)
        e_old = _midpoint_errors(old, zeta, wn, q, rw, T)
        assert e_old > old_lo and abs(e_old - old.lq_table_error) <= ref_tol, (T, e_old)
        if capped:
            with pytest.warns(RuntimeWarning, match="capped at 2000 rows"):
                uni = design_channel(2, zeta, wn, lq(T))
            assert len(uni.lq_times) == LQ_TABLE_MAX_POINTS
        else:
            uni = design_channel(2, zeta, wn, lq(T))
            assert LQ_TABLE_MIN_POINTS < len(uni.lq_times) < LQ_TABLE_MAX_POINTS
        e_uni = _midpoint_errors(uni, zeta, wn, q, rw, T)
        assert abs(e_uni - uni.lq_table_error) <= ref_tol and e_uni < e_old / 10, (T, e_uni)
        assert capped or e_uni <= LQ_TABLE_TOL
        np.testing.assert_allclose(uni.lq_times, np.linspace(0.0, T, len(uni.lq_times)), rtol=0, atol=0)
        lg = design_channel(2, zeta, wn, lq(T), lq_grid="log")
        e_log = _midpoint_errors(lg, zeta, wn, q, rw, T)
        assert e_log <= LQ_TABLE_TOL and len(lg.lq_times) <= 120 and lg.lq_warp > 0, (T, e_log, len(lg.lq_times))
    # an accurate table keeps today's 201 rows, bit for bit (slow gain: wn = 1, T = 1)
    a = design_channel(2, 1.0, 1.0, {"q": 1.0, "r": 1.0, "horizon": 1.0})
    b = design_channel(2, 1.0, 1.0, {"q": 1.0, "r": 1.0, "horizon": 1.0}, table_points=201)
    assert len(a.lq_times) == 201 and a.lq_table_error <= LQ_TABLE_TOL
    np.testing.assert_array_equal(a.lq_gain, b.lq_gain)
    # r = 4 on the log grid meets the tolerance too
    c = design_channel(4, 1.0, 10.0, lq(12.0), lq_grid="log")
    assert _midpoint_errors(c, 1.0, 10.0, q, rw, 12.0) <= LQ_TABLE_TOL and len(c.lq_times) < 200


def test_log_grid_gain_at_is_the_runtime_formula():
    """gain_at on the log grid: the rows at the nodes, held before 0 and after T, linear in the
    warped time sigma = 1 - log1p((T - t) / tau_w) / log1p(T / tau_w) between rows."""
    T = 2.0
    ch = design_channel(3, 1.0, 10.0, {"q": 100.0, "r": 0.01, "horizon": T}, lq_grid="log")
    n, tw = len(ch.lq_times), ch.lq_warp
    sigma = lambda t: 1 - np.log1p((T - t) / tw) / np.log1p(T / tw)
    # the times are the grid's map of the linspace, rounded (eps |t|), and sigma's slope is
    # 1 / ((T - t + tau_w) L), L = log1p(T / tau_w): sigma back to a few eps (4) plus eps |t|
    # times that slope (largest at T: 1.2e-14 here; measured 1.8e-15, 0.22 of it)
    L = np.log1p(T / tw)
    d_sigma = 4 * EPS + EPS * ch.lq_times / ((T - ch.lq_times + tw) * L)
    assert np.all(np.abs(sigma(ch.lq_times) - np.linspace(0, 1, n)) <= d_sigma)
    # at a node the weight is off by (n - 1) d_sigma, moving the gain by that of the step to the
    # next row, plus the interpolation's eps |K| (measured 1.7e-13, at most 0.03 of it)
    step = np.abs(np.diff(ch.lq_gain, axis=0)).max()
    for i in (0, 1, n // 2, n - 2, n - 1):
        tol = (n - 1) * d_sigma[i] * step + 2 * EPS * np.abs(ch.lq_gain).max()
        np.testing.assert_allclose(ch.gain_at(ch.lq_times[i]), ch.lq_gain[i], rtol=0, atol=tol)
    np.testing.assert_array_equal(ch.gain_at(-1.0), ch.lq_gain[0])
    np.testing.assert_array_equal(ch.gain_at(T + 1.0), ch.lq_gain[-1])
    i = n // 3
    t = T - tw * np.expm1((1 - (i + 0.3) / (n - 1)) * np.log1p(T / tw))
    # the same between two rows, t's rounding carried by sigma's slope there (measured 0.05)
    ds = 4 * EPS + EPS * t / ((T - t + tw) * L)
    tol = (n - 1) * ds * np.abs(ch.lq_gain[i + 1] - ch.lq_gain[i]).max() + 2 * EPS * np.abs(ch.lq_gain[i:i + 2]).max()
    np.testing.assert_allclose(ch.gain_at(t), 0.7 * ch.lq_gain[i] + 0.3 * ch.lq_gain[i + 1], rtol=0, atol=tol)


# --- rest-to-rest planning for any r (001, eq. 36-38) ---------------------------------------

def test_rest_to_rest_coefficients_closed_form():
    """s(u) = sum_j a_j u^j of degree 2r + 1: the known profiles, and the closed form
    s'(u) = (2r + 1)! / (r!)^2 u^r (1 - u)^r."""
    from math import factorial

    np.testing.assert_array_equal(rest_to_rest_coefficients(1), [0, 0, 3, -2])
    np.testing.assert_array_equal(rest_to_rest_coefficients(2), [0, 0, 0, 10, -15, 6])
    np.testing.assert_array_equal(rest_to_rest_coefficients(3), [0, 0, 0, 0, 35, -84, 70, -20])
    np.testing.assert_array_equal(rest_to_rest_coefficients(4), [0] * 5 + [126, -420, 540, -315, 70])
    for r in range(1, 9):
        a = Polynomial(rest_to_rest_coefficients(r))
        c = factorial(2 * r + 1) // factorial(r) ** 2
        expect = c * Polynomial([0, 1]) ** r * Polynomial([1, -1]) ** r
        np.testing.assert_array_equal(a.deriv().coef, expect.coef)
        # boundary conditions of the polynomial itself: s(0) = 0, s(1) = 1, s^(k) = 0 for k = 1..r
        # at both ends (integer coefficients, far below 2^53, at u = 0 and 1: exact), and s^(r+1)
        # is not (only r are zero)
        ends = [a(0.0), a(1.0) - 1.0] + [a.deriv(k)(u) for k in range(1, r + 1) for u in (0.0, 1.0)]
        np.testing.assert_array_equal(ends, 0)
        assert a.deriv(r + 1)(0.0) != 0 and a.deriv(r + 1)(1.0) != 0


@pytest.mark.parametrize("r", [1, 2, 3, 4])
def test_rest_to_rest_move(r):
    """RestToRest(start, end, t0, t1, order=r): rest at both ends (held exactly; just inside the
    move to the polynomial's value and rounding there), derivatives against central differences of the next lower one, the rows
    layout (ny, r + 1) of the runtime's reference, and the peak velocity and acceleration."""
    y0, y1, t0, t1 = np.array([0.1, -0.2, 0.3]), np.array([0.6, -1.2, 0.3]), 0.5, 2.0
    mv = RestToRest(y0, y1, t0, t1, order=r)
    eps = np.finfo(float).eps
    s_u, D = Polynomial(rest_to_rest_coefficients(r)), t1 - t0
    for t, y in ((t0, y0), (t0 - 1.0, y0), (t1, y1), (t1 + 1.0, y1)):
        at = mv.at(t)
        assert at.shape == (r + 1, 3)
        # held: y0 itself, or y0 + 1 (y1 - y0), two roundings of y1 (measured: equal), and no
        # derivative at all
        np.testing.assert_allclose(at[0], y, atol=2 * eps * np.abs(y1).max(), rtol=0)
        np.testing.assert_array_equal(at[1:], 0)
    # continuity into the polynomial branch: s^(k) ~ u^(r+1-k) near the ends, so the largest,
    # y^(r) = s^(r+1)(0) u / D^r dy with s^(r+1)(0) = c r!, c = (2r + 1)! / (r!)^2, is O(h)
    from math import factorial

    h = 1e-9
    bound = 2 * factorial(2 * r + 1) / factorial(r) * (h / D) / D ** r * np.abs(y1 - y0).max()
    for t, y, u in ((t0 + h, y0, h / D), (t1 - h, y1, 1 - h / D)):
        at = mv.at(t)
        # the position: |s(u) - s(end)| |dy| (c u^(r+1), 1e-18 and less) and Horner's rounding
        # of s near the end, (2m + 3) eps sum |a_j| u^j (measured at most 7.1e-15, r = 4 at t1,
        # 0.001 of it: the alternating coefficients up to 540 round far less than their sum)
        tol = (abs(s_u(u) - round(u)) + (2 * (2 * r + 1) + 3) * eps * Polynomial(np.abs(s_u.coef))(u)) \
            * np.abs(y1 - y0).max() + 2 * eps * np.abs(y1).max()
        np.testing.assert_allclose(at[0], y, atol=tol)
        np.testing.assert_allclose(at[1:], 0, atol=bound)
    # derivatives against central differences of the row below (step d = 1e-5), each element
    # to ref_numeric.central_difference_error: truncation d^2 / 6 |y^(k+2)(xi)|, xi in t +- d
    # (Lagrange's remainder; eq. 36's polynomial, its largest of t - d, t, t + d plus d |y^(k+3)|),
    # and each row's rounding, Horner's 2m eps sum |a_j| u^j (degree m, the a_j of s^(k), u at
    # t + d where the nonnegative sum is largest) plus 3 eps for / D^k, * dy and + start.  The
    # truncation is that remainder exactly, so where it dominates (the lower rows) the error is
    # the bound less the rounding's worst case: measured 0.91 (r = 1) .. 0.9993 (r = 4) of it
    from ref_numeric import EPS, central_difference_error

    d, dy, s_u = 1e-5, np.abs(y1 - y0), Polynomial(rest_to_rest_coefficients(r))
    rounding = lambda k, u: ((2 * (2 * r + 1 - k) + 3) * EPS * Polynomial(np.abs(s_u.deriv(k).coef))(u)
                             / D ** k * dy + (k == 0) * EPS * np.abs(y0))
    for t in np.linspace(t0 + 0.05, t1 - 0.05, 7):
        up, dn, at = mv.at(t + d), mv.at(t - d), mv.at(t)
        fd = (up[:-1] - dn[:-1]) / (2 * d)
        u, du = (t - t0) / D, d / D
        for k in range(1, r + 1):   # row k against the difference of row k - 1
            f3 = (max(abs(s_u.deriv(k + 2)(x)) for x in (u - du, u, u + du))
                  + du * max(abs(s_u.deriv(k + 3)(x)) for x in (u - du, u + du))) / D ** (k + 2) * dy
            f1 = abs(s_u.deriv(k)(u)) / D ** k * dy
            bound = central_difference_error(d, f3, rounding(k - 1, u + du), f1, t) + rounding(k, u + du)
            err = np.abs(at[k] - fd[k - 1])
            assert np.all(err <= bound), (r, t, k, err, bound)
    # rows: row i = [y_i, y_i', ..., y_i^(r)]; __call__ like QuinticMove
    t = 1.1
    np.testing.assert_array_equal(mv.rows(t), mv.at(t).T)
    assert mv.rows(t).shape == (3, r + 1)
    for k, yk in enumerate(mv(t)):
        np.testing.assert_array_equal(yk, mv.at(t)[k])
    # the same polynomials evaluated the same way, scaled by dy and shifted by y0 in the same
    # order: the same bits (measured: equal)
    np.testing.assert_array_equal(rest_to_rest(t, t0, t1, r) * (y1 - y0)[1] + np.r_[y0[1], np.zeros(r)],
                                  mv.rows(t)[1])
    # peak speed and acceleration against a dense sampling (and the quintic's 15/8, 10/sqrt(3)):
    # the grid's max falls short of a peak by at most Delta^2 / 8 |f''| (the nearest sample is
    # within Delta / 2 of it, where f' = 0), f'' the largest of the polynomial's next two
    # derivatives; r = 1's accelerations are forward differences of the velocity, off by
    # Delta / 2 |y'''| at the end where the peak is, and their rounding 2 eps |y'| / Delta; and a
    # few eps (4) of every value for the evaluations.  Measured: the velocity's peak sampled
    # exactly (u = 1/2 is a grid point); the accelerations 0.03 .. 0.57 of the bound, r = 1's
    # 0.99999996 (a cubic's forward difference is off by exactly Delta / 2 y''': the rest is
    # the rounding's worst case)
    ts = np.linspace(t0, t1, 20001)
    prof = np.array([mv.at(t) for t in ts])
    Delta, uu = ts[1] - ts[0], np.linspace(0.0, 1.0, 100001)
    top = lambda k: np.abs(s_u.deriv(k)(uu)).max() / D ** k * dy   # |y^(k)|'s largest
    tol_v = Delta ** 2 / 8 * top(3) + 4 * EPS * top(1)
    assert np.all(np.abs(np.abs(prof[:, 1]).max(axis=0) - mv.peak_velocity) <= tol_v)
    acc = prof[:, 2] if r >= 2 else np.diff(prof[:, 1], axis=0) / Delta
    tol_a = (Delta ** 2 / 8 * top(4) if r >= 2 else Delta / 2 * top(3) + 2 * EPS * top(1) / Delta) + 4 * EPS * top(2)
    assert np.all(np.abs(np.abs(acc).max(axis=0) - mv.peak_acceleration) <= tol_a)
    if r == 2:
        # the closed forms against the peak factors (c / 4^r, s'' at w = 1 / sqrt(2r - 1)) times
        # L / D^k: a few roundings each side, 4 eps (measured 0 and 0.78 eps)
        L, D = np.abs(y1 - y0), t1 - t0
        np.testing.assert_allclose(mv.peak_velocity, 15 / 8 * L / D, rtol=4 * EPS)
        np.testing.assert_allclose(mv.peak_acceleration, 10 / np.sqrt(3) * L / D ** 2, rtol=4 * EPS)
    if r == 1:  # s'' = 6 - 12 u: largest at the ends, where it jumps (a cubic is C^1 only)
        np.testing.assert_allclose(mv.peak_acceleration, 6 * np.abs(y1 - y0) / (t1 - t0) ** 2, rtol=4 * EPS)  # measured 0


def test_rest_to_rest_order_2_is_the_quintic():
    """order = 2 gives QuinticMove's and quintic's numbers to round-off: each side's s^(k)(u) /
    d^k, Horner's (or the factored forms') 2m + 3 roundings of sum |a_j| u^j (degree m), and
    u's own rounding carried by s^(k+1), of |dy|; + y0's eps (measured at most 0.04 of it;
    1.8e-14 absolute, a few ulps of the accelerations ~10)."""
    y0, y1 = np.array([0.2, -0.1]), np.array([1.0, -2.0])
    mv, q = RestToRest(y0, y1, 0.5, 1.5, order=2), QuinticMove(y0, y1, 0.5, 1.5)
    s_u, d = Polynomial([0, 0, 0, 10, -15, 6]), 1.0
    for t in np.r_[0.0, 0.5, np.linspace(0.5, 1.5, 37), 1.5, 2.0]:
        u = min(max((t - 0.5) / d, 0.0), 1.0)
        one = np.array([(2 * (5 - k) + 3) * Polynomial(np.abs(s_u.deriv(k).coef))(u) + u * abs(s_u.deriv(k + 1)(u))
                        for k in range(3)]) * EPS / d ** np.arange(3)
        tol = 2 * one
        tol_y = 2 * np.outer(one, np.abs(y1 - y0)) + np.outer([EPS, 0, 0], np.abs(y0) + np.abs(y1))
        err_y = np.abs(mv.at(t) - np.array(q(t)))
        err = np.abs(rest_to_rest(t, 0.5, 1.5, 2) - np.array(quintic(t, 0.5, 1.5)))
        assert np.all(err_y <= tol_y) and np.all(err <= tol), (t, err_y, tol_y, err, tol)
    assert RestToRest(0.0, 1.0, 0.0, 1.0).at(0.5).shape == (3, 1)   # scalars: ny = 1, order 2


@pytest.mark.parametrize("kwargs, match", [
    ({"start": [0, 0], "end": [1, 1, 1], "t0": 0, "t1": 1}, "one shape"),
    ({"start": [0], "end": [1], "t0": 1, "t1": 1}, "t1 > t0"),
    ({"start": [0], "end": [1], "t0": 0, "t1": 1, "order": 0}, "relative degree"),
])
def test_rest_to_rest_refuses(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RestToRest(**kwargs)
