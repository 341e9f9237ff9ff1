"""simulate.measurement (issue 26: the plants a drive engineer turns on): what the controller
reads at each tick is the plant's state with white noise, encoder quantization and a delay of
whole ticks, each checked against its definition written out here, and the quantization's
effect on the closed loop bounded through the designed error dynamics."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

import mac
from mac.describe import DescribeError, Measurement
from mac.harness.loop import readings
from mac.harness.simulate import run_scenario

from conftest import EXAMPLES

NAMES = ["q[0]", "q[1]", "qd[0]", "qd[1]", "theta[0]", "theta[1]", "theta_d[0]", "theta_d[1]"]


def test_encoders_round_revolute_positions_to_their_counts():
    """q and theta of a revolute joint to the nearest multiple of 2 pi / counts; a prismatic
    joint's position and every rate untouched."""
    x = np.array([0.123456789, 0.4, -2.5, 3.1, 0.123456789 + 1e-4, 0.4, 1.0, -1.0])
    read = readings(Measurement(encoder=4096), NAMES, np.array([True, False]))
    step = 2 * np.pi / 4096
    got = read(x)
    want = x.copy()
    for i in (0, 4):  # q[0], theta[0]: joint 0 is revolute
        want[i] = step * round(x[i] / step)
    np.testing.assert_array_equal(got, want)
    assert abs(got[0] - x[0]) <= step / 2 and got[1] == 0.4 and got[5] == 0.4


def test_a_delay_of_k_ticks_returns_the_reading_k_calls_before():
    read = readings(Measurement(delay=2), NAMES, np.array([True, True]))
    xs = [np.full(8, float(k)) for k in range(6)]
    got = [read(x)[0] for x in xs]
    assert got == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]  # the first readings until two are behind


def test_the_noise_has_its_standard_deviation_and_its_seed():
    """Per group, the sample standard deviation of n readings of a constant state within 5
    standard errors of sigma (the sample sd's standard error is sigma / sqrt(2 n) for normal
    noise); the mean within 5 sigma / sqrt(n); the same seed, the same noise."""
    noise = {"q": 1e-4, "qd": 1e-2, "theta": 2e-4}
    n = 20000
    read = readings(Measurement(noise=noise, seed=3), NAMES, np.array([True, True]))
    x = np.zeros(8)
    r = np.array([read(x) for _ in range(n)])
    for g, cols in (("q", [0, 1]), ("qd", [2, 3]), ("theta", [4, 5])):
        s = noise[g]
        for c in cols:
            assert abs(r[:, c].std() - s) < 5 * s / np.sqrt(2 * n), (g, r[:, c].std())
            assert abs(r[:, c].mean()) < 5 * s / np.sqrt(n)
    assert np.all(r[:, 6:] == 0)  # theta_d: no noise asked
    again = readings(Measurement(noise=noise, seed=3), NAMES, np.array([True, True]))
    np.testing.assert_array_equal(again(x), r[0])


class _Spy:
    """A controller that records the state each tick reads."""

    def __init__(self, ctrl):
        self._ctrl, self.seen = ctrl, []

    def __getattr__(self, name):
        return getattr(self._ctrl, name)

    def step_x(self, t, x, ref, *meas):
        self.seen.append(np.array(x, dtype=float))
        return self._ctrl.step_x(t, x, ref, *meas)


def _ur5(tmp_path, measurement: dict | None, lq: bool = True, duration: float = 0.5):
    """The UR5 example with its readings `measurement`, a conditioned start and a move over
    `duration` s, written into `tmp_path` and loaded (tests/test_fastsim_readings.py's too)."""
    doc = yaml.safe_load((EXAMPLES / "ur5.yaml").read_text())
    if not lq:
        doc["controller"]["lq"] = None
    doc["simulate"] = {"q0": [0.3, -1.2, 1.5, -1.4, -1.57, 0.2], "duration": duration,
                       "move": [0.05, 0, 0, 0, 0, 0.1], "move_time": [0, duration]}
    if measurement:
        doc["simulate"]["measurement"] = measurement
    p = tmp_path / f"ur5_{len(list(tmp_path.iterdir()))}.yaml"
    p.write_text(yaml.safe_dump(doc))
    return mac.load_system(p)


@pytest.fixture(scope="module")
def ur5_ctrl(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("m")
    system = _ur5(tmp, None, lq=False)
    return mac.compile(system, tmp / "out", log=lambda m: None), tmp


def test_the_loop_reads_the_delayed_quantized_state(ur5_ctrl):
    """Each tick's reading is the previous tick's true state (SimResult.x records the truth)
    rounded to the encoder's counts: the definition applied to the recorded states."""
    ctrl, tmp = ur5_ctrl
    system = _ur5(tmp, {"encoder": 65536, "delay": 1}, lq=False)
    spy = _Spy(ctrl)
    r = run_scenario(spy, system)
    seen, true = np.array(spy.seen), r.x
    step = 2 * np.pi / 65536
    want = true.copy()
    want[:, :6] = step * np.round(true[:, :6] / step)
    np.testing.assert_array_equal(seen[0], want[0])      # the first tick: nothing behind it
    np.testing.assert_array_equal(seen[1:], want[:len(seen) - 1])


def test_the_encoders_error_reaches_the_tip_through_the_designed_loop(ur5_ctrl):
    """Quantized positions, exact rates, LQ off: the controller sees e + J dq with |dq_j| <=
    step / 2, and the pole-placed channel k_p / (s^2 + k_v s + k_p) (critically damped: a
    non-negative impulse response, L1 norm = its DC gain 1) passes at most that to the tip:
    |e_enc - e_exact| <= max_t sum_j |J_ij(q)| step / 2 per position row, up to the loop's
    second-order change (relative ~ |dq| |dJ/dq| / |J|, below 1e-2 here: a 10 % margin)."""
    ctrl, tmp = ur5_ctrl
    counts = 4096
    exact = run_scenario(ctrl, _ur5(tmp, None, lq=False))
    enc = run_scenario(ctrl, _ur5(tmp, {"encoder": counts}, lq=False))
    model = mac.build_model(exact_system := _ur5(tmp, None, lq=False))
    step = 2 * np.pi / counts
    J = np.array([model.output_jacobian(q) for q in exact.q])           # (K, 6, 6)
    bound = 1.1 * (np.abs(J[:, :3, :]).sum(axis=2).max(axis=0)) * step / 2
    diff = np.abs(enc.e[:, :3] - exact.e[:, :3]).max(axis=0)
    assert np.all(diff <= bound), (diff, bound)
    # measured 0.040 of the bound (the joints' rounding errors partly cancel at the tip); that it
    # reached the tip at all: above a hundredth of the bound
    assert diff.max() > 0.01 * bound.max()
    assert exact_system.simulation.measurement is None


@pytest.mark.parametrize("measurement, key, words", [
    ({"noise": {"q": -1}}, "simulate.measurement.noise.q", "in [0, 1] rad or m"),
    ({"noise": {"i": 0.01}}, "simulate.measurement.noise.i", "no i reading"),
    ({"delay": 0.5}, "simulate.measurement.delay", "whole number"),
    ({"encoder": 2 ** 40}, "simulate.measurement.encoder", ""),
    ({"jitter": 1}, "simulate.measurement.jitter", ""),
])
def test_bad_measurement_options_are_refused(tmp_path, measurement, key, words):
    with pytest.raises(DescribeError) as info:
        _ur5(tmp_path, measurement)
    assert info.value.key == key and words in info.value.expected


def test_readings_need_a_sampled_controller(tmp_path):
    doc = yaml.safe_load((EXAMPLES / "ur5.yaml").read_text())
    doc["simulate"] = {"rate": None, "measurement": {"delay": 1}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key == "simulate.measurement" and "simulate.rate" in info.value.expected


def test_all_off_is_no_measurement(tmp_path):
    s = _ur5(tmp_path, {"noise": {"q": 0}, "encoder": 0, "delay": 0})
    assert s.simulation.measurement is None
    assert dataclasses.replace(s.simulation, measurement=None) == s.simulation
