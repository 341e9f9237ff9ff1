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
    """c = s / |A|_F with s >= sigma_min (1 / s a lower bound of |A^-1|): c / true >=
    sigma_max / |A|_F >= 1 / sqrt(ny) at every state, to the solves' round-off; and above, c is
    the documented algorithm's (refsolve.condition_estimate), whose LINPACK start vector brings
    s close to sigma_min (measured: c / true in 0.60 .. 1.03 over 1e-8 .. 1e-1 for the three
    arms, the lower end the Frobenius norm's share)."""
    name, model, ctrl, r = sampled
    resolved = r.true > 1e-8  # a redundant arm's A A' squares the conditioning: round-off below
    idx = np.flatnonzero(resolved)
    ratio = r.estimate[idx] / r.true[idx]
    jac = [model.output_jacobian(r.q[i]) for i in idx]
    sv = np.array([np.linalg.svd(J, compute_uv=False) for J in jac])
    share = sv[:, 0] / np.sqrt((sv ** 2).sum(axis=1))          # sigma_max / |A|_F
    # the solves' round-off, relative: n eps cond (cond squared for A A'), n = 6, as in
    # test_estimate_is_the_documented_algorithm (1.3e-7 at 1e-8 square; vacuous for the Panda
    # below ~1e-7, where A A' has lost it all)
    k = 1 if model.nq == model.ny else 2
    rnd = 6 * np.finfo(float).eps / r.true[idx] ** k
    # below: measured c / true at least share (1 - 1.8e-8) (PUMA, UR5; at most 0.17 of the
    # round-off) and 0.895 share (Panda, 0.018 of it), so also >= 0.60 > 1 / sqrt(6)
    assert np.all(ratio >= share * (1 - rnd)), (ratio / share).min()
    # above: measured at most 1 + 3.1e-9 of the numpy algorithm's (PUMA, UR5; 0.037 of the
    # round-off), 1.12 (Panda, 0.021 of it); the algorithm's own c / true at most 1.03
    ref = np.array([condition_estimate(J) for J in jac]) / r.true[idx]
    assert np.all(ratio <= ref * (1 + rnd)), (ratio / ref).max()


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
    # the damped step at rest: tau = g + M A'(A A' + l^2 I)^-1 v (conftest.damped_solve, c the
    # runtime's estimate, eps = 1e-6), v = -(k1 + K_lq,1) e, e = -0.01 per output: moderate, as
    # |A'(A A' + l^2)^-1| <= 1 / 2l gives |tau| <= |g| + |M| |v| / 2l (measured 31 N m, 0.07 of
    # it), and that torque to the damped solve's round-off, n eps cond(A A' + l^2 I) of |M| |x|
    # plus eps |g| (cond 3.1e4: 1.5e-9 N m); measured 4.9e-13 N m, 0.0003 of it: the worst case
    # is an error along the damped direction at the full cond, and there the solve damps it too
    from conftest import damped_solve

    A, M, g = model.output_jacobian(q), model.mass_matrix(q), model.gravity(q)
    AAt = A @ A.T
    l2 = 1e-4 * np.trace(AAt) / 6 * (1 - (max(ctrl.conditioning, 0) / 1e-6) ** 2)
    ch = mac.design.design_channel(2, system.controller.zeta, system.controller.omega_n, system.controller.lq)
    v = (ch.k[0] + ch.lq_gain[0][0]) * 0.01 * np.ones(6)
    assert np.abs(tau).max() <= np.abs(g).max() + np.linalg.norm(M, 2) * np.linalg.norm(v) / (2 * np.sqrt(l2))
    x = damped_solve(A, v, ctrl.conditioning, 1e-6)
    eps = np.finfo(float).eps
    tol = 6 * eps * np.linalg.cond(AAt + l2 * np.eye(6)) * np.abs(M).sum(axis=1).max() * np.abs(x).max() + eps * np.abs(g).max()
    np.testing.assert_allclose(tau, g + M @ x, rtol=0, atol=tol)


def test_float_build_estimate(example_controller):
    """The float build (threshold 1e-3) at 5,000 states near the PUMA 560's singular sets:
    none below 1e-4 returns status 0, and the estimate resolves down to 1e-5."""
    system = mac.load_system(EXAMPLES / "puma560_float.yaml")
    model = mac.build_model(system)
    ctrl = example_controller("puma560_float")
    r = conditioning_table(ctrl, model, near_singular_states(model, 5000, np.random.default_rng(3), points=40))
    below = r.true < 1e-4
    assert below.sum() > 2000 and not np.any(r.status[below] == 0)
    # the bracket of test_estimate_brackets_the_true_conditioning with float's round-off, n eps_f
    # cond (n = 6; 0.07 at 1e-5: the float build's Jacobian and solves): measured c / true in
    # 0.63 .. 1.14, its distance past either side at most 0.045 and 0.059 of that round-off
    idx = np.flatnonzero(r.true > 1e-5)
    ratio = r.estimate[idx] / r.true[idx]
    jac = [model.output_jacobian(r.q[i]) for i in idx]
    sv = np.array([np.linalg.svd(J, compute_uv=False) for J in jac])
    share = sv[:, 0] / np.sqrt((sv ** 2).sum(axis=1))
    rnd = 6 * np.finfo(np.float32).eps / r.true[idx]
    ref = np.array([condition_estimate(J) for J in jac]) / r.true[idx]
    assert np.all(ratio >= share * (1 - rnd)), (ratio / share).min()
    assert np.all(ratio <= ref * (1 + rnd)), (ratio / ref).max()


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
