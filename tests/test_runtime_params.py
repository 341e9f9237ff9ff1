"""codegen.runtime_parameters (issue 29): an arm's payload as an input of the generated code.

References: Pinocchio's crba / nonLinearEffects on its own parse of the UR5 URDF with the payload
added as a ``pin.Inertia`` at the tip (not mac's model), and a controller compiled with that
payload in the file; the runtime's checks against the rigid-body conditions written out here.
"""
from __future__ import annotations

import ctypes

import numpy as np
import pinocchio as pin
import pytest
import yaml

import mac
from mac.describe import urdf_chain_model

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
    (["object.mass"], "'object.mass' is not a runtime parameter (the held object's inertia is a constant"),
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
    ({"lq": {"q": 100.0, "r": 0.01}}, "the LQ tables are designed from the poles at compile time; expected controller.lq: null with runtime poles"),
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
