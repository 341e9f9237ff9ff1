"""The held object on a rigid, frictionless surface (issue 15; 002, eq. 10-14; 003): the plant
(:class:`mac.harness.plants.SurfacePlant`, an explicit KKT beside Pinocchio's grasps) and
``mac verify``'s check of the controller's reduced model against it."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

import mac
from mac.harness.plants import SurfacePlant, check_on_surface, make_plant
from mac.harness.verify import project_to_surface, surface_model_function, surface_samples, verify_surface
from mac.model import build_model, closure

from conftest import EXAMPLES

CIRCLE = EXAMPLES / "two_planar3_circle.yaml"


@pytest.fixture(scope="module")
def circle():
    system = mac.load_system(CIRCLE)
    return system, build_model(system)


def _holding(system, model, plant, f_n: float):
    """The closed start state at rest and the minimum-norm torques that hold the object still
    pressing with f_n: B tau = E + J_phi' f_n (002, eq. 11 at nu' = 0)."""
    theta = closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    fn = surface_model_function(system, model)
    _, E, B, Jp, *_ = (np.asarray(v, float) for v in fn(theta, np.zeros_like(theta)))
    tau = np.linalg.lstsq(B, E.ravel() + Jp.ravel() * f_n, rcond=None)[0]
    x, v = plant.initial(theta, np.zeros_like(theta))
    return x, v, tau


def test_verify_check_on_the_circle(circle):
    """(a) The reduced model's nu', f_n, theta'' equal the plant's constraint dynamics at random
    closed states on the ring (the plant's object the model's)."""
    _, model = circle
    rep = verify_surface(model, n=20, seed=3)
    print(rep.table())
    for k in ("surface nu'", "surface f_n", "surface theta''"):
        assert rep.rel_err[k] < 1e-8, (k, rep.rel_err[k])
    assert rep.ok
    # the model's KKT returns the motion the sample's torques were made for
    for s in surface_samples(model, n=5, seed=4):
        np.testing.assert_allclose(s["nu_dot_model"], s["nu_dot_target"], rtol=0, atol=1e-9)
        assert s["f_n_model"] == pytest.approx(s["f_n_target"], rel=1e-10)
        assert abs(s["phi"]) < 1e-12 and s["drift"] < 1e-11


def test_holding_torque_holds_the_object_and_presses_with_f_n(circle):
    """(b) The model's holding torque for a chosen f_n: the plant stays at rest and its normal
    force is f_n; the arms carry the object's weight plus the surface's reaction -f_n grad Phi
    (for the ring at [0, 1] the object presses up and out, grad Phi = +y)."""
    system, model = circle
    plant = SurfacePlant(system, plant_object=False)
    for f_n in (25.0, -10.0):
        x, v, tau = _holding(system, model, plant, f_n)
        a = plant.acceleration(x, v, tau)
        assert np.abs(a).max() < 1e-9, a
        assert plant.normal_force(x, v, tau) == pytest.approx(f_n, rel=1e-10, abs=1e-9)
        w = plant.contact_wrenches(x, v, tau).reshape(-1, 6)
        m = system.object.mass
        np.testing.assert_allclose(w[:, :3].sum(axis=0), -m * np.asarray(system.gravity) + f_n * np.array([0, 1, 0]),
                                   atol=1e-8)
    # the true object (simulate.plant.object: 40 kg, not 20) on the ring's top: its extra weight
    # rests on the surface (grad Phi vertical), it stays still and presses 20 g N harder (down)
    true = SurfacePlant(system)
    assert true.model.inertias[true.obj].mass == 40.0 and true.model.inertias[true.obj].inertia[2, 2] == 4.0
    assert plant.model.inertias[plant.obj].mass == 20.0
    x, v, tau = _holding(system, model, true, 25.0)
    assert np.abs(true.acceleration(x, v, tau)).max() < 1e-9
    assert true.normal_force(x, v, tau) == pytest.approx(25.0 - 20.0 * 9.81, rel=1e-10)
    # params["object"] overrides the plant object where it gives a field
    p = SurfacePlant(system, params={"object": {"mass": 30.0}})
    assert p.model.inertias[p.obj].mass == 30.0 and p.model.inertias[p.obj].inertia[2, 2] == 4.0
    assert type(make_plant(system)) is SurfacePlant


def test_rk4_run_stays_on_the_surface(circle):
    """(c) 1 s of RK4 (dt = 1 ms) under the model's holding torque plus a sinusoid on the true
    (heavier) object: the object slides along the ring, Phi stays below 1e-8."""
    system, model = circle
    plant = make_plant(system)
    x, v, tau0 = _holding(system, model, plant, 20.0)
    s = np.concatenate([x, v])
    dt, worst, fns = 1e-3, 0.0, []
    u = lambda t: tau0 + 40.0 * np.sin(2 * np.pi * t) * np.array([1, 0, 0, 1, 0, 0])
    p0 = plant.object_pose(x).translation.copy()
    for k in range(1000):
        t = k * dt
        k1 = plant.derivative(s, u(t))
        k2 = plant.derivative(plant.advance(s, 0.5 * dt * k1), u(t + 0.5 * dt))
        k3 = plant.derivative(plant.advance(s, 0.5 * dt * k2), u(t + 0.5 * dt))
        k4 = plant.derivative(plant.advance(s, dt * k3), u(t + dt))
        s = plant.advance(s, dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        worst = max(worst, abs(plant.surface_state(s)))
        if k % 100 == 0:
            fns.append(plant.normal_force_state(s, u(t + dt)))
    moved = np.linalg.norm(plant.object_pose(s[:plant._nc]).translation - p0)
    print(f"max |Phi| {worst:.3e} m, object moved {moved:.3f} m, grasp drift {plant.drift_state(s):.3e} m, "
          f"f_n {np.round(fns, 2)} N")
    assert worst < 1e-8
    assert moved > 0.05
    assert plant.drift_state(s) < 1e-8
    r, rdot = plant.coordinates(s[:plant._nc], s[plant._nc:])
    assert abs(r[0]) < 1e-8 and abs(rdot[0]) < 1e-7


def test_start_pose_off_the_surface_is_refused(circle):
    system, model = circle
    assert abs(check_on_surface(system, [0.0, 1.0, 0.3])) < 1e-12
    with pytest.raises(ValueError, match=r"simulate\.object_pose: expected an object pose on the surface"):
        check_on_surface(system, [0.0, 1.01, 0.0])
    theta = closure(system, [0.0, 1.01, 0.0], system.simulation.q0, model=model)
    with pytest.raises(ValueError, match=r"simulate\.object_pose"):
        SurfacePlant(system).initial(theta, np.zeros_like(theta))


def test_projection_onto_the_surface(circle):
    system, _ = circle
    y = project_to_surface(system, [0.3, 1.2, 0.1])
    assert abs(np.hypot(y[0], y[1]) - 1) < 1e-14 and y[2] == 0.1


# the spatial case: two PUMA 560 pressing their box (0.3 x 0.3 x 0.2 m) onto a sphere of radius
# 0.5 m at the box's bottom centre; Phi depends on the box's attitude through that point
SPHERE = "sqrt((x - 0.55)**2 + y**2 + (z + 0.75)**2) - 0.5"


@pytest.fixture(scope="module")
def sphere(tmp_path_factory):
    doc = yaml.safe_load((EXAMPLES / "two_puma560.yaml").read_text())
    doc["name"] = "two_puma_sphere"
    doc["controller"] = {"formulation": "variable_structure"}
    doc["object"]["constraint"] = {"surface": SPHERE, "point": [0, 0, -0.1],
                                   "coordinates": ["x", "y", "yaw", "pitch", "roll"]}
    doc["simulate"] = {"object_pose": [0.55, 0, -0.15, 0, 0, 0], "q0": doc["simulate"]["q0"], "duration": 1.0}
    path = tmp_path_factory.mktemp("sphere") / "two_puma_sphere.yaml"
    path.write_text(yaml.safe_dump(doc))
    system = mac.load_system(path)
    return system, build_model(system)


def test_verify_check_spatial_sphere(sphere):
    """(d) Check (a) for two PUMA 560 (zyx) holding a box on a sphere."""
    system, model = sphere
    rep = verify_surface(model, n=10, seed=1)
    print(rep.table())
    for k in ("surface nu'", "surface f_n", "surface theta''"):
        assert rep.rel_err[k] < 1e-8, (k, rep.rel_err[k])


def test_spatial_holding_torque(sphere):
    """(b) in space: held at rest pressing with f_n = -15 N (into the sphere: -grad Phi)."""
    system, model = sphere
    plant = SurfacePlant(system)
    x, v, tau = _holding(system, model, plant, -15.0)
    assert np.abs(plant.acceleration(x, v, tau)).max() < 1e-8
    assert plant.normal_force(x, v, tau) == pytest.approx(-15.0, rel=1e-9)
    w = plant.contact_wrenches(x, v, tau).reshape(-1, 6)
    np.testing.assert_allclose(w[:, :3].sum(axis=0), -system.object.mass * np.asarray(system.gravity)
                               + (-15.0) * np.array([0, 0, 1]), atol=1e-8)


def test_mac_verify_runs_the_surface_check(capsys):
    """``mac verify`` prints the surface check beside the model's, both within tolerance."""
    import mac.cli

    assert mac.cli.main(["verify", str(CIRCLE), "--states", "4"]) == 0
    out = capsys.readouterr().out
    assert "against the plant's constraint dynamics" in out and "surface f_n" in out
    assert out.count("random states; tolerance 1e-09 relative: ok") == 2
