"""The integrator's error, computed rather than guessed: a closed loop run with RK4 at dt and
at dt / 2 (the controller at every stage, so the loop is one smooth ODE and RK4 has order 4).

With e_h(t) the recorded error and e*(t) the designed response, d_h = e_h - e* is
C(t) h^4 + O(h^5) if the loop does follow e* (then d_h - 16 d_{h/2} = O(h^5): a fraction
O(lambda h) of d_h, lambda the fastest pole), while a law that misses e* by delta leaves
d_h - 16 d_{h/2} = -15 delta + O(h^4): the check below separates the two, and (16 d_{h/2} -
d_h) / 15 is Richardson's estimate of what is left at h -> 0.
"""
from __future__ import annotations

import numpy as np


def order4(run, expected, scale, dt, floor=1e-12):
    """Run `run(dt)` and `run(dt / 2)` (each returning (t, e), e (K, n)), against `expected(t)`
    (K, n), per channel in units of `scale` (n,).

    Returns
    -------
    dev : ndarray (n,)
        max_t |d_dt| / scale per channel (the deviation at dt).
    residual : float
        max |d_dt - 16 d_dt/2| / max(max |d_dt|, floor scale), over all channels and the dt grid: O(lambda dt)
        when the deviation is RK4's own, about 15 |delta| / |d_dt| when the law misses by delta.
    limit : ndarray (n,)
        max_t |16 d_dt/2 - d_dt| / 15 / scale: Richardson's h -> 0 deviation per channel.
    """
    scale = np.asarray(scale, float)
    t1, e1 = run(dt)
    t2, e2 = run(dt / 2)
    idx = np.searchsorted(t2, t1 - 1e-12)
    assert np.allclose(t2[idx], t1, rtol=0, atol=1e-12)
    d1 = (e1 - expected(t1)) / scale
    d2 = (e2[idx] - expected(t1)) / scale
    dev = np.abs(d1).max(axis=0)
    residual = float(np.abs(d1 - 16 * d2).max() / max(np.abs(d1).max(), floor))
    limit = np.abs(16 * d2 - d1).max(axis=0) / 15
    return dev, residual, limit


def rk4_response(A, x0, dt, t):
    """The first state of x' = A x from x0 as RK4 at step dt computes it, at the times t (on
    the dt grid from 0): x_{n+1} = (I + hA + (hA)^2/2 + (hA)^3/6 + (hA)^4/24) x_n.  A loop
    whose error obeys x' = A x at every RK4 stage (the exact linearization, evaluated at each
    stage) is integrated to this; its distance from e^{At} x0 is RK4's own global error."""
    A = np.asarray(A, float)
    hA = dt * A
    Phi, term = np.eye(len(A)), np.eye(len(A))
    for j in range(1, 5):
        term = term @ hA / j
        Phi = Phi + term
    steps = np.rint(np.asarray(t) / dt).astype(int)
    assert np.allclose(steps * dt, t, rtol=0, atol=1e-9)
    out, x = np.empty(len(steps)), np.asarray(x0, float)
    k = 0
    for n in range(steps.max() + 1):
        while k < len(steps) and steps[k] == n:
            out[k] = x[0]
            k += 1
        x = Phi @ x
    return out
