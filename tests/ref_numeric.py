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



def care_gain_error(A, q, r, K):
    """A posteriori first-order bound on a steady LQ gain's error, relative to its largest
    entry: K = r^-1 b' P (b = e_n, Q = q I, R = r) of the channel A.  Any P near the solution
    whose residual R(P) = P A + A' P - P b b' P / r + Q is small lies within |R|_F / sep of it,
    sep = sigma_min(I kron A_K' + A_K' kron I) the closed loop A_K = A - b K's Lyapunov
    operator; here R is scipy's solution's (evaluated in floating point, plus that evaluation's
    own n eps of its terms' sizes), so the bound covers any gain within that of the true one.
    Vacuous (>= 1) where the equation is ill conditioned (sep tiny)."""
    from scipy.linalg import solve_continuous_are

    A = np.asarray(A, float)
    n = len(A)
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    P = solve_continuous_are(A, b, q * np.eye(n), np.array([[r]]))
    terms = np.abs(P @ A) + np.abs(A.T @ P) + np.abs(P @ b @ b.T @ P) / r + q * np.eye(n)
    res = P @ A + A.T @ P - P @ b @ b.T @ P / r + q * np.eye(n)
    A_K = A - b @ np.atleast_2d(np.asarray(K, float))
    sep = np.linalg.svd(np.kron(np.eye(n), A_K.T) + np.kron(A_K.T, np.eye(n)), compute_uv=False)[-1]
    dP = (np.linalg.norm(res) + 4 * n * EPS * np.linalg.norm(terms)) / sep
    return float(dP / r / np.abs(K).max())


def eig_roundoff(A):
    """The error bound of LAPACK's balanced QR on A's eigenvalues, the largest: backward error
    n eps |B|_F on the balanced B = D^-1 A D, amplified by an eigenvalue's condition 1 / |y' x|
    (unit left and right eigenvectors of B)."""
    from scipy.linalg import eig, matrix_balance

    B = matrix_balance(np.asarray(A, float), permute=False)[0]
    _, vl, vr = eig(B, left=True, right=True)
    s = np.abs(np.sum(vl.conj() * vr, axis=0)) / (np.linalg.norm(vl, axis=0) * np.linalg.norm(vr, axis=0))
    return float(len(B) * EPS * np.linalg.norm(B) / s.min())


def char_poly_roundoff(A):
    """The error bound of np.poly(A) (A's eigenvalues, then the monic polynomial with those
    roots), coefficient by coefficient, highest power first: the eigenvalues are exact for the
    balanced B + E, |E|_F <= n eps |B|_F, and det(sI - B - E) moves from det(sI - B) by
    tr(adj(sI - B) E) to first order, adj(sI - B) = sum_k B_k s^k with Faddeev-LeVerrier's
    B_(n-1) = I, B_(k-1) = B B_k + c_(n-k) I: coefficient k by at most |E|_F |B_k|_F (a cluster
    of roots, whose own errors are large, moves the coefficients no more than this); plus the
    products' rounding, n eps the coefficients of prod (s + |root_j|)."""
    from scipy.linalg import matrix_balance

    B = matrix_balance(np.asarray(A, float), permute=False)[0]
    n = len(B)
    c = np.poly(B)
    Bk, bound = np.eye(n), np.zeros(n + 1)
    for k in range(n - 1, -1, -1):       # the s^k coefficient is c[n - k]
        bound[n - k] = np.linalg.norm(Bk)
        Bk = B @ Bk + c[n - k] * np.eye(n)
    bound *= n * EPS * np.linalg.norm(B)
    return bound + n * EPS * np.abs(np.poly(-np.abs(np.linalg.eigvals(B))))
