"""Closed loop on the Pinocchio plant (compiles C): exactness of the linearization and
Table 1 of seed 001."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import mac
from mac.harness.reference import PinocchioSystem
from mac.harness.simulate import run_scenario, simulate

from conftest import EXAMPLES
from rk4_order import rk4_response

CASES = [("puma560", [0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, np.pi / 2]),
         ("ur5", [0.3, -1.2, 1.5, -0.8, 1.2, 0.4]),
         # the law cancels the joints' friction (arms[].friction) at every stage as it does M and h
         ("ur5_friction", [0.3, -1.2, 1.5, -0.8, 1.2, 0.4])]


@pytest.mark.parametrize("ex, q0", CASES)
@pytest.mark.exactness("task_space")
def test_error_follows_the_designed_linear_response(tmp_path, ex, q0):
    """Exact model in the plant, LQ off, controller at every RK4 stage: the task-space error
    from an initial offset is e(t) = e0 (1 + wn t) exp(-wn t), the solution of
    e'' + 2 wn e' + wn^2 e = 0 (zeta = 1), for all six outputs, as RK4 integrates it."""
    base = mac.load_system(EXAMPLES / f"{ex}.yaml")
    system = dataclasses.replace(base, controller=dataclasses.replace(base.controller, lq=None))
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    q0 = np.array(q0)
    delta = np.array([0.02, -0.015, 0.01, 0.03, -0.02, 0.025])  # m and rad
    yd = PinocchioSystem(system).output(q0) + delta
    zero = np.zeros(6)
    r = simulate(ctrl, system, lambda t: (yd, zero, zero), q0, duration=1.0, dt=1e-3, rate=None)
    wn = system.controller.omega_n
    A = np.array([[0.0, 1.0], [-wn ** 2, -2 * wn]])
    # the designed response as RK4 at 1 ms integrates it (the law linearizes exactly at every
    # stage): its distance from e0 (1 + wn t) exp(-wn t) is RK4's own error, computed (9.7e-11
    # of delta; the run's distance from the exact response is 9.3e-11 to 1.0e-10)
    rk4 = np.array([rk4_response(A, [-d, 0.0], 1e-3, r.t) for d in delta]).T
    off = np.abs(r.e - rk4).max(axis=0)
    # what is left is round-off: each step leaves every joint off by a rounding of the largest
    # state (eps/2 of max|q|, which the law's sums mix into all joints; twice that for the
    # margin: eps), output i sees a joint offset through |J_i|_1 (Pinocchio's dy/dq at q0) and
    # the channel gives it back at most once (p(t) <= 1), over N = 1000 steps:
    # N eps max|q| |J_i|_1; measured 1.3e-15 .. 4.3e-13 against bounds 2.6e-13 .. 2.1e-12 (at most 0.36 of them)
    J, _ = PinocchioSystem(system).output_jacobian_and_drift(q0, zero)
    bound = 1000 * np.finfo(float).eps * np.abs(r.q).max() * np.abs(J).sum(axis=1)
    assert np.all(off < bound), (off, bound)
    assert set(r.status.tolist()) == {0}


@pytest.mark.slow
def test_table1_of_seed_001(tmp_path):
    """The exact model's errors in Table 1's 0 % column are the zero-order hold's: with the
    controller at every RK4 stage they vanish (to RK4's error and round-off, 3e-12 m); with 10 %
    and 30 % parameter errors the LQ loop at least halves the max position error; errors
    grow with the parameter error.  (Every cell against the paper: tests/test_paper.py.)"""
    system = mac.load_system(EXAMPLES / "puma560_table1.yaml")
    no_lq = dataclasses.replace(system, controller=dataclasses.replace(system.controller, lq=None))
    with_lq = mac.compile(system, tmp_path / "lq", log=lambda m: None)
    without = mac.compile(no_lq, tmp_path / "nolq", log=lambda m: None)
    cont = lambda s, dt: dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, rate=None, dt=dt))
    eps, (lo, hi) = np.finfo(float).eps, system.simulation.window
    continuous = []
    for ctrl, s in ((with_lq, system), (without, no_lq)):
        full, half = (run_scenario(ctrl, cont(s, dt), 0.0, fast=True) for dt in (1e-3, 5e-4))
        w = (full.t >= lo) & (full.t <= hi)
        # the exact feedforward leaves RK4's error in the plant's coordinates, which halving dt
        # divides by 16 (Richardson: 16/15 of the change), and round-off R = N eps max|q| |J_i|_1
        # per output (as in the test above, N = 13200 steps, J from Pinocchio along the window),
        # for both runs: 16/15 |e - e_half| + (1 + 16/15) R + 16/15 R_half; measured 1.5e-11
        # (LQ) and 4.6e-12 m, RK4's (8.8e-13 and 2.9e-13 at 0.5 ms), bounds 7.6e-11 and 6.6e-11
        rich = 16 / 15 * np.linalg.norm(full.e[w] - half.e[::2][w], axis=1).max()
        pin = PinocchioSystem(s)
        rows = max(np.abs(pin.output_jacobian_and_drift(q, 0 * q)[0]).sum(axis=1).max() for q in full.q[w][::500])
        R = (len(full.t) - 1) * eps * np.abs(full.q).max() * rows * np.sqrt(full.e.shape[1])
        bound = rich + (1 + 16 / 15) * R + 16 / 15 * 2 * R
        assert full.max_position_error() < bound, (full.max_position_error(), bound)
        continuous.append(bound)
    pos, runs = {}, {}
    for p in (0.0, 0.1, 0.3):
        runs[p] = (run_scenario(with_lq, system, p, fast=True), run_scenario(without, no_lq, p, fast=True))
        pos[p] = tuple(r.max_position_error() for r in runs[p])
    # the 0 % column is the zero-order hold's: with the exact model y'' = v at each tick, and
    # within the hold the output's acceleration drifts from the continuous law's by up to the
    # step the next tick applies, J M^-1 (tau_{k+1} - tau_k) (Pinocchio's J, M along the run;
    # the drift grows linearly over the period, so this bounds it).  Through the error channel
    # (LQ on: s^2 + 2 zeta wn s + wn^2 closed by the LQ gain, as mac.design builds it) that is
    # at most the step times the L1 norm of the channel's impulse response (1 / wn^2 without
    # LQ, zeta = 1), per output.  Measured 5.0e-6 m (LQ) and 1.68e-5 m against 1.34e-5 and
    # 3.97e-5: 0.37 and 0.42 of them (the average lag is half the period).  And the hold's error
    # is more than the continuous loop's (the bounds above, RK4 and round-off, 7.6e-11 m)
    from ref_zoh import task_hold_bound

    for r, s, floor in zip(runs[0.0], (system, no_lq), continuous):
        ticks = [k for k in np.nonzero(np.abs(np.diff(r.tau, axis=0)).max(axis=1) > 0)[0] if lo - 1.0 <= r.t[k] <= hi]
        hold = np.linalg.norm(task_hold_bound(s, r, ticks))
        assert floor < r.max_position_error() < hold, (floor, r.max_position_error(), hold)
    assert pos[0.0][0] < pos[0.0][1]  # the LQ loop cuts the hold's error too
    for p in (0.1, 0.3):
        assert pos[p][0] <= 0.5 * pos[p][1], pos
    assert pos[0.0][0] < pos[0.1][0] < pos[0.3][0] and pos[0.0][1] < pos[0.1][1] < pos[0.3][1]
