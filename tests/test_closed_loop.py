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

CASES = [("puma560", [0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, np.pi / 2]),
         ("ur5", [0.3, -1.2, 1.5, -0.8, 1.2, 0.4])]


@pytest.mark.parametrize("ex, q0", CASES)
def test_error_follows_the_designed_linear_response(tmp_path, ex, q0):
    """Exact model in the plant, LQ off, controller at every RK4 stage: the task-space error
    from an initial offset is e(t) = e0 (1 + wn t) exp(-wn t), the solution of
    e'' + 2 wn e' + wn^2 e = 0 (zeta = 1), for all six outputs."""
    base = mac.load_system(EXAMPLES / f"{ex}.yaml")
    system = dataclasses.replace(base, controller=dataclasses.replace(base.controller, lq=None))
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    q0 = np.array(q0)
    delta = np.array([0.02, -0.015, 0.01, 0.03, -0.02, 0.025])  # m and rad
    yd = PinocchioSystem(system).output(q0) + delta
    zero = np.zeros(6)
    r = simulate(ctrl, system, lambda t: (yd, zero, zero), q0, duration=1.0, dt=1e-3, rate=None)
    wn = system.controller.omega_n
    expected = -delta[None, :] * ((1 + wn * r.t) * np.exp(-wn * r.t))[:, None]
    # RK4 at dt = 1 ms on error dynamics with wn = 10/s is exact to about (wn dt)^4 = 1e-8;
    # anything above 1e-7 is the controller, not the integrator (measured: 1e-10 to 1e-9)
    rel = np.abs(r.e - expected).max() / np.abs(expected).max()
    assert rel < 1e-7, rel
    per_output = np.abs(r.e - expected).max(axis=0) / np.abs(delta)
    assert np.all(per_output < 1e-7), per_output
    assert set(r.status.tolist()) == {0}


@pytest.mark.slow
def test_table1_of_seed_001(tmp_path):
    """The exact model's errors in Table 1's 0 % column are the zero-order hold's: with the
    controller at every RK4 stage they vanish (below 1e-6 mm along the trajectory); with 10 %
    and 30 % parameter errors the LQ loop at least halves the max position error; errors
    grow with the parameter error.  (Every cell against the paper: tests/test_paper.py.)"""
    system = mac.load_system(EXAMPLES / "puma560_table1.yaml")
    no_lq = dataclasses.replace(system, controller=dataclasses.replace(system.controller, lq=None))
    with_lq = mac.compile(system, tmp_path / "lq", log=lambda m: None)
    without = mac.compile(no_lq, tmp_path / "nolq", log=lambda m: None)
    cont = lambda s: dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, rate=None))
    for ctrl, s in ((with_lq, system), (without, no_lq)):
        assert run_scenario(ctrl, cont(s), 0.0, fast=True).max_position_error() < 1e-9
    pos = {}
    for p in (0.0, 0.1, 0.3):
        pos[p] = (run_scenario(with_lq, system, p, fast=True).max_position_error(),
                  run_scenario(without, no_lq, p, fast=True).max_position_error())
    assert 1e-6 < pos[0.0][0] < pos[0.0][1] < 1e-4  # m: the hold's 0.008 and 0.028 mm
    for p in (0.1, 0.3):
        assert pos[p][0] <= 0.5 * pos[p][1], pos
    assert pos[0.0][0] < pos[0.1][0] < pos[0.3][0] and pos[0.0][1] < pos[0.1][1] < pos[0.3][1]
