"""The laws beyond the rigid torque-driven arm (no C compiler): the closed forms of
mac.laws.jets against numpy and finite differences, the engine's check of every law against
the Lie derivatives of its raw system, and that the check catches a wrong closed form."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

import mac
from mac.compiler import control_law
from mac.laws import formulation
from mac.laws.jets import engine_checked, jet_derivative, spd_solve
from mac.linearize import LinearizationError
from mac.model import build_model

from conftest import EXAMPLES


def test_spd_solve_equals_numpy(rng):
    """The unrolled LDL' of a random SPD 6 x 6 against numpy.linalg.solve."""
    A = rng.standard_normal((6, 6))
    M = A @ A.T + 6 * np.eye(6)
    B = rng.standard_normal((6, 2))
    Ms, Bs = ca.SX.sym("M", 6, 6), ca.SX.sym("B", 6, 2)
    f = ca.Function("f", [Ms, Bs], [spd_solve(Ms, Bs)])
    assert np.allclose(np.array(f(M, B).full()), np.linalg.solve(M, B), rtol=1e-12, atol=1e-12)


def test_jet_derivative_is_the_time_derivative():
    """d/dt sin(q1 q2) along q(t) = (t, t^2): by the jet against the analytic derivative."""
    q, qd = ca.SX.sym("q", 2), ca.SX.sym("qd", 2)
    e = ca.sin(q[0] * q[1])
    de = ca.Function("d", [q, qd], [jet_derivative(e, [q], [qd])])
    t = 0.7
    expected = np.cos(t ** 3) * 3 * t ** 2
    assert abs(float(de([t, t ** 2], [1, 2 * t])) - expected) < 1e-14


@pytest.mark.parametrize("ex, r", [("puma560_voltage", 3), ("ur5_voltage", 3), ("ur5_flexible", 4),
                                   ("puma560_flexible", 4)])
def test_every_law_passes_the_engine_check(ex, r):
    """Building the law runs the engine on the raw system (M^-1 in the drift) and checks T, A
    and b at 24 sample states; the relative degree is the model's."""
    system = mac.load_system(EXAMPLES / f"{ex}.yaml")
    law = formulation(system).build(system, build_model(system))
    assert law.linearization.r == [r] * 6
    assert law.nxe == {3: 6, 4: 12}[r]


def test_the_flexible_closed_chain_has_mixed_relative_degrees():
    """Object pose r = 4, arm 0's internal wrench r = 2 (004), checked by the engine on the KKT
    system."""
    system = mac.load_system(EXAMPLES / "two_planar3_flexible.yaml")
    law = formulation(system).build(system, build_model(system))
    assert law.linearization.r == [4, 4, 4, 2, 2, 2]
    assert int(law.z.numel()) == 18 and law.nxe == 12


def test_voltage_law_with_zero_inductance_has_relative_degree_2():
    system = mac.load_system(EXAMPLES / "puma560_voltage.yaml")
    arms = tuple(dataclasses.replace(a, motors=dataclasses.replace(a.motors, inductance=np.zeros(a.nq)))
                 for a in system.arms)
    system = dataclasses.replace(system, arms=arms)
    law = formulation(system).build(system, build_model(system))
    assert law.linearization.r == [2] * 6 and law.nxe == 0


def test_the_engine_check_catches_a_wrong_input_map():
    """The flexible UR5's u with the rotor inertia 1 % off: A and b no longer equal the
    engine's A_u N and b_u + A_u d."""
    system = mac.load_system(EXAMPLES / "ur5_flexible.yaml")
    model = build_model(system)
    law = formulation(system).build(system, model)
    from mac.laws.flexible_joint.law import flexible_samples, raw_flexible
    from mac.laws.jets import flexible_constants
    K, Jr = flexible_constants(system)
    xs, f, g = raw_flexible(model, K, Jr)
    x = ca.vertcat(law.q, law.qd, law.xe)
    args = (model, x, law.z, law.A, law.b)
    good = engine_checked(*args, law.U, law.w, law.aux, law.aux_val, xs, f, g, flexible_samples(system))
    assert good.r == [4] * 6
    n = model.nq
    wrong = law.U + 0.01 * ca.DM(Jr) * law.aux[2 * n:3 * n]  # Jr qdd 1 % too large
    with pytest.raises(LinearizationError, match="differs from its Lie derivatives"):
        engine_checked(*args, wrong, law.w, law.aux, law.aux_val, xs, f, g, flexible_samples(system))
    # and a wrong T (the jerk entries scaled) is caught too
    bad_T = ca.vertcat(law.z[:-1], 1.001 * law.z[-1])
    with pytest.raises(LinearizationError, match="closed form of T"):
        engine_checked(model, x, bad_T, law.A, law.b, law.U, law.w, law.aux, law.aux_val, xs, f, g,
                       flexible_samples(system))


def test_motor_data_a_model_does_not_use_is_a_compile_warning():
    """motors on a rigid, torque-driven arm and viscous friction on flexible joints reach no
    equation: the compile says so (puma560_flexible's built-in table has B)."""
    flex = mac.load_system(EXAMPLES / "puma560_flexible.yaml")
    got = []
    control_law(flex, build_model(flex), got.append)
    assert got == ["arms[0].motors.viscous: not part of the flexible-joint model (004: "
                   "G^2 Jm theta_dd + K (theta - q) = u); ignored"]
    volt = mac.load_system(EXAMPLES / "puma560_voltage.yaml")
    rigid = dataclasses.replace(volt, controller=dataclasses.replace(volt.controller, input="torque"))
    got = []
    control_law(rigid, build_model(rigid), got.append)
    assert len(got) == 1 and got[0].startswith("arms[0].motors: not used by the rigid")
