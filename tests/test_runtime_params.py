"""codegen.runtime_parameters (issue 29): an arm's payload, a held object's mass and inertia and
the poles as inputs of the generated code.

References: Pinocchio's crba / nonLinearEffects on its own parse of the UR5 URDF with the payload
added as a ``pin.Inertia`` at the tip (not mac's model), and a controller compiled with that
payload in the file; for a closed chain, Pinocchio's constrained plant carrying the set object
(the designed response, 001 eq. 9-10, written out here) and a controller compiled with it; the
runtime's checks against the rigid-body conditions written out here.
"""
from __future__ import annotations

import ctypes

import numpy as np
import pinocchio as pin
import pytest
import yaml

import mac
from mac.describe import urdf_chain_model
from mac.harness.simulate import simulate

from conftest import EXAMPLES, write_system

EXAMPLE = "ur5_runtime_payload"
NAMES = ["mass", "com[0]", "com[1]", "com[2]"] + [f"inertia[{i}]" for i in range(6)]


def payload_vector(mass, com, I):
    """The 10 entries of a payload (docs/system-file.md): mass, com, inertia xx, xy, xz, yy, yz, zz."""
    I = np.asarray(I, float)
    return np.array([mass, *com, I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]])


def pinocchio_ur5(mass, com, I):
    """Pinocchio's UR5 (its URDF parse, root -> tool0) with a payload at tool0 and the tool0
    frame id: the independent reference of M and C qd + G."""
    system = mac.load_system(EXAMPLES / f"{EXAMPLE}.yaml")
    arm = system.arms[0]
    model, tip, _ = urdf_chain_model(arm.file, arm.urdf_tip, arm.urdf_root,
                                     lambda k, m: ValueError(f"{k}: {m}"), arm.file_format)
    last = model.njoints - 1
    # the payload in tool0's frame, carried to the last joint's frame by tool0's placement
    model.inertias[last] = model.inertias[last] + model.frames[tip].placement.act(
        pin.Inertia(float(mass), np.asarray(com, float), np.asarray(I, float)))
    return model


def random_payload(rng):
    """A rigid body's payload: mass in [0.5, 6] kg, com within 0.1 m, inertia R diag R' with
    principal moments of a box (triangle inequality holds)."""
    a, b, c = rng.uniform(0.02, 0.2, 3)
    m = rng.uniform(0.5, 6.0)
    d = m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    return m, rng.uniform(-0.1, 0.1, 3), R @ np.diag(d) @ R.T


def test_names_defaults_and_header(example_controller):
    ctrl = example_controller(EXAMPLE)
    assert ctrl.np == 12
    assert ctrl.param_names == [f"arms.arm.payload.{n}" for n in NAMES] + ["controller.poles.zeta",
                                                                           "controller.poles.omega_n"]
    doc = yaml.safe_load((EXAMPLES / f"{EXAMPLE}.yaml").read_text())
    load, poles = doc["arms"][0]["payload"], doc["controller"]["poles"]
    Ixx, Iyy, Izz = load["inertia"]
    np.testing.assert_array_equal(ctrl.params, np.r_[payload_vector(load["mass"], load["com"], np.diag([Ixx, Iyy, Izz])),
                                                     poles["zeta"], poles["omega_n"]])
    header = (ctrl.outdir / "c" / "ur5_rp.h").read_text()
    assert "#define UR5_RP_NP 12" in header
    assert "int ur5_rp_set_params(ur5_rp_work *w, const ur5_rp_real *p);" in header
    for i, n in enumerate(ctrl.param_names):
        assert f" *   {i:2d} {n}\n" in header
    name = ctrl._lib.ur5_rp_param_name
    name.restype, name.argtypes = ctypes.c_char_p, [ctypes.c_int]
    assert [name(i) for i in range(-1, 13)] == [None, *(n.encode() for n in ctrl.param_names), None]


def test_model_follows_a_set_payload_as_pinocchio(example_controller, rng):
    """M(q), C qd + G, alpha and beta after a set payload against Pinocchio with that payload:
    beta = M Jy^-1, alpha = -M Jy^-1 drift + nle (the task-space law, 001 eq. 5-6)."""
    ctrl = example_controller(EXAMPLE)
    for _ in range(3):
        m, c, I = random_payload(rng)
        ctrl.params = np.r_[payload_vector(m, c, I), ctrl.params[10:]]
        model = pinocchio_ur5(m, c, I)
        data = model.createData()
        for _ in range(4):
            q, qd = rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6)
            M = pin.crba(model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            nle = pin.nonLinearEffects(model, data, q, qd)
            scale = np.abs(M).max()
            np.testing.assert_allclose(ctrl.mass_matrix(q), M, rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(ctrl.bias(q, qd), nle, rtol=0, atol=1e-11 * np.abs(nle).max())
            Jy, drift = ctrl.output_jacobian(q), ctrl.output_drift(q, qd)
            beta_ref = M @ np.linalg.inv(Jy)
            alpha_ref = -beta_ref @ drift + nle
            np.testing.assert_allclose(ctrl.beta(q, qd), beta_ref, rtol=0, atol=1e-9 * np.abs(beta_ref).max())
            np.testing.assert_allclose(ctrl.alpha(q, qd), alpha_ref, rtol=0, atol=1e-9 * np.abs(alpha_ref).max())


def test_set_poles_give_the_pole_placement_of_001(example_controller):
    """v = yd'' - wn^2 e - 2 zeta wn e' (001, eq. 9-10) with the set zeta, omega_n, read back
    from the step's torque as v = beta^-1 (tau - alpha)."""
    ctrl = example_controller(EXAMPLE)
    q, qd = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2]), np.array([0.1, -0.2, 0.15, 0.05, -0.1, 0.2])
    y, yd1 = ctrl.output(q), ctrl.output_jacobian(q) @ qd
    yd = y + np.array([0.01, -0.02, 0.015, 0.02, -0.01, 0.03])
    ydot_d, yddot_d = np.array([0.05, 0, -0.02, 0.1, 0, 0.03]), np.array([0.2, -0.1, 0, 0.3, 0.1, 0])
    e, ed = y - yd, yd1 - ydot_d
    for zeta, wn in ((1.0, 10.0), (0.7, 25.0), (3.0, 0.5)):
        ctrl.params = np.r_[ctrl.params[:10], zeta, wn]
        tau = ctrl.step(0.0, q, qd, yd, ydot_d, yddot_d)
        assert ctrl.last_status == 0
        v = np.linalg.solve(ctrl.beta(q, qd), tau - ctrl.alpha(q, qd))
        expected = yddot_d - wn ** 2 * e - 2 * zeta * wn * ed
        np.testing.assert_allclose(v, expected, rtol=0, atol=1e-10 * (1 + wn ** 2))


@pytest.mark.parametrize("q_rate", [None, 4.0])
def test_set_poles_with_the_steady_lq_loop(tmp_path, q_rate):
    """With the steady LQ loop on (controller.lq, horizon null), set poles give v = yd'' -
    (k + K) [e; e'] with k the pole gains of 001 eq. 9-10 and K = R^-1 b' P the steady LQ gain
    of that channel (001, eq. 16), P from python-control's ``lqr`` (not mac's closed form),
    read back from the step's torque as v = beta^-1 (tau - alpha)."""
    import control

    doc = yaml.safe_load((EXAMPLES / f"{EXAMPLE}.yaml").read_text())
    lq = {"q": 100.0, "r": 0.01, "horizon": None, **({"q_rate": q_rate} if q_rate else {})}
    doc["controller"]["lq"] = lq
    ctrl = mac.compile(mac.load_system(write_system(tmp_path, doc)), tmp_path / "out", log=lambda m: None)
    q, qd = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2]), np.array([0.1, -0.2, 0.15, 0.05, -0.1, 0.2])
    y, yd1 = ctrl.output(q), ctrl.output_jacobian(q) @ qd
    yd = y + np.array([0.01, -0.02, 0.015, 0.02, -0.01, 0.03])
    ydot_d, yddot_d = np.array([0.05, 0, -0.02, 0.1, 0, 0.03]), np.array([0.2, -0.1, 0, 0.3, 0.1, 0])
    e, ed = y - yd, yd1 - ydot_d
    Q = np.diag([lq["q"], q_rate or lq["q"]])
    for zeta, wn in ((1.0, 10.0), (0.7, 25.0), (3.0, 0.5), (0.05, 400.0)):
        if (zeta, wn) != (1.0, 10.0):  # the first: the file's poles, before any set
            ctrl.params = np.r_[ctrl.params[:10], zeta, wn]
        k = np.array([wn ** 2, 2 * zeta * wn])
        K = np.asarray(control.lqr(np.array([[0.0, 1.0], -k]), np.array([[0.0], [1.0]]), Q, [[lq["r"]]])[0]).ravel()
        tau = ctrl.step(0.0, q, qd, yd, ydot_d, yddot_d)
        assert ctrl.last_status == 0
        v = np.linalg.solve(ctrl.beta(q, qd), tau - ctrl.alpha(q, qd))
        expected = yddot_d - (k[0] + K[0]) * e - (k[1] + K[1]) * ed
        np.testing.assert_allclose(v, expected, rtol=0, atol=1e-9 * (1 + np.abs(k + K).max()) * np.abs(e).max())


def test_refused_sets_change_nothing(example_controller):
    """NaN, a negative mass, an indefinite inertia, one breaking the triangle inequality: the
    library refuses the whole set (ValueError naming its status), the parameters stay."""
    ctrl = example_controller(EXAMPLE)
    good = np.r_[payload_vector(3.0, [0, 0, 0.1], np.diag([0.01, 0.02, 0.025])), 0.8, 15.0]
    ctrl.params = good
    q, qd = np.full(6, 0.3), np.full(6, 0.1)
    tau = ctrl.alpha(q, qd)
    bad = {"nan": (1, np.nan), "mass": (0, -0.1), "indefinite": (5, 0.5), "triangle": (9, 0.05),
           "zeta": (10, 0.0), "omega_n": (11, 2e3)}
    for what, (i, v) in bad.items():
        p = good.copy()
        p[i] = v
        status = "NONFINITE_INPUT" if what == "nan" else "IMPLAUSIBLE_INPUT"
        with pytest.raises(ValueError, match=status):
            ctrl.params = p
        np.testing.assert_array_equal(ctrl.params, good)
        np.testing.assert_array_equal(ctrl.alpha(q, qd), tau)
    with pytest.raises(ValueError, match="expected 12 values"):
        ctrl.params = good[:11]
    ctrl.reset()  # the held torque drops, the parameters stay
    np.testing.assert_array_equal(ctrl.params, good)


@pytest.mark.slow
def test_set_4kg_equals_compiled_4kg(tmp_path, rng):
    """A controller compiled with 2 kg and set to 4 kg (and a new com and inertia) and to new
    poles gives the step's torque, alpha and beta of one compiled with them in the file."""
    doc = yaml.safe_load((EXAMPLES / f"{EXAMPLE}.yaml").read_text())
    load = {"mass": 4.0, "com": [0.01, -0.02, 0.08], "inertia": [0.012, 0.015, 0.009, 0.001, 0.0, -0.002]}
    runtime = mac.compile(mac.load_system(EXAMPLES / f"{EXAMPLE}.yaml"), tmp_path / "rt", log=lambda m: None)
    doc["arms"][0]["payload"] = load
    doc["controller"]["poles"] = {"zeta": 0.8, "omega_n": 15.0}
    del doc["codegen"]
    fixed = mac.compile(mac.load_system(write_system(tmp_path, doc)), tmp_path / "fixed", log=lambda m: None)
    Ixx, Iyy, Izz, Ixy, Ixz, Iyz = load["inertia"]
    I = np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
    runtime.params = np.r_[payload_vector(load["mass"], load["com"], I), 0.8, 15.0]
    assert fixed.np == 0
    for _ in range(8):
        q, qd = rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6)
        yd, yd1, yd2 = fixed.output(q) + rng.normal(0, 0.01, 6), rng.normal(0, 0.1, 6), rng.normal(0, 0.5, 6)
        a, b = fixed.alpha(q, qd), fixed.beta(q, qd)
        np.testing.assert_allclose(runtime.alpha(q, qd), a, rtol=0, atol=1e-12 * np.abs(a).max())
        np.testing.assert_allclose(runtime.beta(q, qd), b, rtol=0, atol=1e-12 * np.abs(b).max())
        t1, t2 = fixed.step(0.0, q, qd, yd, yd1, yd2), runtime.step(0.0, q, qd, yd, yd1, yd2)
        assert fixed.last_status == runtime.last_status == 0
        np.testing.assert_allclose(t2, t1, rtol=0, atol=1e-11 * np.abs(t1).max())


@pytest.mark.parametrize("paths, expected", [
    (["arms.other.payload"], "unknown runtime parameter 'arms.other.payload'; accepted: arms.arm.payload"),
    (["object.mass"], "'object.mass' is not a runtime parameter (the arms hold no object); accepted: arms.arm.payload"),
    (["arms.arm.payload", "arms.arm.payload"], "codegen.runtime_parameters[1]: 'arms.arm.payload' is listed twice"),
])
def test_bad_path_is_one_line_exit_2(tmp_path, capsys, paths, expected):
    """mac compile (its main, in process): one line naming the file, the key and the accepted
    paths on stderr, exit 2, no output folder."""
    from mac.cli import main

    doc = yaml.safe_load((EXAMPLES / f"{EXAMPLE}.yaml").read_text())
    doc["codegen"]["runtime_parameters"] = paths
    path = write_system(tmp_path, doc)
    out = tmp_path / "out"
    assert main(["compile", str(path), "-o", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mac: error: {path}: codegen.runtime_parameters")
    assert expected in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("controller, expected", [
    ({"lq": {"q": 100.0, "r": 0.01, "horizon": 2.0}},
     "the finite-horizon LQ table is integrated from the poles at compile time; expected controller.lq.horizon: "
     "null (the steady-state gain, solved again at run time) or controller.lq: null with runtime poles"),
    ({"lq": {"q": 100.0, "r": 0.01, "integral": True}},
     "controller.lq.integral's third-order channels take their LQ gain from a compile-time Riccati solve; "
     "expected no integral with runtime poles"),
    ({"poles": [-8, -12]}, "an explicit list of poles; expected controller.poles {zeta, omega_n}"),
])
def test_runtime_poles_need_zeta_omega_n_and_no_lq(tmp_path, controller, expected):
    doc = yaml.safe_load((EXAMPLES / f"{EXAMPLE}.yaml").read_text())
    doc["controller"].update(controller)
    with pytest.raises(mac.describe.DescribeError) as err:
        mac.load_system(write_system(tmp_path, doc))
    assert str(err.value).endswith(f"codegen.runtime_parameters[1]: 'controller.poles' is not a runtime parameter "
                                   f"({expected}); accepted: arms.arm.payload")


def test_a_law_without_runtime_parameters_refuses_them(tmp_path):
    doc = yaml.safe_load((EXAMPLES / "ur5_voltage.yaml").read_text())
    doc.setdefault("codegen", {})["runtime_parameters"] = [f"arms.{doc['arms'][0]['name']}.payload"]
    with pytest.raises(mac.describe.DescribeError,
                       match=r"codegen\.runtime_parameters: the motor_voltage law takes no runtime parameters"):
        mac.load_system(write_system(tmp_path, doc))


# ----------------------------------------------------------------------------- a held object

CHAIN = "two_planar3"
#: what the planar pair carries in the tests below: a heavier object (the file's: 40 kg, Izz 4)
#: and a payload on arm2's tip (none in the file), and retuned poles
CARRIED_OBJECT = {"mass": 55.0, "inertia": [1.0, 1.0, 5.5, 0, 0, 0]}
CARRIED_PAYLOAD = {"mass": 2.0, "com": [0.05, 0.01, 0.0], "inertia": [0.01, 0.02, 0.03]}
CARRIED_POLES = {"zeta": 0.8, "omega_n": 14.0}


def chain_doc(runtime: bool) -> dict:
    """examples/two_planar3.yaml, LQ off; with `runtime` its object, arm2's payload and the
    poles as runtime parameters (the file's values), else what the pair carries as constants."""
    doc = yaml.safe_load((EXAMPLES / f"{CHAIN}.yaml").read_text())
    doc["controller"]["lq"] = None
    if runtime:
        doc["codegen"] = {"runtime_parameters": ["object.mass", "object.inertia", "arms.arm2.payload",
                                                 "controller.poles"]}
    else:
        doc["object"].update(CARRIED_OBJECT)
        doc["arms"][1]["payload"] = CARRIED_PAYLOAD
        doc["controller"]["poles"] = CARRIED_POLES
    return doc


def carried_params() -> np.ndarray:
    """The runtime vector of what the pair carries: arm2's payload (10), the object's mass and
    inertia (xx, xy, xz, yy, yz, zz), zeta and omega_n (docs/system-file.md's order)."""
    Ixx, Iyy, Izz = CARRIED_PAYLOAD["inertia"]
    I = np.diag(CARRIED_OBJECT["inertia"][:3])
    return np.r_[payload_vector(CARRIED_PAYLOAD["mass"], CARRIED_PAYLOAD["com"], np.diag([Ixx, Iyy, Izz])),
                 CARRIED_OBJECT["mass"], I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2],
                 CARRIED_POLES["zeta"], CARRIED_POLES["omega_n"]]


@pytest.fixture(scope="module")
def chain_pair(tmp_path_factory):
    """(runtime controller, constant controller, the carried system): the planar pair compiled
    with its object, payload and poles as runtime parameters and as what it carries."""
    tmp = tmp_path_factory.mktemp("chain_rp")
    runtime = mac.compile(mac.load_system(write_system(tmp, chain_doc(True), "rt.yaml")), tmp / "rt", log=lambda m: None)
    carried = mac.load_system(write_system(tmp, chain_doc(False), "carried.yaml"))
    fixed = mac.compile(carried, tmp / "fixed", log=lambda m: None)
    return runtime, fixed, carried


def test_chain_names_defaults_and_refusals(chain_pair):
    """The object's entries after the payloads, before the poles, at the file's values; a mass
    of 0 or less, an indefinite inertia or a NaN are refused and change nothing; a planar
    task's inertia may break the triangle inequality (the file's own check skips it there)."""
    runtime, _, _ = chain_pair
    assert runtime.param_names == ([f"arms.arm2.payload.{n}" for n in NAMES] + ["object.mass"]
                                   + [f"object.inertia[{i}]" for i in range(6)]
                                   + ["controller.poles.zeta", "controller.poles.omega_n"])
    doc = yaml.safe_load((EXAMPLES / f"{CHAIN}.yaml").read_text())
    Ixx, Iyy, Izz = doc["object"]["inertia"][:3]
    assert Ixx + Iyy < Izz  # the example's placeholders
    np.testing.assert_array_equal(runtime.params[10:17], [doc["object"]["mass"], Ixx, 0, 0, Iyy, 0, Izz])
    good = carried_params()
    runtime.params = good
    for i, v, status in ((10, 0.0, "IMPLAUSIBLE_INPUT"), (10, -1.0, "IMPLAUSIBLE_INPUT"),
                         (12, 2.0, "IMPLAUSIBLE_INPUT"),  # xy^2 > xx yy: indefinite
                         (16, -0.1, "IMPLAUSIBLE_INPUT"), (13, np.nan, "NONFINITE_INPUT")):
        p = good.copy()
        p[i] = v
        with pytest.raises(ValueError, match=status):
            runtime.params = p
        np.testing.assert_array_equal(runtime.params, good)


def test_chain_set_equals_compiled(chain_pair, rng):
    """Set to what the pair carries, the runtime controller's torque equals that of the one
    compiled with it (to round-off); at the file's values it differs (the set matters)."""
    runtime, fixed, carried = chain_pair
    sim = carried.simulation
    q0 = mac.closure(carried, sim.object_pose, sim.q0)
    runtime.params = np.r_[runtime.params[:10], 40.0, 1.0, 0, 0, 1.0, 0, 4.0, 1.0, 10.0]  # the file's
    runtime.reset()
    args = [(q0 + rng.normal(0, 0.02, 6), rng.normal(0, 0.3, 6), sim.object_pose + rng.normal(0, 0.01, 3),
             rng.normal(0, 0.1, 3), rng.normal(0, 0.5, 3)) for _ in range(6)]
    before = [runtime.step(0.0, *a) for a in args]
    runtime.params = carried_params()
    for a, b in zip(args, before):
        t_fixed, t_rt = fixed.step(0.0, *a), runtime.step(0.0, *a)
        assert fixed.last_status == runtime.last_status == 0
        scale = np.abs(t_fixed).max()
        np.testing.assert_allclose(t_rt, t_fixed, rtol=0, atol=1e-12 * scale)
        assert np.abs(b - t_fixed).max() > 1e-3 * scale


@pytest.mark.exactness("closed_chain")
def test_chain_set_object_tracks_as_designed(chain_pair):
    """Pinocchio's constrained plant carrying the heavier object and arm2's payload: the runtime
    controller set to them moves the object as designed, e'' + 2 zeta' wn' e' + wn'^2 e = 0 with
    the set zeta', omega_n' (as RK4 integrates it), to the closure residual's level
    (tests/test_closed_chain.py's bound); left at the file's object it does not."""
    from rk4_order import rk4_response

    runtime, _, carried = chain_pair
    sim = carried.simulation
    q0 = mac.closure(carried, sim.object_pose, sim.q0)
    delta = np.array([0.02, -0.015, 0.03])
    yd, z = sim.object_pose + delta, np.zeros(3)
    zeta, wn = CARRIED_POLES["zeta"], CARRIED_POLES["omega_n"]
    A = np.array([[0.0, 1.0], [-wn ** 2, -2 * zeta * wn]])  # e'' + 2 zeta wn e' + wn^2 e = 0 (001, eq. 9-10)
    runtime.params = carried_params()
    runtime.reset()
    r = simulate(runtime, carried, lambda t: (yd, z, z), q0, duration=1.0, dt=1e-3, rate=None)
    rk4 = np.array([rk4_response(A, [-d, 0.0], 1e-3, r.t) for d in delta]).T
    off = np.abs(r.e - rk4).max(axis=0)
    assert np.all(off < 1000 * np.finfo(float).eps * np.pi + 2 * r.drift.max()), (off, r.drift.max())
    assert set(r.status.tolist()) == {0}
    runtime.params = np.r_[runtime.params[:10], 40.0, 1.0, 0, 0, 1.0, 0, 4.0, zeta, wn]  # the file's object
    runtime.reset()
    wrong = simulate(runtime, carried, lambda t: (yd, z, z), q0, duration=1.0, dt=1e-3, rate=None)
    assert np.abs(wrong.e - rk4).max() > 1e3 * off.max()


@pytest.mark.slow
def test_two_ur5_set_object_equals_compiled(tmp_path, rng):
    """examples/two_ur5_runtime_object.yaml (spatial, the steady LQ loop on), set to a 5 kg box
    with another inertia, a 1.5 kg tool on the left flange and new poles, gives the torque of
    the file compiled with them (its LQ gain from python-control's lqr at compile time)."""
    doc = yaml.safe_load((EXAMPLES / "two_ur5_runtime_object.yaml").read_text())
    runtime = mac.compile(mac.load_system(EXAMPLES / "two_ur5_runtime_object.yaml"), tmp_path / "rt", log=lambda m: None)
    box = {"mass": 5.0, "inertia": [0.05, 0.04, 0.06, 0.002, -0.001, 0.003]}  # Ixx Iyy Izz Ixy Ixz Iyz
    tool = {"mass": 1.5, "com": [0.0, 0.01, 0.04], "inertia": [0.003, 0.002, 0.002]}
    doc["object"].update(box)
    doc["arms"][0]["payload"] = tool
    doc["controller"]["poles"] = {"zeta": 0.8, "omega_n": 12.0}
    del doc["codegen"]
    carried = mac.load_system(write_system(tmp_path, doc))
    fixed = mac.compile(carried, tmp_path / "fixed", log=lambda m: None)
    assert runtime.param_names[:11] == [f"arms.left.payload.{n}" for n in NAMES] + ["object.mass"]
    xx, yy, zz, xy, xz, yz = box["inertia"]
    runtime.params = np.r_[payload_vector(tool["mass"], tool["com"], np.diag(tool["inertia"])),
                           box["mass"], xx, xy, xz, yy, yz, zz, 0.8, 12.0]
    sim = carried.simulation
    q0 = mac.closure(carried, sim.object_pose, sim.q0)
    for _ in range(6):
        a = (q0 + rng.normal(0, 0.01, 12), rng.normal(0, 0.3, 12), sim.object_pose + rng.normal(0, 0.01, 6),
             rng.normal(0, 0.1, 6), rng.normal(0, 0.5, 6))
        t_fixed, t_rt = fixed.step(0.0, *a), runtime.step(0.0, *a)
        assert fixed.last_status == runtime.last_status == 0
        np.testing.assert_allclose(t_rt, t_fixed, rtol=0, atol=1e-11 * np.abs(t_fixed).max())
