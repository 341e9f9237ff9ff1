"""Several arms holding one object as a closed chain (seed 000, section 3; seed 002)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import mac
from mac.describe import DescribeError, mobility
from mac.harness.simulate import ClosedChainPlant, run_scenario, simulate

from conftest import EXAMPLES, damped_solve, no_lq, with_options
from refsolve import condition_estimate
from ref_zoh import assert_within_hold_bounds, closed_chain_states, half_step_run, hold_bounds, internal_bounds
from rk4_order import rk4_response

TWO = EXAMPLES / "two_puma560.yaml"


_no_lq, _with = no_lq, with_options


def test_mobility_by_kutzbach_gruebler():
    two = mac.load_system(TWO)
    assert mobility(two.arms, planar=False) == 6          # 001: two 6-link arms and an object
    assert mobility(mac.load_system(EXAMPLES / "three_ur5.yaml").arms, planar=False) == 6
    assert mobility(mac.load_system(EXAMPLES / "two_planar3.yaml").arms, planar=True) == 3


def test_closed_chain_input_errors(system_file):
    base = {"name": "cc", "arms": [{"name": "l", "dh": "puma560", "base": {"xyz": [0, 0.5, 0]}},
                                   {"name": "r", "dh": "planar3", "base": {"xyz": [0, -0.5, 0]}}],
            "object": {"mass": 1, "inertia": [0.1, 0.1, 0.1], "grasps": {"l": {}, "r": {}}},
            "controller": {"formulation": "closed_chain"}}
    with pytest.raises(DescribeError, match=r"mobility 3 \(Kutzbach-Grubler: 6\(1 - 2\) \+ 9 joints\)") as e:
        mac.load_system(system_file(base))
    assert e.value.key == "arms"
    base["arms"][1]["dh"] = "puma560"
    base["controller"]["internal_wrench"] = {"l": [0, -10, 0, 0, 0, 0], "r": [0, 9, 0, 0, 0, 0]}
    with pytest.raises(DescribeError, match="they sum to") as e:
        mac.load_system(system_file(base))
    assert e.value.key == "controller.internal_wrench"
    base["controller"]["internal_wrench"] = "free"
    base["controller"]["load_weights"] = [1, 2, 3]
    with pytest.raises(DescribeError, match="list of 12 numbers") as e:
        mac.load_system(system_file(base))
    assert e.value.key == "controller.load_weights"


def test_closure_places_every_tip_on_its_grasp():
    system = mac.load_system(TWO)
    model = mac.build_model(system)
    pose = np.array([0.5, 0.05, -0.1, 0.2, -0.1, 0.15])
    q = mac.closure(system, pose, system.simulation.q0, model=model)
    np.testing.assert_allclose(model.output(q), pose, atol=1e-12)  # the object pose, through arm 0
    T_o = np.eye(4)
    from scipy.spatial.transform import Rotation
    T_o[:3, :3], T_o[:3, 3] = Rotation.from_euler("ZYX", pose[3:]).as_matrix(), pose[:3]
    for a in system.arms:
        np.testing.assert_allclose(model.tip_pose(q, a.name), T_o @ system.object.grasps[a.name], atol=1e-12)


@pytest.mark.parametrize("example, delta, friction", [
    ("two_puma560.yaml", [0.02, -0.015, 0.01, 0.03, -0.02, 0.025], None),
    ("two_planar3.yaml", [0.02, -0.015, 0.03], None),
    # every joint with viscous and Coulomb friction (arms[].friction), in the law and the plant
    ("two_planar3.yaml", [0.02, -0.015, 0.03], ([0.3, 0.2, 0.1], [0.5, 0.3, 0.2])),
    ("three_ur5.yaml", [0.02, -0.015, 0.01, 0.03, -0.02, 0.025], None),
])
@pytest.mark.exactness("closed_chain")
def test_object_error_follows_the_designed_linear_response(tmp_path, example, delta, friction):
    """Exact plant (arms + free-floating object + 6-D constraints), LQ off, controller at every
    RK4 stage: the object pose error is e0 (1 + wn t) exp(-wn t); the chain stays closed."""
    system = _no_lq(mac.load_system(EXAMPLES / example))
    if friction is not None:
        system = dataclasses.replace(system, arms=tuple(
            dataclasses.replace(a, friction=tuple(np.array(f, float) for f in friction)) for a in system.arms))
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    sim = system.simulation
    q0 = mac.closure(system, sim.object_pose, sim.q0)
    delta = np.array(delta)
    yd, z = sim.object_pose + delta, np.zeros(len(delta))
    r = simulate(ctrl, system, lambda t: (yd, z, z), q0, duration=1.0, dt=1e-3, rate=None)
    wn = system.controller.omega_n
    # the designed response as RK4 at 1 ms integrates it (the law linearizes exactly at every
    # stage): its distance from e^{At} e0 is the integrator's error (computed: 9.7e-11 of e0;
    # the run's from the exact response, 2e-10 to 3.6e-10, is that and the plant's round-off)
    A = np.array([[0.0, 1.0], [-wn ** 2, -2 * wn]])
    rk4 = np.array([rk4_response(A, [-d, 0.0], 1e-3, r.t) for d in delta]).T
    # what is left: round-off, at most one rounding (eps) per step of states up to pi (rad, m)
    # over N = 1000 steps (N eps pi = 7e-13), and the closure's residual: the plant's y is its
    # free-flying object, the law's arm 0's tip times the grasp inverse, apart by the grasp's
    # residual (r.drift, its translation: 6e-12 to 3e-11 m here); measured off = 1.6e-12 to
    # 4.9e-11 (m, rad), at most 1.6 drift (the translation's residual bounds the rotation's
    # only through the grasp's lever, so the bound is 2 drift; RK4 alone would leave 1e-12)
    off = np.abs(r.e - rk4).max(axis=0)
    assert np.all(off < 1000 * np.finfo(float).eps * np.pi + 2 * r.drift.max()), (off, r.drift.max())
    # the drift is the integrator's, not the constraint solve's: RK4 moves the object's free
    # flyer by its stages' twists, each taken at its own pose, second order on SE(3) (the arms'
    # joints, a vector space, fourth), so at dt / 2 it falls 4x: measured 3.93, 3.82, 4.07
    # (3.0e-11, 6.7e-12, 6.4e-12 m at 1 ms; the planar pair's start, closed to 8e-13 m, is a
    # floor the Baumgarte terms take out)
    half = simulate(ctrl, system, lambda t: (yd, z, z), q0, duration=1.0, dt=5e-4, rate=None)
    assert 3.5 < r.drift.max() / half.drift.max() < 4.5, (r.drift.max(), half.drift.max())
    assert set(r.status.tolist()) == {0}


@pytest.mark.parametrize("squeeze", [0.0, 25.0])
def test_internal_wrench_in_the_plant_tracks_the_command(tmp_path, squeeze):
    """Along the quintic move (1 kHz), the internal part of the constraint forces measured in
    the Pinocchio plant (the grasp matrix's null space) equals controller.internal_wrench."""
    from scipy.spatial.transform import Rotation

    wrench = {"left": [0, -squeeze, 0, 0, 0, 0.1 * squeeze], "right": [0, squeeze, 0, 0, 0, -0.1 * squeeze]}
    system = _with(mac.load_system(TWO), internal_wrench={k: np.array(v, float) for k, v in wrench.items()})
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    with closed_chain_states() as states:
        r = run_scenario(ctrl, system)
    model = mac.build_model(system)
    off = np.empty(len(r.t))
    for k in range(len(r.t)):
        R = Rotation.from_euler("ZYX", model.output(r.q[k])[3:]).as_matrix()
        expected = np.concatenate([np.r_[R @ np.array(w[:3]), R @ np.array(w[3:])] for w in wrench.values()])
        off[k] = np.abs(r.internal[k] - expected).max()
    # tests/ref_zoh.py's internal_bounds: where the law computed the torque at the state, the
    # chain's closure to its drift d turns the wrenches by up to d / lever, |lambda| d / lever
    # (bound 1.8e-8 / 2.3e-8 N; measured 3.0e-9 both); the last record holds the last tick's
    # torque, + 2 |S dtau| (bound 2.1e-8 / 4.1e-8; measured 1.6e-9 / 9.1e-9 = S dtau)
    plant = ClosedChainPlant(system)
    fresh, last = internal_bounds(system, plant, states, r.drift.max())
    assert off[:-1].max() < fresh and off[-1] < last, (off[:-1].max(), fresh, off[-1], last)
    # the hold's error through the designed loop, ||h||_1 max |beta dtau| (tests/ref_zoh.py):
    # bound 3.0e-6 m, measured 2.2e-7 / 1.3e-7 m (14x / 23x: the sawtooth's mean is half its
    # peak, and the peak torque rate, at the quintic's ends, does not last the LQ loop's slow
    # pole, 1.4 /s, which the L1 bound assumes)
    pos, _, _ = hold_bounds(system, plant, states)
    assert r.max_position_error() < pos, (r.max_position_error(), pos)


def test_free_internal_wrench_gives_the_minimum_weighted_energy_distribution(tmp_path, example_controller):
    """internal_wrench: free -> tau = W^-1 B' (B W^-1 B')^-1 F (002, eq. 37): tau produces the
    same generalized force as the internal-wrench law and W tau lies in range(B')."""
    base = mac.load_system(TWO)
    W = np.array([1, 2, 3, 1, 1, 0.5, 2, 1, 1, 3, 1, 1], float)
    free = _with(base, internal_wrench="free", load_weights=W)
    c_free = mac.compile(free, tmp_path / "free", log=lambda m: None)
    c_int = example_controller(TWO.stem)
    model = mac.build_model(base)
    q = mac.closure(base, base.simulation.object_pose + [0.02, 0, 0.03, 0.1, 0, 0], base.simulation.q0, model=model)
    rng = np.random.default_rng(3)
    # B = J_theta' from Pinocchio-independent pieces: J_theta_i = J_i^-1 X_i (the tip Jacobians)
    p_o = model.output(q)[:3]
    Bs = []
    for a in base.arms:
        J, _ = model.jacobian(q, np.zeros(12), a.name)
        r = model.tip_pose(q, a.name)[:3, 3] - p_o
        X = np.eye(6)
        X[:3, 3:] = -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        Bs.append(np.linalg.solve(J, X).T)
    B = np.hstack(Bs)
    for _ in range(3):
        qd = np.zeros(12)
        yd = model.output(q) + rng.normal(0, 0.01, 6)
        t_free = c_free.step(0.0, q, qd, yd, np.zeros(6), np.zeros(6))
        t_int = c_int.step(0.0, q, qd, yd, np.zeros(6), np.zeros(6))
        np.testing.assert_allclose(B @ t_free, B @ t_int, rtol=1e-9, atol=1e-8)
        # optimality of min tau' W tau s.t. B tau = F: W tau = B' mu for some mu
        mu = np.linalg.lstsq(B.T, W * t_free, rcond=None)[0]
        np.testing.assert_allclose(B.T @ mu, W * t_free, rtol=1e-9, atol=1e-8)
        assert np.sum(W * t_free ** 2) <= np.sum(W * t_int ** 2) + 1e-9


def test_three_arms_track_a_quintic(tmp_path):
    """Three UR5 and a plate, exact plant, LQ on, 1 kHz zero-order hold along the quintic.
    The errors are those of the sampled loop, bounded by the hold's disturbance through the
    designed error dynamics (tests/ref_zoh.py); the internal wrench (command 0) by the
    chain's closure and the last record's held torque; the drift as in the exactness test."""
    system = mac.load_system(EXAMPLES / "three_ur5.yaml")
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    with closed_chain_states() as states:
        r = run_scenario(ctrl, system)
    plant = ClosedChainPlant(system)
    # sup |e| <= ||h||_1 max |beta dtau| (||h||_1 = 1 / (k1 + K1) = 7.1e-3 s^2, the LQ loop's
    # real poles): bounds 1.6e-5 m, 3.2e-5 rad; measured 2.3e-6 m, 8.3e-6 rad (7x, 3.9x: the
    # sawtooth's mean is half its peak, and the peak torque rate does not last the slow pole's
    # 0.7 s); the final error under the same bound (measured 2.1e-6, the slow pole's tail)
    assert_within_hold_bounds(system, plant, states, r)
    # the drift is the integrator's: RK4 moves the object's free flyer by its stages' twists,
    # each taken at its own pose, which is second order on SE(3) (the arms' joints, a vector
    # space, fourth): at dt / 2 it falls 4x (measured 4.01; 1.5e-10 m at 1 ms) while the hold's
    # error falls 2x (first order; measured 1.98)
    half = half_step_run(ctrl, system)
    assert 3.5 < r.drift.max() / half.drift.max() < 4.5, (r.drift.max(), half.drift.max())
    assert 1.8 < r.max_position_error() / half.max_position_error() < 2.2
    # internal wrench command 0 (none given): |lambda| d / lever where the torque is the law's
    # at the state (bound 5e-9, measured 3.9e-9 N), + 2 |S dtau| at the last record, whose
    # torque is the last tick's (bound 2.4e-7, measured 1.16e-7 N = S dtau)
    fresh, last = internal_bounds(system, plant, states, r.drift.max())
    off = np.abs(r.internal).max(axis=1)
    assert off[:-1].max() < fresh and off[-1] < last, (off[:-1].max(), fresh, off[-1], last)


@pytest.mark.slow
def test_lq_loop_halves_the_object_error_under_parameter_errors(tmp_path, example_controller):
    system = mac.load_system(TWO)
    with_lq = example_controller(TWO.stem)
    without = mac.compile(_no_lq(system), tmp_path / "nolq", log=lambda m: None)
    for p in (-0.1, 0.2, 0.3):
        a = run_scenario(with_lq, system, p).max_position_error()
        b = run_scenario(without, _no_lq(system), p).max_position_error()
        assert a <= 0.5 * b, (p, a, b)


@pytest.mark.parametrize("example", ["two_puma560.yaml", "three_ur5.yaml"])
def test_closed_chain_dynamics_against_pinocchio_constraint_dynamics(example):
    """D nu' + E = B tau (000, eq. 5-7) against Pinocchio's constrained forward dynamics of
    the arms + free-floating object at closed states with consistent rates and random torques."""
    import casadi as ca

    system = mac.load_system(EXAMPLES / example)
    model = mac.build_model(system)
    cc = model.closed_chain
    f = ca.Function("cc", [cc.theta, cc.theta_d], [cc.D, cc.E, cc.B, ca.vertcat(*cc.J_theta)])
    plant = ClosedChainPlant(system, baumgarte=(0.0, 0.0))
    rng = np.random.default_rng(2)
    for _ in range(3):
        pose = system.simulation.object_pose + rng.normal(0, 0.03, 6)
        th = mac.closure(system, pose, system.simulation.q0, model=model)
        nu = rng.normal(0, 0.5, 6)
        Jth = np.array(f(th, np.zeros_like(th))[3])
        thd = Jth @ nu
        D, E, B, _ = [np.array(v) for v in f(th, thd)]
        tau = rng.normal(0, 20, th.size)
        model_acc = np.linalg.solve(D, B @ tau - E.ravel())
        x, v = plant.initial(th, np.zeros_like(th))
        R = plant.object_pose(x).rotation
        v[:plant.nth] = thd
        v[plant.nth:] = np.r_[R.T @ nu[:3], R.T @ nu[3:]]
        a = plant.acceleration(x, v, tau)[plant.nth:]
        wl, vl = v[plant.nth + 3:], v[plant.nth:plant.nth + 3]
        pin_acc = np.r_[R @ (a[:3] + np.cross(wl, vl)), R @ a[3:]]  # classical, world axes
        np.testing.assert_allclose(model_acc, pin_acc, rtol=1e-7, atol=1e-7 * np.abs(pin_acc).max())


@pytest.mark.parametrize("example", ["two_puma560.yaml", "three_ur5.yaml", "two_planar3.yaml"])
def test_block_form_of_the_internal_wrench_law(example):
    """What the runtime computes (each arm's K_i x_i = P_i w + c_i solved numerically, the
    grasp's (G G')^-1 in closed form, A^-1 = blockdiag(I, E)) equals the symbolic law."""
    import casadi as ca

    from mac.compiler import control_law
    from mac.laws.closed_chain.law import closed_chain_torque, grasp_inverse

    system = mac.load_system(EXAMPLES / example)
    model = mac.build_model(system)
    cc, law, s = model.closed_chain, control_law(system, model), model.sym
    blk = law.blocks
    k, m = blk.k, len(blk)
    sym_tau = ca.Function("t", [s.q, s.qd, law.w], [closed_chain_torque(cc, system, law.w)])
    parts = ca.Function("p", [s.q, s.qd], [ca.vertcat(*[ca.vec(K) for K in blk.K]), ca.vertcat(*[ca.vec(P) for P in blk.P]),
                                           ca.vertcat(*blk.c), law.aux_val, grasp_inverse(cc), cc.G, law.A, law.A_inv])
    u = ca.Function("u", [s.q, s.qd, law.w, law.aux, blk.x, blk.K_sym, blk.P_sym], [law.U])
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, qd, w = rng.uniform(-1, 1, model.nq), rng.uniform(-1, 1, model.nq), rng.normal(0, 1, k)
        K, P, c, aux, Gi, G, A, Ai = [np.array(v) for v in parts(q, qd)]
        np.testing.assert_allclose(Gi, np.linalg.inv(G @ G.T), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(Ai @ A, np.eye(k), atol=1e-10)
        x = np.concatenate([np.linalg.solve(K.ravel()[i * k * k:(i + 1) * k * k].reshape((k, k), order="F"),
                                            P.ravel()[i * k * k:(i + 1) * k * k].reshape((k, k), order="F") @ w
                                            + c.ravel()[i * k:(i + 1) * k]) for i in range(m)])
        tau = np.array(u(q, qd, w, aux, x, K, P)).ravel()
        ref = np.array(sym_tau(q, qd, w)).ravel()
        np.testing.assert_allclose(tau, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def _reference_step(system, model, q, qd, yd, eps):
    """What the runtime's step computes, redone in numpy from the law's CasADi functions:
    w from A^-1 (or damped A when cos(pitch) < eps), each arm's block by LU (or damped),
    then u.  Returns (tau, number of damped solves)."""
    import casadi as ca

    from mac.compiler import control_law
    from mac.design import design_channel

    law, s = control_law(system, model), model.sym
    blk = law.blocks
    lin = ca.Function("lin", [s.q, s.qd], [law.A, law.A_inv, law.A_cond, law.b, law.z, law.aux_val,
                                           *blk.K, *blk.P, *blk.c])
    u = ca.Function("u", [s.q, s.qd, law.w, law.aux, blk.x, blk.K_sym, blk.P_sym], [law.U])
    m = len(blk)
    vals = [np.array(v) for v in lin(q, qd)]
    A, Ai, Ac, b, z, aux = vals[0], vals[1], float(vals[2].ravel()[0]), vals[3].ravel(), vals[4].ravel(), vals[5]
    Ks, Ps, cs = vals[6:6 + m], vals[6 + m:6 + 2 * m], vals[6 + 2 * m:]
    c = system.controller
    ch = design_channel(2, c.zeta, c.omega_n, c.lq)
    K1, K2 = ch.k[0] + ch.gain_at(0.0)[0], ch.k[1] + ch.gain_at(0.0)[1]
    e, ed = z[0::2] - yd, z[1::2]
    e[3:] = (e[3:] + np.pi) % (2 * np.pi) - np.pi
    rhs = -K1 * e - K2 * ed - b
    damped = int(Ac < eps)
    w = damped_solve(A, rhs, Ac, eps) if damped else Ai @ rhs
    xs = []
    for K, P, cc in zip(Ks, Ps, cs):
        r = P @ w + cc.ravel()
        cond = condition_estimate(K)
        damped += cond < eps
        xs.append(damped_solve(K, r, cond, eps) if cond < eps else np.linalg.solve(K, r))
    tau = np.array(u(q, qd, w, aux, np.concatenate(xs), np.concatenate([K.ravel(order="F") for K in Ks]),
                     np.concatenate([P.ravel(order="F") for P in Ps]))).ravel()
    return tau, damped


def test_singular_arm_block_falls_back_to_damped_least_squares(tmp_path):
    """An arm's Jacobian block below the conditioning threshold is solved by damped least
    squares, x_i = K_i' (K_i K_i' + l^2 I)^-1 (P_i w + c_i) with the damping of the decoupling
    solve, and the step says so; the torques match that computation done here in numpy."""
    system = _with(mac.load_system(TWO), singular_threshold=0.9)
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    model = mac.build_model(system)
    q = mac.closure(system, system.simulation.object_pose + [0.02, 0, 0.03, 0.1, 0, 0], system.simulation.q0,
                    model=model)
    qd = np.linspace(-0.2, 0.2, q.size)
    yd = model.output(q) + 0.01
    tau = ctrl.step(0.0, q, qd, yd, np.zeros(6), np.zeros(6))
    ref, damped = _reference_step(system, model, q, qd, yd, 0.9)
    assert damped > 0 and ctrl.last_status == ctrl.status_codes["SINGULAR"]
    np.testing.assert_allclose(tau, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize("real, eps", [("double", 1e-7), ("float", 1e-4)])
def test_object_pitch_singularity_is_reported_and_damped(tmp_path, real, eps):
    """A^-1 = blockdiag(I, E) stays finite at the object's pitch +-90 deg; its conditioning
    estimate cos(pitch) below the threshold (1e-6, float 1e-3) switches to the damped solve
    of A with the singular status, as an LU estimate would (double: against numpy), down to
    the singularity itself (cos(pitch) at round-off)."""
    base = mac.load_system(TWO)
    system = dataclasses.replace(base, codegen=dataclasses.replace(base.codegen, real=real))
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    model = mac.build_model(system)
    threshold = 1e-6 if real == "double" else 1e-3
    for e in (0.3, eps, 0.0):
        pose = np.array(system.simulation.object_pose, float)
        pose[4] = np.pi / 2 - e
        q = mac.closure(system, pose, system.simulation.q0, model=model)
        qd, yd = np.full(model.nq, 0.1), model.output(q) + 0.01
        tau = ctrl.step(0.0, q, qd, yd, np.zeros(6), np.zeros(6))
        assert np.all(np.isfinite(tau))
        if e == 0.3:
            assert ctrl.last_status == 0
            continue
        assert ctrl.last_status & ctrl.status_codes["SINGULAR"]
        if real == "double" and e == eps:
            ref, damped = _reference_step(system, model, q, qd, yd, threshold)
            assert damped >= 1
            np.testing.assert_allclose(tau, ref, rtol=1e-7, atol=1e-7 * np.abs(ref).max())
