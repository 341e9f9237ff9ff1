"""Task planning beyond the straight rest-to-rest line (001, eq. 35-38): orientation along the
shortest rotation, via points, the final time from velocity / acceleration / jerk limits, and
the reference of a CSV file (read by :mod:`mac.describe.reference_file`).

Every planned move is a path in the normalized time ``u = (t - t0) / T`` in [0, 1] (at rest
before and after), so its k-th time derivative is its k-th u-derivative over T^k; that is what
makes the smallest T meeting the limits a closed expression of the path's peaks at T = 1
(:func:`minimum_duration`).

* **Coordinates.**  Positions (and force rows) are planned as they are.  With
  ``orientation: shortest`` a ZYX frame's three angles are replaced by the rotation vector
  phi of ``R0^T R`` (R0 the start orientation): with no via points ``phi(u) = s(u) phi_1``,
  the rotation from the start to the goal about one fixed axis whose angle follows the same
  time-scaling s(u) as the position (001, eq. 38); the output is ``zyx(R0 exp([phi]))`` and
  its derivatives.  A planar yaw moves by the wrapped difference (at most half a turn).
  ``orientation: euler`` (the default, and mac's behaviour before this module) plans each
  ZYX angle as a coordinate.
* **Time-scaling.**  Without via points the coordinates follow ``c0 + s(u) (c1 - c0)`` with
  s the rest-to-rest polynomial of degree 2r + 1 (:func:`mac.design.rest_to_rest_coefficients`,
  the quintic of 001 eq. 36 for r = 2).  With via points, the interpolating B-spline of the
  same degree through the points at equal (or given) fractions of the move, with derivatives
  1..r zero at both ends (scipy's ``make_interp_spline``): y, y', ..., y^(2r) continuous, at rest at the
  ends; with no via points it is that same polynomial.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np
from numpy.polynomial import polynomial as _P
from scipy.interpolate import BPoly, make_interp_spline
from scipy.spatial.transform import Rotation  # (loaded with scipy.interpolate already)

from .design import rest_to_rest_coefficients
from .model import euler_zyx

__all__ = ["PlannedMove", "TabulatedReference", "angle_groups", "minimum_duration", "zyx_jet", "PEAK_SAMPLES"]

#: samples of u in [0, 1] the peaks of a path that is not one polynomial are taken over (the
#: largest |f| of a smooth f sampled with step h is below the true one by at most
#: h^2 / 8 max|f''|: relative 1e-9 for these paths)
PEAK_SAMPLES = 20001


def angle_groups(angles: np.ndarray, orientation: str) -> tuple[list[np.ndarray], list[int]]:
    """The reference's rotations: index triples (yaw, pitch, roll) of every ZYX frame, and the
    indices of every planar yaw, from the angle mask of :func:`mac.model.output_layout`."""
    idx = [int(i) for i in np.flatnonzero(np.asarray(angles, bool))]
    if orientation == "zyx":
        return [np.array(idx[i:i + 3]) for i in range(0, len(idx), 3)], []
    if orientation == "planar":
        return [], idx
    return [], []


_ZYX_JETS: dict[int, Callable] = {}


def zyx_jet(K: int) -> Callable:
    """CasADi function (R0 (3, 3), jet (3, K + 1)) -> (3, K + 1): the u-derivatives 0..K of
    e(u) = zyx(R0 exp([phi(u)])) from those of phi (the Taylor polynomial of phi in tau,
    differentiated K times at tau = 0)."""
    if K in _ZYX_JETS:
        return _ZYX_JETS[K]
    tau = ca.SX.sym("tau")
    R0 = ca.SX.sym("R0", 3, 3)
    jet = ca.SX.sym("jet", 3, K + 1)
    phi = sum((jet[:, j] * tau ** j / math.factorial(j) for j in range(K + 1)), ca.SX.zeros(3))
    t2 = ca.dot(phi, phi)
    small = t2 < 1e-6
    # unit quaternion exp(phi / 2) = [cos(|phi| / 2), sin(|phi| / 2) phi / |phi|], its
    # series below |phi| = 1e-3 (smooth in |phi|^2, so differentiable at phi = 0)
    th = ca.sqrt(ca.if_else(small, 1.0, t2))
    w = ca.if_else(small, 1 - t2 / 8 + t2 ** 2 / 384, ca.cos(th / 2))
    k = ca.if_else(small, 0.5 - t2 / 48 + t2 ** 2 / 3840, ca.sin(th / 2) / th)
    x, y, z = k * phi[0], k * phi[1], k * phi[2]
    E = ca.vertcat(ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
                   ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
                   ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))
    e = euler_zyx(ca.mtimes(R0, E))
    cols, d = [e], e
    for _ in range(K):
        d = ca.jacobian(d, tau)
        cols.append(d)
    out = ca.substitute(ca.horzcat(*cols), tau, 0)
    f = ca.Function("zyx_jet", [R0, jet], [out])
    _ZYX_JETS[K] = f
    return f


def _poly_peak(a: np.ndarray) -> float:
    """max over u in [0, 1] of |p(u)|, p with ascending coefficients a (at the ends and the
    real roots of p' in [0, 1]: exact, the closed form of a polynomial's peak)."""
    cand = [0.0, 1.0]
    d = _P.polyder(a)
    if d.size and np.any(d):
        r = _P.polyroots(d) if d.size > 1 else np.array([])
        cand += [float(x.real) for x in np.atleast_1d(r) if abs(x.imag) < 1e-9 and 0 <= x.real <= 1]
    return max(abs(float(_P.polyval(u, a))) for u in cand)


@dataclass(frozen=True)
class PlannedMove:
    """A planned rest-to-rest move through via points, callable as a reference.

    Parameters
    ----------
    points : array_like (m + 2, ny)
        Outputs (m, rad, N) at the start, at every via point and at the goal.
    t0, T : float
        Start and duration of the move, s (T > 0).
    order : int
        r: the reference gives y_d and r derivatives; the time-scaling has degree 2 max(r, 2) + 1.
    rotations : sequence of index triples
        Where every ZYX frame's (yaw, pitch, roll) sit in y (:func:`angle_groups`).
    yaws : sequence of int
        Planar yaws.
    shortest : bool
        Orientation along the shortest rotation (True) or each angle as a coordinate.
    fractions : sequence of float
        Where in the move (u in (0, 1), increasing) each via point is passed; empty: at equal
        fractions i / (m + 1).
    """
    points: np.ndarray
    t0: float
    T: float
    order: int = 2
    rotations: tuple = ()
    yaws: tuple = ()
    shortest: bool = False
    fractions: tuple = ()

    def __post_init__(self):
        P = np.atleast_2d(np.asarray(self.points, float)).copy()
        if P.ndim != 2 or P.shape[0] < 2:
            raise ValueError(f"PlannedMove: expected points of shape (m + 2, ny); got {P.shape}")
        if not (math.isfinite(self.T) and self.T > 0):
            raise ValueError(f"PlannedMove: expected a duration T > 0; got {self.T!r}")
        rot = tuple(np.asarray(g, int) for g in self.rotations) if self.shortest else ()
        C = P.copy()
        R0s = []
        for g in rot:  # rotation vectors of R0^T R_i (001, eq. 38: one fixed axis without vias)
            # (ZYX: intrinsic z-y'-x'', R = Rz Ry Rx, the inverse of mac.model.euler_zyx; the
            # rotation vector with |phi| <= pi)
            R0 = Rotation.from_euler("ZYX", P[0, g])
            R0s.append(R0.as_matrix())
            C[:, g] = (R0.inv() * Rotation.from_euler("ZYX", P[:, g])).as_rotvec()
        if self.shortest:
            for j in self.yaws:  # each leg by the wrapped difference
                for i in range(1, P.shape[0]):
                    C[i, j] = C[i - 1, j] + (P[i, j] - C[i - 1, j] + math.pi) % (2 * math.pi) - math.pi
        rs = max(int(self.order), 2)
        object.__setattr__(self, "points", P)
        object.__setattr__(self, "rotations", rot)
        object.__setattr__(self, "_C", C)
        object.__setattr__(self, "_R0", tuple(R0s))
        object.__setattr__(self, "_rs", rs)
        # the path c(u) and its u-derivatives up to max(r, 3) (the jerk of the limits)
        K = max(int(self.order), 3)
        object.__setattr__(self, "_K", K)
        if P.shape[0] == 2:
            a, coefs = rest_to_rest_coefficients(rs), []
            for _ in range(K + 1):
                coefs.append(a)
                a = _P.polyder(a)
            object.__setattr__(self, "_coef", tuple(coefs))
            object.__setattr__(self, "_spline", None)
        else:
            u = (np.r_[0.0, np.asarray(self.fractions, float), 1.0] if len(self.fractions)
                 else np.linspace(0.0, 1.0, P.shape[0]))
            if u.size != P.shape[0] or not np.all(np.diff(u) > 0):
                raise ValueError(f"PlannedMove: expected {P.shape[0] - 2} increasing fractions in (0, 1); "
                                 f"got {list(self.fractions)}")
            rest = [(j, np.zeros(P.shape[1])) for j in range(1, rs + 1)]
            spl = make_interp_spline(u, C, k=2 * rs + 1, bc_type=(rest, rest))
            object.__setattr__(self, "_spline", spl)
            # the same spline of the points' raw angles: where the ZYX output is unwrapped to
            object.__setattr__(self, "_raw", make_interp_spline(u, P, k=2 * rs + 1, bc_type=(rest, rest)))
            object.__setattr__(self, "_coef", ())

    @property
    def t1(self) -> float:
        """End of the move, s."""
        return self.t0 + self.T

    def path(self, u: np.ndarray, K: int | None = None) -> np.ndarray:
        """(N, K + 1, ny): the outputs' u-derivatives 0..K at normalized times u (N,) in
        [0, 1] (K: the reference's order by default)."""
        K = self.order if K is None else K
        u = np.atleast_1d(np.asarray(u, float))
        C0, dC = self._C[0], self._C[-1] - self._C[0]
        if self._spline is None:
            S = np.stack([_P.polyval(u, self._coef[k]) for k in range(K + 1)], axis=1)  # (N, K+1)
            jets = S[:, :, None] * dC[None, None, :]
            jets[:, 0] += C0
            raw = self.points[0] + S[:, :1] * (self.points[-1] - self.points[0])
        else:
            jets = np.stack([self._spline(u, nu=k) for k in range(K + 1)], axis=1)
            raw = self._raw(u)
        if self.rotations:
            f = zyx_jet(K) if u.size == 1 else zyx_jet(K).map(u.size)
            for g, R0 in zip(self.rotations, self._R0):
                # (3, N (K + 1)) in column blocks of K + 1 per sample
                jet = np.transpose(jets[:, :, g], (2, 0, 1)).reshape(3, -1)
                e = f(np.tile(R0, (1, u.size)), jet).full().reshape(3, u.size, K + 1)
                e = np.transpose(e, (1, 2, 0))  # (N, K+1, 3)
                ref = raw[:, g]  # unwrapped to the nearest turn of the Euler path
                e[:, 0] += 2 * np.pi * np.round((ref - e[:, 0]) / (2 * np.pi))
                jets[:, :, g] = e
        return jets

    def at(self, t: float) -> np.ndarray:
        """(r + 1, ny): row k is y_d^(k)(t) (m/s^k or rad/s^k)."""
        u = min(max((t - self.t0) / self.T, 0.0), 1.0)
        # (one jet function per process: the order of the peaks, max(r, 3))
        out = self.path(np.array([u]), K=self._K)[0][:self.order + 1]
        if not self.t0 < t < self.t1:
            out[1:] = 0.0
        scale = self.T ** -np.arange(self.order + 1)
        return out * scale[:, None]

    def rows(self, t: float) -> np.ndarray:
        """(ny, r + 1): the layout of the runtime's reference ``ref``."""
        return self.at(t).T.copy()

    def sample(self, times: np.ndarray) -> np.ndarray:
        """(N, ny, r + 1): :meth:`rows` at every time of `times` (N,), vectorized (the
        compiled loop's table of the reference)."""
        t = np.asarray(times, float)
        u = np.clip((t - self.t0) / self.T, 0.0, 1.0)
        out = self.path(u, K=self._K)[:, :self.order + 1]
        out[~((t > self.t0) & (t < self.t1)), 1:] = 0.0
        out *= (self.T ** -np.arange(self.order + 1))[None, :, None]
        return np.ascontiguousarray(out.transpose(0, 2, 1))

    def __call__(self, t: float) -> tuple[np.ndarray, ...]:
        """(y_d, y_d', ..., y_d^(r)) at time t, each (ny,)."""
        return tuple(self.at(t))

    def peaks(self) -> np.ndarray:
        """(3, ny): max over the move of |y'|, |y''|, |y'''| at T = 1 (divide row k by T^k):
        exact for a single straight polynomial leg, sampled at :data:`PEAK_SAMPLES` otherwise."""
        if self._spline is None and not self.rotations:
            dC = np.abs(self._C[-1] - self._C[0])
            return np.array([_poly_peak(self._coef[k]) * dC for k in (1, 2, 3)])
        d = self.path(np.linspace(0.0, 1.0, PEAK_SAMPLES), K=self._K)
        return np.abs(d[:, 1:4]).max(axis=0)


def minimum_duration(move: PlannedMove, velocity=None, acceleration=None, jerk=None) -> float:
    """The smallest T for which every output's peak |y'|, |y''|, |y'''| is within its limit.

    With the path in u = (t - t0) / T the peaks are P_k / T^k (P_k those at T = 1,
    :meth:`PlannedMove.peaks`), so ``T = max_k,i (P_k,i / limit_k,i)^(1/k)``: for the quintic's
    straight leg ``max(15/8 D / v, (10 / sqrt(3) D / a)^(1/2), (60 D / j)^(1/3))``.

    Parameters
    ----------
    move : PlannedMove
        Its T is not used.
    velocity, acceleration, jerk : array_like (ny,) or None
        Limits per output (m/s^k, rad/s^k, N/s^k), > 0; None: none.

    Returns
    -------
    float
        T in s; 0 when nothing moves.
    """
    P = move.peaks()
    T = 0.0
    for k, lim in enumerate((velocity, acceleration, jerk), start=1):
        if lim is not None:
            T = max(T, float(np.max((P[k - 1] / np.asarray(lim, float)) ** (1.0 / k))))
    return T


# ----------------------------------------------------------------------------- tabulated reference

@dataclass(frozen=True)
class TabulatedReference:
    """A reference read from a file: times (N,), and per output its values and given derivatives.

    With only values the outputs are the interpolating spline of degree 3 (r <= 2; 5 above:
    y_d^(r) continuous; not-a-knot ends), differentiated; with values and m derivatives, the
    piecewise polynomial of degree 2m + 1 matching all of them at every row (scipy's
    ``BPoly.from_derivatives``), its further derivatives its own.  Before the first row and
    after the last the reference holds that row's values, its rates zero.

    Parameters
    ----------
    times : ndarray (N,)
    data : ndarray (N, m + 1, ny)
        Row i, block k: y^(k) at times[i].
    order : int
        r: derivatives returned.
    """
    times: np.ndarray
    data: np.ndarray
    order: int = 2

    def __post_init__(self):
        t, D = np.asarray(self.times, float), np.asarray(self.data, float)
        m = D.shape[1] - 1
        if m == 0:
            # y_d^(r) continuous needs degree r + 1 (odd: 3 for r <= 2, 5 above; 3 with
            # fewer than 6 rows)
            k = 5 if self.order > 2 and t.size >= 6 else 3
            parts = [make_interp_spline(t, D[:, 0, :], k=k)]
            ev = lambda tt, nu: parts[0](tt, nu=nu)
        else:
            parts = [BPoly.from_derivatives(t, D[:, :, i]) for i in range(D.shape[2])]
            ev = lambda tt, nu: np.array([p(tt, nu=nu) for p in parts]).T
        object.__setattr__(self, "_ev", ev)

    def at(self, t: float) -> np.ndarray:
        """(r + 1, ny)."""
        t0, t1 = float(self.times[0]), float(self.times[-1])
        tc = min(max(t, t0), t1)
        out = np.array([np.asarray(self._ev(tc, k), float).reshape(-1) for k in range(self.order + 1)])
        if not t0 <= t <= t1:
            out[1:] = 0.0
        return out

    def rows(self, t: float) -> np.ndarray:
        """(ny, r + 1): the layout of the runtime's reference ``ref``."""
        return self.at(t).T.copy()

    def sample(self, times: np.ndarray) -> np.ndarray:
        """(N, ny, r + 1): :meth:`rows` at every time of `times` (N,), vectorized."""
        t = np.asarray(times, float)
        t0, t1 = float(self.times[0]), float(self.times[-1])
        tc = np.clip(t, t0, t1)
        out = np.stack([np.asarray(self._ev(tc, k), float).reshape(t.size, -1)
                        for k in range(self.order + 1)], axis=2)
        out[(t < t0) | (t > t1), :, 1:] = 0.0
        return np.ascontiguousarray(out)

    def __call__(self, t: float) -> tuple[np.ndarray, ...]:
        return tuple(self.at(t))
