"""Tables 1 and 2 of seed 001 reproduced: the paper's arm (puma560_3dof), the simulate: keys the
setup needs (window, torque_scale, lq.q_rate, table pairs), the tables' format, and every cell
of each table against the paper's numbers (slow)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

import mac
from mac.errors import DescribeError
from mac.harness.paper import (CELLS, CELLS2, PLUS_P, RATIO_COLUMNS, TABLE1, TABLE2, band, band2,
                               is_paper_system, is_table2_system, paper_velocity_position_ratio, ratios, ratios2,
                               run_table1, run_table2, table1_row, table2_lines, table_lines,
                               velocity_position_ratio)
from mac.harness.paper import READINGS2, cells2, with_reading

from conftest import EXAMPLES

TABLE_FILE = EXAMPLES / "puma560_table1.yaml"
TABLE2_FILE = EXAMPLES / "two_puma560_table2.yaml"


def _doc(**simulate) -> dict:
    doc = yaml.safe_load(TABLE_FILE.read_text())
    doc["simulate"].update(simulate)
    return doc


def test_puma560_3dof_is_the_six_joint_arm_with_the_wrist_locked(rng):
    """M(q), C(q, qd) qd + g(q) and the wrist centre of puma560_3dof equal the first three rows
    of puma560's at q4 = q5 = q6 = 0 (links 3-6 folded into one body by the parallel-axis
    theorem, 10 digits in the table)."""
    three = mac.build_model(mac.load_system(EXAMPLES / "puma560_3dof.yaml"))
    six = mac.build_model(mac.load_system(EXAMPLES / "puma560.yaml"))
    name = mac.load_system(EXAMPLES / "puma560.yaml").arms[0].name
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        q6, qd6 = np.r_[q, 0, 0, 0], np.r_[qd, 0, 0, 0]
        M6 = six.mass_matrix(q6)
        # the folded body's parameters are printed to 10 digits (5e-10 relative each, x 2): M
        # and the bias, sums of such terms (|M| qd^2 and gravity's), to 1e-9 of their size;
        # measured 3.4e-11 of |M| and 1.0e-9 N m of 31 (0.03 of the bounds)
        assert np.abs(three.mass_matrix(q) - M6[:3, :3]).max() < 1e-9 * np.abs(M6).max()
        size = (np.abs(six.bias(q6, 0 * qd6)) + np.abs(M6) @ qd6 ** 2).max()
        assert np.abs(three.bias(q, qd) - six.bias(q6, qd6)[:3]).max() < 1e-9 * size
        # the output of puma560_3dof.yaml is the wrist centre: frame 4's origin of the six-joint arm
        # (the same DH lengths, exact: round-off of n = 6 transforms, 4 n eps of the reach,
        # |a2| + |a3| + |d3| + |d4| < 1.2 m; measured 5.6e-17)
        T = six.tip_pose(q6, name) @ np.linalg.inv(_flange_in_frame4())
        assert np.abs(three.output(q) - T[:3, 3]).max() < 24 * np.finfo(float).eps * 1.2


def _flange_in_frame4() -> np.ndarray:
    """The six-joint tip (frame 6) in frame 4 at q5 = q6 = 0: the wrist's d5 = d6 = 0, so only
    the rotations Rx(-pi/2) Rx(0): the origins coincide."""
    R = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
    out = np.eye(4)
    out[:3, :3] = R
    return out


def test_the_table_example_is_the_paper_system():
    system = mac.load_system(TABLE_FILE)
    assert is_paper_system(system) and system.task.orientation == "none" and system.nq == 3
    assert system.simulation.window == (10.0, 13.2) and system.simulation.torque_scale == 1.0
    assert system.controller.lq["q_rate"] < system.controller.lq["q"]
    # a six-joint PUMA 560 with position outputs is no system of the paper's
    other = dataclasses.replace(system, task=dataclasses.replace(system.task, orientation="none"),
                                arms=mac.load_system(EXAMPLES / "puma560.yaml").arms)
    assert not is_paper_system(other)


@pytest.mark.parametrize("key, value, message", [
    ("window", [10, 17], "simulate.window: expected [t0, t1] with 0 <= t0 < t1 <= duration (13.2 s); got ['10', '17']"),
    ("window", [12, 11], "simulate.window: expected [t0, t1] with 0 <= t0 < t1 <= duration"),
    ("window", [1], "simulate.window: expected"),
    ("torque_scale", 0, "simulate.torque_scale: expected a number"),
    ("torque_scale", 11, "simulate.torque_scale: expected a number"),
])
def test_bad_simulate_keys_name_file_key_and_expectation(system_file, key, value, message):
    path = system_file(_doc(**{key: value}))
    with pytest.raises(DescribeError) as exc:
        mac.load_system(path)
    assert str(exc.value).startswith(f"{path}: {message}"), str(exc.value)


def test_torque_scale_is_for_torque_driven_free_arms(system_file):
    doc = yaml.safe_load((EXAMPLES / "puma560_voltage.yaml").read_text())
    doc.setdefault("simulate", {"q0": [0] * 6})["torque_scale"] = 0.9
    path = system_file(doc)
    with pytest.raises(DescribeError, match="simulate.torque_scale: expected 1 here"):
        mac.load_system(path)


def test_q_rate_weights_the_error_derivative():
    """Q = diag(q, q_rate) on [e, e'] (python-control's lqr on the PD-closed channel); without
    q_rate, Q = q I as before."""
    import control

    from mac.design import design_channel

    k1, k2 = 400.0, 40.0
    A, b = np.array([[0, 1], [-k1, -k2]]), np.array([[0], [1.0]])
    for lq, Q in (({"q": 1e6, "q_rate": 1e3, "r": 1.0, "horizon": None}, np.diag([1e6, 1e3])),
                  ({"q": 1e4, "r": 0.01, "horizon": None}, 1e4 * np.eye(2))):
        K = np.asarray(control.lqr(A, b, Q, np.array([[lq["r"]]]))[0]).ravel()
        got = design_channel(2, 1.0, 20.0, lq).lq_gain.ravel()
        # the same Riccati solve (python-control's lqr) on the same channel: measured equal, an
        # ulp or two allowed for an equal A formed in another order
        assert np.allclose(got, K, rtol=4 * np.finfo(float).eps, atol=0), (got, K)


def test_torque_scale_runs_the_same_in_both_loops(tmp_path):
    """An actuator gain of 0.8: the compiled loop's equivalent plant (inertias / 0.8) equals the
    Python plant's 0.8 u to round-off, and the recorded torque is the delivered one."""
    from mac.harness.fastsim import simulate_fast
    from mac.harness.simulate import scenario_reference, simulate

    system = mac.load_system(TABLE_FILE)
    ctrl = mac.compile(system, tmp_path / "c", log=lambda m: None)
    sim = system.simulation
    ref = scenario_reference(system, sim.q0)
    kw = dict(duration=0.5, dt=sim.dt, rate=sim.rate, perturbation=0.1, torque_scale=0.8)
    a = simulate_fast(ctrl, system, ref, sim.q0, **kw)
    b = simulate(ctrl, system, ref, sim.q0, **kw)
    # two integrations of the same loop in different code: each step's rounding (eps max|q|)
    # seen through |J_i|_1 and given back by the channel at most once, N steps (as
    # test_closed_loop_actuated.roundoff_bound): measured 1.1e-16 m against 1.7e-13 .. 3.1e-13
    from mac.harness.reference import PinocchioSystem

    pin = PinocchioSystem(system)
    q0 = np.asarray(sim.q0, float)
    J = pin.output_jacobian_and_drift(q0, 0 * q0)[0]
    steps = round(0.5 / sim.dt)
    bound_e = steps * np.finfo(float).eps * np.abs(b.q).max() * np.abs(J).sum(axis=1)
    assert np.all(np.abs(a.e - b.e).max(axis=0) < bound_e), (np.abs(a.e - b.e).max(axis=0), bound_e)
    # the torque sees that state difference through the law's gain, M J^-1 (a0 + a1 wn) (the
    # LQ-closed channel's stiffness a0 = wn^2 + k1 and damping a1 = 2 zeta wn + k2 on a rate
    # off by at most wn times the error), plus its own rounding: measured 2e-13 N m against 5.6e-9
    # (the runs differ by 1e-16, not the 3e-13 their worst-case rounding allows: hence 3e4)
    from mac.design import design_channel

    c = system.controller
    k = np.asarray(design_channel(2, c.zeta, c.omega_n, c.lq).lq_gain)[0]
    a0, a1 = c.omega_n ** 2 + k[0], 2 * c.zeta * c.omega_n + k[1]
    gain = (np.abs(pin.mass_matrix(q0)) @ np.abs(np.linalg.inv(J))).max() * (a0 + a1 * c.omega_n)
    bound_tau = gain * bound_e.max() + 16 * np.finfo(float).eps * np.abs(b.tau).max()
    assert np.abs(a.tau - b.tau).max() < bound_tau, (np.abs(a.tau - b.tau).max(), bound_tau)
    # the recorded torque is the delivered 0.8 u: one rounding (measured equal)
    assert np.all(np.abs(b.tau - 0.8 * b.u) <= np.finfo(float).eps * np.abs(0.8 * b.u))
    exact = simulate(ctrl, system, ref, sim.q0, duration=0.5, dt=sim.dt, rate=sim.rate, perturbation=0.1)
    # 20 % less torque: the plant (inertias x 1.1) falls short by (1 - 0.8) / 1.1 of the model's
    # gravity acceleration J M^-1 g (the reference is still before the move), which the
    # LQ-closed channel holds at a quasi-static error of that over wn^2 + k1 (mac.design's LQ
    # gain): 1.3e-3 m on z; measured 2.0e-3 m; asserted above half of it (millimetres more error)
    shortfall = (1 - 0.8) / 1.1 * np.abs(J @ np.linalg.solve(pin.mass_matrix(q0), pin.gravity(q0))) / a0
    assert np.all(np.abs(exact.e[-1] - b.e[-1]) > 0.5 * shortfall), (exact.e[-1] - b.e[-1], shortfall)


def test_window_bounds_the_max_errors():
    from mac.harness.simulate import SimResult

    t = np.linspace(0, 2, 21)
    e = np.zeros((21, 3))
    e[0, 0], e[15, 1] = 0.5, 0.1  # the start (an offset) and a sample inside the window
    r = SimResult(t=t, q=np.zeros((21, 3)), qd=np.zeros((21, 3)), tau=np.zeros((21, 3)), e=e, ed=2 * e,
                  status=np.zeros(21, int), drift=np.zeros(21), internal=np.zeros((21, 0)),
                  position_rows=np.array([[0, 1, 2]]))
    assert r.max_position_error() == 0.5 and r.max_velocity_error() == 1.0
    r.window = (1.0, 2.0)
    assert r.max_position_error() == 0.1 and r.max_velocity_error() == pytest.approx(0.2)


def test_table_lines_print_mac_paper_and_ratio():
    class R:
        def __init__(self, pos, vel):
            self.pos, self.vel = pos, vel

        def max_position_error(self):
            return self.pos

        def max_velocity_error(self):
            return self.vel

    with_lq = {0.0: R(8e-6, 24e-6), 0.1: R(0.92e-3, 0.19e-3)}
    without = {0.0: R(27e-6, 53e-6), 0.1: R(1.55e-3, 1.22e-3)}
    lines = table_lines(with_lq, without, True)
    assert "ratio = mac / paper" in lines[0] and "paper's column -1 x error" in lines[0]
    row = lines[4].split()
    # the plant's +10 % run beside the paper's -10 % column (PLUS_P = -1): 0.46 mm, 0.19 and 0.61 mm/s
    assert row[:6] == ["+10%", "-10%", "|", "0.92", "0.46", "2.00"] and row[-3:] == ["1.22", "0.61", "2.00"]
    assert row[11:14] == ["0.19", "0.19", "1.00"], row
    assert lines[-1] == "predicted columns (all but 0 %): every cell within a factor 2 of the paper's"
    assert band(with_lq, without) == pytest.approx(2.0)
    assert np.allclose(ratios(with_lq, without)[0.0], 1.0)
    # the other sign reading pairs the run with the paper's +10 % column (0.17 mm/s with LQ)
    assert table1_row(0.1, plus_p=1.0)["velocity_with_lq_mm_s"] == 0.17
    assert table1_row(0.1)["velocity_with_lq_mm_s"] == 0.19


def test_the_velocity_position_relation_and_the_move_time():
    """The relation the trajectory time is fitted on, from the paper's printed cells at +-30 %
    (written out here), and a move time replacing the move, the run and the window's end."""
    from mac.harness.paper import with_move_time

    assert paper_velocity_position_ratio() == pytest.approx((0.54 + 0.53 + 1.81 + 1.82) / (1.37 + 1.37 + 4.64 + 4.65),
                                                            rel=1e-15)
    s = with_move_time(mac.load_system(TABLE_FILE), 6.0)
    assert (s.simulation.move_time, s.simulation.duration, s.simulation.window) == ((10.0, 16.0), 16.0, (10.0, 16.0))


#: every predicted cell (the nonzero columns) within this factor of the paper's (the bound issue
#: 27 sets; measured 1.13: Table 1 in docs/verification.md)
BAND = 1.5
#: the 0 % column, where the rate and the LQ weights were fitted but which the zero-order hold
#: cannot match at the trajectory time the velocity / position ratio gives: its position cells
#: come out 0.62x and its velocity cells 1.36x of the paper's (measured; the bound is the
#: factor of the geometric compromise of stage 1, sqrt(2.4) = 1.55 for mac's 0 % ratio of 4.3 /s
#: against the paper's 2.0 /s, with 10 % for the LQ cells' own fit)
ZERO_BAND = 1.7


@pytest.mark.slow
def test_table1_of_seed_001_every_cell(tmp_path):
    """The 18 runs of examples/puma560_table1.yaml (trajectory time, omega_n, rate and LQ weights
    from benchmarks/paper_tables.py, reading D of docs/verification.md): every cell of Table 1
    beside the paper's printed number, each nonzero column within 1.5x."""
    system = mac.load_system(TABLE_FILE)
    with_lq, without = run_table1(system, tmp_path / "t")
    r = ratios(with_lq, without)
    assert {PLUS_P * p + 0.0 for p in r} == set(TABLE1["errors"])
    lines = table_lines(with_lq, without, True)
    print("\n".join(lines))
    zero = np.maximum(r[0.0], 1 / r[0.0])
    assert np.all(zero <= ZERO_BAND), (zero, lines)
    for p, v in r.items():
        if p != 0:
            worst = np.maximum(v, 1 / v)
            assert np.all(worst <= BAND), (p, dict(zip([c[1] for c in CELLS], v)), lines)
    assert band(with_lq, without) <= BAND
    # the relation the trajectory time was chosen on: velocity / position at +-30 %, 0.391 /s
    # in the paper; the time is kept to 2 digits (3.2 s), and the ratio goes as about 1 / T, so
    # within half a unit of the second digit, 0.05 / 3.2 = 1.6 %
    assert abs(velocity_position_ratio(with_lq, without) / paper_velocity_position_ratio() - 1) < 0.016
    # the sign reading (PLUS_P = -1): the paper's -p velocity cells with LQ are the larger ones
    # (0.099 > 0.084 ... 0.54 > 0.53), and so are mac's runs beside them, the plant's +p ones
    for p in (0.05, 0.1, 0.2, 0.3):
        big, small = (with_lq[-PLUS_P * p], with_lq[PLUS_P * p])
        assert big.max_velocity_error() > small.max_velocity_error(), (p, lines)
    # the paper's shape: LQ / no LQ about 0.3 in position (paper 0.30).  A parameter error is a
    # disturbance d of the output's acceleration that varies with the move; through the error
    # channel 1 / (s^2 + a1 s + a0) (a0 = wn^2, a1 = 2 zeta wn; with LQ a0 + k1, a1 + k2, the
    # constant gain of mac.design) the quasi-static response is d / a0, so the ratio is
    # wn^2 / (wn^2 + k1), each side off by the next term, (a1 / a0) |d'| / |d|, at most
    # (a1 / a0) 10.4 / T (the quintic's jerk over its peak acceleration, move time T).
    from mac.design import design_channel

    c, (t0, t1) = system.controller, system.simulation.move_time
    k1, k2 = np.asarray(design_channel(2, c.zeta, c.omega_n, c.lq).lq_gain)[0]
    a0, a1 = c.omega_n ** 2, 2 * c.zeta * c.omega_n
    rate = 10.4 / (t1 - t0)
    ratio0, slack = a0 / (a0 + k1), rate * (a1 / a0 + (a1 + k2) / (a0 + k1))
    for p in (0.05, 0.1, 0.2, 0.3):
        ratio = with_lq[p].max_position_error() / without[p].max_position_error()
        assert abs(ratio / ratio0 - 1) < slack, (p, ratio, ratio0, slack)
        assert abs(with_lq[p].max_position_error() / with_lq[-p].max_position_error() - 1) < 0.01
    statuses = np.concatenate([x.status for d in (with_lq, without) for x in d.values()])
    assert not statuses.any()


@pytest.mark.slow
def test_table1_readings_rejected_against_the_papers_relations(tmp_path):
    """The readings of docs/verification.md the file does not keep, each against a relation of
    the paper's printed cells: Table 2's 6 s trajectory (A, B) misses its velocity / position
    ratio, the exact "model = plant x (1 + p)" (F) its sign symmetry of the position cells."""
    from mac.harness.paper import with_move_time

    system = mac.load_system(TABLE_FILE)
    T = system.simulation.move_time[1] - system.simulation.move_time[0]
    # A, B: the file's path and gains at 6 s.  The disturbance follows the path, d(t) = D(s(t / T)),
    # so |d'| / |d| goes as 1 / T for its gravity part (|J M^-1 g| 9.5 m/s^2); the commanded
    # acceleration (5.77 L / T^2, 0.6 m/s^2 at 3.2 s: 6 % of it) scales otherwise, hence 10 %
    # about the paper's ratio x 3.2 / 6 (the file's T was fitted on that ratio, to 1.6 %):
    # measured 0.2062 against 0.208, where the paper prints 0.391
    six = with_move_time(system, 6.0)
    a, b = run_table1(six, tmp_path / "six", RATIO_COLUMNS)
    r6 = velocity_position_ratio(a, b)
    assert abs(r6 / (paper_velocity_position_ratio() * T / 6.0) - 1) < 0.10, r6
    assert r6 < 0.6 * paper_velocity_position_ratio()
    # F: the paper's column p is the plant nominal / (1 + p), an effective error p' = 1 / (1 + p) - 1.
    # A plant x (1 + p') under the nominal law has the error channel (1 + p') e'' + a1 e' + a0 e
    # = p' d(t), d the same disturbance for both signs (the states differ by millimetres), so the
    # two no-LQ errors are p' times one response, apart from the p' e'' term (|d''| / (a0 |d|),
    # 2e-4 here) and the hold's own error e0 (the 0 % run's, added on each side): the paper's
    # -30 % cell over its +30 % cell is (1 / 0.7 - 1) / (1 - 1 / 1.3) = 1.857 to within
    # e0 / e(-30 %) + e0 / e(+30 %) + 1e-3 (measured 1.854, 0.15 % off, slack 0.8 %), where the paper
    # prints 4.64 / 4.65
    minus, plus = 1 / 0.7 - 1, 1 / 1.3 - 1
    _, b = run_table1(system, tmp_path / "f", (minus, plus, 0.0))
    e = {p: b[p].max_position_error() for p in (minus, plus, 0.0)}
    slack = e[0.0] / e[minus] + e[0.0] / e[plus] + 1e-3
    assert abs((e[minus] / e[plus]) / ((1 / 0.7 - 1) / (1 - 1 / 1.3)) - 1) < slack, (e, slack)
    paper = TABLE1["position_without_lq_mm"]
    assert abs(paper[TABLE1["errors"].index(-0.3)] / paper[TABLE1["errors"].index(0.3)] - 1) < 0.01


# ----------------------------------------------------------------------------- Table 2

def test_table2_example_is_the_paper_system_and_keeps_table1s_design():
    """Table 2's file: two puma560_3dof in leader/follower mode with Table 1's kept design
    (reading D: poles, rate, LQ weights, the sign of the columns), Table 1's path and offset out
    and back in Table 2's printed 6 s; the reading kept of mac.harness.paper.READINGS2."""
    from mac.harness.paper import KEPT2, TABLE2_TIME, table2_plant_columns

    t1, t2 = mac.load_system(TABLE_FILE), mac.load_system(TABLE2_FILE)
    assert is_table2_system(t2) and not is_table2_system(t1) and not is_paper_system(t2)
    # the paper's columns as plant errors under Table 1's sign: (-a, -b)
    assert t2.simulation.table == table2_plant_columns(PLUS_P) == tuple(
        (-a + 0.0, -b + 0.0) for a, b in TABLE2["errors"])
    assert (t2.controller.omega_n, t2.controller.zeta, t2.controller.lq) == (t1.controller.omega_n,
                                                                           t1.controller.zeta, t1.controller.lq)
    for k in ("rate", "dt", "offset"):
        assert np.array_equal(np.asarray(getattr(t2.simulation, k)), np.asarray(getattr(t1.simulation, k))), k
    assert np.array_equal(t2.simulation.q0[:3], t1.simulation.q0)
    # Table 1's path out (to a via point at half time) and back, 6 s in all after the same hold
    sim = t2.simulation
    assert np.array_equal(sim.plan.via, t1.simulation.move.reshape(1, -1)) and sim.plan.fractions == (0.5,)
    assert not np.any(sim.move) and sim.move_time == (t1.simulation.move_time[0], t1.simulation.move_time[0] + TABLE2_TIME)
    assert sim.window == sim.move_time
    # the reading kept (001 Fig. 3): the follower on the leader's plan, the coordinator with the
    # leader's LQ weights, nothing fitted on Table 2; with_reading rebuilds the file from it
    o = t2.controller.options
    assert o.follower == "plan" and o.coordinator == t1.controller.lq
    r = with_reading(t2, KEPT2)
    assert r.controller == t2.controller
    for k in ("move", "move_time", "window", "duration", "rate", "table"):
        assert np.array_equal(np.asarray(getattr(r.simulation, k)), np.asarray(getattr(sim, k))), k
    assert np.array_equal(r.simulation.plan.via, sim.plan.via) and r.simulation.plan.fractions == sim.plan.fractions


def test_table2_readings_rebuild_each_design():
    """Every reading of READINGS2 from the kept file: its poles, rate, LQ, coordinator, follower,
    sign and trajectory (one 6 s move along Table 1's path, or out and back)."""
    t1, t2 = mac.load_system(TABLE_FILE), mac.load_system(TABLE2_FILE)
    for name, rd in READINGS2.items():
        s = with_reading(t2, name)
        c, sim = s.controller, s.simulation
        assert (c.omega_n, sim.rate, c.lq["q"], c.lq["q_rate"]) == (rd.omega_n, rd.rate, *rd.lq), name
        assert c.options.follower == rd.follower and c.options.coordinator == rd.coordinator
        assert sim.table == tuple((rd.plus_p * a + 0.0, rd.plus_p * b + 0.0) for a, b in TABLE2["errors"])
        assert sim.move_time == (10.0, 16.0) and sim.window == (10.0, 16.0) and sim.duration == 16.0
        if rd.there_and_back:
            assert np.array_equal(sim.plan.via[0], t1.simulation.move) and not np.any(sim.move)
        else:
            assert sim.plan is None and np.array_equal(sim.move, t1.simulation.move)


@pytest.mark.parametrize("table, message", [
    ([[0.1, 0.1, 0.1]], "[leader, follower]"),
    ([[0.1, -1.5]], "simulate.table[0][1]"),
])
def test_bad_table_pairs_are_refused(table, message):
    from mac.describe import system_from_dict
    doc = yaml.safe_load(TABLE2_FILE.read_text())
    doc["simulate"]["table"] = table
    with pytest.raises(DescribeError) as err:
        system_from_dict(doc, TABLE2_FILE)
    assert message in str(err.value), err.value


def test_a_pair_is_for_leader_follower_only():
    from mac.describe import system_from_dict
    doc = yaml.safe_load(TABLE_FILE.read_text())
    doc["simulate"]["table"] = [0, [0.1, 0.2]]
    with pytest.raises(DescribeError) as err:
        system_from_dict(doc, TABLE_FILE)
    assert err.value.key == "simulate.table[1]" and "leader_follower" in err.value.expected


def test_table2_lines_print_mac_paper_and_ratio():
    class R:
        def __init__(self, pos, vel):
            self.pos, self.vel = pos, vel

        def max_relative_error(self):
            return self.pos

        def max_relative_velocity_error(self):
            return self.vel

    # keys: plant errors; the paper's column is PLUS_P (-1) x them: plant +10/-10 is its -10/+10
    with_co = {(0.0, 0.0): R(8e-6, 45e-6), (0.1, -0.1): R(1.52e-3, 0.2e-3)}
    without = {(0.0, 0.0): R(23e-6, 137e-6), (0.1, -0.1): R(2.2e-3, 0.61e-3)}
    lines = table2_lines(with_co, without, True)
    assert "Table 2 of paper 001" in lines[0]
    row = lines[4].split()
    assert row[:11] == ["+10%", "/", "-10%", "-10%", "/", "+10%", "|", "1.52", "0.76", "2.00", "|"], row
    assert band2(with_co, without) == pytest.approx(2.0)
    assert np.allclose(ratios2(with_co, without)[(0.0, 0.0)], 1.0)
    # the other sign: the same runs beside the paper's +10/-10, which it does not have
    assert (0.1, -0.1) not in ratios2(with_co, without, plus_p=1.0)


#: Table 2 under the reading kept (plan-D-back, examples/two_puma560_table2.yaml): the issue's
#: requirement (27), every predicted cell (all but 0/0) within BAND2 of the paper's printed number
BAND2 = 1.5
#: the measured reading (mac.harness.paper.READINGS2["measured"], the reading not kept): the
#: same-sign columns within 1.7, its fitted 0/0 cells within 1.7; its opposite-sign columns miss
#: the issue's BAND2 (4.33x), which with the sign ratio below is why it is not kept
MEASURED_SAME_BAND, MEASURED_ZERO_BAND2 = 1.7, 1.7


def _table2_shape(with_co, without, s=PLUS_P):
    """The paper's shape: the coordinator cuts every relative error, the errors grow with the
    parameter errors, opposite errors err more than equal ones; status 0 on every tick (runs
    keyed by plant errors, `s` x them the paper's column)."""
    for pair, a in with_co.items():
        assert a.max_relative_error() < without[pair].max_relative_error()
        assert a.max_relative_velocity_error() < without[pair].max_relative_velocity_error()
    pos = {tuple(s * x + 0.0 for x in p): without[p].max_relative_error() for p in without}  # the paper's columns
    assert pos[(0.0, 0.0)] < pos[(0.1, 0.1)] < pos[(0.3, 0.3)] and pos[(0.1, 0.1)] < pos[(-0.1, 0.1)] < pos[(-0.2, 0.2)]
    statuses = np.concatenate([x.status for d in (with_co, without) for x in d.values()])
    assert not statuses.any()


@pytest.mark.slow
def test_table2_of_seed_001_every_cell(tmp_path):
    """The 10 runs of examples/two_puma560_table2.yaml (plan-D-back: follower on the leader's
    plan, Table 1's reading D design, Table 1's path out and back in 6 s; nothing fitted on
    Table 2): every predicted cell within 1.5x of the paper's printed number, and the ratio of
    the opposite-sign to the same-sign relative error without the coordinator against the
    closed form: with each arm's quasi-static gravity error w / k (001 Table 1's reading), the
    follower's PD-only one less the leader's cut by its LQ loop, rho = k1 / (k1 + K1), the two
    arms' errors alike: (1 + rho) / (1 - rho)."""
    from mac.design import design_channel

    system = mac.load_system(TABLE2_FILE)
    with_co, without = run_table2(system, tmp_path / "t")
    r = ratios2(with_co, without)
    assert set(r) == set(system.simulation.table)
    assert {tuple(PLUS_P * x + 0.0 for x in p) for p in r} == set(TABLE2["errors"])
    lines = table2_lines(with_co, without, True)
    print("\n".join(lines))
    for pair in r:
        if any(pair):  # 0/0 not matched (reported, docs/verification.md)
            assert np.all(np.maximum(r[pair], 1 / r[pair]) <= BAND2), (pair, lines)
    c = system.controller
    ch = design_channel(2, c.zeta, c.omega_n, c.lq)
    rho = ch.k[0] / (ch.k[0] + ch.lq_gain[0][0])
    closed = (1 + rho) / (1 - rho)
    paper = TABLE2["position_without_mm"][2] / TABLE2["position_without_mm"][1]
    ratio = without[(0.1, -0.1)].max_relative_error() / without[(-0.1, -0.1)].max_relative_error()
    # the closed form (1.97) beside the paper's 1.83: a prediction, within the band of the cells;
    # mac's run against the closed form: the arms' gravity errors differ (the follower faces the
    # leader), 5 %
    assert max(closed / paper, paper / closed) <= BAND2, (closed, paper)
    assert abs(ratio / closed - 1) < 0.05, (ratio, closed)
    _table2_shape(with_co, without)


@pytest.mark.slow
def test_table2_one_move_is_rejected_by_the_velocity_cells(tmp_path):
    """plan-D beside the kept plan-D-back (the same design; Table 2's 6 s as one move along
    Table 1's path instead of out and back): the same position cells, and every velocity cell
    scaled by the ratio of the two trajectories' peak path speeds, so its same-sign velocity
    cells fall outside 1.5x of the paper's.

    Quasi-static (Table 1's reading), each relative error is p d(t) / a0 with d following the
    path, d(t) = D(c(t)): its max is the path's and its rate's max scales with the path's speed.
    The speeds written out here: one rest-to-rest quintic over T, 1.875 / T peak (001 eq. 36-37),
    against the quintic spline through the far end at T / 2 with rest at both ends (its peak from
    scipy, 3.466 / T); 1.875 / 3.466 = 0.541.  Each cell also carries the 0/0 column's own error
    (the hold's and the start's, not scaled so): the slack per cell is e0 / e of both runs."""
    from scipy.interpolate import make_interp_spline

    from mac.harness.paper import KEPT2

    t2 = mac.load_system(TABLE2_FILE)
    runs = {n: run_table2(with_reading(t2, n), tmp_path / n) for n in ("plan-D", KEPT2)}
    u = np.linspace(0.0, 1.0, 200001)
    rest = [(1, 0.0), (2, 0.0)]
    spline = make_interp_spline([0.0, 0.5, 1.0], [0.0, 1.0, 0.0], k=5, bc_type=(rest, rest))
    speed = 1.875 / np.abs(spline(u, 1)).max()
    assert abs(speed - 0.541) < 1e-3
    assert abs(np.abs(spline(u, 2)).max() - 80 / 3) < 1e-6
    cells_of = lambda n: {p: cells2(runs[n][0][p], runs[n][1][p]) for p in runs[n][0]}
    one, back = cells_of("plan-D"), cells_of(KEPT2)
    zero = (0.0, 0.0)
    for p in one:
        if not any(p):
            continue
        # position: the same path, the same max (the acceleration's share: the spline's peak
        # 26.7 L / T^2 = 0.78 m/s^2 against |J M^-1 g| 9.5 m/s^2, 8.2 %, plus the 0/0 column's)
        slack_p = 0.082 + one[zero][:2] / one[p][:2] + back[zero][:2] / back[p][:2]
        assert np.all(np.abs(one[p][:2] / back[p][:2] - 1) <= slack_p), (p, one[p], back[p])
        slack_v = one[zero][2:] / one[p][2:] + back[zero][2:] / back[p][2:]
        assert np.all(np.abs(one[p][2:] / back[p][2:] / speed - 1) <= slack_v), (p, one[p], back[p], speed)
    r = ratios2(*runs["plan-D"])
    same_sign_velocity = np.array([r[p][2:] for p in r if any(p) and p[0] == p[1]])
    assert same_sign_velocity.min() < 1 / BAND2, same_sign_velocity  # the reason it is not kept
    assert band2(*runs[KEPT2]) <= BAND2


@pytest.mark.slow
def test_table2_under_the_measured_reading(tmp_path):
    """The reading not kept, side by side (follower: measured, the coordinator fitted on the
    0/0 column): the same-sign columns near the paper, the opposite-sign ones 2.2-4.3x off and
    their ratio to the same-sign ones far from the paper's 1.83 (the arms' gravity errors
    cancel in y_b - y_a when alike)."""
    system = with_reading(mac.load_system(TABLE2_FILE), "measured")
    assert READINGS2["measured"].plus_p == 1.0  # its runs are keyed by the paper's columns
    with_co, without = run_table2(system, tmp_path / "t")
    r = ratios2(with_co, without, plus_p=1.0)
    zero = r[(0.0, 0.0)][[0, 2]]  # the fitted cells
    assert np.all(np.maximum(zero, 1 / zero) <= MEASURED_ZERO_BAND2)
    for pair in ((0.1, 0.1), (0.3, 0.3)):
        assert np.all(np.maximum(r[pair], 1 / r[pair]) <= MEASURED_SAME_BAND), pair
    assert band2(with_co, without, plus_p=1.0) > BAND2  # rejected by the bound
    ratio = without[(-0.1, 0.1)].max_relative_error() / without[(0.1, 0.1)].max_relative_error()
    assert ratio > 2 * TABLE2["position_without_mm"][2] / TABLE2["position_without_mm"][1], ratio
    _table2_shape(with_co, without, 1.0)
