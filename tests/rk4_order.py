"""The integrator's error, computed rather than guessed: a closed loop whose law linearizes
exactly at every RK4 stage (``rate=None``: the controller at every stage) has an error that
obeys e' = A e at each stage, and RK4 integrates that to the polynomial propagator below; its
distance from e^{At} e0 is RK4's own global error, and the run's distance from it is what
the plant adds (round-off, a constraint's drift, the nonlinear coordinates' share).
"""
from __future__ import annotations

import numpy as np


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
