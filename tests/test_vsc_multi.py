"""002 with two constraints (issue 27; 002 eq. 10-12 with Phi in R^k): the object of
examples/two_planar3_corner.yaml held in a corner, on a floor Phi_1 = 1 - y and against a wall
Phi_2 = -x, its yaw the one motion coordinate, f_n1 and f_n2 its normal forces.

References, none of them mac's model or law: the closed chain's D, E, G, B, J_theta, dE/dtheta'
from Pinocchio (tests/asm_reference.py, the same arms and object as two_planar3_circle.yaml), the
corner's coordinates r = [1 - y, -x, yaw] written out below (the contact point is the object
origin and the planar twist is the pose's rate, so J_r is a constant permutation with signs and
J_r' = 0), and 002's law (eq. 22, 25, 34-37) written out in numpy with k = 2 force channels.
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

import mac
from mac.model import closure
from test_variable_structure import _refused as _refused_vs

ROOT = Path(__file__).resolve().parents[1]
CORNER = ROOT / "examples" / "two_planar3_corner.yaml"
CIRCLE = ROOT / "examples" / "two_planar3_circle.yaml"
EPS = np.finfo(float).eps

#: r = [Phi_1, Phi_2, yaw] = [1 - y, -x, yaw] in nu = [v_x, v_y, w_z]: dr/dnu, by hand
J_R = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def corner():
    return mac.load_system(CORNER)


@pytest.fixture(scope="module")
def model(corner):
    return mac.build_model(corner)


@pytest.fixture(scope="module")
def numbers():
    """Pinocchio's closed chain (asm_reference.Reference of the circle example: the same arms,
    grasps and object as the corner's; its own surface rows are not used here)."""
    from asm_reference import Reference

    return Reference(mac.load_system(CIRCLE)).numbers


@pytest.fixture(scope="module")
def compiled(corner, tmp_path_factory):
    return mac.compile(corner, tmp_path_factory.mktemp("corner") / "out")


@pytest.fixture(scope="module")
def compiled_numeric(tmp_path_factory):
    """The corner's size-first build with its 3 x 3 systems solved at run time (the law's
    threshold DirectLaw.NUMERIC_MIN lowered to 3, as two PUMA 560's 6 x 6 ones are by default):
    the QR inverses, the looped products and the SX in stages of mac.laws.base.staged."""
    from mac.laws.base import DirectLaw

    d = tmp_path_factory.mktemp("corner_size")
    doc = yaml.safe_load(CORNER.read_text())
    doc.setdefault("codegen", {})["optimize"] = "size"
    (d / CORNER.name).write_text(yaml.safe_dump(doc, sort_keys=False))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(DirectLaw, "NUMERIC_MIN", 3)
        compiled = mac.compile(d / CORNER.name, d / "out", log=lambda m: None)
    assert "casadi_qr" in (d / "out" / "c" / "two_planar_corner_control.c").read_text()
    return compiled


def _states(system, model, n, seed=0):
    """Closed states in the corner (the object origin at (0, 1), yaw random), turning about it
    (nu = [0, 0, w]: Phi_1' = Phi_2' = 0), with random references, readings and integrals."""
    rng = np.random.default_rng(seed)
    q0 = closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    cc = model.closed_chain
    Jf = ca.Function("J", [cc.theta], [ca.vertcat(*cc.J_theta)])
    out = []
    for _ in range(n):
        yaw = 0.15 * rng.standard_normal()
        q = closure(system, np.array([0.0, 1.0, yaw]), q0, model=model)
        nu = np.array([0.0, 0.0, rng.standard_normal()])
        x = np.r_[q, np.asarray(Jf(q)) @ nu]
        ref = np.zeros((3, 3))        # rows yaw, f_n1, f_n2; columns y_d, y_d', y_d''
        ref[0] = yaw + 0.05 * rng.standard_normal(), rng.standard_normal(), rng.standard_normal()
        ref[1:, 0] = 20 + 5 * rng.standard_normal(2)
        f_meas = ref[1:, 0] + 2 * rng.standard_normal(2)
        out.append((x, ref, f_meas, 0.1 * rng.standard_normal(2)))
    return out


def _law(system, numbers, x, ref, f, integral) -> dict:
    """002's law (eq. 22, 25, 34-37) with k = 2 constraints, in numpy: r = [Phi_1, Phi_2, yaw],
    s = [K1 sigma_1, K1 sigma_2, e' + lambda e], the gains per output (yaw, f_n1, f_n2) put in
    the paper's order (f_n1, f_n2, yaw)."""
    o = system.controller.options
    g = {k: np.r_[np.asarray(v, float)[1:], np.asarray(v, float)[:1]] for k, v in o.sliding.items()
         if k != "bounds_state"}
    n = len(x) // 2
    D, E, G, B, _, _, _, nu, Jth, dE = numbers(x[:n], x[n:])
    nu = nu.ravel()
    e_p = _yaw(numbers, x) - ref[0, 0]
    ed_p = (J_R @ nu)[2] - ref[0, 1]
    e_f = f - ref[1:, 0]
    sigma = integral + o.period * e_f
    K1, lam = g["lambda"][:2], g["lambda"][2]
    s = np.r_[K1 * sigma, ed_p + lam * e_p]
    rd_eq = np.r_[-K1 * sigma, ref[0, 1] - lam * e_p]
    rdd_eq = np.r_[-K1 * e_f, ref[0, 2] - lam * ed_p]
    nu_eq = np.linalg.solve(J_R, rd_eq)
    nud_eq = np.linalg.solve(J_R, rdd_eq)             # J_r' = 0
    reach = g["R"] * s + (g["epsilon"] + g["bounds"]) * np.clip(s / g["boundary"], -1, 1)
    C_nu_eq = 0.5 * dE @ (Jth @ nu_eq)
    T = D @ nud_eq + C_nu_eq + G.ravel() + J_R[:2].T @ f - J_R.T @ reach   # (002, eq. 34)
    W = np.ones(B.shape[1]) if o.load_weights is None else np.asarray(o.load_weights, float)
    Wi = np.diag(1 / W)
    tau = Wi @ B.T @ np.linalg.solve(B @ Wi @ B.T, T)                        # (eq. 37)
    scale = (np.abs(D) @ np.abs(nud_eq) + 0.5 * np.abs(dE) @ np.abs(Jth @ nu_eq) + np.abs(G.ravel())
             + np.abs(J_R[:2].T) @ np.abs(f) + np.abs(J_R.T) @ (np.abs(g["R"] * s) + g["epsilon"] + g["bounds"])).max()
    kappa = max(np.linalg.cond(D), np.linalg.cond(B @ Wi @ B.T))
    return dict(tau=tau, T=T, B=B, D=D, dE=dE, Jth=Jth, nu=nu, nu_eq=nu_eq, nud_eq=nud_eq, s=s, sigma=sigma,
                reach=reach, scale=scale, kappa=kappa, E=E.ravel())


def _yaw(numbers, x) -> float:
    """The object's yaw from Pinocchio's arm-0 kinematics (asm_reference.Reference.kinematics)."""
    ref = numbers.__self__  # (numbers: a bound method of asm_reference.Reference)
    n = len(x) // 2
    return float(ref.kinematics(x[:n], x[n:])["yaw"])


def _plant_state(plant, model, x):
    """The surface plant's configuration and velocity at the controller's x = [q, qd] (as
    tests/test_variable_structure.py: the object from arm 0, its local twist from nu)."""
    n = model.nq
    c, _ = plant.initial(x[:n], np.zeros(n))
    cc = model.closed_chain
    nu = np.asarray(ca.Function("nu", [cc.theta, cc.theta_d], [cc.nu_])(x[:n], x[n:])).ravel()
    T = plant.object_pose(c)
    v = np.concatenate([x[n:], T.rotation.T @ np.array([nu[0], nu[1], 0.0]), T.rotation.T @ np.array([0, 0, nu[2]])])
    return c, v


def test_the_corner_is_read_as_two_constraints(corner, model, compiled):
    """surfaces gives k = 2: outputs yaw, f_n1, f_n2 (relative degrees 2, 0, 0), two force
    readings and two force integrals; the coordinates r = [1 - y, -x, yaw] at the start."""
    c = corner.object.constraint
    assert c.k == 2 and c.surfaces == ("1 - y", "-x") and c.coordinates == ("yaw",)
    assert compiled.relative_degree == (2, 0, 0) and compiled.nmeas == 2
    assert np.array_equal(compiled.state, [0.0, 0.0])
    from mac.model import surface_coordinates

    np.testing.assert_allclose(surface_coordinates(corner, [0.0, 1.0, 0.3]), [0.0, 0.0, 0.3], atol=1e-15)
    np.testing.assert_allclose(surface_coordinates(corner, [0.2, 0.5, -0.1]), [0.5, -0.2, -0.1], atol=1e-15)


def test_the_plant_solves_the_corner_constraints(corner, model, numbers):
    """The surface plant's KKT with the grasps and two surface rows (Pinocchio) against the
    reduced constrained dynamics solved in numpy from Pinocchio's closed chain and the corner's
    J_phi by hand: [D J_phi'; J_phi 0] [nu'; f] = [B tau - E; 0] (002 eq. 10-14, Phi'' = J_phi
    nu' as J_r' = 0), at closed states turning in the corner under random torques."""
    from mac.harness.plants import SurfacePlant

    plant = SurfacePlant(corner, plant_object=False)
    assert plant.nconstraints == 2
    rng = np.random.default_rng(7)
    worst = 0.0
    for x, *_ in _states(corner, model, 6, seed=2):
        n = len(x) // 2
        D, E, _, B, *_ = numbers(x[:n], x[n:])
        tau = np.linalg.lstsq(B, E.ravel(), rcond=None)[0] + 20 * rng.standard_normal(n)
        Jp = J_R[:2]
        K = np.block([[D, Jp.T], [Jp, np.zeros((2, 2))]])
        rhs = np.r_[B @ tau - E.ravel(), 0.0, 0.0]
        want = np.linalg.solve(K, rhs)
        c, v = _plant_state(plant, model, x)
        sol = plant.solve(c, v, tau)
        got = np.r_[plant.object_acceleration(c, v, sol.a), sol.normal_forces]
        assert np.abs(sol.phis).max() < 1e-12 and sol.normal_forces.shape == (2,)
        # the two solves of one system: each side's matrix and right-hand side are sums rounded
        # to eps (16 eps of their magnitudes, a ~10-term sum x 2), through K^-1; the plant's
        # Baumgarte term -Kp Phi - Kd Phi' (its constraint rows) enters through K^-1 too
        Ki = np.linalg.inv(K)
        kp, kd = plant.baumgarte
        drift = np.r_[np.zeros(3), kp * np.abs(sol.phis) + kd * np.abs(sol.phi_dots)]
        size = np.abs(K) @ np.abs(want) + np.r_[np.abs(B) @ np.abs(tau) + np.abs(E.ravel()), 0.0, 0.0]
        bound = (np.abs(Ki) @ (16 * EPS * size + drift)).max()
        worst = max(worst, np.abs(got - want).max() / bound)
    assert worst < 1, worst  # measured 0.70 of the bound


def test_holding_in_the_corner_balances_the_two_normal_forces(corner, model, numbers):
    """At rest, the model's holding torque for f = (25, 8) N (B tau = E + J_phi' f, 002 eq. 11
    at nu' = 0): the plant stays still, reads both forces, and the arms' forces on the object
    are its weight plus f_1 grad Phi_1 + f_2 grad Phi_2 = (-f_2, -f_1) in the plane (statics)."""
    from mac.harness.plants import SurfacePlant

    plant = SurfacePlant(corner, plant_object=False)
    q = closure(corner, corner.simulation.object_pose, corner.simulation.q0, model=model)
    D, E, _, B, *_ = numbers(q, np.zeros_like(q))
    f = np.array([25.0, 8.0])
    tau = np.linalg.lstsq(B, E.ravel() + J_R[:2].T @ f, rcond=None)[0]
    c, v = plant.initial(q, np.zeros_like(q))
    sol = plant.solve(c, v, tau)
    # round-off of the holding torque's sums (|E| ~ 1e3 N m) through the KKT: 1e-9 N, m/s^2
    assert np.abs(sol.a).max() < 1e-9
    np.testing.assert_allclose(sol.normal_forces, f, rtol=0, atol=1e-9)
    w = plant.contact_wrenches(c, v, tau).reshape(-1, 6)
    m = corner.object.mass
    np.testing.assert_allclose(w[:, :3].sum(axis=0), -m * np.asarray(corner.gravity) + np.array([-f[1], -f[0], 0]),
                               atol=1e-8)


@pytest.mark.parametrize("build", ["compiled", "compiled_numeric"])
def test_the_compiled_step_is_002_with_two_constraints(corner, model, numbers, build, request):
    """The C step at random corner states equals 002's eq. 22-37 with two force channels written
    out in numpy, and both force integrals advance by period x (f_ni - f_ndi): the speed build
    and the size-first one whose solves are numeric (casadi_qr in its C; each inverse's
    round-off is eps times its condition, within kappa's for these systems: measured 0.86)."""
    compiled = request.getfixturevalue(build)
    worst = 0.0
    for x, ref, f, integral in _states(corner, model, 12):
        compiled.state = list(integral)
        u = compiled.step_x(0.0, x, ref, f)
        assert compiled.last_status == 0
        k = _law(corner, numbers, x, ref, f, integral)
        # as tests/test_variable_structure.py: T's terms sum to `scale`, each rounded to eps (a
        # ~10-term sum: < 8 eps scale), through solves of condition kappa
        worst = max(worst, np.abs(u - k["tau"]).max() / (EPS * k["kappa"] * k["scale"]))
        bound = 2 * EPS * (np.abs(integral) + np.abs(k["sigma"]))
        assert np.all(np.abs(compiled.state - k["sigma"]) <= bound)
    assert worst < 8, worst  # measured 0.93 eps kappa scale


def test_the_closed_loop_obeys_002_eq_31_in_the_corner(corner, model, numbers, compiled):
    """With the exact object, the plant under the C torque satisfies 002's closed-loop equation
    (eq. 31-32) with both constraints: D (nu' - nu_eq') + C(nu) (nu - nu_eq) = J_phi' (f_meas -
    f_n) - J_r' (R s + eps sat(s / Delta)), the plant's nu' and (f_n1, f_n2)."""
    from mac.harness.plants import SurfacePlant

    plant = SurfacePlant(corner, plant_object=False)
    worst = 0.0
    for x, ref, f, integral in _states(corner, model, 8, seed=4):
        compiled.state = list(integral)
        u = compiled.step_x(0.0, x, ref, f)
        c, v = _plant_state(plant, model, x)
        sol = plant.solve(c, v, u)
        nud = plant.object_acceleration(c, v, sol.a)
        k = _law(corner, numbers, x, ref, f, integral)
        lhs = k["D"] @ (nud - k["nud_eq"]) + 0.5 * k["dE"] @ (k["Jth"] @ (k["nu"] - k["nu_eq"]))
        rhs = J_R[:2].T @ (f - sol.normal_forces) - J_R.T @ k["reach"]
        # round-off of the terms (their magnitudes `scale`, 16 eps each) through solves of
        # condition max(cond D, kappa), and the plant's Baumgarte term through D J_r^-1 (as
        # tests/test_variable_structure.py)
        kp, kd = plant.baumgarte
        scale = (np.abs(k["D"]) @ (np.abs(nud) + np.abs(k["nud_eq"])) + 0.5 * np.abs(k["dE"]) @ np.abs(
            k["Jth"] @ (k["nu"] - k["nu_eq"])) + np.abs(J_R[:2].T) @ (np.abs(f) + np.abs(sol.normal_forces))
            + np.abs(J_R.T) @ np.abs(k["reach"])).max()
        baum = (np.abs(k["D"] @ np.linalg.inv(J_R)[:, :2]) @ (kp * np.abs(sol.phis) + kd * np.abs(sol.phi_dots))).max()
        bound = 16 * EPS * max(np.linalg.cond(k["D"]), k["kappa"]) * scale + baum
        worst = max(worst, np.abs(lhs - rhs).max() / bound)
    assert worst < 1, worst  # measured 0.58 of the bound


def _refused(tmp_path, capfd, edit, key, words):
    _refused_file(CORNER, tmp_path, capfd, edit, key, words)


def _refused_file(path, tmp_path, capfd, edit, key, words):
    """`path` edited by `edit` is refused by ``mac compile`` (test_variable_structure's check:
    exit 2, one line naming the file and `key` with `words`, nothing written)."""
    _refused_vs(tmp_path, capfd, path, edit, key, words)


def _c(d):
    return d["object"]["constraint"]


@pytest.mark.parametrize("edit, key, words", [
    (lambda d: _c(d).update(surface="1 - y"), "object.constraint", "got both"),
    (lambda d: _c(d).pop("surfaces"), "object.constraint", "got neither"),
    (lambda d: _c(d).update(surfaces=["1 - y", "-x", "yaw - x"]), "object.constraint.surfaces",
     "a list of 1 to 2 expressions"),
    (lambda d: _c(d).update(surfaces=[]), "object.constraint.surfaces", "a list of 1 to 2 expressions"),
    (lambda d: _c(d).update(coordinates=["yaw", "x"]), "object.constraint.coordinates",
     "a list of 1 expressions (the object's 3 pose coordinates less the 2 its constraints take)"),
    (lambda d: _c(d).update(surfaces=["1 - y", "2 - 2*y"]), "object.constraint.surfaces",
     "dependent (rank 1 of 2)"),
    (lambda d: _c(d).update(surfaces=["1 - y", "yaw"]), "object.constraint.surfaces[1]",
     "grad Phi has no x, y part"),
    (lambda d: _c(d).update(surfaces=["1 - y", "x - 0.1"]), "simulate.object_pose", "Phi_2 = -0.1"),
    (lambda d: _c(d).update(surfaces=["1 - y", "q"]), "object.constraint.surfaces[1]", "unknown name 'q'"),
    (lambda d: _c(d).update(surfaces=["1 - y", "-x"], coordinates=["x"]), "object.constraint.coordinates",
     "independent of Phi"),
    (lambda d: d["controller"].update(formulation="adaptive_sliding_mode", sliding={"lambda": [20, 0.01, 0.01]}),
     "object.constraint.surfaces", "one constraint for formulation adaptive_sliding_mode"),
])
def test_bad_constraints_are_refused_by_key(tmp_path, capfd, edit, key, words):
    """Both or neither of surface and surfaces, too many or no constraints, the coordinates'
    count wrong, dependent gradients, a constraint without a position part, a start off the
    second constraint, the adaptive law with two: one line naming the file and key, exit 2."""
    _refused(tmp_path, capfd, edit, key, words)


def test_one_surface_in_surfaces_is_the_surface_key(tmp_path):
    """surfaces: [Phi] is surface: Phi: the same constraint and the same generated C, byte for
    byte (the digest included)."""
    from mac.compiler import compile_stages

    doc = yaml.safe_load(CIRCLE.read_text())
    doc["object"]["constraint"]["surfaces"] = [doc["object"]["constraint"].pop("surface")]
    (tmp_path / "src").mkdir()
    p = tmp_path / "src" / CIRCLE.name  # (the banner names the file)
    p.write_text(yaml.safe_dump(doc))
    a, b = mac.load_system(CIRCLE).object.constraint, mac.load_system(p).object.constraint
    assert b.surfaces == a.surfaces and b.k == 1 and b.more_surfaces == () and b.coordinates == a.coordinates
    for src, out in ((CIRCLE, tmp_path / "a"), (p, tmp_path / "b")):
        compile_stages(src, out, log=lambda m: None, build=False)
    files = sorted(f.relative_to(tmp_path / "a") for f in (tmp_path / "a").rglob("*") if f.is_file())
    assert files and files == sorted(f.relative_to(tmp_path / "b") for f in (tmp_path / "b").rglob("*") if f.is_file())
    for f in files:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f


def test_two_puma560_hold_a_box_on_an_edge():
    """In space (examples/two_puma560_edge.yaml: the table top z = -0.25 and a wall y = 0): at
    rest, the model's holding torque for f = (12, 7) N (B tau = E + J_phi' f, 002 eq. 11 at
    nu' = 0, J_phi with two rows): the Pinocchio plant stays still and reads both forces, the
    arms' forces on the box are its weight plus f_1 grad Phi_1 + f_2 grad Phi_2 = (0, -f_2,
    -f_1) (statics), and mac verify's reduced model agrees with the plant."""
    from mac.harness.plants import SurfacePlant
    from mac.harness.verify import surface_model_function, verify_surface

    system = mac.load_system(ROOT / "examples" / "two_puma560_edge.yaml")
    assert system.object.constraint.k == 2 and len(system.object.constraint.coordinates) == 4
    model = mac.build_model(system)
    theta = closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    _, E, B, Jp, *_ = (np.asarray(v, float) for v in surface_model_function(system, model)(theta, np.zeros_like(theta)))
    assert Jp.shape == (2, 6)
    f = np.array([12.0, 7.0])
    tau = np.linalg.lstsq(B, E.ravel() + Jp.T @ f, rcond=None)[0]
    plant = SurfacePlant(system, plant_object=False)
    x, v = plant.initial(theta, np.zeros_like(theta))
    sol = plant.solve(x, v, tau)
    # round-off of the holding torque's sums (|E| ~ 1e2 N m) through the KKT (cond ~ 1e5 for a
    # PUMA 560's wrist, as tests/test_surface_plant.py's sphere): 1e-8
    assert np.abs(sol.a).max() < 1e-8
    np.testing.assert_allclose(sol.normal_forces, f, rtol=1e-9)
    w = plant.contact_wrenches(x, v, tau).reshape(-1, 6)
    np.testing.assert_allclose(w[:, :3].sum(axis=0), -system.object.mass * np.asarray(system.gravity)
                               + np.array([0.0, -f[1], -f[0]]), atol=1e-8)
    rep = verify_surface(model, n=5, seed=1)
    for k in ("surface nu'", "surface f_n", "surface theta''"):  # (as the sphere's in test_surface_plant)
        assert rep.rel_err[k] < 1e-8, (k, rep.rel_err[k])


def test_a_start_off_the_second_surface_is_refused(corner):
    """check_on_surface takes every Phi_i: the corner's start pose moved 1 mm along x leaves the
    floor 1 - y = 0 alone and the wall -x = 0 by 1e-3 (before, only Phi_1 was checked)."""
    from mac.harness.plants.surface import check_on_surface

    pose = np.asarray(corner.simulation.object_pose, float)
    assert abs(check_on_surface(corner, pose)) < 1e-12
    moved = pose + np.array([1e-3, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"got Phi = -0\.001"):
        check_on_surface(corner, moved)


def test_the_pose_reference_refuses_two_constraints(corner):
    """The comparison's pose reference solves [Phi = 0; r_p] of one static surface: with the
    corner's two it would read f_n1 as a motion coordinate, so it refuses."""
    from mac.laws.variable_structure.harness import pose_reference

    with pytest.raises(ValueError, match="one static surface"):
        pose_reference(corner, lambda t: None, corner.simulation.object_pose)

