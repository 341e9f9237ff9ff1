"""Adaptive sliding mode on a constraint surface (issue 15; seed 003, eq. 35-43): the compiled
step against 003's law written out in numpy with Pinocchio (tests/asm_reference.py), the
estimates' projection and reset."""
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


@pytest.mark.exactness("adaptive_sliding_mode")
def test_the_compiled_step_is_the_law_and_the_estimates_stay_projected(setup):
    """At random states the C step and its state update equal 003's law (eq. 35-43) written
    out in numpy with Pinocchio's dynamics and regressor (tests/asm_reference.py, no CasADi
    function of mac's); every estimate moves by period x gamma |sigma_i| and stays within
    [0, bounds |alpha_i(0)|], the parameters the model has as 0 staying 0."""
    from asm_reference import Reference, surface_coordinates

    system, model, law, ctrl = setup
    reference = Reference(system)
    # the reference's alpha (Pinocchio's inertias) is the law's start: each body's 10 (m, m c,
    # the inertia about the joint: sums of 2-3 products of m, c and I) to a few roundings of the
    # body's largest, 4 eps max|alpha_body| (measured 8.7e-18 at most, 0.25 of it)
    eps = np.finfo(float).eps
    a_ref = np.abs(reference.alpha)
    body = np.repeat(a_ref.reshape(-1, 10).max(axis=1), 10)
    assert np.all(np.abs(a_ref - law.state0[:-1]) <= 4 * eps * body) and law.state0[-1] == 0
    rng = np.random.default_rng(1)
    q = closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    ctrl.reset()
    state = ctrl.state
    worst, worst_state = 0.0, 0.0
    for i in range(30):
        x = np.r_[q + 0.02 * rng.standard_normal(6), 0.5 * rng.standard_normal(6)]
        ref = rng.standard_normal((3, 3))
        ref[0, 0] -= np.pi / 2
        if i % 2:  # a reference within 1e-3 of the state: sigma in the boundary layer's linear zone
            kin = reference.kinematics(x[:6], x[6:])
            r, J_r, _ = surface_coordinates(kin["p"], kin["yaw"])
            ref[:2, :2] = np.c_[r[1:], (J_r @ kin["nu"])[1:]] + 1e-3 * rng.standard_normal((2, 2))
        meas = [20 + 5 * rng.standard_normal()]
        u = ctrl.step_x(0.0, x, ref, meas)
        assert ctrl.last_status == 0
        tick = reference.tick(x, ref, meas, state)
        # round-off: every entry of T is a sum of ~70 terms whose magnitudes add up to
        # tick.scale (|Y1| |phi| + |K_d L s| + |J_phi| |f|, with s's and, in the boundary
        # layer's linear zone, phi's own error carried: see Reference.tick), each rounded to eps
        # relative: a random-walk sum errs by ~ sqrt(70) eps scale < 8 eps scale; the solves
        # with J_r, D, G G', P J_i multiply it by at most their condition number kappa (11-13
        # here); the two sides differ by 0.27 eps kappa scale at worst (measured), asserted < 8
        worst = max(worst, np.abs(u - tick.tau).max() / (eps * tick.kappa * tick.scale))
        # the estimates: beta + period gamma |sigma| rounded once (eps of it), sigma's own error
        # (8 eps kappa sigma_mag, as T's); the integral: int + period e_f, e_f = f_n - f_nd
        ad, period = system.controller.options.adaptation, system.controller.options.period
        dt_g = period * ad["gamma"]
        bound = eps * np.r_[np.abs(state[:-1]) + dt_g * (np.abs(tick.sigma) + 8 * tick.kappa * tick.sigma_mag),
                            np.abs(state[-1]) + period * (abs(meas[0]) + abs(ref[-1, 0]))]
        worst_state = max(worst_state, (np.abs(ctrl.state - tick.state_next) / (bound + 1e-300)).max())
        state = ctrl.state
    assert worst < 8, worst
    assert worst_state < 2, worst_state  # (two roundings of eps relative each: 2; measured 0.73)
    beta, alpha0 = state[:-1], law.state0[:-1]
    # the projection's upper end bounds |alpha_i(0)|: one rounding of the product in C
    assert np.all(beta >= 0) and np.all(beta <= ad["bounds"] * alpha0 * (1 + 2 * eps))
    assert np.all(beta[alpha0 == 0] == 0)
    assert np.any(beta > alpha0)  # they moved
    # a non-finite tick keeps the estimates (HELD)
    bad = x.copy()
    bad[0] = np.nan
    ctrl.step_x(0.0, bad, ref, meas)
    assert ctrl.last_status & ctrl.status_codes["HELD"] and np.array_equal(ctrl.state, state)


def test_the_references_regressor_is_its_dynamics():
    """The reference's own check: its Y1 (Pinocchio's regressors, the polarized rates' term)
    times alpha is its D a + E (Pinocchio's crba and nle) at v = nu, at random states whose
    joint rates close the chain (theta' = J_theta nu: C(nu) nu = E - G needs it)."""
    from asm_reference import Reference

    system = mac.load_system(EXAMPLE)
    reference = Reference(system)
    q0 = closure(system, system.simulation.object_pose, system.simulation.q0)
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, nu = q0 + 0.02 * rng.standard_normal(6), 0.5 * rng.standard_normal(3)
        kin = reference.kinematics(q, np.zeros(6))
        qd = np.concatenate([np.linalg.solve(a["PJ"], a["PX"] @ nu) for a in kin["arms"]])
        kin = reference.kinematics(q, qd)
        # nu back through arm 0's Jacobian: solves of condition cond(P J_i) (3.8 here) on sums of
        # n = 6 terms, 4 n eps cond |nu| (measured 2.2e-16, 0.02 of it)
        kappa = max(np.linalg.cond(a["PJ"]) for a in reference.kinematics(q, np.zeros(6))["arms"])
        assert np.abs(kin["nu"] - nu).max() <= 24 * np.finfo(float).eps * kappa * np.abs(nu).max()
        a = rng.standard_normal(3)
        D, E = reference.D_E(q, qd, kin)[:2]
        W = reference.Y1(q, qd, a, kin["nu"], kin) @ reference.alpha
        # two routes of ~10 products each on terms of |D| |a| + |E| (~4e2 N): a few ulp of it (1.29 measured)
        assert np.abs(W - (D @ a + E)).max() < 16 * np.finfo(float).eps * (np.abs(D) @ np.abs(a) + np.abs(E)).max()


@pytest.mark.slow
def test_the_closed_loop_converges_with_wrong_object_and_links(setup):
    """On the Pinocchio surface plant with the object 40 kg / 4 kg m^2 (the model's 20 / 2: 50 %
    errors) and every link's mass and inertia +20 %, along 002's move and then at rest: the
    motion error converges, the normal force follows f_nd, the internal force stays near its
    20 N command, and the estimates stay finite within their projection."""
    from mac.laws.variable_structure import harness as surface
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
    # (the projection's upper end: one rounding of bounds |alpha_i(0)| in C)
    assert np.all(beta <= system.controller.options.adaptation["bounds"] * law.state0[:-1] * (1 + 2 * np.finfo(float).eps))
    assert np.all(r.status == 0)


# ----------------------------------------------------------------------------- 003 in space
SPACE = ROOT / "examples" / "two_puma560_slide_adaptive.yaml"


#: the box on a tilted table through the same start contact point (grad Phi has x, y and z
#: parts, so J_phi mixes the twist's rows): the law's step in space beyond an axis-aligned plane
TILTED = "-(z + 0.25 + 0.2 * (x - 0.55) + 0.1 * y)"


@pytest.fixture(scope="module")
def space(tmp_path_factory):
    system = mac.load_system(SPACE)
    model = mac.build_model(system)
    ctrl = mac.compile(system, tmp_path_factory.mktemp("asm6") / "out", log=lambda m: None)
    return system, model, ctrl


@pytest.fixture(scope="module")
def tilted(tmp_path_factory):
    import yaml

    doc = yaml.safe_load(SPACE.read_text())
    doc["name"] = "two_puma_tilted_adaptive"
    doc["object"]["constraint"]["surface"] = TILTED
    out = tmp_path_factory.mktemp("asm6t")
    (out / "tilted.yaml").write_text(yaml.safe_dump(doc))
    system = mac.load_system(out / "tilted.yaml")
    model = mac.build_model(system)
    return system, model, mac.compile(system, out / "out", log=lambda m: None)


def _space_states(system, model, reference, n, seed):
    """Random spatial states near the start (12 joints: the box's 6-D twist closes them through
    arm 0), references near the state, f_n readings."""
    rng = np.random.default_rng(seed)
    q = closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    out = []
    for i in range(n):
        x = np.r_[q + 0.02 * rng.standard_normal(12), 0.5 * rng.standard_normal(12)]
        kin = reference.kinematics(x[:12], x[12:])
        r, J_r, _ = reference.coordinates(kin)
        ref = 0.1 * rng.standard_normal((6, 3))
        ref[:5, 0] += r[1:]
        if i % 2:  # within 1e-3 of the state: sigma in the boundary layer's linear zone
            ref[:5, :2] = np.c_[r[1:], (J_r @ kin["nu"])[1:]] + 1e-3 * rng.standard_normal((5, 2))
        ref[5, 0] = 15.0
        out.append((x, ref, [15 + 5 * rng.standard_normal()]))
    return out


@pytest.mark.parametrize("surface", [None, TILTED])
def test_the_references_regressor_is_its_dynamics_in_space(tmp_path, surface):
    """The spatial reference's own check (no compile): its Y1 (Pinocchio's regressors of the 12
    links and the box, the polarized rates' term) times alpha is its D a + E (Pinocchio's crba
    and nle) at v = nu, at random states whose joint rates close the chain; and its plane
    coordinates' J_r' (the table's, a tilted one's) is the central difference of J_r along the
    motion."""
    import yaml

    from asm_reference import Reference

    doc = yaml.safe_load(SPACE.read_text())
    if surface is not None:
        doc["object"]["constraint"]["surface"] = surface
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(doc))
    system = mac.load_system(tmp_path / "s.yaml")
    reference = Reference(system)
    assert len(reference.alpha) == 130  # 10 per link of two 6-joint arms, 10 for the box
    q0 = closure(system, system.simulation.object_pose, system.simulation.q0)
    rng = np.random.default_rng(3)
    eps = np.finfo(float).eps
    for _ in range(4):
        q, nu = q0 + 0.02 * rng.standard_normal(12), 0.5 * rng.standard_normal(6)
        kin = reference.kinematics(q, np.zeros(12))
        qd = np.concatenate([np.linalg.solve(a["PJ"], a["PX"] @ nu) for a in kin["arms"]])
        kin = reference.kinematics(q, qd)
        # nu back through arm 0's Jacobian: 4 n eps cond(J) |nu| (n = 6 terms per row)
        kappa = max(np.linalg.cond(a["PJ"]) for a in kin["arms"])
        assert np.abs(kin["nu"] - nu).max() <= 24 * eps * kappa * np.abs(nu).max()
        a = rng.standard_normal(6)
        D, E = reference.D_E(q, qd, kin)[:2]
        W = reference.Y1(q, qd, a, kin["nu"], kin) @ reference.alpha
        # two routes of tens of products each (12 links and the box) on terms of |D| |a| + |E|:
        # a few ulp of it, 16 eps as in the plane
        assert np.abs(W - (D @ a + E)).max() < 16 * eps * (np.abs(D) @ np.abs(a) + np.abs(E)).max()
        # J_r' against the central difference of J_r along theta' (step h: error h^2 |J_r'''| /
        # 6 ~ 1e-10 at h = 1e-5, rounding eps |J_r| / h ~ 2e-11)
        h = 1e-5
        Jp = reference.coordinates(reference.kinematics(q + h * qd, qd))[1]
        Jm = reference.coordinates(reference.kinematics(q - h * qd, qd))[1]
        assert np.abs((Jp - Jm) / (2 * h) - reference.coordinates(kin)[2]).max() < 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("which", ["space", "tilted"])
def test_the_compiled_step_is_003_in_space(request, which):
    """Two PUMA 560 and the box, on the example's table and on a tilted one: at random states
    the C step and its state update equal 003's law (eq. 35-43) written out in numpy with
    Pinocchio and the plane's coordinates by hand (tests/asm_reference.py), 130 estimates each
    moving by period x gamma |sigma_i| within its projection."""
    from asm_reference import Reference

    system, model, ctrl = request.getfixturevalue(which)
    reference = Reference(system)
    eps = np.finfo(float).eps
    a_ref = np.abs(reference.alpha)
    body = np.repeat(a_ref.reshape(-1, 10).max(axis=1), 10)
    ctrl.reset()
    alpha0 = np.asarray(ctrl.state)[:-1]
    assert ctrl.ns == 131 and np.all(np.abs(a_ref - alpha0) <= 4 * eps * body)  # as in the plane
    state = ctrl.state
    ad, period = system.controller.options.adaptation, system.controller.options.period
    worst = worst_state = 0.0
    for x, ref, meas in _space_states(system, model, reference, 12, seed=4):
        u = ctrl.step_x(0.0, x, ref, meas)
        assert ctrl.last_status == 0
        tick = reference.tick(x, ref, meas, state)
        # round-off as in the plane (test above): < 8 eps kappa scale; kappa is 7e2 here (the
        # PUMA's wrists), and the bound holds with room (measured 0.014 of it)
        worst = max(worst, np.abs(u - tick.tau).max() / (eps * tick.kappa * tick.scale))
        bound = eps * np.r_[np.abs(state[:-1]) + period * ad["gamma"] * (np.abs(tick.sigma) + 8 * tick.kappa * tick.sigma_mag),
                            np.abs(state[-1]) + period * (abs(meas[0]) + abs(ref[-1, 0]))]
        worst_state = max(worst_state, (np.abs(ctrl.state - tick.state_next) / (bound + 1e-300)).max())
        state = ctrl.state
    assert worst < 8 and worst_state < 2, (worst, worst_state)
    beta = state[:-1]
    assert np.all(beta >= 0) and np.all(beta <= ad["bounds"] * alpha0 * (1 + 2 * eps)) and np.any(beta > alpha0)


def _inertia_in_r(reference, q):
    """H = J_r^-T D J_r^-1 (k, k), the chain's inertia in r = [Phi; r_p] at rest at q (002 eq.
    18), from the reference's Pinocchio D and hand-written J_r."""
    kin = reference.kinematics(q, np.zeros(len(q)))
    J_inv = np.linalg.inv(reference.coordinates(kin)[1])
    return J_inv.T @ reference.D_E(q, np.zeros(len(q)), kin)[0] @ J_inv


def _plant_parameters(system, reference, error):
    """The plant's alpha: every link's 10 parameters x (1 + error) (scaled_params: masses and
    inertias, centres of mass kept) and the box of simulate.plant.object."""
    import pinocchio as pin

    obj, (mass, inertia) = system.object, system.simulation.plant_object
    alpha = reference.alpha.copy()
    alpha[:-10] *= 1 + error
    alpha[-10:] = pin.Inertia(obj.mass if mass is None else mass, np.asarray(obj.com, float),
                              np.asarray(obj.inertia if inertia is None else inertia, float)).toDynamicParameters()
    return alpha


def _rest(system, reference, alpha_p, q, e, beta):
    """003's law at rest on the plant (the reference still, theta' = 0), in numpy: the rest
    error e* of the motion coordinates and the force mismatch d.

    At rest nu_r = -L Lambda e, nu_r' = 0, so Y1 = Y_G(q), the gravity regressor, and the plant
    holds T = G_p + J_phi' f_n with G_p = Y_G alpha_p.  L' kills the force term (L' J_phi' = 0,
    Property 3.2) and L' K_d L s = R_p s, so the motion rows read L' Y_G phi - R_p s = L' G_p
    with phi = -beta sat(Y_G' L s / epsilon): in the boundary layer's linear zone
    s* = -(L' Y_G diag(beta / epsilon) Y_G' L + diag(R_p))^-1 L' G_p, e* = s* / Lambda.
    d = [J_r^-T (T - G_p)]_0 - f_c: what the plant's normal force exceeds the commanded f_c by
    (the normal row of the same balance, T the law's at f_n = f_nd and no integral)."""
    o = system.controller.options
    R_p, lam = np.asarray(o.sliding["R"][:-1]), np.asarray(o.sliding["lambda"][:-1])
    eps_b = o.adaptation["boundary"]
    n = len(q)
    kin = reference.kinematics(q, np.zeros(n))
    r, J_r, _ = reference.coordinates(kin)
    L = np.linalg.inv(J_r)[:, 1:]
    Y_G = reference.E_regressor(q, np.zeros(n), kin)
    A = L.T @ Y_G @ np.diag(beta / eps_b) @ Y_G.T @ L + np.diag(R_p)
    s = -np.linalg.solve(A, L.T @ Y_G @ alpha_p)
    linear = np.abs(Y_G.T @ L @ s).max() < eps_b
    ref = np.zeros((len(r), 3))
    ref[:-1, 0], ref[-1, 0] = r[1:] - e, 15.0
    T = reference.tick(np.r_[q, np.zeros(n)], ref, [15.0], np.r_[beta, 0.0]).T
    d = np.linalg.solve(J_r.T, T - Y_G @ alpha_p)[0] - 15.0
    return s / lam, linear, d


@pytest.mark.slow
@pytest.mark.parametrize("error", [0.1, -0.1])
def test_the_closed_loop_in_space_with_wrong_box_and_links(space, error):
    """On the Pinocchio surface plant with the box 6 kg (the model's 4 kg) and every link's
    masses and inertias x (1 +- 10 %), along the move (f_nd 10 -> 15 N, 5 cm in x and y, 0.2 rad
    of yaw) and 0.5 s at rest: every tick applies the law, the box stays on the table, the
    estimates stay in their projection, the rest error is 003's law at rest written out in
    numpy (:func:`_rest`), and the force's error is within what the integral leaves."""
    from asm_reference import Reference
    from mac.harness.plants import scaled_params
    from mac.harness.simulate import run_scenario
    from mac.laws.adaptive_sliding_mode.harness import estimate_excursion

    system, model, ctrl = space
    reference = Reference(system)
    alpha_p = _plant_parameters(system, reference, error)
    r = run_scenario(ctrl, system, params=scaled_params(system, {a.name: error for a in system.arms}))
    assert np.all(r.status == 0)
    # the plant holds Phi = 0 by Baumgarte stabilization, as for 002's box on this table
    # (tests/test_variable_structure.py): its drift stays at the integrator's round-off
    assert np.abs(r.phi).max() < 1e-9
    o = system.controller.options
    beta = r.state[:, :-1]
    assert np.all(np.isfinite(r.state)) and np.all(beta >= 0)
    # (the projection's upper end: one rounding of bounds |alpha_i(0)| in C, and the start's
    # own 4 eps against the reference's alpha, test above)
    assert np.all(beta <= o.adaptation["bounds"] * np.abs(reference.alpha) * (1 + 8 * np.finfo(float).eps))
    assert estimate_excursion(r) > 0  # they adapt
    # at rest (the move ends at 1.5 s): the law's rest error e*(q, beta), which moves slowly as
    # beta grows (beta' = gamma |sigma| > 0 off s = 0); the loop follows it through the sliding
    # motion (time constant at most max H_ii / R_i, K_d alone: the adaptive term only adds gain)
    # and e' = -Lambda e + s (1 / Lambda): a lag of (1 / Lambda + max H_ii / R_i) |de*/dt| at most
    H = _inertia_in_r(reference, closure(system, system.simulation.object_pose, system.simulation.q0, model=model))
    R_p, lam = np.asarray(o.sliding["R"][:-1]), np.asarray(o.sliding["lambda"][:-1])
    tau_max = 1 / lam.min() + (np.diag(H)[1:] / R_p).max()
    i1, i0 = len(r.t) - 1, int(np.searchsorted(r.t, r.t[-1] - 0.1))
    want1, lin1, d1 = _rest(system, reference, alpha_p, r.q[i1], r.e[i1, :-1], beta[i1])
    want0, lin0, d0 = _rest(system, reference, alpha_p, r.q[i0], r.e[i0, :-1], beta[i0])
    assert lin1 and lin0
    rate = np.abs(want1 - want0) / (r.t[i1] - r.t[i0])
    assert np.all(np.abs(r.e[i1, :-1] - want1) <= tau_max * rate + 1e-9), (r.e[i1, :-1], want1, tau_max * rate)
    # the force: with K_I the loop e(k+1) = -K_lambda e(k) - K_I int e + d(k) leaves |d'| / K_I
    # of a mismatch d that drifts at d'; d (tens of N: the box's 2 kg and the links' error) is
    # the plant's normal balance against the commanded force
    d_rate = abs(d1 - d0) / (r.t[i1] - r.t[i0])
    assert abs(r.e[i1, -1]) <= d_rate / o.adaptation["force_integral"], (r.e[i1, -1], d_rate)


def _zyx(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll), written out (the box's ZYX angles to its rotation)."""
    cz, sz, cy, sy, cx, sx = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    return (np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
            @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]))


@pytest.mark.slow
def test_the_internal_wrench_in_space_is_003s_command_on_the_exact_plant(space):
    """003's third output in space (eq. 54-55): each arm's internal wrench, 6-D (force and
    moment, world axes at its tip: the part of the contact wrenches in the grasp matrix's null
    space), is the commanded F_I (controller.internal_wrench, the box's axes) turned by the box's
    rotation, on the exact plant (the box as the model's, the links exact), along the move.

    003 measures no contact wrench: F_I is open loop, realized when the law's model is the
    plant. The law's one inexact input on the exact plant is the surface force f_n it reads,
    one tick old; a change delta of the surface force is carried by the grasps, whose wrenches
    move by at most |delta| in force and |delta| x the grasp's lever (|r| <= 0.3 m from the
    box's bottom) in moment; so the internal part by at most as much.  At the first tick the
    reading is the plant's own force: round-off (1e-9 N against 20 N)."""
    import dataclasses

    from mac.harness.simulate import run_scenario

    system, model, ctrl = space
    exact = dataclasses.replace(system, simulation=dataclasses.replace(
        system.simulation, plant_object=None, duration=1.0))
    r = run_scenario(ctrl, exact)
    assert np.all(r.status == 0)
    cmd = system.controller.options.internal_wrench
    assert r.internal.shape == (len(r.t), 12)  # 6 per arm: force and moment
    f_n = r.normal_force[:, 0]
    delta = np.abs(np.diff(f_n)).max()  # the largest change of f_n over one tick, N
    assert delta > 0
    for i, a in enumerate(system.arms):
        f = np.asarray(cmd[a.name], float)
        want = np.array([np.r_[_zyx(*e) @ f[:3], _zyx(*e) @ f[3:]] for e in r.r[:, 3:6]])
        err = np.abs(r.internal[:, 6 * i:6 * i + 6] - want)
        assert err[0].max() < 1e-9, (a.name, err[0])
        # (the last record pairs the end state with the torque of the tick before it: it lags
        # by the command's own turn over one tick, |F_I| yaw' dt; left out)
        along = err[:-1]
        assert np.linalg.norm(along[:, :3], axis=1).max() <= delta, (a.name, along[:, :3].max(0), delta)
        assert np.linalg.norm(along[:, 3:], axis=1).max() <= 0.3 * delta, (a.name, along[:, 3:].max(0), delta)
        print(a.name, "internal wrench error: force", np.linalg.norm(along[:, :3], axis=1).max(), "N, moment",
              np.linalg.norm(along[:, 3:], axis=1).max(), "N m; max |delta f_n| per tick", delta, "N")
        # the command is held in the box's axes while the box turns (0.2 rad of yaw by 1 s)
        assert abs(r.r[-1, 3]) > 0.1


@pytest.mark.parametrize("K_lambda, refused", [(0.5, False), (1.2, True)])
def test_003s_force_law_without_the_integral_is_checked_by_its_own_root(tmp_path, K_lambda, refused):
    """adaptation.force_integral: 0 is 003's eq. 42 alone: the force error then moves by
    -K_lambda per tick (the measured force lags one), so the tick closes it for K_lambda < 1
    and refuses it beyond (naming |K_lambda|); the unused integral's own root z = 1 is not the
    loop's (it was refused as one before)."""
    import yaml

    from mac.errors import DescribeError

    doc = yaml.safe_load(EXAMPLE.read_text())
    doc["controller"]["adaptation"]["force_integral"] = 0
    doc["controller"]["sliding"]["lambda"][-1] = K_lambda
    path = tmp_path / "ki0.yaml"
    path.write_text(yaml.safe_dump(doc))
    system = mac.load_system(path)
    model = mac.build_model(system)
    if refused:
        with pytest.raises(DescribeError, match=r"controller\.sliding\.lambda.*multiplied by 1\.2 per tick"):
            adaptive_sliding_mode.build(system, model)
    else:
        law = adaptive_sliding_mode.build(system, model)
        assert law.state0[-1] == 0.0


@pytest.mark.parametrize("boundary, start, edge", [(0.2, None, None), (0.05, 1.98, 5.86)])
def test_a_boundary_layer_the_tick_cannot_close_is_warned(tmp_path, boundary, start, edge):
    """In space with the planar example's boundary 0.05 the adaptive term's linear-zone gain at
    rest, L' Y_G diag(beta / epsilon) Y_G' L beside K_d, moves the sliding motion by more than 2
    per tick once beta nears its projection's bound (and f_n oscillates at the tick in the
    closed loop); the example's 0.2 stays below.  The factors are those of the same matrices
    written out in numpy with Pinocchio (tests/asm_reference.py: Y_G, J_r and D for H), to the
    3 digits printed."""
    import yaml

    from asm_reference import Reference

    doc = yaml.safe_load(SPACE.read_text())
    doc["controller"]["adaptation"]["boundary"] = boundary
    path = tmp_path / "b.yaml"
    path.write_text(yaml.safe_dump(doc))
    system = mac.load_system(path)
    model = mac.build_model(system)
    warned = []
    adaptive_sliding_mode.build(system, model, warn=warned.append)
    # the numpy factors: Y_G the reference's gravity regressor, L = J_r^-1 [0; I] at the start
    reference = Reference(system)
    q = closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    kin = reference.kinematics(q, np.zeros(12))
    L = np.linalg.inv(reference.coordinates(kin)[1])[:, 1:]
    YL = reference.E_regressor(q, np.zeros(12), kin).T @ L
    H = _inertia_in_r(reference, q)[1:, 1:]
    o = system.controller.options
    a0 = np.abs(reference.alpha)

    def per_tick(beta):
        G = np.diag(o.sliding["R"][:-1]) + YL.T @ np.diag(beta / boundary) @ YL
        return np.linalg.eigvals(o.period * np.linalg.solve(H, G)).real.max()

    if start is None:
        assert warned == [] and per_tick(3 * a0) < 2
    else:
        assert round(per_tick(a0), 2) == start and round(per_tick(3 * a0), 2) == edge
        assert len(warned) == 1 and warned[0].startswith("controller.adaptation.boundary:")
        assert f"moves {start:.3g} of s per tick" in warned[0] and f"{edge:.3g} at the projection's bound" in warned[0]
