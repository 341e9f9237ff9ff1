"""The compiled closed loop (mac.harness.fastsim.simulate_fast) gives simulate()'s results:
the same RK4, hold and records, the plant Pinocchio's C++ instead of its Python bindings
(round-off apart: measured 1e-17 to 9e-15 on q, qd, u over 0.1-1 s runs, at most 0.4 of
N eps (_same); closed chains below).  Builds the C++
loop on first use (a few minutes, cached)."""
from __future__ import annotations

import copy

import numpy as np
import pinocchio as pin
import pytest

import mac
from mac.harness.fastsim import fallback_reason, simulate_fast
from mac.harness.plants import nominal_params
from mac.harness.simulate import scenario_reference, simulate

from conftest import EXAMPLES

Q0 = {"puma560": [0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, np.pi / 2], "ur5": [0.3, -1.2, 1.5, -0.8, 1.2, 0.4]}
FIELDS = ("t", "q", "qd", "tau", "u", "x", "e", "ed", "y", "yd")


def _case(example_controller, name):
    system = mac.load_system(EXAMPLES / f"{name}.yaml")
    ctrl = example_controller(name)
    sim = system.simulation
    q0 = np.asarray(sim.q0 if sim is not None and sim.q0 is not None else Q0[name.split("_")[0]], float)
    if system.controller.formulation == "closed_chain":
        from mac.model import closure
        q0 = closure(system, sim.object_pose, sim.q0)
    return system, ctrl, q0, scenario_reference(system, q0, max(ctrl.relative_degree))


def _same(a, b, tol=None):
    """a's and b's records equal to tol of each field's scale; by default N eps over the run's
    N steps: the two loops order the same sums differently (numpy against Eigen), so each step
    leaves the state a rounding apart in its update and another in the record's evaluation
    (eps/2 of the largest entry each), and the stable loop carries them on without growing
    them (measured at most 0.4 N eps: u of the flexible UR5, N = 1000)."""
    if tol is None:
        tol = (len(a.t) - 1) * np.finfo(float).eps
    for k in FIELDS + ("current", "theta", "theta_d", "rel", "rel_rate", "rel_positions"):
        A, B = getattr(a, k), getattr(b, k)
        if A is None:
            assert B is None, k
            continue
        assert A.shape == B.shape, (k, A.shape, B.shape)
        scale = max(1.0, float(np.abs(A).max()))
        assert np.abs(A - B).max() <= tol * scale, (k, np.abs(A - B).max())
    np.testing.assert_array_equal(a.status, b.status)
    assert a.names == b.names and a.joint_names == b.joint_names and a.state_names == b.state_names


@pytest.mark.parametrize("name, rate", [("puma560", None), ("puma560", 1000.0), ("ur5", None), ("ur5", 1000.0)])
def test_rigid_arms_equal_the_python_loop(example_controller, name, rate):
    system, ctrl, q0, ref = _case(example_controller, name)
    kw = dict(duration=0.4, dt=1e-3, rate=rate, perturbation=0.2)
    _same(simulate(ctrl, system, ref, q0, **kw), simulate_fast(ctrl, system, ref, q0, fallback=False, **kw))


@pytest.mark.parametrize("name", ["puma560_voltage", "ur5_flexible"])
def test_voltage_and_flexible_arms_equal_the_python_loop(example_controller, name):
    system, ctrl, q0, ref = _case(example_controller, name)
    kw = dict(duration=0.1, dt=1e-4, rate=1000.0, perturbation=0.1)
    _same(simulate(ctrl, system, ref, q0, **kw), simulate_fast(ctrl, system, ref, q0, fallback=False, **kw))


def test_leader_follower_equals_the_python_loop(example_controller):
    """The compiled loop records both arms and derives the leader's error and the relative
    error as the Python loop does (001 eq. 28), per-arm parameter errors included."""
    from mac.harness.plants import nominal_params
    system, ctrl, q0, ref = _case(example_controller, "two_ur5_leader_follower")
    p = nominal_params(system)
    p["right"] = {"mass": 1.2 * p["right"]["mass"]}
    kw = dict(duration=0.4, dt=1e-3, rate=1000.0, params=p)
    a, b = simulate(ctrl, system, ref, q0, **kw), simulate_fast(ctrl, system, ref, q0, fallback=False, **kw)
    _same(a, b)
    assert a.rel.shape == (401, 6) and a.max_relative_error() == b.max_relative_error() > 1e-3


def test_plan_follower_equals_the_python_loop(example_controller):
    """follower: plan (examples/two_puma560_table2.yaml, 001 Fig. 3): the compiled loop gives
    the Python loop's records, the leader 1 cm off its reference and the arms' masses apart."""
    from mac.harness.plants import scaled_params
    system, ctrl, q0, ref = _case(example_controller, "two_puma560_table2")
    assert system.controller.options.follower == "plan"
    kw = dict(duration=0.4, dt=1e-3, rate=system.simulation.rate, params=scaled_params(system, {"a": -0.1, "b": 0.1}))
    a, b = simulate(ctrl, system, ref, q0, **kw), simulate_fast(ctrl, system, ref, q0, fallback=False, **kw)
    # N eps of _same with N the run's 400 RK4 steps (at 166.7 Hz it records one sample a tick, 68 with the start,
    # so its default N would count the ticks, not the steps that carry the roundings)
    _same(a, b, 400 * np.finfo(float).eps)
    # (the file's window starts at 10 s: the relative error itself; both arms start 1 cm off
    # the plan and converge at their own rates, the leader's with LQ: apart by a sizeable part
    # of the 1 cm (0.7 mm at most with Table 1's reading D gains), not round-off)
    assert a.rel.shape == (68, 3) and np.abs(a.rel).max() > 1e-4


def test_two_followers_equal_the_python_loop(tmp_path):
    """Three UR5, two followers of one leader (tests/test_leader_follower._three): the compiled
    loop records the three arms and derives both followers' e_rel as the Python loop does."""
    from test_leader_follower import _three  # (tests/ is on the path, as for conftest)
    system = _three("plan", "lf3_fast")
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    q0 = np.array(system.simulation.q0)
    p = nominal_params(system)
    p["third"] = {"mass": 1.2 * p["third"]["mass"]}
    kw = dict(duration=0.4, dt=1e-3, rate=1000.0, params=p)
    ref = scenario_reference(system, q0, 2)
    a, b = simulate(ctrl, system, ref, q0, **kw), simulate_fast(ctrl, system, ref, q0, fallback=False, **kw)
    _same(a, b)
    assert a.rel.shape == (401, 12) and a.rel_positions.tolist() == b.rel_positions.tolist() == [[0, 1, 2], [6, 7, 8]]


def test_params_in_the_compiled_loop(example_controller):
    system, ctrl, q0, ref = _case(example_controller, "ur5")
    nom = nominal_params(system)
    scaled = copy.deepcopy(nom)
    for v in scaled.values():
        v["mass"], v["inertia"] = v["mass"] * 1.3, v["inertia"] * 1.3
    kw = dict(duration=0.3, dt=1e-3, rate=1000.0)
    _same(simulate_fast(ctrl, system, ref, q0, **kw), simulate_fast(ctrl, system, ref, q0, params=nom, **kw), 0.0)
    a = simulate_fast(ctrl, system, ref, q0, perturbation=0.3, **kw)
    _same(a, simulate_fast(ctrl, system, ref, q0, params=scaled, **kw), 0.0)
    one = copy.deepcopy(nom)
    one[system.arms[0].name]["mass"][2] *= 1.5
    _same(simulate(ctrl, system, ref, q0, params=one, **kw), simulate_fast(ctrl, system, ref, q0, params=one, **kw))


# the rigid chains' records to N eps (_same: measured over 0.3 s at 1 kHz, two_planar3, two_ur5,
# two_puma560, perturbation 0.2: q, qd, u, y within 1.1e-14 relative, 0.17 of N eps, the drift
# 2.8e-16 m); the internal wrench to _internal_tol
CHAIN_TOL = None


def _internal_tol(system, q0, a, perturbation):
    """The internal wrench's tolerance, relative to its records' scale: it is (I - G^+ G)
    lambda, the contact wrenches less their load-carrying part, so its error is lambda's, not
    its own size's: the same constraintDynamics on states N eps apart gives lambda to N eps of
    |lambda|, and numpy's and Eigen's projections (a solve with G G', the lever arms') 6 eps
    more; |lambda| that of the start (the object's weight and the holding squeeze, from the
    plant), x 2 for the run's inertial share (measured 0.15 .. 0.2 of the bound without it)."""
    from mac.harness.plants import make_plant

    plant = make_plant(system, perturbation=perturbation)
    s0 = plant.initial_state(q0, np.zeros(len(q0)))
    c, v = plant._split(s0)[:2]
    lam = plant.contact_wrenches(c, v, plant.joint_torque(s0, a.tau[0]))
    n = len(a.t) - 1
    return 2 * (n + 6) * np.finfo(float).eps * np.abs(lam).max() / max(1.0, float(np.abs(a.internal).max()))


@pytest.mark.parametrize("name, rate", [("two_planar3", 1000.0), ("two_planar3", None), ("two_ur5", 1000.0),
                                        ("two_puma560", 1000.0)])
def test_rigid_closed_chains_equal_the_python_loop(example_controller, name, rate):
    """constraintDynamics (proximal Cholesky) from C++ beside its Python binding: the same
    function on the same model, so the differences are round-off (numpy's and Eigen's sums
    and solves in the records, the internal wrench's projection the largest)."""
    system, ctrl, q0, ref = _case(example_controller, name)
    assert fallback_reason(ctrl, system) is None
    kw = dict(duration=0.3, dt=1e-3, rate=rate, perturbation=0.2)
    a = simulate(ctrl, system, ref, q0, **kw)
    b = simulate_fast(ctrl, system, ref, q0, fallback=False, **kw)
    _same(a, b, CHAIN_TOL)
    # the internal wrench: measured 2.4e-12, 1.8e-13, 1.7e-13 relative (|lambda| 194, 15, 20 N
    # against |internal| 0.8, 1.1, 0.13 N), 0.09, 0.10, 0.065 of _internal_tol
    tol_internal = _internal_tol(system, q0, a, kw["perturbation"])
    for k, tol in (("drift", (len(a.t) - 1) * np.finfo(float).eps), ("internal", tol_internal)):
        A, B = getattr(a, k), getattr(b, k)
        assert A.shape == B.shape and A.size, (k, A.shape, B.shape)
        assert np.abs(A - B).max() <= tol * max(1.0, float(np.abs(A).max())), (k, np.abs(A - B).max())


def _constraint_data(plant):
    """pinocchio's Data and the RigidConstraintData of `plant`'s grasps, initialized for
    constraintDynamics."""
    d = plant.model.createData()
    cds = pin.StdVec_RigidConstraintData()
    for cm in plant.cmodels:
        cds.append(cm.createData())
    pin.initConstraintDynamics(plant.model, d, plant.cmodels, cds)
    return d, cds


def _kkt_reference(plant, x, v, tau):
    """pinocchio.constraintDynamics (Python) at (x, v, tau) run to convergence (no stopping
    tolerance; the plant's own settings stop at a residual of 1e-12) and its KKT matrix
    [M J'; J 0] from pinocchio.crba and getConstraintsJacobian: (a, lambda_c, cond(K))."""
    m = plant.model
    d, cds = _constraint_data(plant)
    a = pin.constraintDynamics(m, d, x, v, np.r_[tau, np.zeros(m.nv - len(tau))], plant.cmodels, cds,
                               pin.ProximalSettings(0.0, 0.0, 1e-12, 200)).copy()
    lam = d.lambda_c.copy()
    J = pin.getConstraintsJacobian(m, d, plant.cmodels, cds)
    M = np.triu(pin.crba(m, d, x))
    M = M + np.triu(M, 1).T
    K = np.block([[M, J.T], [J, np.zeros((len(J), len(J)))]])
    return a, lam, np.linalg.cond(K)


@pytest.mark.parametrize("name", ["two_ur5", "three_ur5", "two_panda", "two_puma560"])
def test_generated_chain_step_equals_constraint_dynamics(example_controller, name):
    """The compiled loop's generated constrained step (mac_plantgen's crba, nle, grasp
    Jacobian and drift on casadi::SX, the KKT system solved in C++ by Pinocchio's sparse
    Cholesky of M and the Schur complement) beside pinocchio.constraintDynamics from Python,
    at random states off the closure (the Baumgarte terms act) of a drawn plant (its inertias
    are the code's inputs, not its constants), and beside the loop's own constraintDynamics
    path.  Each of them solves K x = b, K = [M J'; J 0], x = [a; lambda], from K and b formed
    to n eps of themselves (sums of at most n = nv + m terms) by a backward-stable solve: to
    first order within cond(K) (|dK| / |K| + |db| / |b|) |x| <= 2 n eps cond(K) |x|_2 of the
    exact x (2-norms), so two of them within twice that of each other."""
    from mac.campaign import draw_params
    from mac.harness.fastsim import chain_acceleration
    from mac.harness.plants import make_plant

    system, ctrl, q0, ref = _case(example_controller, name)
    params, _ = draw_params(system, 0.3, 1, 4)
    plant = make_plant(system, params=params)
    m = plant.model
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(20):
        x = pin.randomConfiguration(m, -np.pi * np.ones(m.nq), np.pi * np.ones(m.nq))
        v, tau = rng.uniform(-1, 1, m.nv), rng.uniform(-50, 50, plant.nth)
        a_ref, lam_ref, cond = _kkt_reference(plant, x, v, tau)
        a, lam, solved = chain_acceleration(plant, system, x, v, tau)
        assert solved
        bound = 4 * (m.nv + len(lam)) * np.finfo(float).eps * cond * np.linalg.norm(np.r_[a_ref, lam_ref])
        err = max(np.abs(a - a_ref).max(), np.abs(lam - lam_ref).max())
        worst = max(worst, err / bound)
        # the loop's constraintDynamics path (the plant's proximal settings) beside the same
        a_cd, lam_cd, solved_cd = chain_acceleration(plant, system, x, v, tau, dynamics="pinocchio")
        assert not solved_cd
        worst = max(worst, max(np.abs(a - a_cd).max(), np.abs(lam - lam_cd).max()) / bound)
    assert worst < 1, worst


def test_planar_chain_keeps_constraint_dynamics(example_controller):
    """A planar chain's 6-D grasps repeat the object's out-of-plane rows (J of rank 9 of 12 on
    two_planar3, pinocchio.getConstraintsJacobian: the Schur complement is singular), so the
    generated step is not built there and the loop runs constraintDynamics (its records equal
    to the Python loop's: test_rigid_closed_chains_equal_the_python_loop)."""
    from mac.harness.fastsim import chain_acceleration, dynamics_library
    from mac.harness.plants import make_plant

    system, ctrl, q0, ref = _case(example_controller, "two_planar3")
    plant = make_plant(system)
    assert dynamics_library(plant, system) is None
    m = plant.model
    d, cds = _constraint_data(plant)
    rng = np.random.default_rng(6)
    for _ in range(3):
        x = pin.randomConfiguration(m, -np.pi * np.ones(m.nq), np.pi * np.ones(m.nq))
        v, tau = rng.uniform(-1, 1, m.nv), rng.uniform(-20, 20, plant.nth)
        assert not chain_acceleration(plant, system, x, v, tau)[2]
        pin.constraintDynamics(m, d, x, v, np.r_[tau, np.zeros(m.nv - len(tau))], plant.cmodels, cds, plant.prox)
        J = pin.getConstraintsJacobian(m, d, plant.cmodels, cds)
        assert J.shape == (12, 12) and np.linalg.matrix_rank(J) == 9


def test_flexible_closed_chain_equals_the_python_loop(example_controller):
    """The springs, the rotors and arm 0's internal wrench among the outputs (its rate by the
    plant's central differences, h = 1e-6: round-off of the wrench divided by 2h)."""
    system, ctrl, q0, ref = _case(example_controller, "two_planar3_flexible")
    assert fallback_reason(ctrl, system) is None
    kw = dict(duration=0.05, dt=1e-4, rate=1e4, perturbation=0.1)
    a = simulate(ctrl, system, ref, q0, **kw)
    b = simulate_fast(ctrl, system, ref, q0, fallback=False, **kw)
    # the records to N eps (_same; q, qd, theta, u within 1.1e-14 relative, 0.1 of it) but arm
    # 0's wrench, the outputs' last 3 of y and e, and the internal wrench, to _internal_tol, and
    # the wrench's rate, the plant's central difference of it at s +- h ds, h = 1e-6, to that
    # tolerance's absolute value over h.  Measured 4.6e-13 relative (|lambda| 195 N, |internal|
    # 7.1 N), 0.075 of the tolerance; the rate 1.2e-8 relative (2.1e-6 of 180 N/s), 0.05 of its
    # bound
    assert a.y.shape[1] == 6   # [object x, y, yaw; arm 0's wrench in object axes]
    tol = _internal_tol(system, q0, a, kw["perturbation"])
    w_abs = tol * max(1.0, float(np.abs(a.internal).max()))
    rate_tol = w_abs / 1e-6 / max(1.0, float(np.abs(a.ed[:, 3:]).max()))
    wrench = {k: (getattr(a, k)[:, 3:].copy(), getattr(b, k)[:, 3:].copy()) for k in ("y", "e", "ed")}
    for k in ("y", "e", "ed"):
        getattr(a, k)[:, 3:] = 0.0
        getattr(b, k)[:, 3:] = 0.0
    _same(a, b)
    for k in ("y", "e"):
        A, B = wrench[k]
        assert np.abs(A - B).max() <= w_abs, (k, np.abs(A - B).max(), w_abs)
    A, B = wrench["ed"]
    assert np.abs(A - B).max() <= rate_tol * max(1.0, float(np.abs(A).max()))
    for k, t in (("drift", (len(a.t) - 1) * np.finfo(float).eps), ("internal", tol)):
        A, B = getattr(a, k), getattr(b, k)
        assert A.shape == B.shape and A.size, (k, A.shape, B.shape)
        assert np.abs(A - B).max() <= t * max(1.0, float(np.abs(A).max())), (k, np.abs(A - B).max())


def test_generated_dynamics_equal_pinocchio_aba(example_controller):
    """mac_plantgen's aba (Pinocchio's templates on casadi::SX, written out as C) beside
    pinocchio.aba: on a drawn plant whose values the code was not generated from (the
    inertias are its inputs), and over a closed loop against the loop on Pinocchio's templates."""
    import ctypes

    from mac.campaign import draw_params
    from mac.harness.fastsim import dynamics_library
    from mac.harness.plants import make_plant

    system, ctrl, q0, ref = _case(example_controller, "ur5")
    lib = dynamics_library(make_plant(system), system)
    params, _ = draw_params(system, 0.3, 7, 0)
    plant = make_plant(system, params=params)
    assert dynamics_library(plant, system) == lib  # the zero pattern is the nominal one: one build
    fn = getattr(ctypes.CDLL(str(lib)), "mac_plant_aba0")
    P = ctypes.POINTER(ctypes.c_double)
    arm = plant.arms[0]
    m = arm.model
    pi = np.concatenate([m.inertias[j].toDynamicParameters() for j in range(1, m.njoints)])
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(50):
        q, v, tau = rng.uniform(-3, 3, 6), rng.uniform(-3, 3, 6), rng.uniform(-80, 80, 6)
        out = np.zeros(6)
        fn((P * 4)(*[x.ctypes.data_as(P) for x in (q, v, tau, pi)]), (P * 1)(out.ctypes.data_as(P)), None, None, 0)
        want = pin.aba(m, arm.data, arm.pin_q(q), v, tau)
        # the same recursion in another order: a rounding per body (6 eps for the six) of the
        # solve with M, which cond(M) (Pinocchio's crba) amplifies at most
        M = np.triu(pin.crba(m, arm.data, arm.pin_q(q)))           # crba fills the upper half
        cond = np.linalg.cond(M + np.triu(M, 1).T)
        err = float(np.abs(out - want).max() / max(1.0, np.abs(want).max()))
        worst = max(worst, err / (6 * np.finfo(float).eps * cond))
    assert worst < 1, worst  # measured 5e-16 relative, at most 0.0023 of the bound
    kw = dict(duration=1.0, dt=1e-3, rate=1000.0, params=params)
    a = simulate_fast(ctrl, system, ref, q0, dynamics="pinocchio", **kw)
    b = simulate_fast(ctrl, system, ref, q0, dynamics="generated", **kw)
    _same(a, b)
    with pytest.raises(ValueError, match="dynamics"):
        simulate_fast(ctrl, system, ref, q0, dynamics="numeric", **kw)


def test_a_new_zero_pattern_gets_its_own_dynamics(example_controller):
    """A centre of mass moved off its axis is a parameter the nominal code holds at zero: that
    plant gets code of its own, equal to pinocchio.aba in the loop."""
    from mac.harness.fastsim import dynamics_library
    from mac.harness.plants import make_plant

    system, ctrl, q0, ref = _case(example_controller, "ur5")
    nom = nominal_params(system)
    moved = copy.deepcopy(nom)
    com = moved[system.arms[0].name]["com"]
    assert (com == 0).any()
    com[com == 0] = 0.01
    assert dynamics_library(make_plant(system, params=moved), system) != dynamics_library(make_plant(system), system)
    kw = dict(duration=0.3, dt=1e-3, rate=1000.0, params=moved)
    _same(simulate_fast(ctrl, system, ref, q0, dynamics="pinocchio", **kw), simulate_fast(ctrl, system, ref, q0, **kw))


@pytest.mark.parametrize("name", ["ur5", "puma560_voltage", "two_planar3"])
def test_friction_in_the_compiled_loop(example_controller, name):
    """Joint friction (plants.joint_friction) in the C++ loop as in the Python plants: a free
    arm, the motor plant and a closed chain, viscous and Coulomb on every joint."""
    from mac.design import RestToRest
    from mac.model import output_layout

    system, ctrl, q0, ref = _case(example_controller, name)
    if system.simulation is None or system.simulation.move is None:  # a move, so that the joints turn
        y0 = np.asarray(ref(0.0)[0], float)
        ref = RestToRest(y0, y0 + 0.05 * (~output_layout(system)[0]), 0.0, 0.3, order=max(ctrl.relative_degree))
    params = {a.name: {"viscous": np.full(a.nq, 0.8), "coulomb": np.linspace(0.1, 0.6, a.nq)} for a in system.arms}
    dt = 1e-4 if name.endswith("voltage") else 1e-3
    kw = dict(duration=0.3, dt=dt, rate=1000.0, params=params)
    a = simulate(ctrl, system, ref, q0, **kw)
    b = simulate_fast(ctrl, system, ref, q0, fallback=False, **kw)
    _same(a, b, CHAIN_TOL)
    free = simulate_fast(ctrl, system, ref, q0, fallback=False, **{**kw, "params": None})
    assert np.abs(free.q - b.q).max() > 1e-6  # the friction acted


@pytest.mark.parametrize("name", ["ur5", "two_planar3"])
def test_one_compiled_loop_many_plants(example_controller, name):
    """A CompiledLoop reuses its plant between runs (inertias reset, params applied): every
    run equals a fresh simulate_fast with the same params, bit for bit, in any order."""
    from mac.campaign import draw_params
    from mac.harness.fastsim import CompiledLoop

    system, ctrl, q0, ref = _case(example_controller, name)
    kw = dict(duration=0.2, dt=1e-3, rate=1000.0)
    loop = CompiledLoop(ctrl, system, ref, q0, **kw)
    A, _ = draw_params(system, 0.3, 1, 0, viscous=0.5)
    B, _ = draw_params(system, 0.3, 1, 1)
    fresh = {k: simulate_fast(ctrl, system, ref, q0, params=p, **kw) for k, p in (("A", A), ("B", B), ("none", None))}
    for k, p in (("A", A), ("B", B), ("A", A), ("none", None), ("B", B)):
        _same(loop.run(params=p), fresh[k], 0.0)
    _same(loop.run(perturbation=0.2), simulate_fast(ctrl, system, ref, q0, perturbation=0.2, **kw), 0.0)


def test_without_generated_dynamics_the_templates_run(example_controller, monkeypatch, capsys):
    """A machine where the generated dynamics cannot be built (no casadi headers, no compiler)
    runs Pinocchio's templates, says so once on stderr, and gets the same results."""
    from mac.harness import fastsim

    system, ctrl, q0, ref = _case(example_controller, "ur5")
    kw = dict(duration=0.2, dt=1e-3, rate=1000.0, perturbation=0.1)
    want = simulate_fast(ctrl, system, ref, q0, dynamics="pinocchio", **kw)

    def unavailable(plant, system, note=None):
        raise RuntimeError("the casadi wheel has no C++ headers (/x/include): no generated plant dynamics")

    monkeypatch.setattr(fastsim, "dynamics_library", unavailable)
    loop = fastsim.CompiledLoop(ctrl, system, ref, q0, duration=0.2, dt=1e-3, rate=1000.0)
    _same(loop.run(perturbation=0.1), want, 0.0)
    _same(loop.run(perturbation=0.1), want, 0.0)
    err = capsys.readouterr().err
    assert err.count("generated plant dynamics are unavailable") == 1 and loop.dynamics == "pinocchio"
