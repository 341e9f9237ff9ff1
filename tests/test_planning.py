"""The planner (mac/planning.py; 001, eq. 35-38): orientation along the shortest rotation
against the quaternion slerp written out here (mac uses scipy's Rotation), via points against
the rest-to-rest polynomial they lie on, the final time from the limits against the quintic's
closed form, and the CSV reference file with every refusal."""
from __future__ import annotations

import copy
import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import mac
from mac.describe import DescribeError, system_from_dict
from mac.describe.reference_file import read_reference_csv
from mac.planning import PlannedMove, TabulatedReference, minimum_duration

from conftest import EXAMPLES, ROOT

EPS = np.finfo(float).eps


def _s(u):
    """The quintic of 001 eq. 36, written out: s(u) = 10 u^3 - 15 u^4 + 6 u^5 on [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# ----------------------------------------------------------------------------- unit quaternions
# [w, x, y, z], the reference of the orientation tests, written out independently of scipy
# (which mac.planning uses): q of Rz(a) Ry(b) Rx(c) = qz(a) qy(b) qx(c), the Hamilton product,
# the matrix of q, the log (rotation vector, |phi| <= pi) and exp, slerp q0 exp(s log(q0* q1))

def _qmul(p, q):
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _qconj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def _q_zyx(e):
    """The unit quaternion of intrinsic ZYX angles e = (yaw, pitch, roll): Rz Ry Rx."""
    a, b, c = (float(v) / 2 for v in e)
    qz, qy, qx = (np.array([np.cos(a), 0, 0, np.sin(a)]), np.array([np.cos(b), 0, np.sin(b), 0]),
                  np.array([np.cos(c), np.sin(c), 0, 0]))
    return _qmul(qz, _qmul(qy, qx))


def _qmatrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _qzyx_angles(q):
    """ZYX angles of q: yaw atan2(R10, R00), pitch atan2(-R20, |(R21, R22)|), roll atan2(R21, R22)."""
    R = _qmatrix(q)
    return np.array([np.arctan2(R[1, 0], R[0, 0]), np.arctan2(-R[2, 0], np.hypot(R[2, 1], R[2, 2])),
                     np.arctan2(R[2, 1], R[2, 2])])


def _qlog(q):
    """The rotation vector phi of q (|phi| <= pi: q and -q are one rotation, w >= 0 taken)."""
    q = q if q[0] >= 0 else -q
    n = np.linalg.norm(q[1:])
    return np.zeros(3) if n == 0 else 2 * np.arctan2(n, q[0]) * q[1:] / n


def _qexp(phi):
    th = np.linalg.norm(phi)
    return np.r_[1.0, 0, 0, 0] if th == 0 else np.r_[np.cos(th / 2), np.sin(th / 2) * phi / th]


def _slerp(q0, q1, s):
    return _qmul(q0, _qexp(s * _qlog(_qmul(_qconj(q0), q1))))


def _stencil(f, t, h):
    """Five-point central differences f'(t), f''(t) (truncation h^4 f^(5) / 30 and
    h^4 f^(6) / 90)."""
    fm2, fm1, f0, fp1, fp2 = (f(t + k * h) for k in (-2, -1, 0, 1, 2))
    d1 = (fm2 - 8 * fm1 + 8 * fp1 - fp2) / (12 * h)
    d2 = (-fm2 + 16 * fm1 - 30 * f0 + 16 * fp1 - fp2) / (12 * h * h)
    return d1, d2


# ----------------------------------------------------------------------------- orientation

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shortest_rotation_is_the_slerp_with_the_quintic(seed):
    """ZYX angles of the planned orientation = the quaternion slerp from R0 to R1 at s(u) (the
    rotation about one fixed axis, eq. 38, :func:`_slerp`), read back as intrinsic ZYX angles;
    position the straight quintic; rates and accelerations the five-point differences of the
    slerp's angles."""
    rng = np.random.default_rng(seed)
    y0 = np.r_[rng.uniform(-0.5, 0.5, 3), rng.uniform(-2.5, 2.5), rng.uniform(-1.2, 1.2), rng.uniform(-2.5, 2.5)]
    y1 = np.r_[rng.uniform(-0.5, 0.5, 3), rng.uniform(-2.5, 2.5), rng.uniform(-1.2, 1.2), rng.uniform(-2.5, 2.5)]
    t0, T = 0.3, 1.7
    move = PlannedMove(np.array([y0, y1]), t0, T, order=2, rotations=[np.arange(3, 6)], shortest=True)
    q0, q1 = _q_zyx(y0[3:]), _q_zyx(y1[3:])
    # the shortest rotation: its angle below pi
    assert np.linalg.norm(_qlog(_qmul(_qconj(q0), q1))) <= np.pi

    def slerp_angles(t):
        return _qzyx_angles(_slerp(q0, q1, _s((t - t0) / T)))

    h = 1e-3
    for t in np.linspace(t0 + 0.01, t0 + T - 0.01, 13):
        y, yd, ydd = move(t)
        np.testing.assert_allclose(y[:3], y0[:3] + _s((t - t0) / T) * (y1[:3] - y0[:3]), atol=1e-15)
        # both from one rotation matrix to within a few eps (atan2 of products of unit entries)
        np.testing.assert_allclose(_wrap(y[3:] - slerp_angles(t)), 0.0, atol=1e-12)
        # unwrap the slerp's angles to the planner's before differencing (atan2's branch cut)
        f = lambda tt: y[3:] + _wrap(slerp_angles(tt) - y[3:])
        d1, d2 = _stencil(f, t, h)
        e1, e2 = _stencil(f, t, h / 2)
        # truncation: fourth order in h, so 16/15 |d(h) - d(h/2)| estimates it (Richardson;
        # near ZYX's gimbal lock the angles' high derivatives are large); round-off: 1e-12
        # (the angles' agreement) x 18 / (12 h) and x 64 / (12 h^2) at h / 2: 3e-9 and 2.2e-5
        np.testing.assert_allclose(yd[3:], d1, rtol=0, atol=2 * 16 / 15 * np.abs(d1 - e1).max() + 3e-9)
        np.testing.assert_allclose(ydd[3:], d2, rtol=0, atol=2 * 16 / 15 * np.abs(d2 - e2).max() + 2.2e-5)
    # at rest, at the start and goal orientation, before and after
    for t, y in ((0.0, y0), (t0, y0), (t0 + T, y1), (5.0, y1)):
        a, b, c = move(t)
        np.testing.assert_allclose(_wrap(a - y), 0.0, atol=1e-12)
        assert not b.any() and not c.any()


def test_the_axis_is_fixed_and_the_angle_follows_the_position():
    """R0^T R(t) = exp(s(u) theta k) for one axis k: the rotation vector of R0^T R(t) (:func:`_qlog`)
    divided by that of R0^T R1 is s(u) on every component (eq. 38)."""
    y0 = np.array([0, 0, 0, 0.4, -0.3, 2.8])
    y1 = np.array([0, 0, 0, -2.9, 0.5, -2.7])   # yaw and roll cross the +-pi cut: shortest is not Euler's
    move = PlannedMove(np.array([y0, y1]), 0.0, 1.0, rotations=[np.arange(3, 6)], shortest=True)
    q0 = _qconj(_q_zyx(y0[3:]))
    full = _qlog(_qmul(q0, _q_zyx(y1[3:])))
    for u in (0.1, 0.35, 0.5, 0.8):
        part = _qlog(_qmul(q0, _q_zyx(move(u)[0][3:])))
        np.testing.assert_allclose(part, _s(u) * full, atol=1e-12)


def test_euler_is_the_straight_move_and_a_planar_yaw_takes_the_short_way():
    """orientation euler: every angle a coordinate (mac's quintic before the planner, to a
    few ulps); shortest for a planar yaw: +3.5 rad is -2.78 rad the other way."""
    from mac.design import QuinticMove

    y0, y1 = np.array([1.0, 0.2, 0.1]), np.array([1.1, 0.3, 3.6])
    quintic = QuinticMove(y0, y1, 0.0, 1.0)
    euler = PlannedMove(np.array([y0, y1]), 0.0, 1.0, yaws=[2], shortest=False)
    for t in np.linspace(0, 1, 11):
        for a, b in zip(quintic(t), euler(t)):
            # nested vs factored polynomial evaluation, and 1/T^k applied to the coefficients or after:
            # a few ulps of the largest term (|y''| ~ 20 here)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-14 * max(1.0, np.abs(a).max()))
    short = PlannedMove(np.array([y0, y1]), 0.0, 1.0, yaws=[2], shortest=True)
    assert short(1.0)[0][2] == pytest.approx(3.6 - 2 * np.pi, abs=1e-15)
    assert short(0.5)[0][2] == pytest.approx(0.1 + 0.5 * (3.5 - 2 * np.pi), abs=1e-15)


# ----------------------------------------------------------------------------- via points

def test_via_points_on_the_quintic_give_the_quintic():
    """Via points placed where the rest-to-rest quintic passes at u = i / (m + 1): the
    degree-5 spline at rest at both ends through them is that polynomial itself (it is in the
    spline space and meets every condition; the interpolant is unique)."""
    y0, y1 = np.array([0.1, -0.2, 0.3]), np.array([0.4, 0.2, -0.1])
    via = [y0 + _s(u) * (y1 - y0) for u in (0.25, 0.5, 0.75)]
    move = PlannedMove(np.array([y0, *via, y1]), 0.5, 2.0)
    T = 2.0
    for t in np.linspace(0.5, 2.5, 17):
        u = (t - 0.5) / T
        y, yd, ydd = move(t)
        np.testing.assert_allclose(y, y0 + _s(u) * (y1 - y0), atol=1e-14)
        np.testing.assert_allclose(yd, 30 * u ** 2 * (1 - u) ** 2 / T * (y1 - y0), atol=1e-13)
        np.testing.assert_allclose(ydd, 60 * u * (1 - u) * (1 - 2 * u) / T ** 2 * (y1 - y0), atol=1e-12)


def test_via_points_at_given_fractions_on_the_quintic_give_the_quintic():
    """As above with the via points at uneven fractions (0.1, 0.3, 0.85) of the move."""
    y0, y1 = np.array([0.1, -0.2, 0.3]), np.array([0.4, 0.2, -0.1])
    us = (0.1, 0.3, 0.85)
    move = PlannedMove(np.array([y0, *[y0 + _s(u) * (y1 - y0) for u in us], y1]), 0.0, 1.0, fractions=us)
    for u in np.linspace(0, 1, 23):
        np.testing.assert_allclose(move(u)[0], y0 + _s(u) * (y1 - y0), atol=1e-14)
        np.testing.assert_allclose(move(u)[1], 30 * u ** 2 * (1 - u) ** 2 * (y1 - y0), atol=1e-12)


def test_via_points_are_passed_with_continuous_rates_and_accelerations(rng):
    """Through arbitrary via points (shortest rotation, a ZYX frame): each point reached at
    its fraction of the move, y, y', y'' continuous there (left and right limits 1e-9 s apart
    agree to 1e-9 times the next derivative's size), and at rest at both ends."""
    y0 = np.r_[0.3, 0.1, 0.4, 0.2, -0.1, 0.3]
    pts = [y0 + np.r_[rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.6, 0.6, 3)] for _ in range(4)]
    move = PlannedMove(np.array([y0, *pts]), 0.0, 3.0, rotations=[np.arange(3, 6)], shortest=True)
    for i, p in enumerate(pts[:-1], start=1):
        t = 3.0 * i / 4
        y = move(t)[0]
        np.testing.assert_allclose(y[:3], p[:3], atol=1e-14)
        np.testing.assert_allclose(_qmatrix(_q_zyx(y[3:])), _qmatrix(_q_zyx(p[3:])), atol=1e-12)
        left, right = move.at(t - 1e-9), move.at(t + 1e-9)
        # |y^(k+1)| <= 100 here: the jump a continuous y^(k) shows over 2e-9 s is below 2e-7
        np.testing.assert_allclose(left, right, atol=2e-7)
    for t in (0.0, 3.0):
        a = move.at(t)
        assert not a[1:].any()
    # continuous into the rest: |y'(t)| <= t^2 / 2 max|y'''|, |y''(t)| <= t max|y'''| after the
    # start (y' = y'' = 0 there), with max|y'''| < 1e3 for this move
    a = move.at(1e-6)
    assert np.abs(a[1]).max() < 1e3 * 1e-12 / 2 and np.abs(a[2]).max() < 1e3 * 1e-6


def test_the_compiled_loops_table_is_the_references_rows(rng):
    """PlannedMove.sample and TabulatedReference.sample (the compiled loop's vectorized table)
    equal rows(t) at every time, before, at and after the move's ends, for r = 2 and 3."""
    y0 = np.r_[0.3, 0.1, 0.4, 0.2, -0.1, 0.3]
    pts = np.array([y0, y0 + [0.05, 0, 0, 0.2, 0, 0.1], y0 + [0.1, 0.1, -0.05, 0.6, -0.3, 0.4]])
    t = np.r_[0.0, 0.1, rng.uniform(0, 2.5, 50), 2.1, 3.0]
    tab = np.linspace(0.1, 2.1, 9)
    data = np.stack([np.c_[np.sin(tab), tab ** 2]], axis=1)
    for order in (2, 3):
        for ref in (PlannedMove(pts, 0.1, 2.0, order, [np.arange(3, 6)], (), True),
                    TabulatedReference(tab, data, order)):
            np.testing.assert_allclose(ref.sample(t), np.array([ref.rows(x) for x in t]), rtol=0, atol=1e-13)


# ----------------------------------------------------------------------------- limits

def test_the_quintics_duration_is_its_closed_form():
    """Straight leg: T = max(15/8 D / v, (10 / sqrt(3) D / a)^(1/2), (60 D / j)^(1/3)) over the
    outputs (the quintic's peaks: s' = 15/8 at u = 1/2, |s''| = 10 / sqrt(3) at
    u = 1/2 -+ sqrt(3) / 6, |s'''| = 60 at the ends)."""
    y0, y1 = np.zeros(3), np.array([0.3, -0.1, 1.2])
    D = np.abs(y1 - y0)
    move = PlannedMove(np.array([y0, y1]), 0.0, 1.0)
    for v, a, j in (([0.2, 1, 1], [10, 10, 10], [1e3] * 3), ([5, 5, 5], [0.3, 1, 1], [1e3] * 3),
                    ([5, 5, 5], [10, 10, 10], [0.5, 0.5, 0.5])):
        v, a, j = (np.array(x, float) for x in (v, a, j))
        expect = max((15 / 8 * D / v).max(), np.sqrt(10 / np.sqrt(3) * D / a).max(), np.cbrt(60 * D / j).max())
        assert minimum_duration(move, v, a, j) == pytest.approx(expect, rel=1e-13)
    assert minimum_duration(move, velocity=[1, 1, 1]) == pytest.approx(15 / 8 * 1.2, rel=1e-14)


def test_the_peaks_of_the_degree_7_leg_are_its_polynomials():
    """r = 3 (motor-voltage outputs): s = 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7 written out and
    differentiated by hand, sampled at 10^6 + 1 points (a smooth peak is missed by at most
    h^2 / 8 |f''| = 1e-12 relative to |f''| ~ 1e3 here); s' peaks at 35/16 at u = 1/2."""
    u = np.linspace(0.0, 1.0, 10 ** 6 + 1)
    d1 = 140 * u ** 3 * (1 - u) ** 3
    d2 = 420 * u ** 2 * (1 - u) ** 2 * (1 - 2 * u)
    d3 = 840 * u * (1 - u) * (1 - 5 * u + 5 * u ** 2)
    D = np.array([0.3, 1.2])
    P = PlannedMove(np.array([[0.0, 0.0], D]), 0.0, 1.0, order=3).peaks()
    assert P[0] == pytest.approx(35 / 16 * D, rel=1e-14)
    for row, d in zip(P, (d1, d2, d3)):
        np.testing.assert_allclose(row, np.abs(d).max() * D, rtol=1e-9)


def test_a_planned_duration_meets_its_limits_and_one_of_them_is_tight():
    """Via points and a shortest rotation: at the chosen T the reference's peaks, sampled
    every 1 ms (and the jerk as differences of y''), are within every limit and one reaches
    it (sampling misses a peak by at most h^2 / 8 |f''|: relative 1e-5 here)."""
    y0 = np.r_[0.3, 0.1, 0.4, 0.2, -0.1, 0.3]
    pts = np.array([y0, y0 + [0.05, 0, 0, 0.2, 0, 0.1], y0 + [0.1, 0.1, -0.05, 0.6, -0.3, 0.4]])
    lim = dict(velocity=np.r_[0.2, 0.2, 0.2, 1.0, 1.0, 1.0], acceleration=np.r_[1.0, 1, 1, 4, 4, 4],
               jerk=np.r_[10.0, 10, 10, 40, 40, 40])
    rot = [np.arange(3, 6)]
    T = minimum_duration(PlannedMove(pts, 0.0, 1.0, 2, rot, (), True), **lim)
    move = PlannedMove(pts, 0.0, T, 2, rot, (), True)
    ts = np.arange(0.0, T, 1e-3)
    A = np.array([move.at(t) for t in ts])
    v, a = np.abs(A[:, 1]).max(axis=0), np.abs(A[:, 2]).max(axis=0)
    j = np.abs(np.diff(A[:, 2], axis=0) / 1e-3).max(axis=0)
    ratios = np.r_[v / lim["velocity"], a / lim["acceleration"], j / lim["jerk"]]
    assert ratios.max() <= 1 + 1e-6, ratios
    assert ratios.max() >= 1 - 1e-4, ratios


# ----------------------------------------------------------------------------- CSV reference

def _planar(sim: dict) -> dict:
    return {"name": "demo", "task": {"orientation": "planar"},
            "arms": [{"name": "arm", "dh": "planar3"}], "simulate": sim}


def _load(doc, folder):
    return system_from_dict(copy.deepcopy(doc), folder / "system.yaml")


def test_a_csv_of_positions_is_a_spline_that_reproduces_a_cubic(tmp_path):
    """Positions only: the not-a-knot cubic spline reproduces a cubic exactly, so its rates and
    accelerations are the cubic's derivatives written out; before and after, at rest."""
    t = np.linspace(0.0, 2.0, 9)
    f = lambda t: np.c_[1 + 0.1 * t ** 3, 0.2 - 0.3 * t ** 2 + 0.05 * t ** 3, 0.5 * t]
    (tmp_path / "ref.csv").write_text("t,x,y,yaw\n" + "\n".join(",".join(repr(float(v)) for v in [ti, *row])
                                                                 for ti, row in zip(t, f(t))) + "\n")
    system = _load(_planar({"reference": "ref.csv"}), tmp_path)
    times, data = system.simulation.reference
    ref = TabulatedReference(times, data)
    for tt in (0.1, 0.77, 1.5, 1.99):
        y, yd, ydd = ref(tt)
        np.testing.assert_allclose(y, f(np.array([tt]))[0], atol=1e-14)
        np.testing.assert_allclose(yd, [0.3 * tt ** 2, -0.6 * tt + 0.15 * tt ** 2, 0.5], atol=1e-13)
        np.testing.assert_allclose(ydd, [0.6 * tt, -0.6 + 0.3 * tt, 0.0], atol=1e-12)
    y, yd, ydd = ref(3.0)
    np.testing.assert_allclose(y, f(np.array([2.0]))[0], atol=1e-14)
    assert not yd.any() and not ydd.any()


def test_a_csv_with_rates_and_accelerations_matches_them_at_every_row(tmp_path):
    """1 + 3 ny columns: the Hermite pieces (scipy's BPoly.from_derivatives) take each row's
    value, rate and acceleration exactly."""
    t = np.linspace(0.0, 1.0, 6)
    Y = np.c_[np.sin(t), np.cos(t), t]
    Yd = np.c_[np.cos(t), -np.sin(t), np.ones_like(t)]
    Ydd = np.c_[-np.sin(t), -np.cos(t), np.zeros_like(t)]
    rows = np.c_[t, Y, Yd, Ydd]
    (tmp_path / "ref.csv").write_text("\n".join(",".join(repr(float(v)) for v in r) for r in rows))
    times, data = read_reference_csv(tmp_path / "ref.csv", 3)
    ref = TabulatedReference(times, data)
    for i in range(1, 5):
        y, yd, ydd = ref(t[i])
        np.testing.assert_allclose(np.r_[y, yd, ydd], np.r_[Y[i], Yd[i], Ydd[i]], atol=1e-13)
    # between the rows: the quintic Hermite piece of sin is within h^6 / (6! 2^6) of it (h = 0.2)
    np.testing.assert_allclose(ref(0.5)[0][0], np.sin(0.5), atol=0.2 ** 6 / (720 * 64) * 1.01)


@pytest.mark.parametrize("text, where, expected", [
    (None, "no such file", "expected a reference file"),
    ("0,1,2\n1,1,2\n2,1,2\n3,1,2\n", "row 1", "expected 4 (t and the 3 outputs), 7 (with their rates) or 10"),
    ("0,1,2,3\n1,1,2,3\n2,1,2\n3,1,2,3\n", "row 3", "expected 4 columns, as the first data row; got 3"),
    ("0,1,2,3\n1,1,x,3\n2,1,2,3\n3,1,2,3\n", "row 2, column 3", "expected a number; got 'x'"),
    ("0,1,2,3\n1,1,2,3\n1,1,2,3\n3,1,2,3\n", "row 3, column 1", "strictly increasing"),
    ("0,1,2,3\n1,1,2,3\n2,nan,2,3\n3,1,2,3\n", "row 3, column 2", "expected a finite number; got nan"),
    ("t,x,y,yaw\n0,1,2,3\n1,1,2,3\n", "row 3", "expected at least 4 data rows"),
], ids=["missing", "columns", "ragged", "non-numeric", "time", "nan", "few-rows"])
def test_every_bad_reference_file_is_one_line_naming_the_file_row_and_column(tmp_path, text, where, expected):
    if text is not None:
        (tmp_path / "ref.csv").write_text(text)
    with pytest.raises(DescribeError) as err:
        _load(_planar({"reference": "ref.csv"}), tmp_path)
    msg = str(err.value)
    assert err.value.key == "simulate.reference"
    assert str(tmp_path / "ref.csv") in msg and where in msg and expected in msg, msg
    assert "\n" not in msg


@pytest.mark.parametrize("sim, key, expected", [
    ({"reference": "ref.csv", "move": [0.1, 0, 0]}, "simulate.reference", "either a reference file or simulate.move"),
    ({"reference": 3}, "simulate.reference", "expected a CSV file's path"),
    ({"plan": {"via": [[0.1, 0]]}}, "simulate.plan.via[0]", "3"),
    ({"plan": {"via": 1}}, "simulate.plan.via", "expected a list of via points"),
    ({"plan": {"limits": {}}}, "simulate.plan.limits", "expected at least one of velocity"),
    ({"plan": {"limits": {"velocity": [1, 1, 0]}}}, "simulate.plan.limits.velocity[2]", "(0, 1e6]"),
    ({"plan": {"limits": {"velocity": [1, 1, 1]}}, "move_time": [0, 1]}, "simulate.move_time",
     "expected no move_time with simulate.plan.limits"),
    ({"plan": {"start": 0.5}}, "simulate.plan.start", "applies with simulate.plan.limits only"),
    ({"plan": {"orientation": "slerp"}}, "simulate.plan.orientation", "euler, shortest"),
    ({"plan": {"via_fractions": [0.5]}}, "simulate.plan.via_fractions", "applies with simulate.plan.via only"),
    ({"plan": {"via": [[0, 0, 0], [0, 0, 0]], "via_fractions": [0.5]}}, "simulate.plan.via_fractions", "list of 2"),
    ({"plan": {"via": [[0, 0, 0], [0, 0, 0]], "via_fractions": [0.6, 0.5]}}, "simulate.plan.via_fractions",
     "increasing; got [0.6, 0.5]"),
], ids=["with-move", "not-a-path", "via-size", "via-type", "no-limit", "zero-limit", "move-time",
        "start", "choice", "fractions-alone", "fractions-count", "fractions-order"])
def test_bad_plan_keys_are_refused(tmp_path, sim, key, expected):
    (tmp_path / "ref.csv").write_text("0,1,2,3\n1,1,2,3\n2,1,2,3\n3,1,2,3\n")
    with pytest.raises(DescribeError) as err:
        _load(_planar(sim), tmp_path)
    assert err.value.key == key and expected in err.value.expected, err.value


def test_a_folder_or_fifo_is_refused_unread(tmp_path):
    """Not a regular file: refused from its stat (a FIFO would block a read)."""
    import os

    (tmp_path / "ref.csv").mkdir()
    with pytest.raises(DescribeError, match="ref.csv: expected a regular file .*; it is a folder"):
        _load(_planar({"reference": "ref.csv"}), tmp_path)
    os.mkfifo(tmp_path / "fifo.csv")
    with pytest.raises(DescribeError, match="fifo.csv: expected a regular file .*; it is a device, FIFO or socket"):
        _load(_planar({"reference": "fifo.csv"}), tmp_path)


def test_shortest_is_refused_on_a_surface():
    """The sliding laws' outputs are surface coordinates and f_n (002, 003): no rotation to plan."""
    import yaml

    doc = yaml.safe_load((EXAMPLES / "two_planar3_circle.yaml").read_text())
    doc["simulate"]["plan"] = {"orientation": "shortest"}
    with pytest.raises(DescribeError) as err:
        system_from_dict(doc, EXAMPLES / "two_planar3_circle.yaml")
    assert err.value.key == "simulate.plan.orientation" and "surface's coordinates" in err.value.expected
    doc["simulate"]["plan"] = {"orientation": "euler", "via": [[0.2, 0.1, 5]]}
    assert system_from_dict(doc, EXAMPLES / "two_planar3_circle.yaml").simulation.plan.via.shape == (1, 3)


# ----------------------------------------------------------------------------- a run shorter than its plan

#: a planar3 arm moving 0.1 m along x with a velocity limit of 0.1 m/s from 0.5 s: the
#: quintic's peak rate is 15/8 D / T (s'(1/2) = 15/8), so T = 15/8 * 0.1 / 0.1 = 1.875 s and
#: the move ends at 2.375 s
_LIMITED = {"q0": [0.3, 0.5, 0.3], "move": [0.1, 0.0, 0.0],
            "plan": {"limits": {"velocity": [0.1, 1.0, 1.0]}, "start": 0.5}}
_LIMITED_END = 0.5 + 15 / 8 * 0.1 / 0.1


@pytest.mark.parametrize("duration, refused", [(2.0, True), (2.374, True), (_LIMITED_END, False), (3.0, False)])
def test_a_run_shorter_than_its_planned_move_is_refused(tmp_path, duration, refused):
    """With simulate.plan.limits the move's end is computed: a simulate.duration before it is
    refused at that key, naming the end (2.375 s, the closed form above)."""
    from mac.harness.simulate import PlannedEndError, check_planned_end, scenario_reference

    system = _load(_planar({**_LIMITED, "duration": duration}), tmp_path)
    ref = scenario_reference(system, system.simulation.q0)
    assert ref.t1 == pytest.approx(_LIMITED_END, rel=1e-13)
    if not refused:
        check_planned_end(system, ref)
        return
    with pytest.raises(PlannedEndError) as err:
        check_planned_end(system, ref)
    assert err.value.key == "simulate.duration"
    assert err.value.why == (f"expected a run that lasts the planned move, at least 2.375 s (it starts at "
                             f"simulate.plan.start = 0.5 s and lasts 1.875 s, the smallest duration within "
                             f"simulate.plan.limits); got {duration:g} s")


def test_a_plan_that_moves_nothing_and_a_given_move_time_are_not_refused(tmp_path):
    """Decided: a plan whose points are all equal holds for any duration, and move_time past
    the duration (the file's own end, never refused) stays allowed."""
    from mac.harness.simulate import check_planned_end, scenario_reference

    still = _load(_planar({**_LIMITED, "move": [0.0, 0.0, 0.0], "duration": 0.5}), tmp_path)
    check_planned_end(still, scenario_reference(still, still.simulation.q0))
    given = _load(_planar({"q0": [0.3, 0.5, 0.3], "move": [0.1, 0, 0], "move_time": [0.5, 3.0],
                           "plan": {"via": [[0.05, 0.01, 0.0]]}, "duration": 1.0}), tmp_path)
    ref = scenario_reference(given, given.simulation.q0)
    assert (ref.t0, ref.t1) == (0.5, 3.0)
    check_planned_end(given, ref)


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_the_cli_refuses_a_run_shorter_than_its_planned_move_in_one_line(tmp_path, plant):
    """mac simulate, on either plant: exit 2, one stderr line naming the file, simulate.duration
    and the end."""
    import yaml

    if plant == "mujoco":
        pytest.importorskip("mujoco")
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(_planar({**_LIMITED, "duration": 2.0, "rate": 1000.0})))
    r = subprocess.run([sys.executable, "-m", "mac", "simulate", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "o"),
                        "--plant", plant], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"mac: error: {tmp_path / 's.yaml'}: simulate.duration: expected a run that "
                               "lasts the planned move, at least 2.375 s"), lines[0]


# ----------------------------------------------------------------------------- via points on a surface

def _circle(surface: str, sim: dict) -> dict:
    import yaml

    doc = yaml.safe_load((EXAMPLES / "two_planar3_circle.yaml").read_text())
    doc["object"]["constraint"]["surface"] = surface
    doc["simulate"].update(sim)
    return doc


#: flat (y = 1 to within 1e-9) up to x = 0.6, complex past it: on y = 1 the ring's first
#: coordinate -sqrt(x^2 + y^2) atan2(y, x) grows from -pi/2 by 0.369 at x = 0.6 (0.312 at x =
#: 0.45, 0.460 at x = 1)
_EDGE = "y - 1 + 1e-9*(sqrt(0.6 - x) - sqrt(0.6))"


def test_the_surface_is_checked_at_the_via_points_of_the_plan():
    """The describe-time check along the reference follows the plan's via points: a via point
    0.46 along the first coordinate takes the object to x = 1, past the surface's edge, and is
    refused, though the move itself (f_n only) stays at the start; 0.3 (x = 0.43) loads."""
    path = EXAMPLES / "two_planar3_circle.yaml"
    system_from_dict(_circle(_EDGE, {"move": [0, 0, 10]}), path)
    system_from_dict(_circle(_EDGE, {"move": [0, 0, 10], "plan": {"via": [[0.3, 0, 0]]}}), path)
    with pytest.raises(DescribeError) as err:
        system_from_dict(_circle(_EDGE, {"move": [0, 0, 10], "plan": {"via": [[0.46, 0, 0]]}}), path)
    assert err.value.key == "object.constraint.surface"
    assert "along simulate.offset, simulate.plan.via and simulate.move" in err.value.expected
    # (numpy's sqrt of a negative is NaN): met at the first sample past the edge
    assert "its value is not finite at x = 0.6" in err.value.expected, err.value.expected


@pytest.mark.parametrize("fractions", [(), (0.2, 0.7)])
def test_the_surface_checks_path_is_the_planned_moves(fractions):
    """mac.describe's samples of the planned path (built there without mac.planning's imports)
    are PlannedMove's positions at the same u, and pass every via point."""
    from mac.describe.objects import _planned_displacements

    via = np.array([[0.2, -0.1], [0.05, 0.3]])
    move = np.array([0.4, 0.1])
    samples = _planned_displacements(via, move, fractions)
    u = np.array([a for a, _ in samples])
    knots = np.r_[0.0, np.asarray(fractions or (1 / 3, 2 / 3), float), 1.0]
    at = [int(np.argmin(np.abs(u - k))) for k in knots]
    np.testing.assert_allclose(u[at], knots, rtol=0, atol=1e-15)
    assert len(u) == 3 * 20 + 1  # 20 steps per leg, the via points among them
    planned = PlannedMove(np.vstack([np.zeros(2), via, move]), 0.0, 1.0, order=2, fractions=fractions)
    # one scipy spline evaluated twice: a few ulps
    np.testing.assert_allclose(np.array([d for _, d in samples]), planned.path(u)[:, 0], rtol=0, atol=1e-14)
    for j, p in zip(at, np.vstack([np.zeros(2), via, move])):
        np.testing.assert_allclose(samples[j][1], p, rtol=0, atol=1e-14)


def test_the_cli_refuses_a_bad_reference_file_in_one_line(tmp_path):
    (tmp_path / "ref.csv").write_text("0,1,2,3\n1,1,2,3\n0.5,1,2,3\n3,1,2,3\n")
    (tmp_path / "s.yaml").write_text("name: demo\ntask: {orientation: planar}\narms: [{name: arm, dh: planar3}]\n"
                                     "simulate: {reference: ref.csv}\n")
    r = subprocess.run([sys.executable, "-m", "mac", "simulate", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "ref.csv: row 3, column 1" in lines[0] and "Traceback" not in r.stderr, r.stderr


# ----------------------------------------------------------------------------- closed loop

@pytest.mark.slow
def test_the_planned_example_is_tracked_exactly_by_the_exact_law(tmp_path):
    """examples/ur5_planned.yaml (shortest rotation, two via points, limits) with the
    controller at every RK4 stage on the exact plant: the law's feedforward y_d'' must be the
    second derivative of y_d for the error to stay at the integrator's level, so a wrong ZYX
    rate or acceleration of the planner would show here (an error d in y_d'' leaves
    d / omega_n^2 = 1e-2 d).  The integrator's error converges at least first order in dt
    (fourth order away from the move's ends; the jerk's jump at an end between two steps
    lowers it: the straight quintic ending between ticks halves with dt too: 1.9e-10,
    8.8e-11, 3.6e-11 m at 1, 0.5, 0.25 ms), so |e(dt)| <= 2 |e(dt) - e(dt/2)| (Richardson with
    p >= 1), plus round-off N eps max|q| |J|_1 per step as in tests/test_closed_loop.py
    (N = 3000, |J|_1 < 3).  Measured 6.5e-10 against 7.1e-10."""
    from mac.harness.simulate import run_scenario

    system = mac.load_system(EXAMPLES / "ur5_planned.yaml")
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    cont = lambda dt: dataclasses.replace(system, simulation=dataclasses.replace(system.simulation, rate=None, dt=dt))
    full, half = (run_scenario(ctrl, cont(dt), 0.0, fast=True) for dt in (1e-3, 5e-4))
    rich = 2 * np.abs(full.e - half.e[::2]).max()
    bound = rich + 3 * len(full.t) * EPS * np.abs(full.q).max() * 3
    assert np.abs(full.e).max() < bound, (np.abs(full.e).max(), bound)
    assert set(full.status.tolist()) == {0}
    # the 1 kHz run of the example: the zero-order hold's error, bounded as in
    # tests/test_closed_loop.py::test_table1_of_seed_001: within a hold the output's
    # acceleration drifts from the continuous law's by at most the next tick's step
    # J M^-1 (tau_k+1 - tau_k) (Pinocchio's J, M along the run), and the error channel (with
    # its LQ gain) passes at most that step times the L1 norm of its impulse response
    from ref_zoh import task_hold_bound

    r = run_scenario(ctrl, system, 0.0, fast=True)
    assert set(r.status.tolist()) == {0}
    hold = task_hold_bound(system, r, np.nonzero(np.abs(np.diff(r.tau, axis=0)).max(axis=1) > 0)[0])
    # measured 9.8e-6 m against 5.4e-5 m
    assert r.max_position_error() < np.linalg.norm(hold[:3]), (r.max_position_error(), hold[:3])


@pytest.mark.slow
def test_a_reference_file_is_tracked_exactly_by_the_exact_law(tmp_path):
    """examples/planar3_reference.csv (positions only: mac's cubic spline and its derivatives)
    on a planar3 arm started at the file's first pose, the controller at every RK4 stage on the
    exact plant: the spline's y_d'' is the second derivative of its y_d, so the error stays at
    the integrator's level, bounded as in the test above by 2 |e(dt) - e(dt/2)| (at least first
    order in dt: y_d''' jumps at every row) plus round-off N eps max|q| |J|_1 (N = 2000,
    |J|_1 < 5 for links of 1 m)."""
    from mac.harness.simulate import run_scenario

    doc = {"name": "demo", "task": {"orientation": "planar"}, "arms": [{"name": "arm", "dh": "planar3"}],
           "simulate": {"reference": "planar3_reference.csv", "q0": [0.3, 0.5, 0.3], "duration": 2.0, "rate": None}}
    system = system_from_dict(copy.deepcopy(doc), EXAMPLES / "demo.yaml")
    np.testing.assert_allclose(mac.build_model(system).output(np.array([0.3, 0.5, 0.3])),
                               system.simulation.reference[1][0, 0], atol=1e-8)  # (the file's 8 digits)
    # the spline's rate at the first row is not zero (the not-a-knot cubic's end): the arm
    # starts with it, qd0 = J(q0)^-1 y_d'(0), so that no initial rate error is left
    from mac.harness.simulate import scenario_reference

    q0 = np.array([0.3, 0.5, 0.3])
    yd0 = scenario_reference(system, q0)(0.0)[1]
    qd0 = np.linalg.solve(mac.build_model(system).output_jacobian(q0), yd0)
    system = dataclasses.replace(system, simulation=dataclasses.replace(system.simulation, qd0=qd0))
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    with_dt = lambda dt: dataclasses.replace(system, simulation=dataclasses.replace(system.simulation, dt=dt))
    full, half = (run_scenario(ctrl, with_dt(dt), 0.0, fast=True) for dt in (1e-3, 5e-4))
    # the start's offset: the file's 8 digits (5e-9) decaying through the channel
    e0 = np.abs(full.e[0]).max()
    bound = 2 * np.abs(full.e - half.e[::2]).max() + 2000 * EPS * np.abs(full.q).max() * 5 + e0
    assert np.abs(full.e).max() <= bound, (np.abs(full.e).max(), bound)
    assert set(full.status.tolist()) == {0}


def _quintic_csv(tmp_path, system, q0, move, tf):
    """The analytic reference of `system` (its simulate.move over [0, tf]: mac.design's
    QuinticMove, 001 eq. 36) written as a reference file: rows every 50 ms of t, y, y', y''
    (17 digits), and the file's system.  A quintic Hermite segment (BPoly.from_derivatives on
    values, rates and accelerations) reproduces a quintic exactly, so the file's reference is
    the analytic one up to round-off."""
    from mac.harness.simulate import scenario_reference

    analytic = scenario_reference(system, q0)
    times = np.linspace(0.0, tf, int(round(tf / 0.05)) + 1)
    rows = [np.r_[t, np.concatenate(analytic(t))] for t in times]
    (tmp_path / "quintic.csv").write_text("t,x,y,yaw,xd,yd,yawd,xdd,ydd,yawdd\n"
                                          + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows))
    return analytic


@pytest.mark.slow
def test_a_reference_file_gives_the_closed_loop_of_the_same_reference_given_analytically(tmp_path):
    """A planar3 arm along simulate.move (the analytic quintic) and along the same quintic read
    from a CSV file (t, y, y', y'' every 50 ms), the controller at every RK4 stage on the exact
    plant: the law is exact, so in both runs the output error obeys the same homogeneous
    channel and the outputs differ by the references' difference d (at most max |d|, plus the
    channel's response to d at the start, at most 2 max |d| for zeta = 1) and the integrator's
    round-off N eps max|q| |J|_1 (N = 2000, |J|_1 < 5 for links of 1 m).  The file's
    reference itself is the quintic to round-off (a quintic Hermite segment reproduces it)."""
    from mac.harness.simulate import run_scenario, scenario_reference

    q0 = [0.3, 0.5, 0.3]
    doc = {"name": "demo", "task": {"orientation": "planar"}, "arms": [{"name": "arm", "dh": "planar3"}],
           "simulate": {"q0": q0, "move": [-0.2, 0.1, 0.3], "move_time": [0.0, 1.5], "duration": 2.0, "rate": None}}
    analytic_system = system_from_dict(copy.deepcopy(doc), tmp_path / "a.yaml")
    analytic = _quintic_csv(tmp_path, analytic_system, np.array(q0), [-0.2, 0.1, 0.3], 1.5)
    for k in ("move", "move_time"):
        del doc["simulate"][k]
    doc["simulate"]["reference"] = "quintic.csv"
    file_system = system_from_dict(copy.deepcopy(doc), tmp_path / "f.yaml")
    tab = scenario_reference(file_system, np.array(q0))
    assert type(tab).__name__ == "TabulatedReference" and type(analytic).__name__ == "QuinticMove"
    ctrl = mac.compile(analytic_system, tmp_path / "out", log=lambda m: None)
    runs = [run_scenario(ctrl, s, 0.0) for s in (analytic_system, file_system)]
    d = np.array([np.abs(tab.rows(t) - np.column_stack(analytic(t))).max(axis=0) for t in runs[0].t]).max(axis=0)
    # the Bernstein form's round-off: a few eps of the values (1.6 .. 2.2 m, rad), over the
    # 50 ms segments for the rates (/ 0.05) and accelerations (/ 0.05^2)
    assert np.all(d <= 16 * EPS * 2.5 * np.array([1.0, 1 / 0.05, 1 / 0.05 ** 2])), d
    bound = 3 * d[0] + 2000 * EPS * np.abs(runs[0].q).max() * 5
    assert np.abs(runs[0].y - runs[1].y).max() <= bound, (np.abs(runs[0].y - runs[1].y).max(), bound)
    assert set(runs[1].status.tolist()) == {0}
