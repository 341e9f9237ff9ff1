"""The linearization engine on systems whose linearization is known in closed form."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import mac
from mac.linearize import AffineSystem, LinearizationError, linearize, mechanical_system

from conftest import EXAMPLES


def test_relative_degree_three_system_matches_closed_form(rng):
    """x1' = x2, x2' = x3 + sin x1, x3' = -x3^3 + (2 + cos x1) u, y = x1 (no robot)."""
    x = ca.SX.sym("x", 3)
    f = ca.vertcat(x[1], x[2] + ca.sin(x[0]), -x[2] ** 3)
    g = ca.vertcat(0, 0, 2 + ca.cos(x[0]))
    lin = linearize(AffineSystem(x, f, g, x[0]), rng.normal(size=(8, 3)))
    assert lin.r == [3]
    for s in rng.normal(size=(10, 3)):
        x1, x2, x3 = s
        # y''' = -x3^3 + x2 cos x1 + (2 + cos x1) u
        np.testing.assert_allclose(lin("A", s), [[2 + np.cos(x1)]], rtol=1e-14)
        np.testing.assert_allclose(lin("b", s), [[-x3 ** 3 + x2 * np.cos(x1)]], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(lin("alpha", s), [[(x3 ** 3 - x2 * np.cos(x1)) / (2 + np.cos(x1))]],
                                   rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(lin("beta", s), [[1 / (2 + np.cos(x1))]], rtol=1e-14)
        np.testing.assert_allclose(lin("T", s).ravel(), [x1, x2, x3 + np.sin(x1)], rtol=1e-14, atol=1e-15)


def test_mimo_with_mixed_relative_degrees(rng):
    """Two outputs of relative degree 1 and 2; A(x) = [[1, x1], [0, e^x3]] in closed form."""
    x = ca.SX.sym("x", 3)
    f = ca.vertcat(x[1] ** 2, x[2], -x[0])
    g = ca.horzcat(ca.vertcat(1, 0, 0), ca.vertcat(x[0], 0, ca.exp(x[2])))
    h = ca.vertcat(x[0], x[1])
    lin = linearize(AffineSystem(x, f, g, h), rng.normal(size=(6, 3)))
    assert lin.r == [1, 2]
    for s in rng.normal(size=(5, 3)):
        A = np.array([[1, s[0]], [0, np.exp(s[2])]])
        b = np.array([s[1] ** 2, -s[0]])
        np.testing.assert_allclose(lin("A", s), A, rtol=1e-14)
        np.testing.assert_allclose(lin("alpha", s).ravel(), -np.linalg.solve(A, b), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(lin("beta", s), np.linalg.inv(A), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(lin("T", s).ravel(), [s[0], s[1], s[2]], atol=1e-15)


def test_redundant_inputs_weighted_inverse_and_null_space(rng):
    """One output, two inputs: minimum weighted norm u = W^-1 a' (a W^-1 a')^-1 (v - b) plus
    the null-space term (I - A^+ A) H (000, eq. 12; 002, eq. 37)."""
    x = ca.SX.sym("x", 2)
    f = ca.vertcat(x[1], 0)
    g = ca.vertcat(ca.horzcat(0, 0), ca.horzcat(1, 2 + ca.sin(x[0])))
    W = np.diag([1.0, 4.0])
    H = ca.vertcat(x[1], -x[0])
    lin = linearize(AffineSystem(x, f, g, x[0], weights=W, null=H), rng.normal(size=(4, 2)))
    for s in rng.normal(size=(5, 2)):
        a = np.array([[1, 2 + np.sin(s[0])]])
        Ap = np.linalg.inv(W) @ a.T / (a @ np.linalg.inv(W) @ a.T)
        Hs = np.array([s[1], -s[0]])
        np.testing.assert_allclose(lin("beta", s), Ap, rtol=1e-13)
        np.testing.assert_allclose(lin("alpha", s).ravel(), (np.eye(2) - Ap @ a) @ Hs, rtol=1e-12, atol=1e-14)
        # the null-space part does not move the output: A alpha = -b = 0 here
        assert abs((a @ lin("alpha", s)).item()) < 1e-13


def test_singular_and_undefined_cases_are_reported():
    x = ca.SX.sym("x", 2)
    # A = x1: vanishes at x1 = 0, the relative degree is not defined there
    with pytest.raises(LinearizationError, match="relative degree is not defined"):
        linearize(AffineSystem(x, ca.vertcat(0, 0), ca.vertcat(x[0], 0), x[1] + x[0] ** 2 / 2),
                  [np.array([1.0, 0.0]), np.array([0.0, 1.0])])
    # an output the input never reaches
    with pytest.raises(LinearizationError, match="no relative degree"):
        linearize(AffineSystem(x, ca.vertcat(0, x[0]), ca.vertcat(1, 0), x[1] - x[1]), [np.ones(2)])
    # A(x) of rank 1 everywhere: the outputs cannot be decoupled
    y = ca.SX.sym("y", 2)
    g_rank1 = ca.horzcat(ca.vertcat(1, y[1]), ca.vertcat(1, y[1]))
    with pytest.raises(LinearizationError, match="singular at every sample state"):
        linearize(AffineSystem(y, ca.vertcat(0, 0), g_rank1, y), [np.array([1.0, 2.0])])
    # A(x) = [[1, 0], [1, y0]] is singular where y0 = 0: reported with the state, not fatal
    msgs = []
    lin = linearize(AffineSystem(y, ca.vertcat(0, 0), ca.horzcat(ca.vertcat(1, 0), ca.vertcat(0, y[0])),
                                 ca.vertcat(y[0], y[1] + y[0])),
                    [np.array([1.0, 2.0]), np.array([1e-12, 3.0])], warn=msgs.append)
    assert lin.r == [1, 1]
    assert len(msgs) == 1 and "singular" in msgs[0] and "[1.e-12 3.e+00]" in msgs[0]


@pytest.mark.parametrize("example", ["puma560.yaml", "ur5.yaml"])
def test_arm_linearization_equals_textbook_form_and_computed_torque(example, rng):
    """The compiled (preliminary-feedback) form, the textbook form f = [qd; -M^-1 b],
    g = [0; M^-1] and the computed-torque law built from Pinocchio agree."""
    from mac.harness.reference import PinocchioSystem

    system = mac.load_system(EXAMPLES / example)
    model = mac.build_model(system)
    s = model.sym
    xs = [np.r_[rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6)] for _ in range(6)]
    pre = linearize(mechanical_system(s.q, s.qd, s.M, s.bias, s.y), xs)
    full = linearize(mechanical_system(s.q, s.qd, s.M, s.bias, s.y, preliminary=False), xs)
    # the model's closed form (recursive kinematics) of T, A, b: what the compiler emits
    fast = linearize(mechanical_system(s.q, s.qd, s.M, s.bias, s.y, Jy=s.Jy, Jy_drift=s.Jy_drift), xs)
    assert pre.r == full.r == fast.r == [2] * 6
    for x in xs:
        for k in "TAb":
            np.testing.assert_allclose(fast(k, x), pre(k, x), rtol=1e-12, atol=1e-12)
    # docs/architecture.md and the model docstring say "less than half the instructions"
    assert fast.function("A").n_instructions() < 0.5 * pre.function("A").n_instructions()
    ref = PinocchioSystem(system)
    for x in xs:
        q, qd = x[:6], x[6:]
        J, drift = ref.output_jacobian_and_drift(q, qd)
        M, b = ref.mass_matrix(q), ref.bias(q, qd)
        alpha = b - M @ np.linalg.solve(J, drift)  # tau = M J^-1 (v - Jdot qd) + b
        beta = M @ np.linalg.inv(J)
        scale_a, scale_b = np.abs(alpha).max(), np.abs(beta).max()
        for lin, tol in ((pre, 1e-11), (full, 1e-8)):
            assert np.abs(lin("alpha", x).ravel() - alpha).max() < tol * scale_a
            assert np.abs(lin("beta", x) - beta).max() < tol * scale_b
        np.testing.assert_allclose(pre("T", x).ravel()[0::2], ref.output(q), atol=1e-12)
        np.testing.assert_allclose(pre("T", x).ravel()[1::2], J @ qd, atol=1e-12)


def test_a_wrong_closed_form_is_refused(rng):
    """The engine checks a model's closed form against its own Lie derivatives."""
    system = mac.load_system(EXAMPLES / "ur5.yaml")
    s = mac.build_model(system).sym
    xs = [np.r_[rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6)] for _ in range(3)]
    wrong = s.Jy_drift + 1e-6 * s.qd[0] ** 2 * ca.DM.ones(6)  # a centripetal term off by 1e-6
    with pytest.raises(LinearizationError, match="closed form of b differs"):
        linearize(mechanical_system(s.q, s.qd, s.M, s.bias, s.y, Jy=s.Jy, Jy_drift=wrong), xs)
