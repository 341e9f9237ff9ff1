"""Variable-structure control of an object sliding on a surface (issue 15; seed 002, eq. 22-37).

The compiled step is checked against 002's Theorem 2 written out in numpy from the closed
chain's matrices (D, E, B, J_r, r'' and J_theta) computed with Pinocchio (tests/asm_reference.py),
and the runtime's persistent
state (the force integral), its reset, and its fault handling against the documented rules.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import mac
import ref_surface
from mac.model import closure

ROOT = Path(__file__).resolve().parents[1]
CIRCLE = ROOT / "examples" / "two_planar3_circle.yaml"


@pytest.fixture(scope="module")
def circle():
    return mac.load_system(CIRCLE)


@pytest.fixture(scope="module")
def compiled(circle, tmp_path_factory):
    return mac.compile(circle, tmp_path_factory.mktemp("vsc") / "out")


def _model_numbers(system):
    """mac's model (for closure's start) and the closed chain's matrices at (theta, theta_d) as
    numpy, for the reference law: from Pinocchio (crba, nle, frame Jacobians and classical
    accelerations) and the surface's coordinates written out by hand (tests/asm_reference.py,
    the same arms, object and ring as the adaptive law's example), not from mac's model."""
    from asm_reference import Reference

    return mac.build_model(system), Reference(system).numbers


#: 002's law in numpy and its round-off scale (tests/ref_surface.py, shared with test_firmware)
_sliding_terms, _reference_torque = ref_surface.sliding_terms, ref_surface.reference_torque


def _states(system, model, n, seed=0):
    rng = np.random.default_rng(seed)
    q = closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    out = []
    for _ in range(n):
        ref = rng.standard_normal((3, 3))
        ref[0, 0] -= np.pi / 2
        out.append((np.r_[q + 0.02 * rng.standard_normal(6), 0.3 * rng.standard_normal(6)], ref,
                    20 + 5 * rng.standard_normal(), rng.standard_normal()))
    return out


def test_the_compiled_step_is_002_theorem_2(circle, compiled):
    """At random states, references, force readings and integrals the C step equals 002's eq.
    34-37 written out in numpy, its generalized force is T (B tau = T, eq. 8), and the force
    integral advances by period x (f_n - f_nd)."""
    m, numbers = _model_numbers(circle)
    worst = worst_T = 0.0
    for x, ref, f_n, integral in _states(circle, m, 20):
        compiled.state = [integral]
        u = compiled.step_x(0.0, x, ref, [f_n])
        assert compiled.last_status == 0
        tau, T, B, sigma = _reference_torque(circle, numbers, x, ref, f_n, integral)
        # round-off: T's entries are sums whose terms' magnitudes add up to `scale`, each rounded
        # to eps (a random-walk sum of ~10 terms: < 8 eps scale), through the solves with J_r,
        # D and B W^-1 B' (condition numbers kappa 11-13); measured at most 0.50 (tau) and 1.06
        # (B tau against T) eps kappa scale, asserted < 8
        scale, kappa = ref_surface.roundoff_scale(circle, numbers, x, ref, f_n, integral)
        unit = np.finfo(float).eps * kappa * scale
        worst = max(worst, np.abs(u - tau).max() / unit)
        worst_T = max(worst_T, np.abs(B @ u - T).max() / unit)
        # sigma = integral + period e_f: two roundings
        assert abs(compiled.state[0] - sigma) <= 2 * np.finfo(float).eps * (abs(integral) + abs(sigma))
    assert worst < 8 and worst_T < 8, (worst, worst_T)


def test_the_state_resets_and_a_fault_keeps_it(circle, compiled):
    """reset restores the initial integral (0); a non-finite state input holds the last input
    and keeps the state (HELD | NONFINITE_INPUT); a non-finite force reading reads its
    reference instead (a fresh input, the integral not advanced by a NaN)."""
    m, _ = _model_numbers(circle)
    codes = compiled.status_codes
    (x, ref, f_n, _), = _states(circle, m, 1, seed=3)
    compiled.reset()
    u0 = compiled.step_x(0.0, x, ref, [f_n])
    s1 = compiled.state.copy()
    # integral = 0 + period (f_n - f_nd): two roundings, of eps of period (|f_n| + |f_nd|) at most
    period = circle.controller.options.period
    assert abs(s1[0] - period * (f_n - ref[-1, 0])) <= 2 * np.finfo(float).eps * period * (abs(f_n) + abs(ref[-1, 0]))
    bad = x.copy()
    bad[2] = np.nan
    u = compiled.step_x(0.0, bad, ref, [f_n])
    assert compiled.last_status == codes["NONFINITE_INPUT"] | codes["HELD"]
    assert np.array_equal(u, u0) and np.array_equal(compiled.state, s1)
    u = compiled.step_x(0.0, x, ref, [np.inf])
    assert compiled.last_status == codes["NONFINITE_INPUT"] and np.all(np.isfinite(u))
    assert np.array_equal(compiled.state, s1)  # e_f = 0: the integral unchanged
    compiled.reset()
    assert np.array_equal(compiled.state, [0.0])
    with pytest.raises(TypeError, match="sliding-mode"):
        compiled.alpha(x[:6], x[6:])
    z = compiled.transform(x[:6], x[6:])
    _, numbers = _model_numbers(circle)
    rho, Jr, nu = (numbers(x[:6], x[6:])[i] for i in (4, 5, 7))
    rd = Jr @ nu.ravel()
    # round-off of two evaluations of the same coordinates: 16 eps of the pose's size (~1 m,
    # rad) for r_p, of |J_r| |nu| for its rates (measured 0.05 of that)
    eps = np.finfo(float).eps
    bound = 16 * eps * np.r_[1 + abs(rho[1, 0]), np.abs(Jr[1]) @ np.abs(nu.ravel()),
                             1 + abs(rho[2, 0]), np.abs(Jr[2]) @ np.abs(nu.ravel())]
    assert np.all(np.abs(z - [rho[1, 0], rd[1], rho[2, 0], rd[2]]) <= bound), (z, bound)


def test_the_surface_coordinates_are_002s(circle):
    """r = [Phi, -(r_f + a) phi, theta] and J_r of 002 sec. 4 (the curvilinear choice) at the
    object on the ring: J_c = [[cos phi, sin phi, 0], [-sin phi, cos phi, 0] * a..., [0, 0, 1]]."""
    m, numbers = _model_numbers(circle)
    q = closure(circle, [np.cos(1.2), np.sin(1.2), 0.1], circle.simulation.q0, model=m)
    rho, Jr = (numbers(q, np.zeros(6))[i] for i in (4, 5))
    phi = 1.2
    # r_p1 = -sqrt(x^2 + y^2) atan2(y, x): d/dp = -[phi cos + (-sin), phi sin + cos] at r = 1
    want = np.array([[np.cos(phi), np.sin(phi), 0],
                     [-(phi * np.cos(phi) - np.sin(phi)), -(phi * np.sin(phi) + np.cos(phi)), 0],
                     [0, 0, 1]])
    # closure stops with the grasp (so the object pose) within tol = 1e-12 (mac.model.closure):
    # r is off by |J_r| tol, J_r by its Hessians' |H| tol (entries <= 3 + phi on the unit
    # circle: asm_reference.surface_coordinates), x 2.  Measured 3.6e-15 and 6.7e-16: Newton's
    # last step lands far below tol (quadratic convergence), hence the bounds' 1e3-1e4 margin
    tol = 1e-12
    assert np.all(np.abs(rho.ravel() - [0.0, -phi, 0.1]) <= 2 * tol * np.abs(want).sum(axis=1)), rho
    assert np.all(np.abs(Jr - want) <= 2 * tol * 2 * (3 + phi)), Jr - want


def _plant_state(plant, system, model, x):
    """The surface plant's configuration and velocity at the controller's x = [q, qd] (the
    closed chain's: the object from arm 0, its twist nu = J_theta^+ qd)."""
    n = model.nq
    c, v = plant.initial(x[:n], np.zeros(n))
    cc = model.closed_chain
    nu = np.asarray(ca.Function("nu", [cc.theta, cc.theta_d], [cc.nu_])(x[:n], x[n:])).ravel()
    T = plant.object_pose(c)
    v = np.concatenate([x[n:], T.rotation.T @ np.array([nu[0], nu[1], 0.0]), T.rotation.T @ np.array([0, 0, nu[2]])])
    return c, v


@pytest.mark.exactness("variable_structure")
def test_the_closed_loop_obeys_002_eq_31_on_the_plant(circle, compiled):
    """With the exact object, the Pinocchio surface plant under the C torque satisfies the
    closed-loop equation behind 002's Theorem 1 (eq. 31-32) at every tested state:
    D (nu' - nu_eq') + C(nu) (nu - nu_eq) = J_phi' (f_meas - f_n) - J_r' (R s + eps sat(s / Delta)),
    nu - nu_eq = J_r^-1 s, with the plant's nu' and f_n (the model is the plant's object)."""
    from mac.harness.plants import SurfacePlant

    m, numbers = _model_numbers(circle)
    plant = SurfacePlant(circle, plant_object=False)
    eps = np.finfo(float).eps
    worst = worst_nu = worst_s = 0.0
    rng = np.random.default_rng(5)
    q0 = closure(circle, circle.simulation.object_pose, circle.simulation.q0, model=m)
    Jf = ca.Function("J", [m.closed_chain.theta], [ca.vertcat(*m.closed_chain.J_theta)])
    for _ in range(8):
        a = 1.2 + 0.3 * rng.standard_normal()
        pose = np.array([np.cos(a), np.sin(a), 0.1 * rng.standard_normal()])
        q = closure(circle, pose, q0, model=m)
        nu = np.r_[rng.standard_normal(3)]
        nu[:2] -= pose[:2] * (pose[:2] @ nu[:2])  # tangent to the ring
        J_theta = np.asarray(Jf(q))
        x = np.r_[q, J_theta @ nu]
        ref = rng.standard_normal((3, 3))
        ref[0, 0] -= np.arctan2(pose[1], pose[0])
        f_meas, integral = 20 + 5 * rng.standard_normal(), 0.1 * rng.standard_normal()
        compiled.state = [integral]
        u = compiled.step_x(0.0, x, ref, [f_meas])
        c, v = _plant_state(plant, circle, m, x)
        sol = plant.solve(c, v, u)
        nud = plant.object_acceleration(c, v, sol.a)
        k = _sliding_terms(circle, numbers, x, ref, f_meas, integral)
        g, Jr, s, nu_m, nu_eq = k["g"], k["Jr"], k["s"], k["nu"], k["nu_eq"]
        Jr_inv = np.linalg.inv(Jr)
        # nu back from theta' = J_theta nu through arm 0's Jacobian (Pinocchio): a solve of
        # condition cond(J_theta) on sums of n = 6 terms, 4 n eps cond |nu| (measured <= 0.06 of it)
        worst_nu = max(worst_nu, np.abs(nu_m - nu).max() / (24 * eps * np.linalg.cond(J_theta) * np.abs(nu).max()))
        # s = J_r (nu - nu_eq) holds where Phi' = J_phi nu = 0 (002, eq. 25): to the tangent
        # construction's and the closure's residual J_phi nu_m (through J_r^-1's first column)
        # and the solve's rounding, 8 eps cond(J_r) max(|nu|, |nu_eq|) (measured <= 0.49 of it,
        # the closure's residual Phi' = 1.4e-13 there)
        bound_s = (np.abs(Jr_inv[:, 0]) * abs(Jr[0] @ nu_m)
                   + 8 * eps * np.linalg.cond(Jr) * max(np.abs(nu_m).max(), np.abs(nu_eq).max()))
        worst_s = max(worst_s, (np.abs(nu_m - nu_eq - Jr_inv @ s) / bound_s).max())
        reach = g["R"] * s + g["epsilon"] * np.clip(s / g["boundary"], -1, 1)
        lhs = k["D"] @ (nud - k["nud_eq"]) + 0.5 * k["dE"] @ (k["Jth"] @ (nu_m - nu_eq))
        rhs = Jr[0] * (f_meas - sol.normal_force) - Jr.T @ reach
        # what separates the two sides: the plant's Baumgarte term, Phi'' = -Kp Phi - Kd Phi'
        # where the model has Phi'' = 0 (its nu' off by J_r^-1 e_1 (Kp |Phi| + Kd |Phi'|), D
        # times that), and round-off: the terms' magnitudes (`scale`) to 16 eps each (a sum of
        # ~10 rounded terms, x 2) through solves of condition max(cond D, cond J_r)
        Kp, Kd = plant.baumgarte
        scale = (np.abs(k["D"]) @ (np.abs(nud) + np.abs(k["nud_eq"]))
                 + 0.5 * np.abs(k["dE"]) @ np.abs(k["Jth"] @ (nu_m - nu_eq))
                 + np.abs(Jr[0]) * (abs(f_meas) + abs(sol.normal_force)) + np.abs(Jr.T) @ np.abs(reach)).max()
        baumgarte = (np.abs(k["D"] @ Jr_inv[:, 0]) * (Kp * abs(sol.phi) + Kd * abs(sol.phi_dot))).max()
        bound = 16 * eps * max(np.linalg.cond(k["D"]), np.linalg.cond(Jr)) * scale + baumgarte
        worst = max(worst, np.abs(lhs - rhs).max() / bound)
    # measured: at most 0.71 of the bound (2.1e-13 of |rhs|; there the closure's Phi = 1.1e-13
    # and Baumgarte's share is 4.5e-9 of the 7.9e-9 bound), elsewhere 0.02-0.16
    assert worst < 1 and worst_nu < 1 and worst_s < 1, (worst, worst_nu, worst_s)


def _rest_error(system, q) -> np.ndarray:
    """002's law at rest (e' = e'' = 0, the reference still) on the plant's object: the motion
    rows of the dynamics in r leave R s + (epsilon + delta_T) sat(s / Delta) = -dG_p, dG = J_r^-T
    (G_plant - G_model) at q (only gravity acts at rest), and e = s / lambda."""
    from mac.model import constrained_model

    mass, inertia = system.simulation.plant_object
    true = dataclasses.replace(system, object=dataclasses.replace(
        system.object, mass=system.object.mass if mass is None else mass,
        inertia=system.object.inertia if inertia is None else inertia))
    G, J = [], []
    for s_ in (system, true):
        m = mac.build_model(s_)
        cc, cm = m.closed_chain, constrained_model(s_, m)
        g0 = ca.substitute(cc.E, cc.theta_d, ca.DM.zeros(cc.theta_d.numel()))
        g_, j_ = (np.array(v) for v in ca.Function("g", [cc.theta], [g0, cm.J_r])(q))
        G.append(g_.ravel())
        J.append(j_)
    dG = np.linalg.solve(J[0].T, G[1] - G[0])[1:]
    o = system.controller.options
    R, eps, bounds, Delta, lam = (np.asarray(o.sliding[k], float)[:-1]
                                  for k in ("R", "epsilon", "bounds", "boundary", "lambda"))
    g = eps + bounds
    s = np.where(np.abs(dG) > g, -(dG - g * np.sign(dG)) / R, -dG * Delta / (R * Delta + g))
    return s / lam


@pytest.mark.slow
def test_002s_simulation_beats_the_exact_linearization_on_the_wrong_object(circle, tmp_path):
    """002 sec. 4 on the Pinocchio surface plant, the true object 40 kg / 4 kg m^2 against the
    controller's 20 / 2 (gains as printed): the variable-structure law's motion errors are
    below the exact-linearization closed-chain law's on the same wrong model; at rest its
    error is the one its reaching law leaves against the model's gravity error (analytic,
    :func:`_rest_error`), its force is f_nd, and the object stays on the surface."""
    from mac.laws.variable_structure import harness as surface

    vsc, lin = surface.compare(circle, tmp_path)
    e_v, _ = vsc.max_errors(after=0.1)
    e_l, _ = lin.max_errors(after=0.1)
    # 002's claim: below the exact linearization's on the wrong object (a margin beyond the
    # claim would need a model of both loops' transients); measured 5.2 mm / 9.9 mm and
    # 2.5e-5 / 4.6e-4 rad (0.52 and 0.054)
    assert np.all(e_v < e_l), (e_v, e_l)
    # 0.5 s after the move the arc error is within 1.6e-4 of the analytic 4.69 mm
    assert np.allclose(vsc.r_p[-1] - vsc.r_pd[-1], _rest_error(circle, vsc.q[-1]), rtol=1e-3, atol=1e-7)
    assert abs(vsc.f_n[-1] - vsc.f_nd[-1]) < 0.01   # at f_nd = 30 N (3.5e-3 N)
    assert np.abs(vsc.phi).max() < 1e-9


def _refused(tmp_path, capfd, source: Path, edit, key: str, words: str) -> None:
    """`mac compile` of `source` edited by `edit`: exit 2, one line naming the file, the key and
    `words`, nothing written."""
    import yaml

    from mac.cli import main

    doc = yaml.safe_load(source.read_text())
    edit(doc)
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(doc))
    code = main(["compile", str(p), "-o", str(tmp_path / "out")])
    err = capfd.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert f"{p}: {key}:" in err and words in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("edit, key, words", [
    (lambda d: d["object"]["constraint"].update(surface="sqrt(x**2 + q**2) - 1"), "object.constraint.surface",
     "unknown name 'q'"),
    (lambda d: d["object"]["constraint"].update(surface="2"), "object.constraint.surface", "is a constant"),
    (lambda d: d["object"]["constraint"].update(coordinates=["x"]), "object.constraint.coordinates",
     "a list of 2 expressions"),
    (lambda d: d["object"]["constraint"].update(coordinates=["x", "x"]), "object.constraint.coordinates",
     "independent of Phi"),
    (lambda d: d["simulate"].update(object_pose=[0, 1.1, 0]), "simulate.object_pose", "Phi = 0.1"),
    (lambda d: d["object"].pop("constraint"), "object.constraint", "needs the surface"),
    (lambda d: d["controller"].update(poles={"omega_n": 5}), "controller.poles", "controller.sliding"),
    (lambda d: d["controller"].update(adaptation={"gamma": 1}), "controller.adaptation",
     "adaptive_sliding_mode only"),
    (lambda d: d["controller"]["sliding"].update(boundary=[0.1, 0.1]), "controller.sliding.boundary", "3"),
    (lambda d: d.update(controller={"formulation": "closed_chain"}), "object.constraint",
     "variable_structure or adaptive_sliding_mode only"),
])
def test_bad_constraint_input_is_refused_by_key(tmp_path, capfd, edit, key, words):
    """A bad surface, coordinates, start pose or gain: one line naming the file and the key,
    exit 2, nothing written."""
    _refused(tmp_path, capfd, CIRCLE, edit, key, words)


@pytest.mark.slow
def test_mac_simulate_runs_and_plots_002(tmp_path, capfd):
    """mac simulate on 002's world-coordinate example: the errors over simulate.window, f_n,
    the drift off the surface, and 002's figure set."""
    from mac.cli import main

    png = tmp_path / "fig.png"
    code = main(["simulate", str(ROOT / "examples" / "two_planar3_circle_world.yaml"), "-o", str(tmp_path / "out"),
                 "--plot", str(png)])
    out = capfd.readouterr().out
    assert code == 0, out
    assert "the object 40 kg, the model's 20 kg" in out and "f_n, the object's push on the surface" in out
    # the final x error printed against the analytic rest error, at the pose it leaves (a
    # fixed point from the reference's end pose), the final force against f_nd
    from mac.laws.variable_structure import harness as surface
    from mac.harness.simulate import scenario_reference

    system = mac.load_system(ROOT / "examples" / "two_planar3_circle_world.yaml")
    sim = system.simulation
    q0 = closure(system, sim.object_pose, sim.q0)
    ref = scenario_reference(system, q0)
    e = np.zeros(2)
    for _ in range(3):
        shifted = lambda t: [np.asarray(ref(t)[0], float) + np.r_[e, 0.0], *ref(t)[1:]]
        end = surface.pose_reference(system, shifted, sim.object_pose)(sim.duration)[0]
        e = _rest_error(system, closure(system, end, q0))
    final = float(out.split("final position error ")[1].split()[0])
    assert final == pytest.approx(1e3 * abs(e[0]), rel=3e-3), (final, e)  # 5.39 mm, printed to 3 digits
    assert float(out.split("final force error ")[1].split()[0]) < 0.01, out
    assert png.stat().st_size > 10_000 and "002's Figs. 3-10" in out


SLIDE = ROOT / "examples" / "two_puma560_slide.yaml"


@pytest.mark.parametrize("edit, key, words", [
    # 002's R = 1000 and epsilon = 1 on the box's angles (inertias 0.2-0.4 kg m^2): 40x too much for 1 ms
    (lambda d: [d["controller"]["sliding"].pop(k) for k in ("R", "epsilon")], "controller.sliding.R",
     "moves 40.3 of s per tick"),
    # K1 = 0.2 against the chain's 15 kg along the normal: the force error x -1.98 per tick
    (lambda d: d["controller"]["sliding"].update({"lambda": [20] * 5 + [0.2]}), "controller.sliding.lambda",
     "multiplied by -1.98 per tick"),
])
def test_gains_the_tick_cannot_close_are_refused(tmp_path, capfd, edit, key, words):
    """Sampled at controller.period, the sliding motion and the force loop close only below
    their limits at the start pose: beyond them the compile stops with one line naming the key
    and the factor, and writes nothing."""
    _refused(tmp_path, capfd, SLIDE, edit, key, words)


@pytest.mark.slow
def test_two_puma560_slide_a_box_on_a_table(tmp_path):
    """The spatial case: two PUMA 560 slide a box (6 kg; the model's 4 kg) on a table along x,
    y and its yaw while pressing it down with 10 -> 15 N.  On the Pinocchio surface plant, at
    rest after the move, the motion error is the analytic one (:func:`_rest_error`: 0, the
    weight the model lacks pointing along the normal, where the force loop takes it), the
    force is f_nd, and the box stays on the table."""
    from mac.harness.simulate import run_scenario

    system = mac.load_system(SLIDE)
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    r = run_scenario(ctrl, system)
    assert np.all(r.status == 0)
    want = _rest_error(system, r.q[-1])
    assert np.abs(want).max() < 1e-10
    assert np.allclose(r.e[-1, :-1], want, atol=1e-8), r.e[-1]  # 1e-9 m, rad reached
    assert abs(r.force_errors()[-1]).max() < 1e-3               # 2e-6 N off f_nd
    assert np.abs(r.phi).max() < 1e-9
