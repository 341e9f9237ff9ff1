"""numpy references of the runtime's numerical kernels (written out independently of the C)."""
from __future__ import annotations

import numpy as np


def condition_estimate(A):
    """The runtime's conditioning estimate of A (README, "Singularities"), written out with
    LAPACK's LU (scipy, the same pivots as the runtime's): s / |A|_F, with 1 / s the largest
    growth |M^-1 x| / |x| seen from LINPACK's start y = M^-T e (e_i = +-1 signed against the
    sum so far) through three steps of inverse iteration on M'M; M = A, or A A' for a
    redundant A (then s = sqrt of M's)."""
    from scipy.linalg import lu_factor, lu_solve, solve_triangular

    A = np.asarray(A, float)
    n = A.shape[0]
    M = A if A.shape[1] == n else A @ A.T
    lu, piv = lu_factor(M, check_finite=False)
    U, L = np.triu(lu), np.tril(lu, -1) + np.eye(n)
    w = np.zeros(n)
    for i in range(n):
        s = U[:i, i] @ w[:i]
        w[i] = ((-1.0 if s > 0 else 1.0) - s) / U[i, i]
    y = solve_triangular(L.T, w, lower=False, unit_diagonal=True)
    for i in reversed(range(n - 1)):
        y[i], y[piv[i]] = y[piv[i]], y[i]
    best = np.linalg.norm(y) / np.sqrt(n)
    x = y / np.linalg.norm(y)
    for it in range(3):
        x = lu_solve((lu, piv), x, trans=it % 2)
        g = np.linalg.norm(x)
        best, x = max(best, g), x / g
    fro2 = np.sum(A * A)
    return 1 / (np.sqrt(fro2) * best) if A.shape[1] == n else np.sqrt(1 / (fro2 * best))
