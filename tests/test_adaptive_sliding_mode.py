"""Adaptive sliding mode on a constraint surface (issue 15; seed 003, eq. 35-43): the compiled
step against the law's own CasADi function, the estimates' projection and reset."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mac
from mac.laws.adaptive_sliding_mode import law as adaptive_sliding_mode
from mac.model import closure
from mac.regressor import closed_chain_parameters

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "two_planar3_circle_adaptive.yaml"


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    system = mac.load_system(EXAMPLE)
    model = mac.build_model(system)
    law = adaptive_sliding_mode.build(system, model)
    ctrl = mac.compile(system, tmp_path_factory.mktemp("asm") / "out")
    return system, model, law, ctrl


def test_the_estimates_start_at_the_models_parameters_and_reset_restores_them(setup):
    system, _, law, ctrl = setup
    alpha = np.abs(closed_chain_parameters(system))
    # 10 per link of the two 3-link arms, 10 for the object, then the force integral
    assert len(alpha) == 70 and ctrl.ns == 71
    assert np.array_equal(ctrl.state, np.r_[alpha, 0.0])
    assert alpha[-10] == pytest.approx(20.0)  # the object's mass: the controller's estimate
    ctrl.state = np.r_[2 * alpha, 1.0]
    ctrl.reset()
    assert np.array_equal(ctrl.state, np.r_[alpha, 0.0])


def test_the_compiled_step_is_the_law_and_the_estimates_stay_projected(setup):
    """At random states the C step and its state update equal the law's CasADi function
    (003 eq. 38-42); every estimate moves by period x gamma |sigma_i| and stays within [0,
    bounds |alpha_i(0)|], the parameters the model has as 0 staying 0."""
    system, model, law, ctrl = setup
    F = law.function()
    ad, period = system.controller.options.adaptation, system.controller.options.period
    rng = np.random.default_rng(1)
    q = closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    ctrl.reset()
    state = ctrl.state
    worst = 0.0
    for _ in range(30):
        x = np.r_[q + 0.02 * rng.standard_normal(6), 0.5 * rng.standard_normal(6)]
        ref = rng.standard_normal((3, 3))
        ref[0, 0] -= np.pi / 2
        meas = [20 + 5 * rng.standard_normal()]
        u = ctrl.step_x(0.0, x, ref, meas)
        assert ctrl.last_status == 0
        out = F(x, ref.ravel(), meas, state)
        u_ref, s_next = np.array(out[0]).ravel(), np.array(out[1]).ravel()
        sigma = np.array(out[-1]).ravel()
        worst = max(worst, np.abs(u - u_ref).max() / np.abs(u_ref).max())
        want = np.r_[np.clip(state[:-1] + period * ad["gamma"] * np.abs(sigma), 0, ad["bounds"] * law.state0[:-1]),
                     state[-1] + period * (meas[0] - ref[-1, 0])]
        assert np.allclose(ctrl.state, want, rtol=1e-12, atol=1e-14)
        assert np.allclose(s_next, want, rtol=1e-12, atol=1e-14)
        state = ctrl.state
    assert worst < 1e-12
    beta, alpha0 = state[:-1], law.state0[:-1]
    assert np.all(beta >= 0) and np.all(beta <= ad["bounds"] * alpha0 + 1e-12)
    assert np.all(beta[alpha0 == 0] == 0)
    assert np.any(beta > alpha0)  # they moved
    # a non-finite tick keeps the estimates (HELD)
    bad = x.copy()
    bad[0] = np.nan
    ctrl.step_x(0.0, bad, ref, meas)
    assert ctrl.last_status & ctrl.status_codes["HELD"] and np.array_equal(ctrl.state, state)


@pytest.mark.slow
def test_the_closed_loop_converges_with_wrong_object_and_links(setup):
    """On the Pinocchio surface plant with the object 40 kg / 4 kg m^2 (the model's 20 / 2: 50 %
    errors) and every link's mass and inertia +20 %, along 002's move and then at rest: the
    motion error converges, the normal force follows f_nd, the internal force stays near its
    20 N command, and the estimates stay finite within their projection."""
    from mac.harness import surface
    from mac.harness.plants import scaled_params
    from mac.harness.simulate import run_scenario, scenario_reference

    system, model, law, ctrl = setup
    params = scaled_params(system, {a.name: 0.2 for a in system.arms})
    r = run_scenario(ctrl, system, params=params)
    run = surface.surface_run(r, scenario_reference(system, r.q[0]), system)
    e, ef = run.max_errors(after=0.1)
    assert e[0] < 3e-3 and e[1] < 2e-3, e                      # during the move
    final = np.abs(run.r_p - run.r_pd)[run.t > 4.5].max(axis=0)
    assert final[0] < 1e-3 and final[1] < 1e-4, final            # at rest after it
    assert ef < 0.1, ef                                          # f_n within 0.1 N after 0.1 s
    # the internal force: the command (object axes) turned into world axes at each tip
    yaw = r.y[:, 1]  # (the plant's r_p2 is the object's yaw)
    cmd = np.stack([20 * np.cos(yaw), 20 * np.sin(yaw), 0 * yaw], axis=1)
    err = np.abs(r.internal[:, :3] - cmd)[r.t > 0.1].max(axis=0)
    # open loop (003 measures no contact wrench): the arms' model errors reach it directly;
    # 11.8 N, 0.35 N and 4.8 N m reached (object error alone: 3.4 N, 0.8 N, 6.8 N m)
    assert err[0] < 15.0 and err[1] < 2.0 and err[2] < 8.0, err
    beta = r.state[:, :-1]
    assert np.all(np.isfinite(r.state)) and np.all(beta >= 0)
    assert np.all(beta <= system.controller.options.adaptation["bounds"] * law.state0[:-1] + 1e-9)
    assert np.all(r.status == 0)
