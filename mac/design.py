"""Stage 4, design: the linear part of the controller, per decoupled channel.

After the linearizing feedback every output is a chain of r integrators, ``y^(r) = v``
(seed 001, eq. 7-8); r is the output's relative degree (2 for torque-driven rigid arms, 3
with motor-voltage inputs, 4 for flexible joints).  Per channel:

* **pole placement** (seed 001, eq. 9-10): ``v = v_d - sum_j k_j e^(j-1)``, the gains being
  the coefficients of the channel polynomial
  ``s^r + k_r s^(r-1) + ... + k_1``.  From ``{zeta, omega_n}`` it is
  ``(s^2 + 2 zeta omega_n s + omega_n^2) (s + omega_n)^(r - 2)`` (r >= 2; so ``k1 = omega_n^2``,
  ``k2 = 2 zeta omega_n`` for r = 2) and ``s + omega_n`` for r = 1 (zeta unused); from an
  explicit list of r poles it is ``prod (s - p_i)`` (see :func:`parse_poles`);
* **command generator** (seed 001, eq. 11-12): ``v_d = y_d^(r) + sum_j k_j y_d^(j-1)``, so the
  error obeys ``e^(r) + k_r e^(r-1) + ... + k_1 e = dv``; the runtime writes this as
  ``v = y_d^(r) - sum_j k_j e^(j-1) + dv`` (the same thing without forming v_d);
* **LQ optimal error correction** (seed 001, eq. 13-16; seed 000, eq. 19):
  ``dv = -R^-1 b' P(t) e`` on ``e = [e, e', ..., e^(r-1)]``, ``b = e_r``, minimizing
  ``int dv' R dv + e' Q e dt + e(T)' S e(T)`` with ``Q = q I_r``, ``R = r``, ``S = 0``; P from
  the algebraic Riccati equation (python-control ``lqr``) or, for a finite horizon T, from the
  Riccati differential equation integrated backward from P(T) = S and tabulated on a uniform
  time grid whose size is chosen from an interpolation-error tolerance (see
  :func:`design_channel`);
* **task planning** (seed 001, eq. 36-38): rest-to-rest polynomial profiles as closed
  functions of time, the quintic for r = 2 (:func:`quintic`, :class:`QuinticMove`) and the
  degree-(2r + 1) polynomial with r derivatives at rest at both ends for any r
  (:func:`rest_to_rest`, :class:`RestToRest`).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import control
import numpy as np
from numpy.polynomial import polynomial as _P
from scipy.integrate import solve_ivp

from .describe.poles import check_r, parse_poles

__all__ = ["ChannelDesign", "design_channel", "parse_poles", "quintic", "QuinticMove",
           "rest_to_rest", "rest_to_rest_coefficients", "RestToRest",
           "LQ_TABLE_TOL", "LQ_TABLE_MAX_POINTS", "LQ_TABLE_MIN_POINTS"]

#: Worst linear-interpolation error of the finite-horizon gain table between its rows (quarter,
#: mid and three-quarter points), as a fraction of the largest gain, that
#: :func:`design_channel` aims for.
LQ_TABLE_TOL = 1e-3
#: The fewest rows of a finite-horizon table (the size every table had before the tolerance).
LQ_TABLE_MIN_POINTS = 201
#: The most rows of a finite-horizon table (flash: 2000 r reals per distinct channel design).
LQ_TABLE_MAX_POINTS = 2000


@dataclass(frozen=True)
class ChannelDesign:
    """Linear design of one r-th order channel.

    Attributes
    ----------
    r : int
        Relative degree (number of integrators).
    k : ndarray (r,)
        Pole-placement gains on [e, e', ..., e^(r-1)] (k_1 multiplies e).
    A_cl : ndarray (r, r)
        Error dynamics with pole placement (companion form, last row -k).
    lq_times : ndarray (N,)
        Time grid of the LQ gain table, s, uniform from ``lq_times[0]`` to the horizon T
        uniform in t (``lq_warp = 0``) or in the warped time of ``lq_grid='log'``
        (``lq_warp = tau_w > 0``), always from 0 to the horizon T; a single 0 for the
        steady-state gain.
    lq_gain : ndarray (N, r)
        LQ correction gain R^-1 b' P(t), 1/s^(r - j) on e^(j-1); zeros when the LQ loop is off.
    poles : ndarray (r,) complex or None
        The pole-placement poles (roots of the channel polynomial), sorted by real part then
        imaginary part.
    lq_table_error : float
        Worst error of the linear interpolation of the table at the quarter, mid and
        three-quarter points of its intervals, as a fraction of the largest gain; 0 for a
        single row.
    lq_warp : float
        tau_w (s) of the log grid, 0 for the uniform grid (see :func:`design_channel`).
    """
    r: int
    k: np.ndarray
    A_cl: np.ndarray
    lq_times: np.ndarray
    lq_gain: np.ndarray
    poles: np.ndarray | None = None
    lq_table_error: float = 0.0
    lq_warp: float = 0.0

    def gain_at(self, t: float) -> np.ndarray:
        """LQ gain (r,) at time t (s): linear interpolation, held past the table's ends.

        On the uniform grid (``lq_warp = 0``) the interpolation is linear in t; on the log
        grid it is linear in the warped time sigma of :func:`design_channel` (``lq_grid='log'``),
        as the runtime must do it."""
        if len(self.lq_times) == 1:
            return self.lq_gain[0]
        if self.lq_warp == 0:
            return np.array([np.interp(t, self.lq_times, self.lq_gain[:, j]) for j in range(self.r)])
        n, T, tw = len(self.lq_times), float(self.lq_times[-1]), float(self.lq_warp)
        tau = min(max(T - float(t), 0.0), T)
        s = (1.0 - math.log1p(tau / tw) / math.log1p(T / tw)) * (n - 1)
        s = min(max(s, 0.0), n - 1.0)
        i0 = min(int(s), n - 2)
        f = s - i0
        return (1 - f) * self.lq_gain[i0] + f * self.lq_gain[i0 + 1]


# ---------------------------------------------------------------------------------------------
# pole placement (001, eq. 9-10)

def _pd_gains(r: int, zeta: float, omega_n: float) -> np.ndarray:
    """Coefficients k_1..k_r of (s^2 + 2 zeta omega s + omega^2)(s + omega)^(r - 2).

    For r = 1 the channel polynomial is ``s + omega_n`` (zeta unused): the single pole at the
    natural frequency, the same place as the extra poles of r > 2.
    """
    poly = np.array([1.0, 2 * zeta * omega_n, omega_n ** 2]) if r >= 2 else np.array([1.0, omega_n])
    for _ in range(r - 2):
        poly = np.polymul(poly, [1.0, omega_n])
    return poly[1:][::-1].copy()  # k_1 multiplies e, k_r multiplies e^(r-1)


def _gains_from_poles(p: np.ndarray) -> np.ndarray:
    """k_1..k_r of prod (s - p_i) (conjugate pairs: the coefficients are real)."""
    poly = np.real(np.poly(p))  # [1, k_r, ..., k_1]; imaginary parts are round-off of the pairs
    return poly[1:][::-1].copy()


# ---------------------------------------------------------------------------------------------
# LQ error correction (001, eq. 13-16; 000, eq. 19)

def _riccati_rhs(A: np.ndarray, b: np.ndarray, Q: np.ndarray, Rinv: float) -> Callable:
    r = len(A)

    def riccati(_t, p):  # -P' = P A + A' P - P b R^-1 b' P + Q   (001, eq. 15; 000, eq. 19)
        P = p.reshape(r, r)
        dP = -(P @ A + A.T @ P - Rinv * P @ b @ b.T @ P + Q)
        return dP.ravel()
    return riccati


def _riccati_table(A, b, Q, Rinv, T: float, times: np.ndarray) -> np.ndarray:
    """Gains (N, r) at ascending `times` (<= T), integrated backward from P(T) = 0."""
    r = len(A)
    sol = solve_ivp(_riccati_rhs(A, b, Q, Rinv), (T, float(times[0])), np.zeros(r * r),
                    t_eval=times[::-1], rtol=1e-10, atol=1e-12, method="LSODA")
    if not sol.success:
        raise RuntimeError(f"Riccati integration failed: {sol.message}")
    P = sol.y.T[::-1].reshape(-1, r, r)
    return np.array([Rinv * (b.T @ Pk).ravel() for Pk in P])


def _riccati_dense(A, b, Q, Rinv, T: float) -> Callable[[np.ndarray], np.ndarray]:
    """The gain as a function of time on [0, T] (LSODA's dense output): t (M,) -> (M, r).

    Stepped by hand rather than by ``solve_ivp(dense_output=True)``, which refuses the
    zero-length steps LSODA takes on stiff channels (q / r ~ 1e12)."""
    from scipy.integrate import LSODA, OdeSolution

    r = len(A)
    solver = LSODA(_riccati_rhs(A, b, Q, Rinv), T, np.zeros(r * r), 0.0, rtol=1e-10, atol=1e-12)
    ts, pieces = [T], []
    while solver.status == "running":
        msg = solver.step()
        if solver.status == "failed":
            raise RuntimeError(f"Riccati integration failed: {msg}")
        if solver.t != ts[-1]:
            ts.append(solver.t)
            pieces.append(solver.dense_output())
    sol = OdeSolution(ts, pieces)
    # b = e_r, so R^-1 b' P is R^-1 times the last row of P
    return lambda t: Rinv * np.atleast_2d(sol(np.asarray(t, float)).T)[:, (r - 1) * r:]


def _uniform(t0: float, T: float) -> Callable[[np.ndarray], np.ndarray]:
    """The uniform grid's map sigma in [0, 1] -> t = t0 + sigma (T - t0)."""
    return lambda sg: t0 + np.asarray(sg, float) * (T - t0)


def _log_warp(T: float, tau_w: float) -> Callable[[np.ndarray], np.ndarray]:
    """The log grid's map sigma in [0, 1] -> t = T - tau_w expm1((1 - sigma) log1p(T / tau_w)),
    the inverse of sigma = 1 - log1p((T - t) / tau_w) / log1p(T / tau_w): rows spaced about
    tau_w dsigma near the horizon, where the gain changes fastest, and geometrically wider
    towards t = 0, where it has converged to the steady one."""
    L = math.log1p(T / tau_w)
    return lambda sg: np.clip(T - tau_w * np.expm1((1.0 - np.asarray(sg, float)) * L), 0.0, T)


def _interp_error(gain: Callable, grid: Callable, n: int) -> float:
    """Worst |linear interpolation - gain| at the quarter, mid and three-quarter points (in
    sigma, the variable the runtime interpolates in) of every interval of the n-row grid
    t = grid(sigma), over the largest |gain|.  (For a fine table the midpoint is the worst
    point, h^2 / 8 |K''|; on a coarse one, where K changes within an interval, it need not be.)"""
    sg = np.linspace(0.0, 1.0, n)
    g, scale, err = gain(grid(sg)), 0.0, 0.0
    scale = np.abs(g).max()
    for f in (0.25, 0.5, 0.75):
        gm = gain(grid(sg[:-1] + f * (sg[1:] - sg[:-1])))
        scale = max(scale, np.abs(gm).max())
        err = max(err, np.abs(gm - ((1 - f) * g[:-1] + f * g[1:])).max())
    return 0.0 if scale == 0 else float(err / scale)


def _table_size(gain: Callable, grid: Callable, tol: float, n_min: int,
                n_max: int) -> tuple[int, float]:
    """The fewest rows n in [n_min, n_max] of the grid whose interpolation error is <= tol (or
    n_max), and that error.  Linear interpolation's error is h^2 / 8 |K''|, so from a measured
    error e at n rows the rows needed are about 1 + (n - 1) sqrt(e / tol)."""
    n = n_min
    err = _interp_error(gain, grid, n)
    for _ in range(12):
        if err <= tol or n >= n_max:
            break
        n = min(n_max, max(n + 1, int(math.ceil(1 + (n - 1) * math.sqrt(err / tol) * 1.05))))
        err = _interp_error(gain, grid, n)
    return n, err


def design_channel(r: int, zeta: float | None = None, omega_n: float | None = None,
                   lq: Mapping[str, Any] | None = None, poles: Any = None, *,
                   table_points: int | None = None, table_tol: float = LQ_TABLE_TOL,
                   max_table_points: int = LQ_TABLE_MAX_POINTS,
                   lq_grid: str = "uniform") -> ChannelDesign:
    """Pole placement and LQ correction for a chain of `r` integrators.

    The positional call of the r = 2 engine, ``design_channel(2, zeta, omega_n, lq)``, is
    unchanged.

    Parameters
    ----------
    r : int
        Relative degree, >= 1.
    zeta, omega_n : float, optional
        Damping ratio (> 0) and natural frequency (rad/s, > 0), seed 001 eq. 9-10: the channel
        polynomial ``(s^2 + 2 zeta omega_n s + omega_n^2) (s + omega_n)^(r - 2)``, or
        ``s + omega_n`` for r = 1.  Give these or `poles`, not both.
    lq : mapping or None
        ``{'q': Q weight, 'r': R weight, 'horizon': T (s) or None}``, optionally ``'q_rate'``;
        Q = diag(q, q_rate, ..., q_rate) on [e, e', ...] (q_rate absent: Q = q I_r), R = r,
        S = 0; None switches the LQ loop off (zero gain).
    poles : sequence of r poles, or mapping {zeta, omega_n}, optional
        Explicit closed-loop poles (rad/s; see :func:`parse_poles`: numbers, ``[re, im]``
        pairs or Python complex, complex ones with their conjugates, all with real part < 0);
        the gains are the coefficients of ``prod (s - p_i)``.  A mapping ``{zeta, omega_n}``
        (the system file's ``controller.poles``) is the same as passing zeta and omega_n.
    table_points : int, optional
        Rows N of the finite-horizon gain table, forced (>= 2).  By default the fewest rows
        whose worst linear-interpolation error between rows (at the quarter, mid and
        three-quarter points of every interval) is <= `table_tol` of the largest gain, measured against the Riccati solution itself (LSODA's dense
        output), at most `max_table_points`; on the uniform grid at least
        :data:`LQ_TABLE_MIN_POINTS` (today's 201, so a table that was accurate is unchanged).
        A table capped above the tolerance warns (RuntimeWarning).
    table_tol : float
        That tolerance (fraction of the largest gain).
    max_table_points : int
        The cap on the rows (flash: N r reals per distinct channel design).
    lq_grid : {'uniform', 'log'}
        Where the N rows are.  ``'uniform'`` (default; today's C runtime): ``t_i = i T / (N - 1)``,
        the runtime's index ``s = t / MAC_LQ_T (MAC_LQ_N - 1)``.  ``'log'``: uniform in the
        warped time ``sigma = 1 - log1p((T - t) / tau_w) / log1p(T / tau_w)``, i.e.
        ``t_i = T - tau_w expm1((1 - i / (N - 1)) log1p(T / tau_w))``, with tau_w (s,
        ``ChannelDesign.lq_warp``) chosen for the fewest rows: 60-130 rows instead of
        1,200-18,000 for the same tolerance.  It needs the C runtime to compute, with
        ``MAC_LQ_TW = lq_warp`` and ``MAC_LQ_INVL = 1 / log1p(MAC_LQ_T / MAC_LQ_TW)`` emitted,
        ``tau = MAC_LQ_T - t`` clamped to [0, MAC_LQ_T] and
        ``s = (1 - log1p(tau / MAC_LQ_TW) MAC_LQ_INVL) (MAC_LQ_N - 1)``, then clamp, i0 and the
        linear interpolation between rows i0 and i0 + 1 as now (:meth:`ChannelDesign.gain_at`
        does exactly that).

    Returns
    -------
    ChannelDesign

    Raises
    ------
    ValueError
        A relative degree below 1, both or neither of (zeta, omega_n) and `poles`, zeta or
        omega_n not > 0, invalid poles (:func:`parse_poles`), table_points < 2 or an unknown
        lq_grid.
    """
    r = check_r(r)
    if lq_grid not in ("uniform", "log"):
        raise ValueError(f"lq_grid must be 'uniform' or 'log', got {lq_grid!r}")
    if isinstance(poles, Mapping):
        if zeta is not None or omega_n is not None:
            raise ValueError("give the poles either as zeta, omega_n or as poles, not both")
        unknown = set(poles) - {"zeta", "omega_n"}
        if unknown:
            raise ValueError(f"poles: unknown keys {sorted(unknown)} (expected zeta, omega_n)")
        zeta, omega_n, poles = poles.get("zeta"), poles.get("omega_n"), None
    if poles is not None:
        if zeta is not None or omega_n is not None:
            raise ValueError("give the poles either as zeta, omega_n or as poles, not both")
        p = parse_poles(poles, r)
        k = _gains_from_poles(p)
    else:
        if zeta is None or omega_n is None:
            raise ValueError("design_channel needs zeta and omega_n, or poles")
        if not (zeta > 0 and omega_n > 0):
            raise ValueError(f"zeta and omega_n must be > 0 (poles in the open left half-plane), "
                             f"got zeta={zeta!r}, omega_n={omega_n!r}")
        k = _pd_gains(r, float(zeta), float(omega_n))
        p = np.array(sorted(np.roots(np.r_[1.0, k[::-1]]).astype(complex),
                            key=lambda z: (z.real, z.imag)))
    A = np.zeros((r, r))
    A[:-1, 1:] = np.eye(r - 1)
    A[-1, :] = -k  # e^(r) = -sum k_j e^(j-1) + dv   (001, eq. 9)
    b = np.zeros((r, 1))
    b[-1, 0] = 1.0  # dv enters the last integrator
    if lq is None:
        return ChannelDesign(r, k, A, np.zeros(1), np.zeros((1, r)), p)
    # Q = diag(q, q_rate, ..., q_rate) on [e, e', ...]; q_rate absent: Q = q I  (001, eq. 14)
    Q = np.diag([lq["q"]] + [lq.get("q_rate", lq["q"])] * (r - 1)).astype(float)
    R = np.array([[lq["r"]]])
    if lq.get("horizon") is None:
        K, _, _ = control.lqr(A, b, Q, R)  # steady state (001, eq. 16)
        return ChannelDesign(r, k, A, np.zeros(1), np.asarray(K).reshape(1, r), p)
    T = float(lq["horizon"])
    Rinv = 1.0 / lq["r"]
    if table_points is not None and int(table_points) < 2:
        raise ValueError(f"table_points must be >= 2, got {table_points!r}")
    dense = _riccati_dense(A, b, Q, Rinv, T)
    n_cap = max(2, int(max_table_points))
    if lq_grid == "uniform":
        tau_w, grid = 0.0, _uniform(0.0, T)
        if table_points is not None:
            n = int(table_points)
            err = _interp_error(dense, grid, n)
        else:
            n, err = _table_size(dense, grid, table_tol, min(LQ_TABLE_MIN_POINTS, n_cap), n_cap)
    else:
        # tau_w: the fewest rows over a coarse scan, T 10^(-j/2) and 10^(j/2) / rho with rho the
        # spectral radius of the Hamiltonian [[A, -b R^-1 b'], [-Q, -A']] (001, eq. 15), the
        # fastest rate of the Riccati transient; the error is flat around the optimum
        H = np.block([[A, -Rinv * b @ b.T], [-Q, -A.T]])
        rho = float(np.abs(np.linalg.eigvals(H)).max())
        cands = {T * 10.0 ** (-j / 2) for j in range(1, 15)}
        if rho > 0:
            cands |= {10.0 ** (j / 2) / rho for j in range(-3, 4) if 10.0 ** (j / 2) / rho < T}
        best = None
        for tw in sorted(cands, reverse=True):
            g = _log_warp(T, tw)
            if table_points is not None:
                cand = (int(table_points), _interp_error(dense, g, int(table_points)))
            else:
                cand = _table_size(dense, g, table_tol, 8, n_cap)
            if best is None or (cand[0], cand[1]) < (best[0], best[1]):
                best = (*cand, tw)
        n, err, tau_w = best
        grid = _log_warp(T, tau_w)
    if table_points is None and err > table_tol:
        warnings.warn(f"the LQ gain table of horizon {T:g} s is capped at {n} rows with a worst "
                      f"interpolation error of {err:.2g} of the largest gain (> {table_tol:g})"
                      + ("; lq_grid='log' needs about 100 rows" if lq_grid == "uniform" else ""),
                      RuntimeWarning, stacklevel=2)
    times = np.linspace(0.0, T, n) if lq_grid == "uniform" else grid(np.linspace(0.0, 1.0, n))
    if lq_grid == "log":
        times[0], times[-1] = 0.0, T
    gains = _riccati_table(A, b, Q, Rinv, T, times)
    return ChannelDesign(r, k, A, times, gains, p, err, tau_w)


# ---------------------------------------------------------------------------------------------
# task planning (001, eq. 36-38)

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


def rest_to_rest_coefficients(order: int) -> np.ndarray:
    """Coefficients of the rest-to-rest polynomial s(u) of degree 2 order + 1, ascending.

    s(0) = 0, s(1) = 1 and its first `order` derivatives vanish at u = 0 and u = 1, so
    ``s'(u) = c u^r (1 - u)^r`` with ``c = (2r + 1)! / (r!)^2`` and
    ``s(u) = c sum_i C(r, i) (-1)^i u^(r + 1 + i) / (r + 1 + i)``: for r = 2 the quintic
    ``10 u^3 - 15 u^4 + 6 u^5`` (001, eq. 36), for r = 3 ``35 u^4 - 84 u^5 + 70 u^6 - 20 u^7``.

    Returns
    -------
    ndarray (2 order + 2,)
        ``a[j]`` multiplies u^j (integers, exact in floating point for order <= 12).
    """
    r = check_r(order)
    c = math.factorial(2 * r + 1) // math.factorial(r) ** 2
    a = np.zeros(2 * r + 2)
    for i in range(r + 1):
        num = c * math.comb(r, i)
        assert num % (r + 1 + i) == 0  # the coefficients are integers
        a[r + 1 + i] = (-1) ** i * (num // (r + 1 + i))
    return a


def rest_to_rest(t: float, t0: float, t1: float, order: int = 2) -> np.ndarray:
    """Rest-to-rest profile s(t) from 0 to 1 and its first `order` time derivatives.

    Parameters
    ----------
    t, t0, t1 : float
        Time and the move's start and end, s (t1 > t0); ``u = (t - t0) / (t1 - t0)`` is
        clipped to [0, 1] (at rest before and after).
    order : int
        r: the derivatives 1..r of s are zero at both ends (degree 2r + 1).

    Returns
    -------
    ndarray (order + 1,)
        ``[s, s', ..., s^(r)]``, in 1/s^k.
    """
    r = check_r(order)
    if not t1 > t0:
        raise ValueError(f"rest_to_rest: expected t1 > t0, got t0={t0!r}, t1={t1!r}")
    out = np.zeros(r + 1)
    if t <= t0:
        return out
    if t >= t1:
        out[0] = 1.0
        return out
    d = t1 - t0
    u = (t - t0) / d
    a = rest_to_rest_coefficients(r)
    for kk in range(r + 1):
        out[kk] = _P.polyval(u, a) / d ** kk
        a = _P.polyder(a)
    return out


def _peak_factors(r: int) -> tuple[float, float]:
    """max s'(u) and max |s''(u)| of the degree-(2r + 1) profile in u (t1 - t0 = 1)."""
    c = math.factorial(2 * r + 1) / math.factorial(r) ** 2
    vel = c / 4 ** r  # s' = c (u (1 - u))^r, largest at u = 1/2
    # s'' = c r (u (1 - u))^(r-1) (1 - 2u); with w = 1 - 2u, u (1 - u) = (1 - w^2) / 4 and
    # d/dw [(1 - w^2)^(r-1) w] = 0 at w^2 = 1 / (2r - 1) (r = 1: w = 1, the ends)
    w = 1.0 / math.sqrt(2 * r - 1)
    acc = c * r * ((1 - w * w) / 4) ** (r - 1) * w
    return vel, acc


@dataclass(frozen=True)
class RestToRest:
    """Straight-line rest-to-rest move y(t) = start + s(t) (end - start) for r-th order channels.

    s is :func:`rest_to_rest` of degree 2 order + 1, so y and its first `order` derivatives
    are continuous, and the derivatives are zero at t0 and t1 (a chain of r integrators needs
    y_d^(r) continuous; the quintic of :class:`QuinticMove` is the r = 2 case, 001 eq. 36-38).

    Parameters
    ----------
    start, end : array_like (ny,)
        Rest outputs (m or rad).
    t0, t1 : float
        Start and end of the move, s (t1 > t0).
    order : int
        r, the channels' relative degree.
    """
    start: np.ndarray
    end: np.ndarray
    t0: float
    t1: float
    order: int = 2
    _coef: tuple = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self):
        s, e = np.atleast_1d(np.asarray(self.start, float)), np.atleast_1d(np.asarray(self.end, float))
        if s.shape != e.shape or s.ndim != 1:
            raise ValueError(f"RestToRest: start and end must have one shape (ny,), got {s.shape}, {e.shape}")
        if not self.t1 > self.t0:
            raise ValueError(f"RestToRest: expected t1 > t0, got t0={self.t0!r}, t1={self.t1!r}")
        r = check_r(self.order)
        coefs, a = [], rest_to_rest_coefficients(r)
        for _ in range(r + 1):
            coefs.append(a)
            a = _P.polyder(a)
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "end", e)
        object.__setattr__(self, "_coef", tuple(coefs))

    def at(self, t: float) -> np.ndarray:
        """(r + 1, ny): row k is y_d^(k)(t) (m/s^k or rad/s^k), row 0 the position."""
        r, d, dy = self.order, self.t1 - self.t0, self.end - self.start
        s = np.zeros(r + 1)
        if t >= self.t1:
            s[0] = 1.0
        elif t > self.t0:
            u = (t - self.t0) / d
            s = np.array([_P.polyval(u, a) / d ** kk for kk, a in enumerate(self._coef)])
        out = np.outer(s, dy)
        out[0] += self.start
        return out

    def rows(self, t: float) -> np.ndarray:
        """(ny, r + 1): row i is [y_i, y_i', ..., y_i^(r)] (the layout of the runtime's
        reference ``ref``)."""
        return self.at(t).T.copy()

    def __call__(self, t: float) -> tuple[np.ndarray, ...]:
        """(y_d, y_d', ..., y_d^(r)) at time t, each shape (ny,) (like :class:`QuinticMove`)."""
        return tuple(self.at(t))

    @property
    def peak_velocity(self) -> np.ndarray:
        """(ny,): max |y_d'| = c / 4^r |end - start| / (t1 - t0), at mid-time,
        c = (2r + 1)! / (r!)^2 (15/8 for the quintic)."""
        return _peak_factors(self.order)[0] * np.abs(self.end - self.start) / (self.t1 - self.t0)

    @property
    def peak_acceleration(self) -> np.ndarray:
        """(ny,): max |y_d''| = c r w ((1 - w^2) / 4)^(r-1) |end - start| / (t1 - t0)^2 with
        w = 1 / sqrt(2r - 1), at u = (1 -+ w) / 2 (10 / sqrt(3) for the quintic; 6 at the
        ends for r = 1)."""
        return _peak_factors(self.order)[1] * np.abs(self.end - self.start) / (self.t1 - self.t0) ** 2


def hold(y: Sequence[float]):
    """A constant reference y_d(t) = y."""
    y = np.asarray(y, dtype=float)
    z = np.zeros_like(y)
    return lambda t: (y, z, z)
