"""002 eq. 25's delta_T as a function of the state (controller.sliding.bounds entries that are
expressions): the compiled C step against 002's law in numpy (tests/ref_surface.py) with the
bound evaluated in numpy from Pinocchio's chain (tests/asm_reference.py), and the refusals."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import mac
import ref_surface
from mac.model import closure

ROOT = Path(__file__).resolve().parents[1]
CIRCLE = ROOT / "examples" / "two_planar3_circle.yaml"
#: per output (arc, yaw, f_n): the pose, the equivalent motion's 1-norms, one that goes negative
BOUNDS = ["3 + 40*abs(x)", "v_eq - 20 + x", "10*a_eq + y**2"]


def _bounds_numpy(k):
    """delta_T (paper order: f_n, arc, yaw) from :func:`ref_surface.sliding_terms`' numbers: the
    contact point (the object origin, point [0, 0, 0]) from r = [rho - 1, -rho theta, yaw] by
    hand, v_eq, a_eq the 1-norms of r_eq', r_eq'', each clipped below at 0."""
    rho = k["rho"]
    radius = rho[0] + 1
    th = -rho[1] / radius
    x, y = radius * np.cos(th), radius * np.sin(th)
    v, a = np.abs(k["rd_eq"]).sum(), np.abs(k["rdd_eq"]).sum()
    arc, yaw, fn = 3 + 40 * abs(x), v - 20 + x, 10 * a + y ** 2
    return np.maximum(0.0, np.array([fn, arc, yaw]))


def _system(tmp_path, bounds):
    doc = yaml.safe_load(CIRCLE.read_text())
    doc["controller"]["sliding"]["bounds"] = bounds
    p = tmp_path / "bounds.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_a_state_bound_is_evaluated_in_the_c_step(tmp_path):
    """At random states, references, forces and integrals the C step equals 002 eq. 34-37 in
    numpy with delta_T(state) evaluated in numpy; the round-off tolerance is
    test_variable_structure's (8 eps kappa scale, the scale with the bound's terms added)."""
    from asm_reference import Reference

    system = mac.load_system(_system(tmp_path, BOUNDS))
    assert system.controller.options.sliding["bounds_state"] == tuple(BOUNDS)
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    numbers = Reference(system).numbers
    import casadi as ca

    from mac.laws import formulation

    law = formulation(system).build(system, mac.build_model(system))
    dT_py = ca.Function("dT", [law.x, law.ref, law.meas, law.state], [law.diagnostics["delta_T"]])
    rng = np.random.default_rng(3)
    q = closure(system, system.simulation.object_pose, system.simulation.q0)
    worst, clipped = 0.0, 0
    for _ in range(20):
        x = np.r_[q + 0.02 * rng.standard_normal(6), 0.3 * rng.standard_normal(6)]
        ref = rng.standard_normal((3, 3))
        ref[0, 0] -= np.pi / 2
        f_n, integral = 20 + 5 * rng.standard_normal(), rng.standard_normal()
        ctrl.state = [integral]
        u = ctrl.step_x(0.0, x, ref, [f_n])
        assert ctrl.last_status == 0
        k = ref_surface.sliding_terms(system, numbers, x, ref, f_n, integral)
        dT = _bounds_numpy(k)
        clipped += int(dT[2] == 0.0)
        # the Python law's delta_T (CasADi) against numpy: a few roundings of terms up to |dT|
        got = np.array(dT_py(x, ref.ravel(), [f_n], [integral])).ravel()
        assert np.allclose(got, dT, rtol=1e-12, atol=1e-12 * dT.max()), (got, dT)
        tau, T, B, _ = ref_surface.reference_torque(system, numbers, x, ref, f_n, integral, bounds=_bounds_numpy)
        scale, kappa = ref_surface.roundoff_scale(system, numbers, x, ref, f_n, integral)
        scale += np.abs(k["Jr"].T).max() * dT.sum()  # the bound's share of the reaching law
        worst = max(worst, np.abs(u - tau).max() / (np.finfo(float).eps * kappa * scale))
    assert worst < 8, worst
    assert 0 < clipped < 20  # the yaw channel's bound is clipped at 0 on some of the states


def test_a_constant_bound_keeps_the_generated_c(tmp_path):
    """Numbers and constant expressions ('2*pi') are the constant delta_T of before: no
    expression is kept (the law takes its constant path)."""
    a = mac.load_system(_system(tmp_path, [0, "2*pi", 5]))
    assert "bounds_state" not in a.controller.options.sliding
    assert np.allclose(a.controller.options.sliding["bounds"], [0, 2 * np.pi, 5], rtol=1e-15)


@pytest.mark.parametrize("bounds, key, words", [
    (["3 + q", 0, 0], "controller.sliding.bounds[0]", "unknown name 'q'"),
    ("v_eq + z", "controller.sliding.bounds", "unknown name 'z'"),   # planar: no z
    ([0, "x +", 0], "controller.sliding.bounds[1]", "expected a number or an expression in x, y, yaw, v_eq, a_eq"),
])
def test_bad_state_bounds_are_refused_by_key(tmp_path, capfd, bounds, key, words):
    from mac.cli import main

    p = _system(tmp_path, bounds)
    code = main(["compile", str(p), "-o", str(tmp_path / "out")])
    err = capfd.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert f"{p}: {key}:" in err and words in err, err


def test_the_compile_checks_use_the_bounds_start_value(tmp_path, capfd):
    """The start (0, 1) of 002's ring: a bound 150 + 100 |y| on f_n is 250 N there, above the
    plant object's 20 g = 196 N along the normal (tests/test_vsc_reaching.py), so the compile
    does not warn at controller.sliding.bounds; 1e4 |y| on the arc makes the reaching law's
    linear-zone gain R + (epsilon + delta_T) / boundary = 1000 + 10001 / 0.005 = 2e6 N s/m,
    which the 1 ms tick cannot close on the chain's inertia (test_variable_structure's tick
    check): refused at controller.sliding.R."""
    from mac.cli import main

    system = mac.load_system(_system(tmp_path, [0, 0, "150 + 100*abs(y)"]))
    msgs = []
    mac.compile(system, tmp_path / "a", build=False, log=msgs.append)
    assert not [m for m in msgs if "sliding.bounds" in m], msgs
    from mac.laws import formulation
    from mac.laws.variable_structure.reaching import start_bound

    model = mac.build_model(system)
    b = start_bound(system, model, formulation(system).build(system, model))
    assert np.allclose(b.bounds, [250, 0, 0], rtol=1e-12) and not len(b.uncovered())

    p = _system(tmp_path, ["1e4*abs(y)", 0, 0])
    code = main(["compile", str(p), "-o", str(tmp_path / "b")])
    err = capfd.readouterr().err.strip()
    assert code == 2 and f"{p}: controller.sliding.R:" in err, err
