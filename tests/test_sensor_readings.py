"""``simulate.measurement`` on the sensor values (issue 26: noise on wrenches): white noise of
``noise.wrench`` (N) on forces and ``noise.moment`` (N m) on moments, delayed with the state,
from a generator of its own; checked against the definition (sample statistics against
the chi-square and normal bounds of the draws' count)."""
from __future__ import annotations

import numpy as np
import pytest

import mac
from mac.describe.data import Measurement
from mac.harness.loop import readings, sensor_readings

from conftest import EXAMPLES


def test_forces_and_moments_get_their_own_deviation():
    read = sensor_readings(Measurement(noise={"wrench": 0.2, "moment": 0.01}, seed=3))
    w = np.arange(12.0)  # two sensors
    n = 20000
    got = np.array([read(w) for _ in range(n)]) - w
    sd = got.std(axis=0, ddof=1)
    # the sample deviation of n normal draws is within 5 / sqrt(2 n) of sigma (relative, 5 sd)
    want = np.tile([0.2, 0.2, 0.2, 0.01, 0.01, 0.01], 2)
    assert np.all(np.abs(sd / want - 1) < 5 / np.sqrt(2 * n))
    assert np.all(np.abs(got.mean(axis=0)) < 5 * want / np.sqrt(n))


def test_an_object_on_a_surface_reads_f_n_with_the_force_noise():
    read = sensor_readings(Measurement(noise={"wrench": 0.5}, seed=1), moments=False)
    got = np.array([read(np.array([10.0])) for _ in range(20000)])[:, 0] - 10.0
    assert abs(got.std(ddof=1) / 0.5 - 1) < 5 / np.sqrt(2 * 20000)


def test_the_sensors_are_as_late_as_the_state():
    read = sensor_readings(Measurement(delay=2))
    out = [read(np.array([float(k)] * 6))[0] for k in range(6)]
    assert out == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]  # the first calls return the first reading


def test_the_state_noise_is_the_same_with_or_without_sensor_noise():
    names, rev = ["q[0]", "qd[0]"], np.array([True])
    a = readings(Measurement(noise={"q": 1e-3}, seed=4), names, rev)
    b = readings(Measurement(noise={"q": 1e-3, "wrench": 1.0}, seed=4), names, rev)
    for _ in range(5):
        assert np.array_equal(a(np.zeros(2)), b(np.zeros(2)))


@pytest.mark.parametrize("key", ["wrench", "moment"])
def test_describe_refuses_sensor_noise_without_sensors(tmp_path, key):
    import yaml

    d = yaml.safe_load((EXAMPLES / "ur5.yaml").read_text())
    d["simulate"] = {"rate": 1000, "measurement": {"noise": {key: 0.1}}}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(d))
    with pytest.raises(mac.DescribeError, match=f"simulate.measurement.noise.{key}"):
        mac.load_system(tmp_path / "s.yaml")
