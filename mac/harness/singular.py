"""States near the singular sets of an arm's output map, and the runtime's conditioning
estimate checked against numpy's singular values there.

The singular set of ``y(q)`` is where ``sigma_min(dy/dq) = 0``.  :func:`singular_points`
walks from random joint states onto it by Newton steps on sigma_min (its gradient is
``u' (dJ/dq_k) v`` for the singular pair (u, v)), so it finds whichever sets the arm has
(a PUMA 560's wrist, elbow and shoulder; a UR5's; a Panda's) without knowing them;
:func:`near_singular_states` scatters states around those points at distances spread
log-uniformly over 1e-9 .. 1e-1 rad, so the true conditioning covers the decades around
every threshold.  :func:`conditioning_table` runs the compiled controller at those states.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model, joint_bounds

__all__ = ["ConditioningSample", "conditioning_table", "near_singular_states", "singular_points"]


def _smin(J: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, float]:
    U, S, Vt = np.linalg.svd(J)
    return S[-1], U[:, len(S) - 1], Vt[len(S) - 1], S[0]


def singular_points(model: Model, n: int, rng: np.random.Generator, *, iterations: int = 40,
                    tol: float = 1e-13) -> np.ndarray:
    """Joint states (n, nq) on the singular set of the output Jacobian, rad.

    Parameters
    ----------
    model : Model
    n : int
        Number of points.
    rng : numpy Generator
    iterations : int
        Newton steps per start (a start that does not reach ``sigma_min / sigma_max < tol``
        is replaced by a new one).
    """
    lo, hi = joint_bounds(model.system)
    out: list[np.ndarray] = []
    h = 1e-7
    while len(out) < n:
        q = rng.uniform(lo, hi)
        for _ in range(iterations):
            s, u, v, smax = _smin(model.output_jacobian(q))
            if s < tol * smax:
                out.append(q)
                break
            g = np.empty(len(q))
            for k in range(len(q)):
                dq = np.zeros(len(q))
                dq[k] = h
                dJ = (model.output_jacobian(q + dq) - model.output_jacobian(q - dq)) / (2 * h)
                g[k] = u @ dJ @ v
            if not np.any(g):
                break
            q = q - s * g / (g @ g)  # Newton on sigma_min(q) = 0 along its gradient
    return np.array(out)


def near_singular_states(model: Model, n: int, rng: np.random.Generator, *, points: int = 100,
                         scales: tuple[float, float] = (1e-9, 1e-1)) -> np.ndarray:
    """n joint states (n, nq) around `points` singular points, each displaced by a random
    direction times a distance log-uniform in `scales` (rad, m for prismatic joints)."""
    base = singular_points(model, points, rng)
    d = rng.standard_normal((n, model.nq))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = 10 ** rng.uniform(np.log10(scales[0]), np.log10(scales[1]), n)
    return base[rng.integers(0, len(base), n)] + d * r[:, None]


@dataclass
class ConditioningSample:
    """The runtime at states near singular sets, beside numpy.

    Attributes
    ----------
    q : (n, nq)
    true : (n,)
        numpy's sigma_min / sigma_max of the output Jacobian (per arm block: the smallest).
    estimate : (n,)
        The runtime's conditioning estimate (``<name>_conditioning`` after the step).
    status : (n,) int
    tau_max : (n,)
        Largest |tau_i| of the step, N m.
    """
    q: np.ndarray
    true: np.ndarray
    estimate: np.ndarray
    status: np.ndarray
    tau_max: np.ndarray

    def worst_ok_torque(self) -> float:
        """Largest |tau| among the steps that returned status 0 (N m)."""
        ok = self.status == 0
        return float(self.tau_max[ok].max()) if ok.any() else 0.0


def conditioning_table(ctrl, model: Model, qs: np.ndarray, offset: float = 0.01) -> ConditioningSample:
    """Step `ctrl` (a loaded single-arm Controller) at every state of `qs` with qd = 0 and
    the target ``y(q) + offset`` (m and rad), and record status, estimate and torque."""
    n = len(qs)
    true, est, status, tmax = np.empty(n), np.empty(n), np.empty(n, dtype=int), np.empty(n)
    z = np.zeros(model.nq)
    zy = np.zeros(model.ny)
    for i, q in enumerate(qs):
        s = np.linalg.svd(model.output_jacobian(q), compute_uv=False)
        true[i] = s[-1] / s[0]
        ctrl.reset()
        tau = ctrl.step(0.0, q, z, model.output(q) + offset, zy, zy)
        status[i] = ctrl.last_status
        est[i] = ctrl.conditioning
        tmax[i] = np.abs(tau).max()
    return ConditioningSample(qs, true, est, status, tmax)
