"""controller.sampled (compiles C): the voltage law designed for the zero-order hold of its
tick.  Over a tick h the motors' electrical dynamics L di/dt = u - R i - ke G qd are linear
per joint, and the held u takes each current exactly to the continuous law's end-of-tick value
i + h di/dt (back EMF along qd + qdd s).  The references here are written independently of
mac.laws.motor_voltage: the tick's exact discretization by scipy.linalg.expm, the continuous
law's current rate from its own compiled controller, and the Pinocchio plant."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm

import mac
from mac.describe import DescribeError, system_from_dict
from mac.harness.plants.motor import MotorPlant
from mac.harness.simulate import run_scenario

from conftest import EXAMPLES, no_lq

H = 1e-3  # the example's controller.period (and simulate.rate 1000)
EPS = np.finfo(float).eps
Q0 = np.array([0.5, 1.07, -1.07, 0.0236, 0.5, -0.5])  # the example's start


@pytest.fixture(scope="module")
def pair(example_controller):
    """(system, the continuous law's controller, the sampled one, the plant's motor constants)."""
    system = mac.load_system(EXAMPLES / "puma560_voltage_1khz.yaml")
    plant = MotorPlant(system)
    return system, example_controller("puma560_voltage"), example_controller("puma560_voltage_1khz"), plant


def _tick(R: float, L: float, keG: float, h: float) -> tuple[float, float, float, float]:
    """i(h) = p i0 + g u + c1 qd0 + c2 qdd0 for one joint, the voltage u held and qd = qd0 +
    qdd0 s over the tick: the exact discretization of d/dt [i, qd, qdd, u] = [(u - R i - keG
    qd) / L, qdd, 0, 0] by one matrix exponential (Van Loan's zero-order-hold form)."""
    A = np.zeros((4, 4))
    A[0, :] = [-R / L, -keG / L, 0.0, 1.0 / L]
    A[1, 2] = 1.0
    E = expm(A * h)
    return E[0, 0], E[0, 3], E[0, 1], E[0, 2]


def _states(rng, n: int) -> list[np.ndarray]:
    return [np.r_[Q0 + rng.uniform(-0.3, 0.3, 6), rng.uniform(-0.5, 0.5, 6), rng.uniform(-1.0, 1.0, 6)]
            for _ in range(n)]


def _refs(rng) -> np.ndarray:
    ref = np.zeros((6, 4))  # rows y_i, y_i', y_i'', y_i''' (the continuous law's jerk-level command)
    ref[:, 0] = [0.3, 0.2, 0.6, 0.4, -0.1, 0.2]
    ref[:, 1:] = rng.uniform(-0.2, 0.2, (6, 3))
    return ref


def test_the_held_voltage_is_the_exact_discretization_of_the_current(pair, rng):
    """At sample states: the sampled u solves i(h) = i + h di/dt (di/dt the continuous law's,
    (u_c - R i - ke G qd) / L of its own controller) in the expm discretization of the tick,
    qdd from the Pinocchio plant.  Round-off: each controller evaluates a graph of about 1.7e3
    SX instructions (the compile's count for u), and a sum of n products rounds to within
    n eps of the sum of their magnitudes, here at most n eps s with s the largest term (|R i|,
    |ke G qd|, |u|).  u_s carries that once; the reference carries u_c's through di/dt, scaled
    by L_h / L = a h / (1 - e^{-a h}) <= 1 + a h: together n eps s (2 + a h)."""
    system, cont, samp, plant = pair
    n = plant.nq
    keG = plant.ke * plant.G
    for x in _states(rng, 6):
        ref = _refs(rng)
        q, qd, i = x[:n], x[n:2 * n], x[2 * n:]
        u_c = cont.step_x(0.0, x, ref)
        u_s = samp.step_x(0.0, x, ref)
        assert cont.last_status == 0 and samp.last_status == 0
        idot = (u_c - plant.R * i - keG * qd) / plant.L
        qdd = plant.derivative(x, np.zeros(n))[n:2 * n]
        want = np.empty(n)
        for j in range(n):
            p, g, c1, c2 = _tick(plant.R[j], plant.L[j], keG[j], H)
            want[j] = (i[j] + H * idot[j] - p * i[j] - c1 * qd[j] - c2 * qdd[j]) / g
        scale = np.max(np.abs(np.r_[plant.R * i, keG * qd, u_c, u_s, want]))
        tol = 1700 * EPS * scale * (2 + np.max(plant.R / plant.L) * H)
        assert np.max(np.abs(u_s - want)) <= tol, (u_s - want, tol)
        # the continuous law's u is another voltage: the test tells them apart
        assert np.max(np.abs(u_c - want)) > 1e3 * tol


def test_one_held_tick_on_the_plant_ends_at_the_continuous_laws_current(pair, rng):
    """The plant (RK4, 100 steps over the tick) under the sampled u ends within the design's
    neglected term of i + h di/dt: the design takes qd linear over the tick, so what remains is
    the jerk's, (ke G / L) int_0^h e^{-a (h - s)} s^2 / 2 |q'''| ds <= (ke G / L) h^3 / 6
    max|q'''| (max over the tick, from the plant's own accelerations), plus RK4's O(dt^4).  The
    continuous law's u held over the same tick misses by orders more (its R i and back EMF
    held)."""
    system, cont, samp, plant = pair
    n = plant.nq
    keG = plant.ke * plant.G
    steps = 100
    dt = H / steps

    def run(x, u):
        s, qdds = x.copy(), []
        for _ in range(steps):
            k1 = plant.derivative(s, u)
            k2 = plant.derivative(s + dt / 2 * k1, u)
            k3 = plant.derivative(s + dt / 2 * k2, u)
            k4 = plant.derivative(s + dt * k3, u)
            qdds.append(k1[n:2 * n])
            s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        qdds.append(plant.derivative(s, u)[n:2 * n])
        return s, np.array(qdds)

    for x in _states(rng, 3):
        ref = _refs(rng)
        i, qd = x[2 * n:], x[n:2 * n]
        u_c = cont.step_x(0.0, x, ref)
        idot = (u_c - plant.R * i - keG * qd) / plant.L
        target = i + H * idot
        u_s = samp.step_x(0.0, x, ref)
        end, qdds = run(x, u_s)
        jerk = np.max(np.abs(np.diff(qdds, axis=0)), axis=0) / dt
        # RK4 on the electrical pole: local error (a dt)^5 / 120 of the transient, over the steps
        a = plant.R / plant.L
        rk4 = steps * (a * dt) ** 5 / 120 * np.abs((u_s - keG * qd) / plant.R - i)
        bound = np.abs(keG) / plant.L * H ** 3 / 6 * jerk + rk4
        assert np.all(np.abs(end[2 * n:] - target) <= bound), (end[2 * n:] - target, bound)
        held, _ = run(x, u_c)
        assert np.max(np.abs(held[2 * n:] - target)) > 10 * np.max(bound)


def test_the_gains_tend_to_the_continuous_law():
    """L_h = R h / (1 - e^{-a h}) -> L and c -> h / 2 (the back EMF at the tick's middle) as h
    -> 0, without cancellation (their series); at h the expm tick's own coefficients."""
    from mac.laws.motor_voltage.law import sampled_gains

    R, L = np.array([2.0, 5.0]), np.array([2.5e-3, 2.5e-3])
    for h in (1e-9, 1e-7, 1e-5):
        Lh, c = sampled_gains(R, L, h)
        a = R / L
        # Taylor: L_h = L (1 + a h / 2 + (a h)^2 / 12 + ...), c = h / 2 + a h^2 / 12 + ...
        assert np.allclose(Lh, L * (1 + a * h / 2 + (a * h) ** 2 / 12), rtol=(a * h) ** 3 + 8 * EPS, atol=0)
        assert np.allclose(c, h / 2 + a * h ** 2 / 12, rtol=(a * h) ** 2 + 8 * EPS, atol=0)
    for h in (2e-4, 1e-3, 1e-2):
        Lh, c = sampled_gains(R, L, h)
        for j in range(2):
            p, g, c1, c2 = _tick(R[j], L[j], 1.0, h)
            # u = L_h di/dt + R i + keG (qd + c qdd) reaches i + h di/dt: g L_h = h, c2 / g = -c, c1 / g = -1
            assert np.isclose(g * Lh[j], h, rtol=64 * EPS, atol=0)
            assert np.isclose(-c2 / g, c[j], rtol=64 * EPS * (1 + R[j] / L[j] * h), atol=0)
            assert np.isclose(-c1 / g, 1.0, rtol=64 * EPS * (1 + R[j] / L[j] * h), atol=0)


def _doc(**controller) -> dict:
    return {"name": "v", "gravity": [0, 0, -9.81], "task": {"orientation": "zyx"},
            "arms": [{"name": "arm", "dh": "puma560", "motors": "puma560"}],
            "controller": {"input": "voltage", **controller}}


def test_the_key_is_refused_where_it_has_no_meaning(tmp_path):
    path = tmp_path / "v.yaml"
    doc = _doc(sampled=True)
    doc["controller"].pop("input")
    with pytest.raises(DescribeError, match="controller.input voltage or to arms with joint_stiffness") as err:
        system_from_dict(doc, path)
    assert err.value.key == "controller.sampled"
    with pytest.raises(DescribeError, match="hold_compensation false") as err:
        system_from_dict(_doc(sampled=True, hold_compensation=True), path)
    with pytest.raises(DescribeError, match="true or false"):
        system_from_dict(_doc(sampled="yes"), path)
    assert system_from_dict(_doc(sampled=True), path).controller.options.sampled
    assert not system_from_dict(_doc(), path).controller.options.sampled
    # no inductance: no electrical state to discretize (refused when the law is built)
    doc = _doc(sampled=True)
    doc["arms"][0]["motors"] = [{"gear": 50, "rotor_inertia": 1e-4, "torque_constant": 0.1, "back_emf": 0.1,
                                 "resistance": 1.0, "inductance": 0.0}] * 6
    with pytest.raises(DescribeError, match="inductance > 0") as err:
        mac.compile(system_from_dict(doc, path), tmp_path / "out", log=lambda m: None)
    assert err.value.key == "controller.sampled"


def test_simulate_warns_when_the_run_ticks_at_another_period():
    from mac.cli import _period_warning

    system = mac.load_system(EXAMPLES / "puma560_voltage_1khz.yaml")
    assert _period_warning(system, 1000.0) is None
    assert "controller.period: 0.0002" in _period_warning(system, 5000.0)
    assert "every integration stage" in _period_warning(system, None)
    assert _period_warning(mac.load_system(EXAMPLES / "puma560_voltage.yaml"), 5000.0) is None


@pytest.mark.slow
def test_at_1khz_the_voltage_arm_tracks_like_its_rigid_twin(tmp_path):
    """The example's move on the exact plant at 1 kHz, both laws with their pole placement only
    (lq: null: (s + wn)^3 and (s + wn)^2, wn = 10, explicit gains), against the rigid,
    torque-driven twin on the same start, move, tick and RK4 step.

    The bound, to leading order in h.  The rigid twin holds its torque: the mean torque over a
    tick lags the continuous law's by h / 2, an acceleration disturbance d_r = (h / 2) q''' ,
    whose error is e_r = d_r / wn^2 (static gain of (s + wn)^2).  The sampled voltage law ends
    each tick at the right current, but the current inside the tick is the exponential's, not a
    ramp: its mean leads the ramp's by delta = h ((1 - phi) / (1 - e^{-a h}) - 1 / 2) ~ a h^2 / 12
    (phi = (1 - e^{-a h}) / (a h)), an acceleration disturbance delta q'''.  On the chain
    e''' + 3 wn e'' + 3 wn^2 e' + wn^3 e = 3 wn d + d' its static error is 3 d / wn^2: the
    ratio to the rigid twin's is 3 delta / (h / 2) <= a_max h / 2 (a_max = max R / L).  The
    jerk itself is held too (di/dt is the law's at the tick's start): a jerk disturbance
    (h / 2) q'''' , error (h / 2) q'''' / wn^3, against the twin's (h / 2) q''' / wn^2: the
    ratio max|y''''| / (wn max|y'''|) = (360 / 60) / (wn T) for the quintic over T = 1 s.
    Together: e_v <= (a_max h / 2 + 6 / (wn T)) e_r."""
    v = no_lq(mac.load_system(EXAMPLES / "puma560_voltage_1khz.yaml"))
    r = no_lq(mac.load_system(EXAMPLES / "puma560.yaml"))
    r = dataclasses.replace(r, simulation=v.simulation)
    ev = run_scenario(mac.compile(v, tmp_path / "v", log=lambda m: None), v, fast=True).max_position_error()
    er = run_scenario(mac.compile(r, tmp_path / "r", log=lambda m: None), r, fast=True).max_position_error()
    plant = MotorPlant(v)
    a_max = float(np.max(plant.R / plant.L))
    bound = (a_max * H / 2 + 6 / (10.0 * 1.0)) * er
    assert ev <= bound, (ev, er, bound)
    # and the continuous law under the same hold loses by far more than the twin
    c = dataclasses.replace(v, controller=dataclasses.replace(
        v.controller, options=dataclasses.replace(v.controller.options, sampled=False)))
    ec = run_scenario(mac.compile(c, tmp_path / "c", log=lambda m: None), c, fast=True).max_position_error()
    assert ec > 10 * bound, (ec, bound)
