"""Adaptive sliding mode on a constraint surface (issue 15; seed 003, eq. 35-43): the compiled
step against the law's own CasADi function, the estimates' projection and reset."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mac
from mac.laws import adaptive_sliding_mode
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
    assert ctrl.ns == len(alpha) == 70  # 10 per link of the two 3-link arms, 10 for the object
    assert np.array_equal(ctrl.state, alpha)
    assert alpha[-10] == pytest.approx(20.0)  # the object's mass: the controller's estimate
    ctrl.state = 2 * alpha
    ctrl.reset()
    assert np.array_equal(ctrl.state, alpha)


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
    beta = ctrl.state
    worst = 0.0
    for _ in range(30):
        x = np.r_[q + 0.02 * rng.standard_normal(6), 0.5 * rng.standard_normal(6)]
        ref = rng.standard_normal((3, 3))
        ref[0, 0] -= np.pi / 2
        meas = [20 + 5 * rng.standard_normal()]
        u = ctrl.step_x(0.0, x, ref, meas)
        assert ctrl.last_status == 0
        out = F(x, ref.ravel(), meas, beta)
        u_ref, b_next = np.array(out[0]).ravel(), np.array(out[1]).ravel()
        sigma = np.array(out[-1]).ravel()
        worst = max(worst, np.abs(u - u_ref).max() / np.abs(u_ref).max())
        want = np.clip(beta + period * ad["gamma"] * np.abs(sigma), 0, ad["bounds"] * law.state0)
        assert np.allclose(ctrl.state, want, rtol=1e-12, atol=1e-14)
        assert np.allclose(b_next, want, rtol=1e-12, atol=1e-14)
        beta = ctrl.state
    assert worst < 1e-12
    assert np.all(beta >= 0) and np.all(beta <= ad["bounds"] * law.state0 + 1e-12)
    assert np.all(beta[law.state0 == 0] == 0)
    # a non-finite tick keeps the estimates (HELD)
    bad = x.copy()
    bad[0] = np.nan
    ctrl.step_x(0.0, bad, ref, meas)
    assert ctrl.last_status & ctrl.status_codes["HELD"] and np.array_equal(ctrl.state, beta)
