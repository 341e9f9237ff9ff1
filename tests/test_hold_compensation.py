"""controller.hold_compensation (compiles C): the runtime extrapolates each tick's input by
half a tick against the zero-order hold's lag, which turns the sampled error of the laws of
relative degree 3 and 4 from first into second order in the period."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import mac
from mac.harness.simulate import run_scenario, default_simulation
from mac.model import build_model

from conftest import EXAMPLES


def _with(system, **options):
    return dataclasses.replace(system, controller=dataclasses.replace(
        system.controller, options=dataclasses.replace(system.controller.options, **options)))


@pytest.fixture(scope="module")
def voltage(tmp_path_factory, example_controller):
    system = mac.load_system(EXAMPLES / "puma560_voltage.yaml")
    out = tmp_path_factory.mktemp("hold")
    return (system, example_controller("puma560_voltage"),
            mac.compile(_with(system, hold_compensation=True), out / "hc", log=lambda m: None))


def test_the_step_is_the_half_tick_extrapolation_of_the_law(voltage, rng):
    """u_k + (u_k - u_(k-1)) / 2 of the uncompensated law along a state sequence; the first
    tick and the first after a held (non-finite) one are the law's own u."""
    _, plain, hc = voltage
    q0 = np.array([0.5, 1.07, -1.07, 0.02, 0.5, -0.5])
    xs = [np.r_[q0 + 0.01 * k, np.full(6, 0.1), np.full(6, 0.2 + 0.01 * k)] for k in range(5)]
    ref = np.zeros((6, 4))
    ref[:, 0] = 0.1
    raw = [plain.step_x(1e-3 * k, x, ref) for k, x in enumerate(xs)]
    got = [hc.step_x(1e-3 * k, x, ref) for k, x in enumerate(xs[:3])]
    assert np.array_equal(got[0], raw[0])
    for k in (1, 2):
        assert np.allclose(got[k], raw[k] + 0.5 * (raw[k] - raw[k - 1]), rtol=1e-12, atol=1e-12)
    bad = xs[3].copy()
    bad[14] = np.nan
    held = hc.step_x(3e-3, bad, ref)
    assert hc.last_status & hc.status_codes["HELD"] and np.array_equal(held, got[2])
    assert np.array_equal(hc.step_x(4e-3, xs[4], ref), raw[4])  # the extrapolation starts anew
    hc.reset()
    assert np.array_equal(hc.step_x(0.0, xs[0], ref), raw[0])
    # a call with a null argument is a skipped tick: the next is not extrapolated across it
    import ctypes
    R = ctypes.POINTER(ctypes.c_double)
    fn = getattr(hc._lib, f"{hc.name}_step_x")
    u = np.zeros(hc.nu)
    assert fn(hc._work, 1e-3, xs[1].ctypes.data_as(R), None, None, u.ctypes.data_as(R)) \
        == hc.status_codes["BAD_ARGUMENT"]
    assert np.array_equal(hc.step_x(2e-3, xs[2], ref), raw[2])


def test_simulate_refuses_a_continuous_run_of_an_extrapolating_controller(voltage):
    system, _, hc = voltage
    with pytest.raises(ValueError, match="needs a control rate"):
        mac.harness.simulate.simulate(hc, system, lambda t: [np.zeros(6)] * 4,
                                      np.zeros(6), rate=None, duration=0.01)


@pytest.mark.slow
def test_the_sampled_error_becomes_second_order(voltage):
    """The default move on the exact plant at 1 kHz and 10 kHz: without compensation the max
    position error falls about 10x per 10x in rate (first order; 5.4 and 0.56 mm), with it
    about 100x (0.71 mm and 6.6 um)."""
    system, plain, hc = voltage
    base = default_simulation(system, build_model(system))
    err = {}
    for name, ctrl, sys_ in (("plain", plain, system), ("hc", hc, _with(system, hold_compensation=True))):
        for rate in (1e3, 1e4):
            sim = dataclasses.replace(base, dt=1.0 / rate, rate=rate)
            err[name, rate] = run_scenario(ctrl, dataclasses.replace(sys_, simulation=sim)).max_position_error()
    assert 7 < err["plain", 1e3] / err["plain", 1e4] < 13, err
    assert err["hc", 1e3] / err["hc", 1e4] > 50, err
    assert err["hc", 1e4] < err["plain", 1e4] / 50, err
