"""numpy references of the runtime's numerical kernels (written out independently of the C)."""
from __future__ import annotations

import numpy as np


def condition_estimate(A):
    """The runtime's conditioning estimate of A (docs/firmware.md, "Singularities"), written out with
    LAPACK's LU (scipy, the same pivots as the runtime's): s / |A|_F with 1 / s^2 =
    max(|v|^2 / n, |z|^2 / |v|^2), LINPACK's start v = L^-T U^-T e (e_i = +-1 signed against
    the sum so far) and z = U^-1 L^-1 v; M = A, or A A' for a redundant A (then s = sqrt of
    M's), whose factors are the runtime's LDL' without pivoting (NumPy's Cholesky factor C:
    L = C diag(C)^-1, U = D L', D = diag(C)^2); 0 where M is not positive definite."""
    from scipy.linalg import lu_factor, solve_triangular

    A = np.asarray(A, float)
    n = A.shape[0]
    if A.shape[1] == n:
        M = A
        lu = lu_factor(M, check_finite=False)[0]
        U, L = np.triu(lu), np.tril(lu, -1) + np.eye(n)
    else:
        M = A @ A.T
        try:
            C = np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            return 0.0
        c = np.diag(C)
        L = C / c[None, :]
        U = (c ** 2)[:, None] * L.T
    w = np.zeros(n)
    for i in range(n):
        s = U[:i, i] @ w[:i]
        w[i] = ((-1.0 if s > 0 else 1.0) - s) / U[i, i]
    v = solve_triangular(L.T, w, lower=False, unit_diagonal=True)
    z = solve_triangular(U, solve_triangular(L, v, lower=True, unit_diagonal=True), lower=False)
    g2 = max(v @ v / n, (z @ z) / (v @ v))
    fro2 = np.sum(A * A)
    return np.sqrt(1 / (fro2 * g2)) if A.shape[1] == n else np.sqrt(1 / (fro2 * np.sqrt(g2)))
