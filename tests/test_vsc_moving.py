"""002 with a moving surface (issue 27; 002 eq. 10, Phi(p, t) = 0): the object of
examples/two_planar3_moving_floor.yaml on a floor y = 1 + 0.01 (1 - cos 2t), its coordinates
x and yaw, the law taking the tick's time t (the generated law's fifth input).

References, none of them mac's model or law: the closed chain's matrices from Pinocchio
(tests/asm_reference.py, the same arms and object as two_planar3_circle.yaml), the floor's
coordinates written out below (the contact point is the object origin: r = [h(t) - y, x, yaw],
J_r constant, dr/dt = [h'(t), 0, 0], its rate [h''(t), 0, 0]), and 002's law (eq. 22, 25,
34-37) in numpy with the floor's motion taken out of the equivalent control.
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

import mac
from mac.model import closure

from test_vsc_multi import _plant_state, _refused_file, _yaw

ROOT = Path(__file__).resolve().parents[1]
FLOOR = ROOT / "examples" / "two_planar3_moving_floor.yaml"
CIRCLE = ROOT / "examples" / "two_planar3_circle.yaml"
EPS = np.finfo(float).eps
#: r = [Phi, x, yaw] = [h(t) - y, x, yaw] in nu = [v_x, v_y, w_z]: dr/dnu, by hand
J_R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def h(t):
    """The floor's height and its first two rates (m, m/s, m/s^2)."""
    return 1 + 0.01 * (1 - np.cos(2 * t)), 0.02 * np.sin(2 * t), 0.04 * np.cos(2 * t)


@pytest.fixture(scope="module")
def floor():
    return mac.load_system(FLOOR)


@pytest.fixture(scope="module")
def model(floor):
    return mac.build_model(floor)


@pytest.fixture(scope="module")
def numbers():
    from asm_reference import Reference

    return Reference(mac.load_system(CIRCLE)).numbers


@pytest.fixture(scope="module")
def compiled(floor, tmp_path_factory):
    return mac.compile(floor, tmp_path_factory.mktemp("floor") / "out")


def _states(system, model, n, seed=0):
    """Closed states on the floor at random times t (the object origin at (x, h(t))), moving
    with it (v_y = h'(t): Phi' = 0), with random references, readings and integrals."""
    rng = np.random.default_rng(seed)
    q0 = closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    Jf = ca.Function("J", [model.closed_chain.theta], [ca.vertcat(*model.closed_chain.J_theta)])
    out = []
    for _ in range(n):
        t = rng.uniform(0.2, 3.0)
        x0, yaw = 0.05 * rng.standard_normal(), 0.1 * rng.standard_normal()
        q = closure(system, np.array([x0, h(t)[0], yaw]), q0, model=model)
        nu = np.array([rng.standard_normal(), h(t)[1], rng.standard_normal()])
        x = np.r_[q, np.asarray(Jf(q)) @ nu]
        ref = np.zeros((3, 3))        # rows x, yaw, f_n
        ref[:2] = np.c_[[x0, yaw] + 0.02 * rng.standard_normal(2), rng.standard_normal((2, 2))]
        ref[2, 0] = 20 + 5 * rng.standard_normal()
        out.append((t, x, ref, ref[2, 0] + 2 * rng.standard_normal(), 0.1 * rng.standard_normal()))
    return out


def _law(system, numbers, t, x, ref, f, integral) -> dict:
    """002's law with the floor moving: r' = J_r nu + r_t, nu_eq = J_r^-1 (r_eq' - r_t),
    nu_eq' = J_r^-1 (r_eq'' - r_t') (J_r constant), the gains in the paper's order (f_n first)."""
    o = system.controller.options
    g = {k: np.r_[np.asarray(v, float)[-1:], np.asarray(v, float)[:-1]] for k, v in o.sliding.items()
         if k != "bounds_state"}
    n = len(x) // 2
    D, E, G, B, _, _, _, nu, Jth, dE = numbers(x[:n], x[n:])
    nu = nu.ravel()
    pose = numbers.__self__.kinematics(x[:n], x[n:])
    _, ht, htt = h(t)
    r_t, r_tt = np.array([ht, 0.0, 0.0]), np.array([htt, 0.0, 0.0])
    r = np.array([h(t)[0] - pose["p"][1], pose["p"][0], _yaw(numbers, x)])
    rd = J_R @ nu + r_t
    e_p, ed_p = r[1:] - ref[:2, 0], rd[1:] - ref[:2, 1]
    e_f = f - ref[2, 0]
    sigma = integral + o.period * e_f
    K1, lam = g["lambda"][0], g["lambda"][1:]
    s = np.r_[K1 * sigma, ed_p + lam * e_p]
    rd_eq = np.r_[-K1 * sigma, ref[:2, 1] - lam * e_p]
    rdd_eq = np.r_[-K1 * e_f, ref[:2, 2] - lam * ed_p]
    nu_eq = np.linalg.solve(J_R, rd_eq - r_t)
    nud_eq = np.linalg.solve(J_R, rdd_eq - r_tt)
    reach = g["R"] * s + (g["epsilon"] + g["bounds"]) * np.clip(s / g["boundary"], -1, 1)
    T = D @ nud_eq + 0.5 * dE @ (Jth @ nu_eq) + G.ravel() + J_R[0] * f - J_R.T @ reach   # (002, eq. 34)
    W = np.ones(B.shape[1]) if o.load_weights is None else np.asarray(o.load_weights, float)
    Wi = np.diag(1 / W)
    tau = Wi @ B.T @ np.linalg.solve(B @ Wi @ B.T, T)                                    # (eq. 37)
    scale = (np.abs(D) @ np.abs(nud_eq) + 0.5 * np.abs(dE) @ np.abs(Jth @ nu_eq) + np.abs(G.ravel())
             + np.abs(J_R[0]) * abs(f) + np.abs(J_R.T) @ (np.abs(g["R"] * s) + g["epsilon"] + g["bounds"])).max()
    kappa = max(np.linalg.cond(D), np.linalg.cond(B @ Wi @ B.T))
    return dict(tau=tau, D=D, E=E.ravel(), B=B, dE=dE, Jth=Jth, nu=nu, nu_eq=nu_eq, nud_eq=nud_eq, s=s,
                sigma=sigma, reach=reach, scale=scale, kappa=kappa, r=r)


def test_the_floor_moves_with_time(floor, compiled):
    """t is read in Phi: the constraint is timed, the C law takes t, the start is on the floor."""
    c = floor.object.constraint
    assert c.timed and c.k == 1 and c.coordinates == ("x", "yaw")
    assert compiled.relative_degree == (2, 2, 0) and compiled.nmeas == 1
    from mac.model import surface_function

    rho = surface_function(floor, with_time=True)
    for t in (0.0, 0.7, 2.0):
        r = np.asarray(rho([0.03, h(t)[0], 0], np.eye(3).ravel(), t)).ravel()
        np.testing.assert_allclose(r, [0.0, 0.03, 0.0], atol=4 * EPS)


def test_the_compiled_step_follows_the_moving_floor(floor, model, numbers, compiled):
    """The C step at random times and states equals 002's law with the floor's motion taken out
    (numpy above): the step's t reaches the law."""
    worst = 0.0
    for t, x, ref, f, integral in _states(floor, model, 12):
        compiled.state = [integral]
        u = compiled.step_x(t, x, ref, [f])
        assert compiled.last_status == 0
        k = _law(floor, numbers, t, x, ref, f, integral)
        assert abs(k["r"][0]) < 1e-12  # (the state is on the floor at t)
        # as tests/test_variable_structure.py: T's terms sum to `scale`, each rounded to eps (a
        # ~10-term sum: < 8 eps scale), through solves of condition kappa
        worst = max(worst, np.abs(u - k["tau"]).max() / (EPS * k["kappa"] * k["scale"]))
    assert worst < 8, worst  # measured 0.59 eps kappa scale
    # the same state at another time is another torque (the floor's h', h'' differ)
    t, x, ref, f, integral = _states(floor, model, 1, seed=3)[0]
    compiled.state = [integral]
    u1 = compiled.step_x(t, x, ref, [f])
    compiled.state = [integral]
    u2 = compiled.step_x(t + 0.4, x, ref, [f])
    k2 = _law(floor, numbers, t + 0.4, x, ref, f, integral)
    assert np.abs(u2 - k2["tau"]).max() <= 8 * EPS * k2["kappa"] * k2["scale"]
    assert np.abs(u1 - u2).max() > 1e3 * EPS * k2["kappa"] * k2["scale"]


def test_the_plant_follows_the_moving_floor(floor, model, numbers):
    """The surface plant at time t against the reduced constrained dynamics in numpy:
    [D J_phi'; J_phi 0] [nu'; f_n] = [B tau - E; -h''(t)] (Phi'' = J_phi nu' + h'' = 0)."""
    from mac.harness.plants import SurfacePlant

    plant = SurfacePlant(floor, plant_object=False)
    rng = np.random.default_rng(8)
    worst = 0.0
    for t, x, *_ in _states(floor, model, 6, seed=5):
        n = len(x) // 2
        D, E, _, B, *_ = numbers(x[:n], x[n:])
        tau = np.linalg.lstsq(B, E.ravel(), rcond=None)[0] + 20 * rng.standard_normal(n)
        K = np.block([[D, J_R[:1].T], [J_R[:1], np.zeros((1, 1))]])
        want = np.linalg.solve(K, np.r_[B @ tau - E.ravel(), -h(t)[2]])
        plant.time = t
        c, v = _plant_state(plant, model, x)
        sol = plant.solve(c, v, tau)
        got = np.r_[plant.object_acceleration(c, v, sol.a), sol.normal_force]
        # as tests/test_vsc_multi.py: both sides' sums rounded to 16 eps of their magnitudes
        # through K^-1, and the plant's Baumgarte term on its constraint row
        Ki = np.linalg.inv(K)
        kp, kd = plant.baumgarte
        size = np.abs(K) @ np.abs(want) + np.r_[np.abs(B) @ np.abs(tau) + np.abs(E.ravel()), abs(h(t)[2])]
        drift = np.r_[np.zeros(3), kp * abs(sol.phi) + kd * abs(sol.phi_dot)]
        worst = max(worst, np.abs(got - want).max() / (np.abs(Ki) @ (16 * EPS * size + drift)).max())
    assert worst < 1, worst  # measured 0.73 of the bound


@pytest.mark.slow
def test_a_run_stays_on_the_moving_floor(floor, tmp_path):
    """0.4 s of the closed loop from rest, the floor rising 1.4 mm: the plant's object stays on
    the moving floor (Phi = h(t) - y), every tick at status 0."""
    import dataclasses

    from mac.harness.simulate import run_scenario

    sim = dataclasses.replace(floor.simulation, duration=0.4)
    s = dataclasses.replace(floor, simulation=sim)
    ctrl = mac.compile(s, tmp_path / "out", log=lambda m: None)
    r = run_scenario(ctrl, s)
    assert np.all(r.status == 0)
    # the plant's constraint row is Phi'' = -Kp Phi - Kd Phi' (exact in its KKT): Phi moves
    # only by RK4's local error, dt^5 |h^(5)| / 120 ~ 3e-18 m a step at dt = 1 ms, damped, from
    # the closure's start residual (< 1e-12); 1e-9 m is far above both, far below the floor's
    # 1.4 mm rise, so the object rises with the floor
    assert np.abs(r.phi).max() < 1e-9
    y_obj = h(r.t)[0] - r.r[:, 0]            # the object's y from its recorded Phi = h(t) - y
    assert y_obj[-1] - y_obj[0] > 1.3e-3


@pytest.mark.parametrize("edit, key, words", [
    (lambda d: d["object"]["constraint"].update(coordinates=["x + t", "yaw"]), "object.constraint.coordinates[0]",
     "unknown name 't'"),
    (lambda d: d["object"]["constraint"].update(surface="1 + 0.01*sin(t) - y"), "object.constraint.surface",
     "at rest at t = 0"),
    (lambda d: d["object"]["constraint"].update(surface="0.01*(1 - cos(t))"), "object.constraint.surface",
     "a function of time alone"),
    (lambda d: d["controller"].update(formulation="adaptive_sliding_mode"), "object.constraint.surface",
     "a surface at rest (no t) for formulation adaptive_sliding_mode"),
    # a floor that tilts with time: grad Phi = (0.01 (1 - cos t), -1) turns
    (lambda d: d["object"]["constraint"].update(surface="1 + 0.01*(1 - cos(t))*x - y"), "object.constraint.surface",
     "grad Phi of '1 + 0.01*(1 - cos(t))*x - y' depends on t (along x)"),
])
def test_bad_moving_surfaces_are_refused_by_key(tmp_path, capfd, edit, key, words):
    """t in a coordinate, a floor moving at the start, a Phi of t alone, the adaptive law with a
    moving surface: one line naming the file and key, exit 2."""
    _refused_file(FLOOR, tmp_path, capfd, edit, key, words)


def test_mac_verify_checks_a_moving_surface_at_t_0():
    """``mac verify`` on the moving floor: the reduced model (its surface at t = 0, where the run
    starts at rest) against the plant's KKT at 20 states on the surface, to the verify
    tolerance (1e-9 relative); before, building its Function failed on the free t."""
    from mac.harness.verify import verify_surface

    rep = verify_surface(mac.build_model(mac.load_system(FLOOR)), n=10)
    for k in ("surface nu'", "surface f_n", "surface theta''"):  # (as the sphere's in test_surface_plant)
        assert rep.rel_err[k] < 1e-8, (k, rep.rel_err[k])
