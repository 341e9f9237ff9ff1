"""002 Theorem 1's reaching time (eq. 26-28; mac.laws.variable_structure.reaching): the bound
against the formula written out here from Pinocchio's closed chain (tests/asm_reference.py),
the simulated s(t) on the exact surface plant against the bound, and the compile-time warning
where epsilon = 0 leaves no finite reaching time."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import mac
from mac.model import closure

ROOT = Path(__file__).resolve().parents[1]
CIRCLE = ROOT / "examples" / "two_planar3_circle.yaml"
OFFSET = [0.02, 0.01, 20.0]  # 2 cm along the arc, 10 mrad of yaw, 20 N: s_p(0) = -lambda offset


def _system(tmp_path, epsilon=50.0, boundary=0.02, perfect=True, **sim):
    """002's ring with a start error (OFFSET), no move, and a thin reaching law; `perfect`: the
    plant's object the model's (no modelling error, so that eq. 32 holds with bounds = 0)."""
    doc = yaml.safe_load(CIRCLE.read_text())
    doc["simulate"].update(offset=OFFSET, move=[0, 0, 0], duration=0.6)
    doc["simulate"].update(sim)
    doc["simulate"].pop("window")
    if perfect:
        doc["simulate"].pop("plant")
    doc["controller"]["sliding"].update(epsilon=[epsilon] * 3, boundary=[boundary, boundary, 0.005])
    p = tmp_path / "reach.yaml"
    p.write_text(yaml.safe_dump(doc))
    return mac.load_system(p)


def _bound(system):
    from mac.laws import formulation
    from mac.laws.variable_structure.reaching import start_bound

    model = mac.build_model(system)
    return start_bound(system, model, formulation(system).build(system, model))


def test_the_reaching_time_is_002_eq_26(tmp_path):
    """t_max, c3, c4 and V0 against 002 eq. 26-27 written out: H = J_r^-T D J_r^-1 from
    Pinocchio's chain (not mac's model), s0 = [0; -lambda offset] by hand (the start at rest,
    the quintic's rate 0 at t = 0, the force at its reference)."""
    from asm_reference import Reference

    system = _system(tmp_path)
    b = _bound(system)
    q0 = closure(system, system.simulation.object_pose, system.simulation.q0)
    D, _, _, _, _, Jr = Reference(system).numbers(q0, np.zeros_like(q0))[:6]
    Ji = np.linalg.inv(Jr)
    H = Ji.T @ D @ Ji
    lam = np.linalg.eigvalsh(H)
    s0 = np.r_[0.0, -20.0 * OFFSET[0], -20.0 * OFFSET[1]]  # paper order (s_f, s_p): lambda 20
    V0 = 0.5 * s0 @ H @ s0
    c3 = 2 * 1000.0 / lam[-1]       # min R = 1000
    c4 = 50.0 * np.sqrt(2 / lam[-1])  # epsilon = 50 in every channel
    t_max = 2 / c3 * np.log(1 + c3 / c4 * np.sqrt(V0))
    # round-off: the two chains' matrices agree to ~1e-12 relative (test_surface_plant.py)
    assert np.allclose(b.s0, s0, atol=1e-12)
    assert np.isclose(b.V0, V0, rtol=1e-10) and np.isclose(b.c3, c3, rtol=1e-10) and np.isclose(b.c4, c4, rtol=1e-10)
    assert np.isclose(b.t_max, t_max, rtol=1e-10), (b.t_max, t_max)
    # eq. 28 at 0 is the start's |s| bound sqrt(2 V0 / k'_r) >= |s0|, and 0 from t_max on
    assert np.isclose(b.envelope(0.0), np.sqrt(2 * V0 / lam[0]), rtol=1e-10)
    assert b.envelope(0.0) >= np.linalg.norm(s0) and b.envelope(b.t_max) == 0.0
    # mac simulate's report prints it
    from mac.harness.lawharness import harness_of

    lines = harness_of(system).report_lines(system, None)
    assert len(lines) == 1 and f"t_max = {t_max:.3g} s" in lines[0], lines


def test_the_limits_of_the_bound():
    """R = 0: t_max = 2 sqrt(V0) / c4 (eq. 33 with c3 -> 0); epsilon = 0: no finite time."""
    from mac.laws.variable_structure.reaching import reaching_bound

    H, s0 = np.diag([2.0, 8.0]), np.array([1.0, 0.5])
    V0 = 0.5 * (2 * 1 + 8 * 0.25)  # 2
    b = reaching_bound([0, 0], [3, 4], H, s0)
    assert np.isclose(b.t_max, 2 * np.sqrt(V0) / (3 * np.sqrt(2 / 8)), rtol=1e-14)
    assert math.isinf(reaching_bound([5, 5], [0, 1], H, s0).t_max)
    # small c3: the log form tends to the linear one
    assert np.isclose(reaching_bound([1e-9, 1e-9], [3, 4], H, s0).t_max, b.t_max, rtol=1e-8)


@pytest.mark.slow
def test_the_simulated_s_reaches_its_layer_within_the_bound(tmp_path):
    """On the exact surface plant (the model's object, so bounds = 0 covers the modelling
    error): |s(t)| stays below eq. 28's envelope until s is inside its boundary layer, and it
    gets there no later than t_max.  s_p from the law's diagnostic at the recorded state, s_f =
    K1 times the controller's own recorded integral."""
    from mac.harness.simulate import scenario_reference, simulate
    from mac.laws.variable_structure.harness import switching

    system = _system(tmp_path)
    b = _bound(system)
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    q0 = closure(system, system.simulation.object_pose, system.simulation.q0)
    ref = scenario_reference(system, q0)
    sim = system.simulation
    r = simulate(ctrl, system, ref, q0, duration=sim.duration, dt=sim.dt, rate=sim.rate)
    s = switching(system, r, ref)
    s[:, 0] = 0.01 * r.state[:, 0]  # K1 = 0.01
    inside = np.all(np.abs(s) <= b.boundary, axis=1)
    assert inside.any()
    t_in = r.t[np.argmax(inside)]
    assert t_in <= b.t_max, (t_in, b.t_max)   # measured 0.17 s against 0.386 s
    before = r.t < t_in
    assert np.all(np.linalg.norm(s[before], axis=1) <= b.envelope(r.t[before])), "eq. 28"
    assert np.all(inside[r.t >= t_in]), "s stays in its layer"


def test_epsilon_0_warns_of_no_finite_reaching_time(tmp_path):
    """epsilon = 0 in a channel: the compile warns at controller.sliding.epsilon (the law
    still closes: R s alone decays exponentially; 002 eq. 26 needs epsilon > 0)."""
    system = _system(tmp_path, epsilon=0.0)
    msgs = []
    mac.compile(system, tmp_path / "out", build=False, log=msgs.append)
    warn = [m for m in msgs if m.startswith("warning: controller.sliding.epsilon")]
    assert len(warn) == 1 and "no finite reaching time" in warn[0] and "0 at f_n, " in warn[0], msgs
    # s0 = 0 (no start error) warns all the same: a disturbance can take s out of its layer
    system = _system(tmp_path, epsilon=0.0, offset=[0, 0, 20])
    msgs = []
    mac.compile(system, tmp_path / "out2", build=False, log=msgs.append)
    assert len([m for m in msgs if m.startswith("warning: controller.sliding.epsilon")]) == 1, msgs


def test_the_plant_objects_error_beyond_bounds_warns(tmp_path):
    """002's ring as printed (the plant's object 40 kg, the model's 20 kg, bounds 0): at the
    start (0, 1) the extra 20 kg weighs along the normal grad Phi = +y, so eq. 32's error is
    Delta G_r = [20 g, 0, 0] (f_n channel first; J_r^-T Delta G by hand: dPhi/dy = 1 there and
    the object's weight has no arc or yaw component at the top of the ring).  The compile warns
    at controller.sliding.bounds; bounds of 200 N on f_n cover it and the warning goes."""
    import dataclasses

    system = mac.load_system(CIRCLE)
    b = _bound(system)
    assert np.allclose(b.error, [20 * 9.81, 0, 0], rtol=1e-12, atol=1e-9), b.error
    assert list(b.uncovered()) == [0]
    msgs = []
    mac.compile(system, tmp_path / "a", build=False, log=msgs.append)
    warn = [m for m in msgs if m.startswith("warning: controller.sliding.bounds")]
    assert len(warn) == 1 and "f_n 196" in warn[0] and "at f_n:" in warn[0], msgs
    o = system.controller.options
    sliding = {**o.sliding, "bounds": np.array([0.0, 0.0, 200.0])}  # output order: f_n last
    covered = dataclasses.replace(system, controller=dataclasses.replace(
        system.controller, options=dataclasses.replace(o, sliding=sliding)))
    msgs = []
    mac.compile(covered, tmp_path / "b", build=False, log=msgs.append)
    assert not [m for m in msgs if "sliding.bounds" in m], msgs
