"""The compiled closed loop (mac.harness.fastsim.CompiledLoop) with what the Python loop alone
modelled before: the readings of ``simulate.measurement`` (noise, encoder quantization, a
delay of whole ticks) and the contact plant (ContactPlant: the penalty planes at the tips,
fixed or held by another arm, and the wrist sensors the controller reads as meas).

Why the two loops agree to round-off (_same's N eps): the readings are the same numbers --
the noise is drawn ahead from the same generator and seed in the same order
(loop.reading_noise; checked exactly below), the quantizer is the same operation (round half
to even of x / step, times step) and the delay the same index -- so each tick's reading
differs between the loops only by the states' round-off, which moves a quantized reading
only where a state lies within round-off (1e-16) of a rounding boundary of a step of 1e-5:
a chance of about 1e-11 a reading.  The contact plant is ContactPlant's equations in C++ on
Pinocchio's kinematics, RK4 on the same equations; its force row n k d is k times a position
(k = 20000 N/m), so its round-off is k times the position's: its tolerance is scaled by k.
Builds the C++ loop on first use (a few minutes, cached)."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

import mac
from mac.describe import Measurement
from mac.harness.fastsim import CompiledLoop, fallback_reason, simulate_fast
from mac.harness.loop import reading_model, reading_noise, readings
from mac.harness.plants import make_plant, nominal_params
from mac.harness.simulate import scenario_reference, simulate

from conftest import EXAMPLES
from test_fastsim import _case, _same
from test_measurement import _ur5 as _ur5_file

MEAS = {"noise": {"q": 1.0e-5, "qd": 1.0e-3}, "encoder": 524288, "delay": 2, "seed": 4}


def _ur5(tmp_path, measurement: dict | None):
    # the law without LQ's state: each tick's u a function of its reading
    return _ur5_file(tmp_path, measurement, lq=False, duration=0.3)


@pytest.fixture(scope="module")
def ur5_ctrl(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fr")
    return mac.compile(_ur5(tmp, None), tmp / "out", log=lambda m: None), tmp


def _run_both(ctrl, system, **kw):
    sim = system.simulation
    ref = scenario_reference(system, sim.q0, max(ctrl.relative_degree))
    a = simulate(ctrl, system, ref, sim.q0, duration=sim.duration, measurement=sim.measurement, **kw)
    b = simulate_fast(ctrl, system, ref, sim.q0, duration=sim.duration, fallback=False, **kw)
    return a, b


def test_the_drawn_ahead_noise_is_the_python_loops():
    """reading_noise's rows are exactly what readings adds tick after tick (one generator, one
    seed, one standard normal per entry of x in order): the two loops read the same noise."""
    names = ["q[0]", "q[1]", "qd[0]", "qd[1]"]
    m = Measurement(noise={"q": 1e-4, "qd": 2e-3}, seed=7)
    rev = np.array([True, True])
    read = readings(m, names, rev)
    got = np.array([read(np.zeros(4)) for _ in range(50)])
    sd, quantized, step = reading_model(m, names, rev)
    np.testing.assert_array_equal(reading_noise(m, sd, 50), got)
    assert reading_noise(Measurement(encoder=4096), sd * 0, 50) is None and step == 0.0
    np.testing.assert_array_equal(quantized, [True, True, False, False])  # the revolute q


def test_readings_compiled_equal_the_python_loop(ur5_ctrl):
    """Noise, quantization and a delay of two ticks, and each alone: the compiled loop's records
    equal the Python loop's to N eps (module docstring), under a parameter error."""
    ctrl, tmp = ur5_ctrl
    for meas in (MEAS, {"encoder": 65536}, {"delay": 3}, {"noise": {"q": 1e-4}, "seed": 1}):
        system = _ur5(tmp, meas)
        assert fallback_reason(ctrl, system) is None
        a, b = _run_both(ctrl, system, perturbation=0.2)
        _same(a, b)
    # the readings do reach the loop: without them the records differ by far more than round-off
    plain = _run_both(ctrl, _ur5(tmp, None), perturbation=0.2)[1]
    assert np.abs(plain.u - b.u).max() > 1e-6


def test_the_compiled_loop_reads_the_delayed_quantized_state(ur5_ctrl):
    """The definition applied to the compiled loop's own records: with encoders and a delay of
    d ticks, tick k's u is the (stateless) law at tick k on the true state of tick k - d (the
    first for k < d) rounded to the counts."""
    ctrl, tmp = ur5_ctrl
    d, counts = 3, 65536
    system = _ur5(tmp, {"encoder": counts, "delay": d})
    sim = system.simulation
    ref = scenario_reference(system, sim.q0, max(ctrl.relative_degree))
    r = CompiledLoop(ctrl, system, ref, sim.q0, duration=sim.duration).run(perturbation=0.2)
    assert ctrl.ns == 0
    step = 2 * np.pi / counts
    seen = r.x.copy()
    seen[:, :6] = step * np.round(r.x[:, :6] / step)
    ctrl.reset()
    for k in range(len(r.t) - 1):  # the last record holds the last tick's u
        rows = ref(r.t[k])
        want = ctrl.step_x(r.t[k], seen[max(0, k - d)], np.array(rows[:3]).T)
        np.testing.assert_allclose(r.u[k], want, rtol=1e-13, atol=1e-12)
    np.testing.assert_array_equal(r.u[-1], r.u[-2])


def test_a_campaign_with_readings_runs_compiled(ur5_ctrl):
    from mac import campaign as C

    _, tmp = ur5_ctrl
    res = C.run_campaign(_ur5(tmp, MEAS), 2, 0.1, 5, workers=1, duration=0.2)
    assert all(s.metrics[c]["loop"] == "compiled" for s in res.samples for c in C.CONTROLLERS)
    assert res.loop.startswith("compiled")


# ----------------------------------------------------------------------------- contact plants

def _force_tol(a, k: float) -> float:
    """The force rows' bound: N eps of k times the largest tip coordinate (module docstring)."""
    return (len(a.t) - 1) * np.finfo(float).eps * k * max(1.0, float(np.abs(a.y).max()))


@pytest.mark.parametrize("name", ["ur5_hybrid", "two_ur5_lf_push", "ur5_task_frame", "ur5_face", "ur5_tool_frame",
                                  "ur5_hybrid_joint_torques", "panda_curved"])
def test_the_contact_plant_compiled_equals_the_python_loop(example_controller, name):
    """Hybrid force control on the table (a fixed plane), the leader/follower push (the
    plane held by the leader's tip, its reaction on the leader), the pose and force in a task
    frame on a tilted table (ur5_task_frame), a face's tilt moments there (ur5_face: its
    moment on the arm, on the sensor and in the moment rows), a task frame carried by the tool
    (ur5_tool_frame: its axes turn with the tip), the force from joint torques J' F
    (ur5_hybrid_joint_torques: the values the law reads and the true contact wrench recorded)
    and a curved surface (panda_curved: d and n from Phi's C): records, the sensors' wrench and
    the force rows equal to N eps (the force rows to k N eps, the moment rows, k_r times an
    angle, to k_r N eps; the torques, which carry J_s' F_meas, to N eps of themselves plus k
    N eps (1 m) through a lever of at most 1 m: the sensor's force is k times a position's
    round-off), under a parameter error."""
    system, ctrl, q0, ref = _case(example_controller, name)
    plant = make_plant(system)
    assert fallback_reason(ctrl, system, plant) is None
    kw = dict(duration=0.4, dt=1e-3, rate=1000.0, params=_heavier(system))
    a, b = simulate(ctrl, system, ref, q0, **kw), simulate_fast(ctrl, system, ref, q0, fallback=False, **kw)
    k = max(c[0] for c in plant.contacts if c is not None)
    fr = np.asarray(a.force_rows)
    np.testing.assert_array_equal(fr, b.force_rows)
    assert fr.size and np.abs(a.wrench).max() > 1.0  # in contact: newtons on the sensor
    per = a.y.shape[1] // len(system.arms)
    mr = [i * per + {"mz": 3, "my": 4, "mx": 5}[ax] for i, arm in enumerate(system.arms)
          for ax in system.task.wrench_axes(arm.name) if ax.startswith("m")]
    kr = max([max(r) for r in plant._face_kr if r is not None], default=0.0)
    if name == "ur5_face":
        assert len(mr) == 2 and np.abs(a.y[:, mr]).max() > 1e-6   # the moments are there to compare
    tol = _force_tol(a, k)
    tol_m = (len(a.t) - 1) * np.finfo(float).eps * kr * max(1.0, float(np.abs(a.y).max()))
    for f in ("e", "ed", "y", "rel", "rel_rate"):  # the force rows: k times a position's round-off
        A, B = getattr(a, f), getattr(b, f)
        if A is None:
            continue
        assert np.abs(A[:, fr] - B[:, fr]).max() <= tol, (f, np.abs(A[:, fr] - B[:, fr]).max())
        A[:, fr] = B[:, fr] = 0.0
        if mr:
            assert np.abs(A[:, mr] - B[:, mr]).max() <= tol_m, (f, np.abs(A[:, mr] - B[:, mr]).max())
            A[:, mr] = B[:, mr] = 0.0
    n_eps = (len(a.t) - 1) * np.finfo(float).eps
    tol_u = n_eps * (max(1.0, float(np.abs(a.tau).max())) + k * 1.0 * 1.0)
    for f in ("tau", "u"):
        assert np.abs(getattr(a, f) - getattr(b, f)).max() <= tol_u, (f, np.abs(getattr(a, f) - getattr(b, f)).max())
    for r in (a, b):  # (tau and u may be one array)
        r.tau, r.u = np.zeros_like(r.tau), np.zeros_like(r.u)
    _same(a, b)
    assert np.abs(a.wrench - b.wrench).max() <= tol, np.abs(a.wrench - b.wrench).max()
    if a.contact_wrench is not None:  # force_from: joint_torques records the true contact wrench
        assert np.abs(a.contact_wrench).max() > 1.0
        assert np.abs(a.contact_wrench - b.contact_wrench).max() <= tol
    else:
        assert b.contact_wrench is None


def _heavier(system):
    p = nominal_params(system)
    a = system.arms[-1].name
    p[a] = {"mass": 1.1 * p[a]["mass"]}
    return p


def test_the_contact_plant_runs_compiled_in_campaigns():
    from mac import campaign as C

    system = mac.load_system(EXAMPLES / "ur5_hybrid.yaml")
    res = C.run_campaign(system, 2, 0.1, 3, workers=1, duration=0.3)
    assert all(s.metrics[c]["loop"] == "compiled" for s in res.samples for c in C.CONTROLLERS)


# ----------------------------------------------------------------------------- the object on a surface

def _kkt_condition(system, q0) -> float:
    """cond of SurfacePlant's KKT matrix at the start over its kept singular values (those
    above rcond 1e-11 of the largest, as its least squares keeps them)."""
    import pinocchio as pin

    plant = make_plant(system)
    s = plant.initial_state(q0, np.zeros(len(q0)))
    x, v = s[:plant._nc], s[plant._nc:]
    M = pin.crba(plant.model, plant.data, x)
    M = np.triu(M) + np.triu(M, 1).T
    pin.constraintDynamics(plant.model, plant.data, x, v, np.zeros(plant._nv), plant.cmodels, plant.cdatas,
                           plant.prox)
    J = pin.getConstraintsJacobian(plant.model, plant.data, plant.cmodels, plant.cdatas)
    J = np.vstack([J, np.zeros((1, plant._nv))])
    J[-1, plant.nth:plant.nth + 6] = 1.0  # the surface row's scale (J_s: a unit gradient)
    k = J.shape[0]
    sv = np.linalg.svd(np.block([[M, -J.T], [J, np.zeros((k, k))]]), compute_uv=False)
    return float(sv[0] / sv[sv > 1e-11 * sv[0]][-1])


@pytest.mark.parametrize("name", ["two_planar3_circle", "two_planar3_circle_adaptive", "two_puma560_slide_adaptive"])
def test_the_surface_plant_compiled_equals_the_python_loop(example_controller, name):
    """The object on the ring (002's variable structure, 003's adaptive sliding mode): the KKT
    system solved by LAPACK's SVD (numpy) and by Eigen's JacobiSVD, both in least squares with
    rcond 1e-11, differ by round-off amplified by the matrix's condition; so the records agree
    to N eps x cond (its kept singular values), the law's state, the normal force, Phi, r, r',
    the drift and internal wrench included."""
    from mac.harness.simulate import harness_of

    system = mac.load_system(EXAMPLES / f"{name}.yaml")
    ctrl = example_controller(name)
    sim = system.simulation
    q0 = harness_of(system).start_joints(system, sim)
    ref = scenario_reference(system, q0, max(ctrl.relative_degree))
    assert fallback_reason(ctrl, system) is None
    kw = dict(duration=0.3, dt=sim.dt, rate=sim.rate, params=_heavier(system))
    a, b = simulate(ctrl, system, ref, q0, **kw), simulate_fast(ctrl, system, ref, q0, fallback=False, **kw)
    cond = _kkt_condition(system, q0)
    tol = (len(a.t) - 1) * np.finfo(float).eps * cond
    _same(a, b, tol)
    for f in ("normal_force", "phi", "r", "r_dot", "state", "drift", "internal"):
        A, B = getattr(a, f), getattr(b, f)
        if A is None:
            assert B is None, f
            continue
        assert A.shape == B.shape, (f, A.shape, B.shape)
        assert np.abs(A - B).max() <= tol * max(1.0, float(np.abs(A).max())), (f, np.abs(A - B).max(), tol)
    np.testing.assert_array_equal(a.force_rows, b.force_rows)
    assert np.abs(a.normal_force).max() > 10.0  # pressing on the ring: newtons


def test_the_surface_plant_runs_compiled_in_campaigns():
    from mac import campaign as C

    system = mac.load_system(EXAMPLES / "two_planar3_circle.yaml")
    res = C.run_campaign(system, 2, 0.1, 3, workers=1, duration=0.3)
    assert all(s.metrics[c]["loop"] == "compiled" for s in res.samples for c in C.CONTROLLERS)
    assert all(s.metrics[c]["error"] is None for s in res.samples for c in C.CONTROLLERS)


# ----------------------------------------------------------------------------- the sensor values' readings

def test_the_drawn_ahead_sensor_noise_is_the_python_loops():
    """sensor_reading_noise's rows are exactly what sensor_readings adds (its own generator),
    forces and moments of each sensor with their own standard deviations."""
    from mac.harness.loop import sensor_reading_noise, sensor_readings

    m = Measurement(noise={"wrench": 0.5, "moment": 0.02}, seed=3)
    read = sensor_readings(m, moments=True)
    got = np.array([read(np.zeros(6)) for _ in range(40)])
    np.testing.assert_array_equal(sensor_reading_noise(m, 6, True, 40), got)
    read = sensor_readings(m, moments=False)
    np.testing.assert_array_equal(sensor_reading_noise(m, 1, False, 40), np.array([read(np.zeros(1)) for _ in range(40)]))
    assert sensor_reading_noise(Measurement(noise={"q": 1e-5}), 6, True, 40) is None


def _with_measurement(name: str, measurement: dict, tmp_path):
    doc = yaml.safe_load((EXAMPLES / f"{name}.yaml").read_text())
    doc["simulate"]["measurement"] = measurement
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(doc))
    return mac.load_system(p)


@pytest.mark.parametrize("name, meas", [
    ("ur5_hybrid", {"noise": {"q": 1e-5, "qd": 1e-3, "wrench": 0.5, "moment": 0.05}, "encoder": 524288, "delay": 2,
                    "seed": 2}),
    ("two_planar3_circle", {"noise": {"q": 1e-5, "wrench": 0.5}, "delay": 1, "seed": 1})])
def test_the_sensor_values_readings_compiled_equal_the_python_loop(example_controller, tmp_path, name, meas):
    """The sensors' wrench (the contact plant) and f_n (the surface plant) read with noise and
    delayed with the state, as the Python loop reads them: the records equal to the tolerances
    above (the noise the same numbers, drawn ahead)."""
    from mac.harness.simulate import harness_of

    system = _with_measurement(name, meas, tmp_path)
    ctrl = example_controller(name)
    sim = system.simulation
    q0 = harness_of(system).start_joints(system, sim)
    ref = scenario_reference(system, q0, max(ctrl.relative_degree))
    assert fallback_reason(ctrl, system) is None
    kw = dict(duration=0.3, dt=sim.dt, rate=sim.rate)
    a = simulate(ctrl, system, ref, q0, measurement=sim.measurement, **kw)
    b = simulate_fast(ctrl, system, ref, q0, fallback=False, **kw)
    plain = simulate_fast(ctrl, mac.load_system(EXAMPLES / f"{name}.yaml"), ref, q0, fallback=False, **kw)
    assert np.abs(plain.u - b.u).max() > 1e-3  # the readings reach the loop
    if name == "ur5_hybrid":
        fr = np.asarray(a.force_rows)
        tol = _force_tol(a, 20000.0)
        for f in ("e", "ed", "y"):
            A, B = getattr(a, f), getattr(b, f)
            assert np.abs(A[:, fr] - B[:, fr]).max() <= tol
            A[:, fr] = B[:, fr] = 0.0
        # the law reads the sensors' forces, k times a position's round-off, through J' (levers
        # under 1 m): its torques carry the same bound (measured 2.2e-12 N m against 1e-9)
        for f in ("u", "tau"):
            assert np.abs(getattr(a, f) - getattr(b, f)).max() <= tol, (f, np.abs(getattr(a, f) - getattr(b, f)).max())
        b.u, b.tau = a.u, a.tau
        _same(a, b)
    else:
        _same(a, b, (len(a.t) - 1) * np.finfo(float).eps * _kkt_condition(system, q0))
