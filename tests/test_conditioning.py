"""The runtime's conditioning estimate against numpy's singular values, at 20,000 states
around the singular sets of each of the PUMA 560, UR5 and Panda (compiles C).

Status 0 must mean a trustworthy torque: no state whose true sigma_min / sigma_max lies
below a tenth of the threshold may return it.  The pivot ratio the runtime used before
read 2.6e-6 at a PUMA wrist state whose true value is 2.1e-7 (status 0, |tau| = 4e6 N m).
"""
from __future__ import annotations

import numpy as np
import pytest

import mac
from mac.harness.singular import conditioning_table, near_singular_states

from conftest import EXAMPLES
from refsolve import condition_estimate

N_STATES = 20000


@pytest.fixture(scope="module", params=["puma560", "ur5", "panda"])
def sampled(request, example_controller):
    system = mac.load_system(EXAMPLES / f"{request.param}.yaml")
    model = mac.build_model(system)
    ctrl = example_controller(request.param)
    qs = near_singular_states(model, N_STATES, np.random.default_rng(20261215), points=60)
    return request.param, model, ctrl, conditioning_table(ctrl, model, qs)


def test_no_trusted_torque_below_a_tenth_of_the_threshold(sampled):
    name, model, ctrl, r = sampled
    eps = 1e-6  # the double default
    below = r.true < eps / 10
    assert below.sum() > 0.3 * N_STATES          # the samples do reach the singular sets (measured ~47 %)
    assert not np.any(r.status[below] == 0)
    assert np.all(r.status[below] == ctrl.status_codes["SINGULAR"])  # damped, fresh, finite
    # and the other side: well-conditioned states are not damped
    assert not np.any(r.status[r.true > 10 * eps] & ctrl.status_codes["SINGULAR"])


def test_estimate_brackets_the_true_conditioning(sampled):
    """c = s / |A|_F with s >= sigma_min (a lower bound of |A^-1|) and sigma_max <= |A|_F <=
    sqrt(ny) sigma_max: c >= true / sqrt(ny) always, and LINPACK's start vector brings s close
    to sigma_min (measured: c / true in 0.50 .. 1.03 over 1e-8 .. 1e-1 for the three arms)."""
    name, model, ctrl, r = sampled
    resolved = r.true > 1e-8  # a redundant arm's A A' squares the conditioning: round-off below
    ratio = r.estimate[resolved] / r.true[resolved]
    assert ratio.min() >= 1 / np.sqrt(model.ny) * (1 - 1e-6)
    assert ratio.max() <= 1.05
    assert np.median(ratio) > 0.6  # measured 0.74 .. 0.79 (the Frobenius norm's share)


def test_estimate_is_the_documented_algorithm(sampled):
    """The C estimate equals refsolve's numpy version of the same algorithm (LINPACK's two
    solves, the Frobenius norm) at resolved states."""
    name, model, ctrl, r = sampled
    idx = np.flatnonzero(r.true > 1e-5)[:200]
    ref = np.array([condition_estimate(model.output_jacobian(r.q[i])) for i in idx])
    # the two solves with the factors of A (of A A' for a redundant arm, whose condition is
    # A's squared), each backward stable: n eps cond relative, n = 6, per state (bounds 1.3e-13
    # .. 1.3e-10 square, 3.6e-11 .. 1.3e-5 Panda); measured 1.6e-12 and 9.4e-13 (PUMA, UR5),
    # 3.9e-8 (Panda: A A' summed in another order, then squared), at most 0.019 of the bound
    k = 1 if model.nq == model.ny else 2
    rtol = 6 * np.finfo(float).eps / r.true[idx] ** k
    worst = (np.abs(r.estimate[idx] - ref) / ref / rtol).max()
    assert worst < 1, worst


def test_the_reported_wrist_state_is_now_damped(example_controller):
    """The issue's PUMA 560 state: status 1 with a finite, moderate torque (was 0 and 4e6 N m)."""
    system = mac.load_system(EXAMPLES / "puma560.yaml")
    model = mac.build_model(system)
    ctrl = example_controller("puma560")
    q = np.array([-1.4244164571373361, 2.6346666711725355, 1.6172573701601802, 0.20081133083130265,
                  1.7289990008696998, 2.8363902688459692])
    tau = ctrl.step(0.0, q, np.zeros(6), model.output(q) + 0.01, np.zeros(6), np.zeros(6))
    s = np.linalg.svd(model.output_jacobian(q), compute_uv=False)
    assert s[-1] / s[0] < 2.2e-7
    assert ctrl.last_status == ctrl.status_codes["SINGULAR"]
    assert np.abs(tau).max() < 100  # measured 31 N m


def test_float_build_estimate(example_controller):
    """The float build (threshold 1e-3) at 5,000 states near the PUMA 560's singular sets:
    none below 1e-4 returns status 0, and the estimate resolves down to 1e-5."""
    system = mac.load_system(EXAMPLES / "puma560_float.yaml")
    model = mac.build_model(system)
    ctrl = example_controller("puma560_float")
    r = conditioning_table(ctrl, model, near_singular_states(model, 5000, np.random.default_rng(3), points=40))
    below = r.true < 1e-4
    assert below.sum() > 2000 and not np.any(r.status[below] == 0)
    res = r.true > 1e-5
    ratio = r.estimate[res] / r.true[res]
    assert ratio.min() >= 1 / np.sqrt(6) and ratio.max() <= 1.5  # measured 0.63 .. 1.14 (float round-off)


def test_closed_chain_reports_its_arm_blocks_conditioning(example_controller):
    """A closed chain's conditioning is the smallest of the systems a tick solves: with an
    arm's wrist stretched the step is SINGULAR and <name>_conditioning says why (it read the
    object's cos(pitch), 0.998, before)."""
    system = mac.load_system(EXAMPLES / "two_puma560.yaml")
    model = mac.build_model(system)
    ctrl = example_controller("two_puma560")
    q0 = mac.closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    for stretched, expect in ((False, 0), (True, ctrl.status_codes["SINGULAR"])):
        q = q0.copy()
        if stretched:
            q[4] = 0.0  # arm 0's wrist: joints 4 and 6 aligned
        ctrl.step(0.0, q, np.zeros(12), model.output(q) + 0.01, np.zeros(6), np.zeros(6))
        assert ctrl.last_status == expect
        c = ctrl.conditioning
        assert (c < 1e-6) if stretched else (c > 1e-3), c
