"""``controller.lq.integral`` (issue 26): each output's error integral in the LQ corrector's
state, the channel one degree up on [int(e), e, ..., e^(r-1)] (docs/laws/task_space.md,
"Integral action").  Every number against a reference of its own: the augmented chain's LQ
gain from python-control's ``lqr`` (not mac's design code), RK4's error from a run at dt/2,
a type-1 loop's zero steady error, the saturation flag of each tick."""
from __future__ import annotations

import copy
import dataclasses
import subprocess
import sys

import control
import numpy as np
import pytest
import yaml
from scipy.linalg import expm

import mac
from mac.build import compiler_command
from mac.describe import DescribeError, system_from_dict
from mac.harness.reference import PinocchioSystem
from mac.harness.simulate import default_simulation, run_scenario, simulate

from conftest import EXAMPLES

UR5_Q0 = np.array([0.3, -1.2, 1.5, -0.8, 1.2, 0.4])
LQ = {"q": 100.0, "r": 0.01, "horizon": None}


def _ur5_doc(name: str, *, integral: bool | None = True, **controller) -> dict:
    """examples/ur5.yaml as a dict, its LQ block with ``integral`` (None: without the key)."""
    doc = yaml.safe_load((EXAMPLES / "ur5.yaml").read_text())
    doc["name"] = name
    doc["controller"]["lq"] = {**LQ, **({} if integral is None else {"integral": integral})}
    doc["controller"].update(controller)
    return doc


def _system(doc: dict):
    return system_from_dict(copy.deepcopy(doc), EXAMPLES / f"{doc['name']}.yaml")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    cache = {}

    def get(doc):
        key = doc["name"]
        if key not in cache:
            s = _system(doc)
            cache[key] = (s, mac.compile(s, tmp_path_factory.mktemp(key), log=lambda m: None))
        return cache[key]
    return get


def _augmented_chain(zeta: float, wn: float, q: float, r: float) -> np.ndarray:
    """A of x = [int e, e, e'] closed by the degree-3 pole placement
    (s^2 + 2 zeta wn s + wn^2)(s + wn) and the LQ gain of that chain, K = lqr(A_pp, b, q I, r)
    by python-control (001 eq. 14-16 on the augmented chain): A_pp - b K."""
    poly = np.polymul([1.0, 2 * zeta * wn, wn ** 2], [1.0, wn])  # [1, c2, c1, c0]
    A = np.zeros((3, 3))
    A[0, 1] = A[1, 2] = 1.0
    A[2, :] = -poly[1:][::-1]  # e''' = -c0 int(e) - c1 e - c2 e' + dv
    b = np.array([[0.0], [0.0], [1.0]])
    K, _, _ = control.lqr(A, b, q * np.eye(3), np.array([[r]]))
    return A - b @ np.asarray(K).reshape(1, 3)


# ----------------------------------------------------------------------------- exactness

def test_error_follows_the_augmented_chain(built):
    """Exact plant, the controller at every RK4 stage: each output's error from an initial
    offset follows the augmented chain [int e, e, e'] from [0, e0, 0] (its A from ``lqr``
    above).  The harness calls the controller five times per RK4 step (its record at t, then
    the stages at t, t + dt/2 twice, t + dt), so controller.period = dt / 5 and the integral's
    forward Euler is a first-order quadrature: the deviation halves with dt (measured 1.445e-4 of
    the offset at dt = 1 ms, 7.23e-5 at 0.5 ms, on all six outputs), and Richardson's
    2 |e_dt - e_dt/2| (1.4448e-4) gives it to 1e-3 of itself."""
    c = mac.load_system(EXAMPLES / "ur5.yaml").controller
    A = _augmented_chain(c.zeta, c.omega_n, LQ["q"], LQ["r"])
    delta = np.array([0.02, -0.015, 0.01, 0.03, -0.02, 0.025])  # m and rad
    runs = {}
    for dt in (1e-3, 5e-4):
        s, ctrl = built(_ur5_doc(f"ur5_li_exact_{int(dt * 1e6)}", period=dt / 5))
        yd = PinocchioSystem(s).output(UR5_Q0) + delta
        zero = np.zeros(6)
        runs[dt] = simulate(ctrl, s, lambda t: (yd, zero, zero), UR5_Q0, duration=1.0, dt=dt, rate=None)
        assert set(runs[dt].status.tolist()) == {0}
    full, half = runs[1e-3], runs[5e-4]
    ref = np.array([[(expm(A * tk) @ [0.0, -d, 0.0])[1] for d in delta] for tk in full.t])
    dev = np.abs(full.e - ref).max(axis=0) / np.abs(delta)
    dev_half = np.abs(half.e[::2] - ref).max(axis=0) / np.abs(delta)
    rich = 2 * np.abs(full.e - half.e[::2]).max(axis=0) / np.abs(delta)
    assert np.all(dev < 1e-3), dev
    assert np.all((dev_half / dev > 0.4) & (dev_half / dev < 0.6)), dev_half / dev  # first order
    assert np.all(dev < 1.1 * rich), (dev, rich)
    print("exactness: dev", dev, "dev at dt/2", dev_half, "Richardson", rich)


# ----------------------------------------------------------------------------- a wrong model

def test_integral_removes_the_error_of_heavier_links(built):
    """examples/ur5.yaml's default run (quintic +5 cm x, +0.1 rad yaw over 1 s at 1 kHz; the
    run of ``mac simulate`` lasts 2 s, here 4 s, the same run for its first 2 s) on links 10 %
    heavier.  At rest the gravity mismatch is a constant disturbance on every channel: the LQ
    loop alone (type 0) keeps a steady error, 7.1 mm at 2 s and still growing towards it (7.6
    mm at 4 s: its slowest pole, about -1 /s, is slow); with lq.integral (type 1: no steady
    error to a constant disturbance) 0.032 mm at 2 s, the remaining transient of the augmented
    loop, whose slowest poles -2.43 +- 2.0j /s (lqr above) shrink it: its peak over 3-4 s is
    0.034 of its peak over 1.5-2.5 s (exp(-2.43 * 1.5) = 0.026 for the envelope alone)."""
    plain, plain_ctrl = built(_ur5_doc("ur5_plain", integral=None))  # the example's own LQ block
    s, ctrl = built(_ur5_doc("ur5_li"))
    runs = []
    for sys_, c in ((plain, plain_ctrl), (s, ctrl)):
        sim = default_simulation(sys_, mac.build_model(sys_))
        assert (sim.duration, sim.rate) == (2.0, 1000.0)
        r = run_scenario(c, dataclasses.replace(sys_, simulation=dataclasses.replace(sim, duration=4.0)), 0.1)
        assert set(r.status.tolist()) == {0}
        runs.append((r, np.linalg.norm(r.e[:, :3], axis=1)))
    peak = lambda r, pos, a, b: pos[(r.t >= a - 1e-9) & (r.t <= b + 1e-9)].max()
    at = lambda r, pos, t: pos[int(np.argmin(np.abs(r.t - t)))]
    (r0, pos0), (r1, pos1) = runs
    assert at(r0, pos0, 2.0) > 1e-3, at(r0, pos0, 2.0)   # the 7-8 mm
    assert at(r1, pos1, 2.0) < 1e-4, at(r1, pos1, 2.0)   # within 0.1 mm
    # type 0: the error settles on its steady value; type 1: the transient decays to 0
    assert peak(r0, pos0, 3.0, 4.0) > peak(r0, pos0, 1.5, 2.5)
    A = _augmented_chain(s.controller.zeta, s.controller.omega_n, LQ["q"], LQ["r"])
    slow = np.max(np.linalg.eigvals(A).real)
    assert -2.5 < slow < -2.4, slow
    ratio = peak(r1, pos1, 3.0, 4.0) / peak(r1, pos1, 1.5, 2.5)
    assert ratio < 2 * np.exp(slow * 1.5), (ratio, np.exp(slow * 1.5))
    assert at(r1, pos1, 4.0) < 1e-6, at(r1, pos1, 4.0)
