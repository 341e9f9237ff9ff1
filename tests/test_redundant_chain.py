"""Redundant closed chains (issue 14): arms with more joints than the object has
coordinates, the extra mobility the chain's self-motion, damped in each arm's null space."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import mac
from mac.describe import DescribeError, mobility
from mac.harness.plants.closed_chain import HINGE_POINT
from mac.harness.simulate import ClosedChainPlant, run_scenario, scenario_reference, simulate

from conftest import EXAMPLES, no_lq, with_options
from ref_zoh import assert_within_hold_bounds, closed_chain_states, half_step_run, hold_bounds, internal_bounds
from rk4_order import rk4_response

PANDAS = EXAMPLES / "two_panda.yaml"


_no_lq, _with = no_lq, with_options


def self_motion(system, model, q, qd):
    """Per arm, |N_i theta_i'| (rad/s) with N_i = I - J_i^+ J_i of the tip Jacobian: the part
    of the joint rates that does not move the hand (mac.model.self_motion, checked here
    against numpy's pseudo-inverse of the Pinocchio-checked Jacobian once per call)."""
    from mac.model import self_motion as sm

    out = sm(model, q, qd)
    a = system.arms[0]
    J, _ = model.jacobian(q, qd, a.name)
    ref = np.linalg.norm((np.eye(a.nq) - np.linalg.pinv(J) @ J) @ qd[model.arm_slice(a.name)])
    assert abs(out[0] - ref) <= 1e-12 + 1e-9 * ref
    return out


def _self_motion_bounds(system, model, r, sm, t_a):
    """Bounds on the self-motion sm = |N_i theta_i'| (per arm): the law sets N theta'' =
    -k_n N theta' (k_n = null_damping), so d/dt (N theta') = -k_n N theta' + N' theta' with N =
    I - J^+ J moving with the arm: sm' <= -k_n sm + |N' theta'|, a first-order lag of L1 norm
    1 / k_n driven by the excitation |N' theta'| (N' by differences of numpy's pseudo-inverse
    between records).  Returns (max over the run of the excitation / k_n, the bound at the
    end: sm(t_a) exp(-k_n (T - t_a)) + the excitation after t_a / k_n; the held loop decays by
    1 - k_n dt <= exp(-k_n dt) per tick)."""
    kn = system.controller.options.null_damping
    dt = r.t[1] - r.t[0]

    def nulls(q):
        out = []
        for a in system.arms:
            J, _ = model.jacobian(q, np.zeros_like(q), a.name)
            out.append(np.eye(a.nq) - np.linalg.pinv(J) @ J)
        return out
    exc, prev = np.empty(len(r.t) - 1), nulls(r.q[0])
    for k in range(len(r.t) - 1):
        nxt = nulls(r.q[k + 1])
        exc[k] = max(np.linalg.norm((n1 - n0) / dt @ (0.5 * (r.qd[k] + r.qd[k + 1])[model.arm_slice(a.name)]))
                     for a, n0, n1 in zip(system.arms, prev, nxt))
        prev = nxt
    a = int(np.searchsorted(r.t, t_a))
    return exc.max() / kn, sm[a].max() * np.exp(-kn * (r.t[-1] - r.t[a])) + exc[a:].max() / kn


def _rk4_designed(system, delta, t):
    """-delta (1 + wn t) exp(-wn t) as RK4 at 1 ms integrates it: the law linearizes exactly
    at every stage, so its distance from the exact response (9.7e-11 of delta at wn = 10) is
    RK4's own error, computed (tests/rk4_order.py)."""
    wn = system.controller.omega_n
    A = np.array([[0.0, 1.0], [-wn ** 2, -2 * wn]])
    return np.array([rk4_response(A, [-d, 0.0], 1e-3, t) for d in delta]).T


def _closed_state(system, model, rng):
    """A closed state near the simulate: block's object pose: the joint angles by the closure
    IK, the rates of a random object twist nu plus random self-motion N_i s_i per arm.
    Returns (theta, theta', nu, [N_i])."""
    pose = system.simulation.object_pose + rng.normal(0, 0.03, 6)
    th = mac.closure(system, pose, system.simulation.q0, model=model)
    nu = rng.normal(0, 0.5, 6)
    p_o = model.output(th)[:3]
    thd = np.zeros_like(th)
    Ns = []
    for a in system.arms:
        J, _ = model.jacobian(th, thd, a.name)
        r = model.tip_pose(th, a.name)[:3, 3] - p_o
        X = np.eye(6)
        X[:3, 3:] = -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        N = np.eye(a.nq) - np.linalg.pinv(J) @ J
        Ns.append(N)
        thd[model.arm_slice(a.name)] = np.linalg.pinv(J) @ X @ nu + N @ rng.normal(0, 0.5, a.nq)
    return th, thd, nu, Ns


def _object_acceleration(plant, v, R, acc):
    """The object's classical acceleration in world axes from the plant's generalized one
    (the free flyer's local spatial acceleration)."""
    a_o = acc[plant.nth:]
    wl, vl = v[plant.nth + 3:], v[plant.nth:plant.nth + 3]
    return np.r_[R @ (a_o[:3] + np.cross(wl, vl)), R @ a_o[3:]]


def _torque_law(system, model):
    from mac.laws.closed_chain.law import closed_chain_torque

    cc = model.closed_chain
    w = ca.SX.sym("w", 6)
    return ca.Function("tau", [cc.theta, cc.theta_d, w], [closed_chain_torque(cc, system, w)])


def test_mobility_of_two_pandas_and_the_options_it_refuses(system_file):
    system = mac.load_system(PANDAS)
    assert mobility(system.arms, planar=False) == 8          # 6 (1 - 2) + 14
    assert system.controller.options.null_damping == 10.0
    assert mac.build_model(system).closed_chain.redundant
    assert not mac.build_model(mac.load_system(EXAMPLES / "two_puma560.yaml")).closed_chain.redundant
    import yaml
    doc = yaml.safe_load(PANDAS.read_text())
    doc["controller"]["internal_wrench"] = "free"
    p = system_file(doc)
    with pytest.raises(DescribeError, match=r"'free' .* needs a non-redundant chain; this one has mobility 8") as e:
        mac.load_system(p)
    assert e.value.key == "controller.internal_wrench"


def test_redundant_law_against_pinocchio_constraint_dynamics():
    """At closed states with object twist nu and self-motion in both arms, the law's torques
    for a random object acceleration w, applied to Pinocchio's arms + free-floating object
    with 6-D constraints (no Baumgarte), give the object the acceleration w and every arm's
    self-motion N_i theta_i'' = -null_damping N_i theta_i' (000, eq. 12)."""
    system = _with(mac.load_system(PANDAS), null_damping=7.0)
    model = mac.build_model(system)
    law = _torque_law(system, model)
    plant = ClosedChainPlant(system, baumgarte=(0.0, 0.0))
    rng = np.random.default_rng(14)
    for _ in range(3):
        th, thd, nu, Ns = _closed_state(system, model, rng)
        wv = rng.normal(0, 1, 6)
        tau = np.array(law(th, thd, wv)).ravel()
        x, v = plant.initial(th, np.zeros_like(th))
        R = plant.object_pose(x).rotation
        v[:plant.nth] = thd
        v[plant.nth:] = np.r_[R.T @ nu[:3], R.T @ nu[3:]]
        acc = plant.acceleration(x, v, tau)
        np.testing.assert_allclose(_object_acceleration(plant, v, R, acc), wv, rtol=1e-7, atol=1e-7)
        for a, N in zip(system.arms, Ns):
            s = model.arm_slice(a.name)
            np.testing.assert_allclose(N @ acc[s], -7.0 * N @ thd[s], rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("example", ["two_panda.yaml", "two_puma560_hinge.yaml"])
def test_block_form_of_the_redundant_law(example):
    """What the runtime computes (each arm's (J_i J_i') x_i = PX_i w + acc0_i - J_i H_i by LU,
    theta_i'' = J_i' x_i + H_i in u; hinge grasps: the projected grasp inverse, the hinge's
    torque written as 0) equals the symbolic law."""
    from mac.compiler import control_law
    from mac.laws.closed_chain.law import closed_chain_torque

    system = mac.load_system(EXAMPLES / example)
    model = mac.build_model(system)
    cc, law, s = model.closed_chain, control_law(system, model), model.sym
    blk = law.blocks
    k, m = blk.k, len(blk)
    sym_tau = ca.Function("t", [s.q, s.qd, law.w], [closed_chain_torque(cc, system, law.w)])
    parts = ca.Function("p", [s.q, s.qd], [ca.vertcat(*[ca.vec(K) for K in blk.K]),
                                           ca.vertcat(*[ca.vec(P) for P in blk.P]), ca.vertcat(*blk.c), law.aux_val])
    u = ca.Function("u", [s.q, s.qd, law.w, law.aux, blk.x, blk.K_sym, blk.P_sym], [law.U])
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, qd, w = rng.uniform(-1, 1, model.nq), rng.uniform(-1, 1, model.nq), rng.normal(0, 1, k)
        K, P, c, aux = [np.array(v) for v in parts(q, qd)]
        Ks = [K.ravel()[i * k * k:(i + 1) * k * k].reshape((k, k), order="F") for i in range(m)]
        assert all(np.allclose(Ki, Ki.T) for Ki in Ks)    # J J', symmetric positive definite
        x = np.concatenate([np.linalg.solve(Ks[i], P.ravel()[i * k * k:(i + 1) * k * k].reshape((k, k), order="F") @ w
                                            + c.ravel()[i * k:(i + 1) * k]) for i in range(m)])
        tau = np.array(u(q, qd, w, aux, x, K, P)).ravel()
        ref = np.array(sym_tau(q, qd, w)).ravel()
        np.testing.assert_allclose(tau, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


@pytest.mark.exactness("redundant closed chain")
def test_two_pandas_object_error_follows_the_designed_linear_response(tmp_path):
    """As tests/test_closed_chain.py's exactness test: exact Pinocchio plant, LQ off,
    controller at every RK4 stage: e = e0 (1 + wn t) exp(-wn t) as RK4 integrates it, the
    chain closed, the self-motion (excited only through N_i' theta_i') bounded and decaying."""
    system = _no_lq(mac.load_system(PANDAS))
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    sim = system.simulation
    q0 = mac.closure(system, sim.object_pose, sim.q0)
    delta = np.array([0.02, -0.015, 0.01, 0.03, -0.02, 0.025])
    yd, z = sim.object_pose + delta, np.zeros(6)
    r = simulate(ctrl, system, lambda t: (yd, z, z), q0, duration=1.0, dt=1e-3, rate=None)
    off = np.abs(r.e - _rk4_designed(system, delta, r.t)).max(axis=0)
    # what is left (as in tests/test_closed_chain.py): round-off, N eps pi = 7e-13 over N = 1000
    # steps of states up to pi, and the closure's residual, at most 2 drift (the grasp's lever);
    # measured 1.1e-12 .. 9.2e-12 against 1.12e-11 (drift 5.2e-12 m)
    assert np.all(off < 1000 * np.finfo(float).eps * np.pi + 2 * r.drift.max()), (off, r.drift.max())
    # the drift, the integrator's second-order share (the object's free flyer on SE(3), as in
    # tests/test_closed_chain.py's exactness test): 4x less at dt / 2 (measured 4.04)
    half = simulate(ctrl, system, lambda t: (yd, z, z), q0, duration=1.0, dt=5e-4, rate=None)
    assert 3.5 < r.drift.max() / half.drift.max() < 4.5, (r.drift.max(), half.drift.max())
    assert set(r.status.tolist()) == {0}
    model = mac.build_model(system)
    sm = np.array([self_motion(system, model, q, qd) for q, qd in zip(r.q, r.qd)])
    # a first-order lag 1 / k_n of |N' theta'| (_self_motion_bounds): bound 5.0e-3 rad/s,
    # measured 3.3e-3; at 1 s, from 0.5 s: bound 4.7e-5 (the excitation after 0.5 s taken at its
    # largest, while it decays with the motion), measured 3.4e-6 rad/s
    peak, end = _self_motion_bounds(system, model, r, sm, 0.5)
    assert sm.max() < peak and sm[-1].max() < end, (sm.max(), peak, sm[-1].max(), end)


@pytest.mark.parametrize("squeeze", [0.0, 20.0])
def test_two_pandas_track_a_quintic_with_the_commanded_internal_wrench(tmp_path, squeeze):
    """The quintic pose move of simulate: (LQ on, 1 kHz zero-order hold, exact plant): the
    errors of the sampled loop, bounded by the hold's disturbance through the designed loop
    (tests/ref_zoh.py); the internal part of Pinocchio's constraint forces equals
    controller.internal_wrench; the self-motion stays below 1 % of the joint rates and dies out."""
    from scipy.spatial.transform import Rotation

    wrench = {"left": [0, -squeeze, 0, 0, 0, 0], "right": [0, squeeze, 0, 0, 0, 0]}
    system = _with(mac.load_system(PANDAS), internal_wrench={k: np.array(v, float) for k, v in wrench.items()})
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    with closed_chain_states() as states:
        r = run_scenario(ctrl, system)
    model = mac.build_model(system)
    plant = ClosedChainPlant(system)
    # the hold's error through the designed loop (tests/ref_zoh.py), ||h||_1 max |beta dtau|:
    # bounds 1.6e-5 / 2.4e-5 m and 1.2e-4 / 1.7e-4 rad (squeezed); measured 4.3e-6 / 6.3e-6 m
    # and 3.4e-5 / 4.6e-5 rad (3.6x to 3.8x: the sawtooth's mean is half its peak); the final
    # error under the same bound per row (measured at most 0.12 of it)
    assert_within_hold_bounds(system, plant, states, r)
    # the drift is the integrator's, second order (the object's free flyer on SE(3), as in
    # tests/test_closed_chain.py's three-UR5 test): 4x less at dt / 2 (measured 1.3e-10 m at 1 ms)
    half = half_step_run(ctrl, system)
    assert 3.5 < r.drift.max() / half.drift.max() < 4.5, (r.drift.max(), half.drift.max())
    off = np.empty(len(r.t))
    for k in range(len(r.t)):
        R = Rotation.from_euler("ZYX", model.output(r.q[k])[3:]).as_matrix()
        expected = np.concatenate([np.r_[R @ np.array(w[:3]), R @ np.array(w[3:])] for w in wrench.values()])
        off[k] = np.abs(r.internal[k] - expected).max()
    # tests/ref_zoh.py's internal_bounds: |lambda| d / lever where the law computed the torque at
    # the state (bounds 8.4e-9 / 1.7e-8 N, measured 2.2e-9 / 2.3e-9), + 2 |S dtau| at the last
    # record, whose torque is the last tick's (bounds 2.1e-7 / 2.0e-7, measured 1.0e-7 / 8.9e-8)
    fresh, last = internal_bounds(system, plant, states, r.drift.max())
    assert off[:-1].max() < fresh and off[-1] < last, (off[:-1].max(), fresh, off[-1], last)
    # the self-motion, a first-order lag (1 / k_n) of |N' theta'| (_self_motion_bounds): peak
    # bound 8.0e-3 rad/s, measured 3.7e-3 / 6.4e-3 squeezed (the excitation peaks mid-move
    # only); at 2 s its decay from the move's end: bounds 5.9e-7 / 3.1e-6, measured 5.4e-7 /
    # 2.9e-6 rad/s (the held loop's 1 - k_n dt per tick against exp(-k_n dt))
    sm = np.array([self_motion(system, model, q, qd) for q, qd in zip(r.q, r.qd)])
    peak, end = _self_motion_bounds(system, model, r, sm, system.simulation.move_time[1])
    assert sm.max() < peak and sm[-1].max() < end, (sm.max(), peak, sm[-1].max(), end)


def test_baxter_two_arms_exact_and_along_the_quintic(tmp_path):
    """Baxter's two 7-DOF arms (one URDF, two root -> tip chains) holding a box: the exactness
    test (LQ off, e = e0 (1 + wn t) exp(-wn t)) and the quintic move of simulate: with the
    same controller (one build, 10-25 s), the chain closed and the self-motion bounded."""
    system = _no_lq(mac.load_system(EXAMPLES / "baxter.yaml"))
    assert [a.nq for a in system.arms] == [7, 7] and mobility(system.arms, planar=False) == 8
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    sim = system.simulation
    q0 = mac.closure(system, sim.object_pose, sim.q0)
    delta = np.array([0.02, -0.015, 0.01, 0.03, -0.02, 0.025])
    yd, z = sim.object_pose + delta, np.zeros(6)
    r = simulate(ctrl, system, lambda t: (yd, z, z), q0, duration=1.0, dt=1e-3, rate=None)
    off = np.abs(r.e - _rk4_designed(system, delta, r.t)).max(axis=0)
    # round-off and the closure's residual, as for the Pandas: measured 1.3e-12 .. 1.0e-11
    # against 1.13e-11 (drift 5.3e-12 m)
    assert np.all(off < 1000 * np.finfo(float).eps * np.pi + 2 * r.drift.max()), (off, r.drift.max())
    # the drift, the integrator's second-order share: 4x less at dt / 2 (measured 4.04; 5.3e-12
    # m at 1 ms), here and along the quintic below
    half = simulate(ctrl, system, lambda t: (yd, z, z), q0, duration=1.0, dt=5e-4, rate=None)
    assert 3.5 < r.drift.max() / half.drift.max() < 4.5, (r.drift.max(), half.drift.max())
    assert set(r.status.tolist()) == {0}
    model = mac.build_model(system)
    with closed_chain_states() as states:
        r = run_scenario(ctrl, system)
    assert set(r.status.tolist()) == {0}
    half = simulate(ctrl, system, scenario_reference(system, q0), q0, duration=sim.duration, dt=sim.dt / 2,
                    rate=2 * sim.rate)
    assert 3.5 < r.drift.max() / half.drift.max() < 4.5, (r.drift.max(), half.drift.max())  # 3.99; 1.3e-10 m
    # the internal wrench (command 0), tests/ref_zoh.py's internal_bounds: bound 8.4e-9 N where
    # the law computed the torque (measured 1.3e-9), 8.2e-8 at the last record, whose torque is
    # the last tick's (measured 3.7e-8)
    fresh, last = internal_bounds(system, ClosedChainPlant(system), states, r.drift.max())
    off = np.abs(r.internal).max(axis=1)
    assert off[:-1].max() < fresh and off[-1] < last, (off[:-1].max(), fresh, off[-1], last)
    sm = np.array([self_motion(system, model, q, qd) for q, qd in zip(r.q, r.qd)])
    # the self-motion, a first-order lag 1 / k_n of |N' theta'| (_self_motion_bounds): bound
    # 6.0e-3 rad/s, measured 5.7e-3 (the excitation lasts the move); at 2 s, its decay from the
    # move's end: bound 1.9e-6, measured 1.85e-6 rad/s
    peak, end = _self_motion_bounds(system, model, r, sm, sim.move_time[1])
    assert sm.max() < peak and sm[-1].max() < end, (sm.max(), peak, sm[-1].max(), end)


# ----------------------------------------------------------------------------- hinge grasps

HINGE = EXAMPLES / "two_puma560_hinge.yaml"


def test_hinge_grasps_count_and_their_input_errors(system_file):
    """001's two-PUMA chain with a passive joint at each grasp: 6 (14 - 1) - 5 * 14 = 8; each
    hinge is its arm's last joint (passive, massless); bad hinges are one-line errors."""
    import yaml

    system = mac.load_system(HINGE)
    assert mobility(system.arms, planar=False) == 8
    assert [a.nq for a in system.arms] == [7, 7] and system.nq == 14
    assert [jt.passive for jt in system.arms[0].joints] == [False] * 6 + [True]
    np.testing.assert_allclose(system.object.hinges["left"], [1, 0, 0])
    doc = yaml.safe_load(HINGE.read_text())
    bad = [({"axis": [0, 0, 0]}, "object.grasps.left.joint.axis", "expected a non-zero axis"),
           ({"axis": [0, 1]}, "object.grasps.left.joint.axis", "list of 3 numbers"),
           ({"axle": [1, 0, 0]}, "object.grasps.left.joint", "axle")]
    for joint, key, words in bad:
        d = yaml.safe_load(HINGE.read_text())
        d["object"]["grasps"]["left"]["joint"] = joint
        with pytest.raises(DescribeError) as e:
            mac.load_system(system_file(d))
        assert e.value.key.startswith(key) and words in str(e.value), str(e.value)
    # both axes on the grasp line (tool z, the box's y): the box spins with the arms at rest
    d = yaml.safe_load(HINGE.read_text())
    for g in d["object"]["grasps"].values():
        g["joint"] = {"axis": [0, 0, 1]}
    with pytest.raises(DescribeError, match="free to turn with every arm at rest") as e:
        mac.load_system(system_file(d))
    # a commanded internal wrench with a moment about a hinge axis (the box's x)
    doc["controller"]["internal_wrench"] = {"left": [0, -5, 0, 1, 0, 0], "right": [0, 5, 0, -1, 0, 0]}
    with pytest.raises(DescribeError, match="no moment about the hinge axis") as e:
        mac.load_system(system_file(doc))
    assert e.value.key == "controller.internal_wrench.left"


def test_hinge_law_against_pinocchio_5d_constraints():
    """At closed states with object twist and self-motion, the law's torques for a random
    object acceleration w give the hinges zero torque, and Pinocchio's arms + free object
    held by two 3-D point constraints on each hinge axis (no hinge joint) give the object
    exactly w; the plant's hinge angles and rates are the controller's."""
    system = mac.load_system(HINGE)
    model = mac.build_model(system)
    law = _torque_law(system, model)
    plant = ClosedChainPlant(system, baumgarte=(0.0, 0.0))
    rng = np.random.default_rng(32)
    for _ in range(3):
        th, thd, nu, _ = _closed_state(system, model, rng)
        wv = rng.normal(0, 1, 6)
        tau = np.array(law(th, thd, wv)).ravel()
        assert abs(tau[6]) < 1e-10 * np.abs(tau).max() and abs(tau[13]) < 1e-10 * np.abs(tau).max()
        x, v = plant.initial(th, np.zeros_like(th))
        assert plant.drift(x) < 1e-12
        R = plant.object_pose(x).rotation
        v[:plant.nth] = thd[plant._act]
        v[plant.nth:] = np.r_[R.T @ nu[:3], R.T @ nu[3:]]
        q_p, qd_p = plant.joints(x, v)
        np.testing.assert_allclose(q_p, th, atol=1e-12)
        np.testing.assert_allclose(qd_p, thd, atol=1e-12)
        acc = plant.acceleration(x, v, tau)
        np.testing.assert_allclose(_object_acceleration(plant, v, R, acc), wv, rtol=1e-7, atol=1e-7)


@pytest.mark.slow
def test_hinge_chain_is_exact_and_tracks_the_quintic(tmp_path):
    """001's chain: the exactness test (LQ off; wn = 20: e = e0 (1 + wn t) exp(-wn t) as RK4
    integrates it) and the quintic move (LQ on, 1 kHz) on the plant with 5-D hinge
    constraints: the hinges' torques exactly 0, the chain closed, the internal wrench at its
    command (0), the self-motion bounded."""
    base = mac.load_system(HINGE)
    system = _no_lq(base)
    ctrl = mac.compile(system, tmp_path / "nolq", log=lambda m: None)
    sim = system.simulation
    q0 = mac.closure(system, sim.object_pose, sim.q0)
    delta = np.array([0.02, -0.015, 0.01, 0.03, -0.02, 0.025])
    yd, z = sim.object_pose + delta, np.zeros(6)
    r = simulate(ctrl, system, lambda t: (yd, z, z), q0, duration=1.0, dt=1e-3, rate=None)
    # against the response as RK4 integrates it (RK4's own error 1.6e-9 of delta at wn = 20):
    # round-off, N eps pi, and the closure's residual.  A hinge is held at two points
    # HINGE_POINT = 0.1 m apart on its axis, each off by at most the drift d, so the object can
    # turn off the hinge's axis by 2 d / 0.1 against the arms (and the controller reads the
    # object through arm 0's hinge): angles 20 d, positions d + 0.15 m (the grasps' lever) x 20 d
    # = 4 d; measured 0.18 d .. 0.65 d (positions) and 1.5 d .. 2.5 d (angles), d = 3e-11 m
    # (the previous bound, 1e-7 of delta from the exact response, was not derived)
    off = np.abs(r.e - _rk4_designed(system, delta, r.t)).max(axis=0)
    d = r.drift.max()
    bound = 1000 * np.finfo(float).eps * np.pi + np.where(r.angles, 2 * d / HINGE_POINT, 4 * d)
    assert np.all(off < bound), (off, d)
    # (d < 1e-9 m only guards that the bound above, which scales with d, stays meaningful: the
    # drift's size is the integrator's, checked by its dt / 2 scaling on the quintic below)
    assert d < 1e-9 and set(r.status.tolist()) == {0}
    assert np.all(r.tau[:, [6, 13]] == 0)
    ctrl = mac.compile(base, tmp_path / "lq", log=lambda m: None)
    with closed_chain_states() as states:
        r = run_scenario(ctrl, base)
    model = mac.build_model(base)
    plant = ClosedChainPlant(base)
    assert set(r.status.tolist()) == {0}
    # the hold through the designed loop (tests/ref_zoh.py): bounds 3.0e-6 m, 7.8e-6 rad;
    # measured 2.2e-7 m (14x: the peak torque rate, at the quintic's ends, does not last the LQ
    # loop's slow pole), 1.7e-6 rad (4.7x); the final error at most 0.11 of the same bound
    pos, ang, rows = hold_bounds(base, plant, states)
    assert r.max_position_error() < pos, (r.max_position_error(), pos)
    assert r.max_orientation_error() < ang, (r.max_orientation_error(), ang)
    assert np.all(np.abs(r.e[-1]) < rows), (np.abs(r.e[-1]), rows)
    # the drift, the integrator's second-order share (the object's free flyer on SE(3), as in
    # tests/test_closed_chain.py's three-UR5 test): 4x less at dt / 2 (measured 4.00; 1.3e-10 m)
    half = simulate(ctrl, base, scenario_reference(base, q0), q0, duration=base.simulation.duration,
                    dt=base.simulation.dt / 2, rate=2 * base.simulation.rate)
    assert 3.5 < r.drift.max() / half.drift.max() < 4.5, (r.drift.max(), half.drift.max())
    # the internal wrench (command 0), tests/ref_zoh.py's internal_bounds with the hinges' turn
    # 2 d / HINGE_POINT: bounds 5.4e-8 N where the law computed the torque (measured 2.1e-9: the
    # turn is off the hinges' axes, which carry no moment) and 5.7e-8 at the last record, whose
    # torque is the last tick's (measured 1.4e-9)
    fresh, last = internal_bounds(base, plant, states, r.drift.max())
    off = np.abs(r.internal).max(axis=1)
    assert off[:-1].max() < fresh and off[-1] < last, (off[:-1].max(), fresh, off[-1], last)
    # the self-motion, a first-order lag 1 / k_n of |N' theta'| (_self_motion_bounds): bound
    # 1.42e-2 rad/s, measured 1.34e-2 (the excitation lasts the move, 15 lags: the L1 bound is
    # nearly reached); at 2 s its decay from the move's end: bound 1.95e-6, measured 1.90e-6
    sm = np.array([self_motion(base, model, q, qd) for q, qd in zip(r.q, r.qd)])
    peak, end = _self_motion_bounds(base, model, r, sm, base.simulation.move_time[1])
    assert sm.max() < peak and sm[-1].max() < end, (sm.max(), peak, sm[-1].max(), end)


@pytest.mark.parametrize("example, digest", [
    ("two_puma560.yaml", "217c462dd7ac4807eda78535eef00d54b7a2eab36fcdacda4b8ae9c61be48057"),
    ("two_ur5.yaml", "973af4bfe14176271788c57f95fd38743678cf0faa633a93714b8ef9b9c9f45d"),
    ("two_planar3.yaml", "e69f906038345439ecb4a8f8c231f298f5c204da72c788cbe288ab86dafa0324"),
])
def test_rigid_chains_keep_their_digest(example, digest):
    """The fields issue 14 added (object.hinges, Joint.passive, the chain's null_damping) stay
    out of a rigid chain's digest at their defaults, so its generated C is byte-identical to
    what it was before (the digest is in every generated file's first line)."""
    assert mac.load_system(EXAMPLES / example).digest == digest
