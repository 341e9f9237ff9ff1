"""Independent estimates of numerical error, for setting tests' tolerances from an argument
rather than from a measurement (written out with numpy / scipy, never with mac's functions)."""
from __future__ import annotations

import numpy as np

EPS = np.finfo(float).eps


def lsoda_riccati_error(A, q, r, horizon, times, rtol=1e-10, atol=1e-12, tight=1e-3):
    """LSODA's own error on the finite-horizon Riccati equation of the channel x' = A x + e_n u
    (Q = q I, R = r, P(T) = 0), at the tolerances (rtol, atol) mac.design integrates it with:
    the same equation written out here and solved by scipy's LSODA at those tolerances and at
    `tight` times them, the gain's difference at each of `times` over the largest gain.
    (LSODA's global error is a tolerance-proportional multiple of rtol whose constant depends
    on the problem, 0.5 .. 7 on the channels of test_design; this measures it on the problem
    at hand instead of guessing it.)"""
    from scipy.integrate import solve_ivp

    A = np.asarray(A, float)
    n = len(A)
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    Q = q * np.eye(n)

    def rhs(_t, p):
        P = p.reshape(n, n)
        return -(P @ A + A.T @ P - P @ b @ b.T @ P / r + Q).ravel()

    times = np.asarray(times, float)

    def gain(rt, at):
        s = solve_ivp(rhs, (float(horizon), float(times[0])), np.zeros(n * n), t_eval=times[::-1],
                      rtol=rt, atol=at, method="LSODA")
        assert s.success, s.message
        return s.y.T[::-1].reshape(-1, n, n)[:, -1, :] / r

    K, K_tight = gain(rtol, atol), gain(rtol * tight, atol * tight)
    return np.abs(K - K_tight).max(axis=1) / np.abs(K_tight).max()


def hamiltonian_roundoff(horizon, h=1e-2, n=2):
    """The round-off of conftest.riccati_gain(_chain)'s exact propagation, relative: one
    n x n solve and a 2n x 2n product per step of <= h (a few n eps each; X is within O(h)
    of the identity, so its condition is ~1), over the ceil(T / h) steps."""
    return float(np.ceil(horizon / h) * 4 * n * EPS)


def central_difference_error(h, f3, f_round, f1=0.0, t=0.0):
    """The error bound of (f(t + h) - f(t - h)) / 2h against f'(t): truncation h^2 / 6 |f'''|
    (f3: its largest on [t - h, t + h]); the two values' rounding errors, at most f_round
    each, over 2h (f_round / h); and t +- h's own rounding (eps |t| / 2 each, carried by
    f' = f1: eps |t| |f1| / 2h)."""
    return h * h / 6 * np.abs(f3) + np.abs(f_round) / h + EPS * abs(t) * np.abs(f1) / (2 * h)

