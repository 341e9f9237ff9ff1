"""The general entry point `<name>_step_x` (x, ref rows, meas) against the relative-degree-2
`<name>_step`, and the per-output integrator-chain layout the header declares (compiles C)."""
from __future__ import annotations

import numpy as np
import pytest

import mac

from conftest import EXAMPLES


@pytest.fixture(scope="module", params=["puma560", "panda", "two_puma560"])
def compiled(request, example_controller):
    system = mac.load_system(EXAMPLES / f"{request.param}.yaml")
    return example_controller(request.param), system


def test_step_x_is_the_step(compiled, rng):
    """x = [q, qd], ref rows [y_d, y_d', y_d'']: the same torques, bit for bit, and status."""
    ctrl, system = compiled
    assert ctrl.nx == 2 * ctrl.nq and ctrl.relative_degree == (2,) * ctrl.ny and ctrl.nmeas == 0
    assert ctrl.state_names[:2] == ["q[0]", "q[1]"] and ctrl.state_names[ctrl.nq] == "qd[0]"
    model = mac.build_model(system)
    if system.simulation is not None and system.simulation.object_pose is not None:
        q0 = mac.closure(system, system.simulation.object_pose, system.simulation.q0, model=model)
    else:
        q0 = np.array([0.1, 0.7, 2.9, 0.2, 0.6, 1.4, 0.3][:ctrl.nq])
    for k in range(5):
        q, qd = q0 + 0.01 * k, rng.uniform(-0.3, 0.3, ctrl.nq)
        ref = np.column_stack([model.output(q) + 0.01, rng.uniform(-0.1, 0.1, ctrl.ny),
                               rng.uniform(-1, 1, ctrl.ny)])
        ctrl.reset()
        tau = ctrl.step(0.1 * k, q, qd, ref[:, 0], ref[:, 1], ref[:, 2])
        s = ctrl.last_status
        ctrl.reset()
        u = ctrl.step_x(0.1 * k, np.r_[q, qd], ref)
        assert ctrl.last_status == s
        np.testing.assert_array_equal(u, tau)


def test_the_q_qd_feedback_entry_is_feedback_x(compiled, rng):
    """<name>_feedback(q, qd) (kept for the laws whose state is (q, qd)) equals
    <name>_feedback_x at x = [q, qd], bit for bit; called through ctypes directly."""
    import ctypes

    ctrl, _ = compiled
    fb = getattr(ctrl._lib, f"{ctrl.name}_feedback")
    R = ctypes.POINTER(ctypes.c_double)
    fb.argtypes, fb.restype = [ctypes.c_void_p, R, R, R, R, R], ctypes.c_int
    q, qd = rng.uniform(-1, 1, ctrl.nq), rng.uniform(-1, 1, ctrl.nq)
    alpha, beta, z = ctrl.feedback_x(np.r_[q, qd])
    status = ctrl.last_status
    out = [np.zeros(ctrl.nu), np.zeros(ctrl.nu * ctrl.ny), np.zeros(ctrl.nz)]
    p = lambda a: a.ctypes.data_as(R)
    assert fb(ctrl._work, p(q), p(qd), *map(p, out)) == status
    np.testing.assert_array_equal(out[0], alpha)
    np.testing.assert_array_equal(out[1].reshape(ctrl.ny, ctrl.nu).T, beta)
    np.testing.assert_array_equal(out[2], z)


def test_step_x_argument_checks(compiled):
    ctrl, _ = compiled
    with pytest.raises(ValueError, match=r"ref: expected shape \(\d+, 3\)"):
        ctrl.step_x(0.0, np.zeros(ctrl.nx), np.zeros((ctrl.ny, 2)))
    with pytest.raises(ValueError, match="expected"):
        ctrl.step_x(0.0, np.zeros(ctrl.nx + 1), np.zeros((ctrl.ny, 3)))
    # a non-finite reference derivative: flagged and held, like the step's
    ref = np.zeros((ctrl.ny, 3))
    ref[0, 2] = np.nan
    u = ctrl.step_x(0.0, np.zeros(ctrl.nx), ref)
    assert ctrl.last_status == ctrl.status_codes["NONFINITE_INPUT"] | ctrl.status_codes["HELD"]
    assert np.all(np.isfinite(u))


def test_header_declares_the_chain_layout(compiled):
    ctrl, system = compiled
    h = (ctrl.outdir / "c" / f"{system.name}.h").read_text()
    N = system.name.upper()
    for macro, value in (("NX", ctrl.nx), ("RMAX", 2), ("NREF", 3 * ctrl.ny), ("NMEAS", 0)):
        assert f"#define {N}_{macro} {value} " in h
    assert f"int {system.name}_step_x(" in h and f"int {system.name}_step(" in h


def test_the_general_chain_loop_is_the_uniform_one(tmp_path):
    """The table-driven loop (mac_r, mac_zoff, mac_kcol: outputs of different relative
    degrees) gives the unrolled one-degree loop's torques bit for bit on a PUMA 560."""
    import shutil

    out = tmp_path / "uniform"
    uniform = mac.compile(EXAMPLES / "puma560.yaml", out, log=lambda m: None)
    generic = tmp_path / "generic"
    shutil.copytree(out, generic, ignore=shutil.ignore_patterns("lib"))
    cfg = generic / "c" / "puma560_config.h"
    text = cfg.read_text()
    assert "#define MAC_RUNIFORM 2\n" in text and "mac_zoff[6]" in text
    cfg.write_text(text.replace("#define MAC_RUNIFORM 2\n", "#define MAC_RUNIFORM 0\n"))
    table = mac.load(generic)  # rebuilds the library from the edited sources
    q, qd = np.array([0.1, 0.7, 2.9, 0.2, 0.6, 1.4]), np.array([0.1, -0.2, 0.3, 0.1, 0.0, -0.1])
    ref = np.column_stack([uniform.output(q) + 0.01, np.full(6, 0.05), np.full(6, -0.2)])
    a = uniform.step_x(0.0, np.r_[q, qd], ref)
    b = table.step_x(0.0, np.r_[q, qd], ref)
    assert uniform.last_status == table.last_status == 0
    np.testing.assert_array_equal(a, b)
