"""A drive's reading one tick old (``simulate.measurement.delay: 1``) at 1 kHz: the rigid UR5
stays within the bound of the hold and of the feedback on the old reading (tests/ref_zoh.py's
channel, the plant's own motion), and 004's law on the elastic UR5, by its default gains, stays within a small multiple
of its rigid twin (issue 26's criterion), where its former wrist gain diverged."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import mac
from mac.describe.data import Measurement
from mac.harness.plants import make_plant
from mac.harness.simulate import default_simulation, run_scenario
from ref_zoh import error_system, hold_bounds_arms, l1_norm

ROOT = Path(__file__).resolve().parents[1]
LATE = Measurement(delay=1)


def _late(name: str, **controller):
    system = mac.load_system(ROOT / "examples" / name)
    if controller:
        opts = dataclasses.replace(system.controller.options, **controller)
        system = dataclasses.replace(system, controller=dataclasses.replace(system.controller, options=opts))
    sim = dataclasses.replace(default_simulation(system, mac.build_model(system)), rate=1000.0, measurement=LATE)
    return dataclasses.replace(system, simulation=sim)


def _run(system, tmp_path, tag):
    ctrl = mac.compile(system, tmp_path / tag, log=lambda m: None)
    # the compiled loop reads as the Python loop does (tests/test_fastsim_readings.py)
    return run_scenario(ctrl, system, fast=True)


@pytest.fixture(scope="module")
def rigid(tmp_path_factory):
    system = _late("ur5.yaml")
    return system, _run(system, tmp_path_factory.mktemp("late"), "ur5")


@pytest.mark.slow
def test_the_rigid_arm_a_tick_late_is_within_the_delay_bound(rigid):
    # Over tick k the torque is the law's at the reading of tick k - 1 with tick k's
    # reference.  Against the law at each instant t in the tick, the channel's disturbance is
    # the hold's (ref_zoh: beta dtau over a tick) plus the feedback on the old reading,
    # K [y(t) - y_{k-1}, y'(t) - y'_{k-1}], at most k1 |y_{k+1} - y_{k-1}| + k2 |y'_{k+1} - y'_{k-1}|
    # per row (two ticks of the plant's own motion, from the records), through the same
    # designed error channel h: sup |e| <= ||h||_1 max |d|.
    system, r = rigid
    assert r.diverged() is None
    _, hold = hold_bounds_arms(system, make_plant(system), r)
    A = error_system(system)
    k1, k2 = -A[1, 0], -A[1, 1]
    ydot = r.ed + np.gradient(r.yd, r.t, axis=0)  # y' = e' + y_d'
    d = np.abs(hold).max(axis=0) + k1 * np.abs(r.y[2:] - r.y[:-2]).max(axis=0) \
        + k2 * np.abs(ydot[2:] - ydot[:-2]).max(axis=0)
    bound = l1_norm(A) * d
    e = np.abs(r.e).max(axis=0)
    assert np.all(e <= bound), (e, bound)  # measured e / bound: 0.15-0.68 over the rows


@pytest.mark.slow
def test_004s_law_a_tick_late_tracks_like_its_rigid_twin(rigid, tmp_path):
    _, twin = rigid
    r = _run(_late("ur5_flexible_passivity.yaml"), tmp_path, "fp")
    assert r.diverged() is None and np.all(r.status == 0)
    # issue 26: within a small multiple (2) of the rigid twin's error on the same readings
    # (measured 0.127 mm against 0.0959 mm)
    assert r.max_position_error() <= 2 * twin.max_position_error()


@pytest.mark.slow
def test_the_former_wrist_gain_diverges_a_tick_late(tmp_path):
    # K_o = 3 N m s/rad on the angle rows put the wrist's mode at 511 1/s: 0.77 rad of lag
    # at 1.5 ticks (docs/laws/flexible_passivity.md, "Gains"), and the run leaves the move
    system = _late("ur5_flexible_passivity.yaml")
    g = dict(system.controller.options.passivity)
    g["k_o"] = np.where(np.asarray(g["k_o"]) < 10, 3.0, g["k_o"])
    system = _late("ur5_flexible_passivity.yaml", passivity=g)
    assert _run(system, tmp_path, "fp3").diverged() is not None
