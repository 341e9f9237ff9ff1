"""Joint friction in the law (``arms[].friction``, issue 29): the model's bias is Pinocchio's
C qd + G plus b qd + fc tanh(qd / 0.05), the compiled law's torque differs from the
frictionless law's by exactly that, and the key's refusals.  The closed loop's exactness on
a plant with the same friction is tests/test_closed_loop.py's ``ur5_friction`` case; what
the friction does to a law that does not know it is below."""
from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
import yaml

import mac
from mac.harness.reference import PinocchioArm
from mac.harness.simulate import simulate
from mac.model import joint_bounds

from conftest import EXAMPLES
from rk4_order import rk4_response
from test_hostile_input import cli, one_line

EPS = np.finfo(float).eps
SMOOTHING = 0.05  # rad/s: the plants' tanh width (mac.harness.plants.FRICTION_EPS), as documented


def _friction(system):
    """The file's (viscous, coulomb) per joint, read back from the YAML, not from mac."""
    node = yaml.safe_load((EXAMPLES / "ur5_friction.yaml").read_text())["arms"][0]["friction"]
    return np.array(node["viscous"], float), np.array(node["coulomb"], float)


def test_bias_is_pinocchios_plus_the_joints_friction(rng):
    """model.bias = pin.nonLinearEffects + b qd + fc tanh(qd / 0.05) at random states (the
    friction terms are exact to a rounding each of three operations; the recursion's share is
    test_model's 6 n roundings of |h|)."""
    system = mac.load_system(EXAMPLES / "ur5_friction.yaml")
    model = mac.build_model(system)
    b, fc = _friction(system)
    np.testing.assert_array_equal(system.arms[0].friction[0], b)
    ref = PinocchioArm(dataclasses.replace(system.arms[0], friction=None), system.gravity)
    lo, hi = joint_bounds(system)
    for _ in range(20):
        q, qd = rng.uniform(lo, hi), rng.normal(0, 0.2, 6)  # rates around the tanh's width
        h = pin.nonLinearEffects(ref.model, ref.data, ref.pin_q(q), qd)
        f = b * qd + fc * np.tanh(qd / SMOOTHING)
        tol = 6 * 6 * EPS * np.abs(h) + 4 * EPS * (np.abs(b * qd) + fc)
        assert np.all(np.abs(model.bias(q, qd) - (h + f)) <= tol)
        # the friction enters neither M nor G
        np.testing.assert_array_equal(model.gravity(q), mac.build_model(
            dataclasses.replace(system, arms=(dataclasses.replace(system.arms[0], friction=None),))).gravity(q))


def test_compiled_torque_adds_exactly_the_friction(tmp_path, rng):
    """The C law with friction minus the C law without it, at the same state and reference,
    is b qd + fc tanh(qd / 0.05): alpha's difference (beta is the same M-based map), each
    to the round-off of |alpha| (6 n roundings) and of the friction's three operations."""
    with_f = mac.compile(EXAMPLES / "ur5_friction.yaml", tmp_path / "f", log=lambda m: None)
    without = mac.compile(EXAMPLES / "ur5.yaml", tmp_path / "n", log=lambda m: None)
    b, fc = _friction(None)
    system = mac.load_system(EXAMPLES / "ur5.yaml")
    lo, hi = joint_bounds(system)
    for _ in range(10):
        q, qd = rng.uniform(lo, hi), rng.normal(0, 0.3, 6)
        a1, a0 = with_f.alpha(q, qd), without.alpha(q, qd)
        assert with_f.last_status == 0
        f = b * qd + fc * np.tanh(qd / SMOOTHING)
        tol = 36 * EPS * (np.abs(a0) + np.abs(a1)) + 4 * EPS * (np.abs(b * qd) + fc)
        assert np.all(np.abs((a1 - a0) - f) <= tol)
        np.testing.assert_allclose(with_f.beta(q, qd), without.beta(q, qd), rtol=0,
                                   atol=36 * EPS * np.abs(without.beta(q, qd)).max())


def test_a_law_that_does_not_know_the_friction_leaves_the_designed_response(tmp_path):
    """The frictionless law on the plant with the file's friction, controller at every RK4
    stage (test_closed_loop's set-up): y'' = v - J M^-1 f exactly, so each channel's error
    leaves e0 (1 + wn t) exp(-wn t) by the response of e'' + 2 wn e' + wn^2 e = d(t),
    d = -(J M^-1 f)_i along the run; the critically damped channel's impulse response is
    positive with integral 1 / wn^2, so |off_i| <= max |d_i| / wn^2 (measured: 0.72-0.84 of it, 0.031 at most);
    and it is far above the compensated law's round-off bound (1e-12)."""
    base = mac.load_system(EXAMPLES / "ur5.yaml")
    system = dataclasses.replace(base, controller=dataclasses.replace(base.controller, lq=None))
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    b, fc = _friction(None)
    q0 = np.array([0.3, -1.2, 1.5, -0.8, 1.2, 0.4])
    delta = np.array([0.02, -0.015, 0.01, 0.03, -0.02, 0.025])
    from mac.harness.reference import PinocchioSystem

    yd = PinocchioSystem(system).output(q0) + delta
    zero = np.zeros(6)
    r = simulate(ctrl, system, lambda t: (yd, zero, zero), q0, duration=1.0, dt=1e-3, rate=None,
                 params={"arm": {"viscous": b, "coulomb": fc}})
    wn = system.controller.omega_n
    A = np.array([[0.0, 1.0], [-wn ** 2, -2 * wn]])
    rk4 = np.array([rk4_response(A, [-d, 0.0], 1e-3, r.t) for d in delta]).T
    off = np.abs(r.e - rk4).max(axis=0)
    J, _ = PinocchioSystem(system).output_jacobian_and_drift(q0, zero)
    bound = 1000 * EPS * np.abs(r.q).max() * np.abs(J).sum(axis=1)  # test_closed_loop's
    assert off.max() > 1e6 * bound.max()
    ref = PinocchioSystem(system)
    d = np.array([np.abs(ref.output_jacobian_and_drift(q, qd)[0]
                         @ np.linalg.solve(ref.mass_matrix(q), b * qd + fc * np.tanh(qd / SMOOTHING)))
                  for q, qd in zip(r.q, r.qd)]).max(axis=0)
    # (RK4's own error, 1e-10 of delta in test_closed_loop, is far below the margin)
    assert np.all(off <= d / wn ** 2 + 1e-9), (off, d / wn ** 2)


def test_friction_key_refusals(tmp_path, capfd):
    """Negative friction, a wrong count, friction with motors or under a law that does not
    compensate it: one line naming the file and the key, exit 2."""
    def run(change, key, words, example="ur5_friction"):
        d = yaml.safe_load((EXAMPLES / f"{example}.yaml").read_text())
        change(d)
        p = tmp_path / "bad.yaml"
        p.write_text(yaml.safe_dump(d))
        one_line(*cli(capfd, "verify", p), p, key, words)

    run(lambda d: d["arms"][0]["friction"].update(coulomb=-1.0), "arms[0].friction.coulomb", "got -1")
    run(lambda d: d["arms"][0]["friction"].update(viscous=[1.0, 2.0]), "arms[0].friction.viscous", "6")
    run(lambda d: d["arms"][0]["friction"].update(stiction=1.0), "arms[0].friction.stiction",
        "unknown key; expected one of viscous, coulomb")
    run(lambda d: d["arms"][1].update(friction={"coulomb": 1.0}), "arms[1].friction",
        "controller.formulation variable_structure does not compensate joint friction", "two_puma560_slide")
    run(lambda d: d["arms"][0].update(motors={"gear": 50, "rotor_inertia": 1e-4}, joint_stiffness=1e4),
        "arms[0].friction", "no friction with motors or joint_stiffness")


def test_mujoco_plant_refuses_the_friction_it_does_not_model():
    """MuJoCo's joint friction is a dry-friction constraint, not the smoothed model: refused."""
    from mac.harness.mujoco_plant import unsupported

    system = mac.load_system(EXAMPLES / "ur5_friction.yaml")
    assert unsupported(system)[0] == "arms[0].friction"
