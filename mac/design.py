"""Stage 4, design: the linear part of the controller, per decoupled channel.

After the linearizing feedback every output is a chain of r integrators, ``y^(r) = v``
(seed 001, eq. 7-8).  Per channel:

* **pole placement** (seed 001, eq. 9-10): ``v = v_d - k1 e - k2 e'`` with ``k1 = omega_n^2``,
  ``k2 = 2 zeta omega_n``; for r > 2 the extra poles sit at ``-omega_n``;
* **command generator** (seed 001, eq. 11-12): ``v_d = y_d^(r) + sum_j k_j y_d^(j-1)``, so the
  error obeys ``e^(r) + k_r e^(r-1) + ... + k_1 e = dv``; the runtime writes this as
  ``v = y_d^(r) - sum_j k_j e^(j-1) + dv`` (the same thing without forming v_d);
* **LQ optimal error correction** (seed 001, eq. 13-16; seed 000, eq. 19):
  ``dv = -R^-1 b' P(t) e`` minimizing ``int dv' R dv + e' Q e dt + e(T)' S e(T)``; P from the
  algebraic Riccati equation (python-control ``lqr``) or, for a finite horizon T, from the
  Riccati differential equation integrated backward from P(T) = S and tabulated in time;
* **task planning** (seed 001, eq. 36-38): quintic rest-to-rest profiles as closed functions
  of time for position and orientation.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import control
import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["ChannelDesign", "design_channel", "quintic", "QuinticMove"]


@dataclass(frozen=True)
class ChannelDesign:
    """Linear design of one r-th order channel.

    Attributes
    ----------
    r : int
        Relative degree (number of integrators).
    k : ndarray (r,)
        Pole-placement gains on [e, e', ..., e^(r-1)].
    A_cl : ndarray (r, r)
        Error dynamics with pole placement (companion form).
    lq_times : ndarray (N,)
        Time grid of the LQ gain table, s; a single 0 for the steady-state gain.
    lq_gain : ndarray (N, r)
        LQ correction gain R^-1 b' P(t); zeros when the LQ loop is off.
    """
    r: int
    k: np.ndarray
    A_cl: np.ndarray
    lq_times: np.ndarray
    lq_gain: np.ndarray

    def gain_at(self, t: float) -> np.ndarray:
        """LQ gain at time t (linear interpolation, held past the table's ends)."""
        if len(self.lq_times) == 1:
            return self.lq_gain[0]
        return np.array([np.interp(t, self.lq_times, self.lq_gain[:, j]) for j in range(self.r)])


def _pd_gains(r: int, zeta: float, omega_n: float) -> np.ndarray:
    """Coefficients k_1..k_r of (s^2 + 2 zeta omega s + omega^2)(s + omega)^(r - 2)."""
    poly = np.array([1.0, 2 * zeta * omega_n, omega_n ** 2]) if r >= 2 else np.array([1.0, omega_n])
    for _ in range(r - 2):
        poly = np.polymul(poly, [1.0, omega_n])
    return poly[1:][::-1].copy()  # k_1 multiplies e, k_r multiplies e^(r-1)


def design_channel(r: int, zeta: float, omega_n: float, lq: dict | None,
                   table_points: int = 201) -> ChannelDesign:
    """Pole placement and LQ correction for a chain of `r` integrators.

    Parameters
    ----------
    r : int
    zeta, omega_n : float
        Damping ratio and natural frequency (rad/s), seed 001 eq. 9-10.
    lq : dict or None
        ``{'q': Q weight, 'r': R weight, 'horizon': T or None}``; Q = q I, R = r, S = 0.
    table_points : int
        Number of samples of the finite-horizon gain table.
    """
    k = _pd_gains(r, zeta, omega_n)
    A = np.zeros((r, r))
    A[:-1, 1:] = np.eye(r - 1)
    A[-1, :] = -k  # e^(r) = -sum k_j e^(j-1) + dv   (001, eq. 9)
    b = np.zeros((r, 1))
    b[-1, 0] = 1.0
    if lq is None:
        return ChannelDesign(r, k, A, np.zeros(1), np.zeros((1, r)))
    Q = lq["q"] * np.eye(r)
    R = np.array([[lq["r"]]])
    if lq.get("horizon") is None:
        K, _, _ = control.lqr(A, b, Q, R)  # steady state (001, eq. 16)
        return ChannelDesign(r, k, A, np.zeros(1), np.asarray(K).reshape(1, r))
    T = float(lq["horizon"])
    Rinv = 1.0 / lq["r"]

    def riccati(_t, p):  # -P' = P A + A' P - P b R^-1 b' P + Q   (001, eq. 15; 000, eq. 19)
        P = p.reshape(r, r)
        dP = -(P @ A + A.T @ P - Rinv * P @ b @ b.T @ P + Q)
        return dP.ravel()

    times = np.linspace(0.0, T, table_points)
    sol = solve_ivp(riccati, (T, 0.0), np.zeros(r * r), t_eval=times[::-1], rtol=1e-10,
                    atol=1e-12, method="LSODA")
    if not sol.success:
        raise RuntimeError(f"Riccati integration failed: {sol.message}")
    P = sol.y.T[::-1].reshape(-1, r, r)
    gains = np.array([Rinv * (b.T @ Pk).ravel() for Pk in P])
    return ChannelDesign(r, k, A, times, gains)


def quintic(t: float, t0: float, tf: float) -> tuple[float, float, float]:
    """Rest-to-rest quintic s(t) from 0 to 1 and its first two derivatives (001, eq. 36).

    ``s = 10 u^3 - 15 u^4 + 6 u^5`` with ``u = (t - t0)/(tf - t0)`` clipped to [0, 1]: zero
    velocity and acceleration at both ends, peak velocity at mid-time.
    """
    if t <= t0:
        return 0.0, 0.0, 0.0
    if t >= tf:
        return 1.0, 0.0, 0.0
    d = tf - t0
    u = (t - t0) / d
    s = u ** 3 * (10 - 15 * u + 6 * u ** 2)
    sd = 30 * u ** 2 * (1 - u) ** 2 / d
    sdd = 60 * u * (1 - u) * (1 - 2 * u) / d ** 2
    return s, sd, sdd


@dataclass(frozen=True)
class QuinticMove:
    """Straight-line task-space move y(t) = y0 + s(t) (y1 - y0) (001, eq. 36-38).

    Position moves along the segment A -> B with the quintic arc length r(t) = L s(t)
    (eq. 36-37); orientation coordinates move with the same quintic profile (the rest-to-rest
    polynomial of eq. 38 applied to each ZYX angle).
    """
    y0: np.ndarray
    y1: np.ndarray
    t0: float
    tf: float

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y_d, y_d', y_d'') at time t, each shape (ny,)."""
        s, sd, sdd = quintic(t, self.t0, self.tf)
        dy = np.asarray(self.y1, dtype=float) - np.asarray(self.y0, dtype=float)
        return np.asarray(self.y0, dtype=float) + s * dy, sd * dy, sdd * dy


def hold(y: Sequence[float]):
    """A constant reference y_d(t) = y."""
    y = np.asarray(y, dtype=float)
    z = np.zeros_like(y)
    return lambda t: (y, z, z)
