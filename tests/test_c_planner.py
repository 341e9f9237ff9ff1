"""The C reference generator (``codegen.planner``: csrc/mac_plan.inc, ``<name>_plan`` and
``<name>_ref``) against mac/planning.py's planned move, which builds its path with scipy's
``make_interp_spline`` and its ZYX angles with CasADi's jets, not with the C's Hermite
segments: the same move at many times (to round-off), the shortest rotation and a planar
yaw's wrap, the duration from limits, every bad input's status, and a closed loop driven by
the C reference against one driven by the Python reference."""
from __future__ import annotations

import copy
import ctypes
import dataclasses
import math

import numpy as np
import pytest
from scipy.interpolate import BSpline, make_interp_spline

import mac
from mac.build import PlanError
from mac.describe import DescribeError, system_from_dict
from mac.planning import PlannedMove, minimum_duration

from conftest import EXAMPLES

EPS = np.finfo(float).eps
BAD_ARGUMENT, NONFINITE_INPUT, NONFINITE_INTERNAL = 8, 2, 32

PLANAR = {"name": "p3plan", "task": {"orientation": "planar"}, "arms": [{"name": "arm", "dh": "planar3"}],
          "codegen": {"planner": 3}}


def _collocation_cond(n_points: int, rs: int, fractions=()) -> float:
    """The condition number of the interpolation problem both planners solve: the B-spline of
    degree 2 rs + 1 through n_points at the knots with derivatives 1..rs given at both ends
    (its collocation matrix, built here from scipy's basis functions)."""
    u = np.r_[0.0, np.asarray(fractions, float), 1.0] if len(fractions) else np.linspace(0, 1, n_points)
    rest = [(j, np.zeros(1)) for j in range(1, rs + 1)]
    t = make_interp_spline(u, np.zeros((n_points, 1)), k=2 * rs + 1, bc_type=(rest, rest)).t
    k, n = 2 * rs + 1, len(t) - 2 * rs - 2
    A = np.empty((n, n))
    for j in range(n):
        b = BSpline(t, np.eye(n)[j], k)
        A[:, j] = np.r_[b(u), [b.derivative(m)(0.0) for m in range(1, rs + 1)],
                        [b.derivative(m)(1.0) for m in range(1, rs + 1)]]
    return float(np.linalg.cond(A))


def _round_off(move: PlannedMove, times: np.ndarray, cond: float) -> np.ndarray:
    """(ny, r + 1): the round-off allowed between two evaluations of one move: the solve's
    relative error eps cond (both solve the interpolation problem of :func:`_collocation_cond`)
    on the largest value of every output and order over the run, plus D + 1 terms of a
    polynomial (Horner) and one ulp of 2 pi per unwrapped turn."""
    rows = np.abs(move.sample(times)).max(axis=0) + np.abs(move.points).max(axis=0)[:, None]
    return (cond + 2 * move._rs + 2) * EPS * rows + 8 * EPS * 2 * np.pi


def _assert_within(diff: np.ndarray, tol: np.ndarray) -> None:
    """|diff| (N, ny, r + 1) within tol (ny, r + 1) everywhere; the worst ratio in the message."""
    ratio = np.abs(diff) / tol[None]
    assert ratio.max() <= 1, (ratio.max(), np.unravel_index(ratio.argmax(), ratio.shape))


# ----------------------------------------------------------------------------- the tables

@pytest.mark.parametrize("rs", [2, 3, 4])
def test_the_hermite_tables_interpolate_the_given_derivatives(rs):
    """planner_tables(rs): the polynomial c = herm [a; b] has the s-derivatives a at 0 and b
    at 1 (numpy's polynomial derivatives), e0 and e1 are its derivatives rs + 1..2 rs at 0 and
    1, and falling is j! / (j - k)!; for one segment at rest at both ends it is 001 eq. 36's
    rest-to-rest polynomial (10 s^3 - 15 s^4 + 6 s^5 for rs = 2)."""
    from numpy.polynomial import polynomial as P

    from mac.emit import planner_tables

    tab, D = planner_tables(rs), 2 * rs + 1
    rng = np.random.default_rng(rs)
    for _ in range(5):
        data = rng.normal(size=2 * rs + 2)
        c = tab["herm"] @ data
        d = [c]
        for _ in range(2 * rs):
            d.append(P.polyder(d[-1]))
        # round-off: the product and the sum at s = 1, 2 (D + 2) eps on the terms' magnitudes
        cabs = np.abs(tab["herm"]) @ np.abs(data)
        tol = lambda k: 2 * (D + 2) * EPS * (tab["falling"][:, k] @ cabs)
        for m in range(rs + 1):
            assert abs(P.polyval(0.0, d[m]) - data[m]) <= tol(m)
            assert abs(P.polyval(1.0, d[m]) - data[rs + 1 + m]) <= tol(m)
        for i, k in enumerate(range(rs + 1, 2 * rs + 1)):
            assert abs(tab["e0"][i] @ data - P.polyval(0.0, d[k])) <= 2 * tol(k)
            assert abs(tab["e1"][i] @ data - P.polyval(1.0, d[k])) <= 2 * tol(k)
    assert tab["falling"][D, 2] == D * (D - 1) and tab["falling"][1, 2] == 0
    s = tab["herm"][:, rs + 1]  # from 0 to 1, every derivative zero
    expected = {2: [0, 0, 0, 10, -15, 6]}.get(rs)
    if expected:
        np.testing.assert_array_equal(s, expected)


# ----------------------------------------------------------------------------- a planar arm (fast)

@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    system = system_from_dict(copy.deepcopy(PLANAR), EXAMPLES / "p3plan.yaml")
    return system, mac.compile(system, tmp_path_factory.mktemp("p3plan") / "out", log=lambda m: None)


@pytest.mark.parametrize("orientation", ["euler", "shortest"])
@pytest.mark.parametrize("fractions", [None, (0.2, 0.45, 0.8)])
def test_the_c_plan_of_a_planar_arm_equals_the_python_plan(planar, orientation, fractions):
    """Three via points and a yaw from 3.0 to -3.0 rad (with ``shortest`` the wrapped 0.28 rad
    through +pi, each leg's difference wrapped), at 801 times around the move."""
    system, ctrl = planar
    assert ctrl.has_planner
    pts = np.array([[2.0, 1.4, 3.0], [2.1, 1.2, -2.9], [1.8, 1.5, 3.1], [2.2, 1.0, -3.1], [1.9, 1.3, -3.0]])
    t0, T = 0.25, 1.3
    plan = ctrl.plan(pts[0], pts[-1], pts[1:-1], t0=t0, duration=T, fractions=fractions, orientation=orientation)
    move = PlannedMove(pts, t0, T, 2, (), (2,), orientation == "shortest", fractions or ())
    times = np.linspace(0.0, 1.8, 801)
    tol = _round_off(move, times, _collocation_cond(5, 2, fractions or ()))
    got = np.array([plan.ref(t) for t in times])
    _assert_within(got - move.sample(times), tol)
    if orientation == "shortest":  # the legs' wrapped differences: every leg moves < pi
        yaw = got[:, 2, 0]
        assert np.abs(np.diff(yaw)).max() < 0.05 and abs(yaw[-1] - yaw[0] - (2 * np.pi - 6.0)) < 1e-12


def test_the_c_duration_equals_the_python_duration_from_limits(planar):
    """<name>_plan_duration against mac.planning.minimum_duration: a straight leg (exact peaks:
    the quintic's closed form 15/8 D / v, (10 / sqrt(3) D / a)^(1/2), (60 D / j)^(1/3)) and a
    move through via points (sampled peaks); then the retimed plan is the Python plan of that
    duration."""
    system, ctrl = planar
    y0, goal = np.array([2.0, 1.4, 0.3]), np.array([1.6, 1.7, -0.2])
    lim = {"velocity": [0.3, 0.2, 1.0], "acceleration": [2.0, 1.0, 4.0], "jerk": [20.0, 5.0, 40.0]}
    plan = ctrl.plan(y0, goal)
    D = np.abs(goal - y0)
    closed = max(np.max(15 / 8 * D / lim["velocity"]), np.max(np.sqrt(10 / math.sqrt(3) * D / lim["acceleration"])),
                 np.max(np.cbrt(60 * D / lim["jerk"])))
    assert plan.duration(**lim) == pytest.approx(closed, rel=8 * EPS)
    via = np.array([[1.9, 1.6, 0.4], [1.7, 1.5, 0.0]])
    plan = ctrl.plan(y0, goal, via, orientation="shortest")
    pts = np.vstack([y0, via, goal])
    move = PlannedMove(pts, 0.0, 1.0, 2, (), (2,), True)
    T = plan.duration(**lim)
    # the peaks' relative round-off (eps cond, as the path's), over at most a cube root
    assert T == pytest.approx(minimum_duration(move, **lim), rel=(_collocation_cond(4, 2) + 8) * EPS)
    assert plan.duration(velocity=[math.inf] * 3) == 0.0  # no limit on any output
    plan.retime(0.5, T)
    move = PlannedMove(pts, 0.5, T, 2, (), (2,), True)
    times = np.linspace(0.0, 0.5 + 1.2 * T, 301)
    _assert_within(np.array([plan.ref(t) for t in times]) - move.sample(times),
                   _round_off(move, times, _collocation_cond(4, 2)))


def _raw(ctrl):
    """The C entry points themselves (ctypes), for the arguments Plan does not pass."""
    lib, name, R = ctrl._lib, ctrl.name, ctypes.c_double
    P = ctypes.POINTER(R)
    f = lib[f"{name}_plan"]
    f.argtypes, f.restype = [ctypes.c_void_p, P, P, ctypes.c_int, P, P, ctypes.c_int, R, R], ctypes.c_int
    g = lib[f"{name}_ref"]
    g.argtypes, g.restype = [ctypes.c_void_p, R, P], ctypes.c_int
    lib[f"{name}_plan_size"].restype = ctypes.c_size_t
    return f, g, ctypes.create_string_buffer(int(lib[f"{name}_plan_size"]()))


def test_bad_input_returns_its_status_and_writes_nothing(planar):
    """Null pointers, too many via points, a duration <= 0, fractions out of order or outside
    (0, 1), an unknown orientation: BAD_ARGUMENT; NaN or inf anywhere: NONFINITE_INPUT; a path
    that overflows: NONFINITE_INTERNAL; a failed plan is refused by ref, and ref writes nothing
    but on 0."""
    system, ctrl = planar
    plan, ref, buf = _raw(ctrl)
    P = ctypes.POINTER(ctypes.c_double)
    arr = lambda *v: (ctypes.c_double * len(v))(*v)
    y0, goal = arr(2.0, 1.4, 0.3), arr(1.6, 1.7, -0.2)
    via = arr(*([1.9, 1.5, 0.1] * 4))
    ok = lambda **kw: dict(dict(p=buf, y0=y0, via=None, n=0, goal=goal, fr=None, o=0, t0=0.0, T=1.0), **kw)
    call = lambda a: plan(a["p"], a["y0"], a["via"], a["n"], a["goal"], a["fr"], a["o"], a["t0"], a["T"])
    assert call(ok()) == 0
    out = arr(*([7.0] * 9))
    assert ref(buf, 0.5, out) == 0 and list(out)[3] != 7.0
    cases = [
        (ok(p=None), BAD_ARGUMENT), (ok(y0=None), BAD_ARGUMENT), (ok(goal=None), BAD_ARGUMENT),
        (ok(n=1), BAD_ARGUMENT),  # via NULL with a via point
        (ok(via=via, n=4), BAD_ARGUMENT),  # codegen.planner: 3
        (ok(n=-1), BAD_ARGUMENT), (ok(o=2), BAD_ARGUMENT),
        (ok(T=0.0), BAD_ARGUMENT), (ok(T=-1.0), BAD_ARGUMENT),
        (ok(via=via, n=2, fr=arr(0.6, 0.4)), BAD_ARGUMENT), (ok(via=via, n=1, fr=arr(1.0)), BAD_ARGUMENT),
        (ok(via=via, n=1, fr=arr(0.0)), BAD_ARGUMENT),
        (ok(y0=arr(2.0, math.nan, 0.3)), NONFINITE_INPUT), (ok(goal=arr(2.0, 1.0, math.inf)), NONFINITE_INPUT),
        (ok(via=arr(1.9, 1.5, -math.inf), n=1), NONFINITE_INPUT), (ok(T=math.nan), NONFINITE_INPUT),
        (ok(t0=math.inf), NONFINITE_INPUT), (ok(via=via, n=1, fr=arr(math.nan)), NONFINITE_INPUT),
    ]
    for args, status in cases:
        if args["p"] is not None:
            assert call(ok()) == 0  # a valid plan first: the failed call must invalidate it
        assert call(args) == status, args
        out = arr(*([7.0] * 9))
        assert ref(buf, 0.5, out) == (BAD_ARGUMENT if args["p"] is not None else 0)
        if args["p"] is not None:
            assert list(out) == [7.0] * 9
    assert call(ok()) == 0
    out = arr(*([7.0] * 9))
    assert ref(buf, math.nan, out) == NONFINITE_INPUT and list(out) == [7.0] * 9
    assert ref(None, 0.5, out) == BAD_ARGUMENT and ref(buf, 0.5, ctypes.cast(None, P)) == BAD_ARGUMENT
    # finite input whose path overflows: NONFINITE_INTERNAL, and the plan is refused after
    assert call(ok(y0=arr(1e308, 1.4, 0.3), goal=arr(-1e308, 1.7, -0.2))) == NONFINITE_INTERNAL
    assert ref(buf, 0.5, out) == BAD_ARGUMENT and list(out) == [7.0] * 9
    # the Python side: the same statuses as PlanError
    with pytest.raises(PlanError) as e:
        ctrl.plan([2.0, 1.4, 0.3], [1.6, 1.7, -0.2], duration=0.0)
    assert e.value.status == BAD_ARGUMENT
    p = ctrl.plan([2.0, 1.4, 0.3], [1.6, 1.7, -0.2])
    for lim, status in (({"velocity": [0.3, 0.0, 1.0]}, BAD_ARGUMENT), ({"jerk": [1.0, math.nan, 1.0]}, NONFINITE_INPUT)):
        with pytest.raises(PlanError) as e:
            p.duration(**lim)
        assert e.value.status == status


def test_the_planner_key_is_checked_and_off_by_default(tmp_path):
    """codegen.planner: a whole number of via points in [0, 50]; absent, no planner files."""
    for bad, want in ((2.5, "expected a whole number"), (-1, "expected a number in [0, 50]"), ("x", "expected a number")):
        doc = copy.deepcopy(PLANAR)
        doc["codegen"] = {"planner": bad}
        with pytest.raises(DescribeError) as e:
            system_from_dict(doc, tmp_path / "s.yaml")
        assert "codegen.planner" in str(e.value) and want in str(e.value), str(e.value)
    doc = copy.deepcopy(PLANAR)
    del doc["codegen"]
    system = system_from_dict(doc, tmp_path / "s.yaml")
    assert system.codegen.planner is None
    from mac.compiler import compile_stages

    compile_stages(system, tmp_path / "out", log=lambda m: None, build=False)
    c = tmp_path / "out" / "c"
    assert (c / "p3plan.h").is_file() and not list(c.glob("*_plan*")) and not (c / "mac_plan.inc").exists()
    assert "plan" not in (c / "p3plan.mk").read_text().replace("p3plan", "")


# ----------------------------------------------------------------------------- one UR5 (slow: its build)

@pytest.mark.slow
def test_the_c_plan_of_the_planned_example_equals_the_python_plan(example_controller):
    """examples/ur5_planned.yaml's move (two via points, the shortest rotation of the ZYX tool
    frame, the duration from the limits) from the C planner, at 2001 times: the reference
    mac simulate tracks (mac.harness.simulate.scenario_reference), to round-off; so are the
    Euler path, the move without via points, and given fractions."""
    from mac.harness.simulate import scenario_reference

    system = mac.load_system(EXAMPLES / "ur5_planned.yaml")
    ctrl = example_controller("ur5_planned")
    ref = scenario_reference(system, system.simulation.q0, 2)
    P, lim = ref.points, system.simulation.plan.limits
    plan = ctrl.plan(P[0], P[-1], P[1:-1], orientation="shortest")
    T = plan.duration(**lim)
    assert T == pytest.approx(ref.T, rel=(_collocation_cond(4, 2) + 8) * EPS)
    plan.retime(ref.t0, ref.T)
    times = np.linspace(0.0, system.simulation.duration, 2001)
    got = np.array([plan.ref(t) for t in times])
    _assert_within(got - ref.sample(times), _round_off(ref, times, _collocation_cond(4, 2)))
    for orientation in ("euler", "shortest"):
        for via, fractions in ((None, ()), (P[1:-1], ()), (P[1:-1], (0.3, 0.5))):
            pts = P if via is not None else P[[0, -1]]
            move = PlannedMove(pts, 0.3, 1.7, 2, ref.rotations, (), orientation == "shortest", fractions)
            plan = ctrl.plan(P[0], P[-1], via, t0=0.3, duration=1.7, fractions=fractions or None, orientation=orientation)
            tol = _round_off(move, times, _collocation_cond(len(pts), 2, fractions))
            _assert_within(np.array([plan.ref(t) for t in times]) - move.sample(times), tol)


class _CReference:
    """The C plan as the harness's reference (its rows at t, and the tuple of derivatives)."""

    def __init__(self, plan):
        self.plan = plan

    def rows(self, t):
        return self.plan.ref(t)

    def __call__(self, t):
        return tuple(self.plan.ref(t).T)


@pytest.mark.slow
def test_a_closed_loop_on_the_c_reference_equals_the_loop_on_the_python_reference(example_controller):
    """examples/ur5_planned.yaml on the exact plant with the controller at every RK4 stage,
    once on the C plan and once on mac.planning's: the law is exact, so the output error obeys
    the same homogeneous channel e'' + k1 e' + k0 e = 0 in both runs and the outputs differ by
    the references' difference d (at most max |d| plus the channel's response to d at the
    start, at most 2 max |d| for zeta = 1) and the integrator's round-off N eps max|q| |J|_1
    (as tests/test_planning.py)."""
    from mac.harness.simulate import scenario_reference, simulate

    system = mac.load_system(EXAMPLES / "ur5_planned.yaml")
    ctrl = example_controller("ur5_planned")
    sim = system.simulation
    ref = scenario_reference(system, sim.q0, 2)
    P = ref.points
    plan = ctrl.plan(P[0], P[-1], P[1:-1], t0=ref.t0, duration=ref.T, orientation="shortest")
    runs = [simulate(ctrl, system, r, sim.q0, sim.qd0, duration=sim.duration, dt=1e-3, rate=None)
            for r in (ref, _CReference(plan))]
    d = max(np.abs(plan.ref(t)[:, 0] - ref.rows(t)[:, 0]).max() for t in runs[0].t)
    bound = 3 * d + 3 * len(runs[0].t) * EPS * np.abs(runs[0].q).max() * 3
    assert np.abs(runs[0].y - runs[1].y).max() <= bound, (np.abs(runs[0].y - runs[1].y).max(), bound)
    assert set(runs[1].status.tolist()) == {0}
