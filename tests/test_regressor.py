"""The inertial-parameter regressor (mac.regressor) against Pinocchio and against mac's own
dynamics: single arms (Pinocchio's joint-torque regressor) and closed chains (the closed-chain
model's D, E), for the adaptive law of seed 003 (eq. 20-21, 34, 37)."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import mac
from mac.harness.reference import PinocchioArm
from mac.model import joint_bounds, rnea
from mac.regressor import (arm_dynamics, arm_regressor, body_parameters, closed_chain_dynamics,
                           closed_chain_known, closed_chain_parameters, closed_chain_regressor,
                           object_parameters)

from conftest import ERD, EXAMPLES
from roundoff import U, dot_bound, running_error

UR5 = f"{ERD}/ur_description/urdf/ur5_robot.urdf"
ARMS = {  # (arm entry, orientation, gravity)
    "planar3": ({"name": "p", "dh": "planar3"}, "planar", (0, -9.81, 0)),
    "puma560": ({"name": "p", "dh": "puma560", "base": {"xyz": [0.1, -0.2, 0.3], "rpy": [0.2, -0.1, 0.4]}},
                "zyx", (0, 0, -9.81)),
    "puma560_armature": ({"name": "p", "dh": "puma560", "armature": True}, "zyx", (0, 0, -9.81)),
    "ur5": ({"name": "u", "urdf": UR5, "tip": "tool0"}, "zyx", (0, 0, -9.81)),
    # a tilted base: the URDF universe is not the world, Pinocchio's gravity is turned into it
    "ur5_tilted": ({"name": "u", "urdf": UR5, "tip": "tool0",
                    "base": {"xyz": [0.2, 0.1, -0.3], "rpy": [0.3, -0.5, 1.1]}}, "zyx", (0.5, -1.0, -9.7)),
}


def _arm_system(system_file, name):
    arm, orientation, gravity = ARMS[name]
    return mac.load_system(system_file({"name": "s", "gravity": list(gravity), "arms": [arm],
                                        "task": {"orientation": orientation}}))


def _states(system, rng, count):
    lo, hi = joint_bounds(system)
    n = len(lo)
    return [(rng.uniform(lo, hi), rng.normal(0, 1.5, n), rng.normal(0, 3.0, n)) for _ in range(count)]


def _arm_functions(arm, gravity):
    q, qd, qdd = (ca.SX.sym(s, arm.nq) for s in ("q", "qd", "qdd"))
    p = ca.SX.sym("p", 10 * arm.nq)
    return (ca.Function("Y", [q, qd, qdd], [arm_regressor(arm, q, qd, qdd, gravity)]),
            ca.Function("tau", [q, qd, qdd], [rnea(arm, q, qd, qdd, gravity)]),
            ca.Function("tau_p", [q, qd, qdd, p], [arm_dynamics(arm, q, qd, qdd, gravity, p)]))


EPS = np.finfo(float).eps


def _close(a, b, tol):
    """|a - b| <= tol elementwise (tol an array: assert_allclose formats atol as a number)."""
    err = np.abs(np.asarray(a, float) - np.asarray(b, float))
    assert np.all(err <= tol), (err.max(), np.max(err / tol))


def _dot_roundoff(Y, p, n):
    """The round-off of Y @ p against another evaluation of the same dynamics, per row: the
    dot product's (m = 10 n terms, m eps of the absolute products |Y| |p|; Higham's gamma_m),
    and each of Y's entries' own through the n-body recursion, 6 n roundings (a spatial
    transform and a cross product per body) on either side: (m + 12 n) eps (|Y| @ |p|)."""
    Y = np.atleast_2d(Y)
    return (Y.shape[1] + 12 * n) * EPS * (np.abs(Y) @ np.abs(p))


@pytest.mark.parametrize("name", list(ARMS))
def test_arm_regressor_is_pinocchios_joint_torque_regressor(system_file, rng, name):
    """Y(q, qd, qdd) column by column equals ``pin.computeJointTorqueRegressor`` of the
    reference model (its bodies' parameters in the same joint frames, the same order), and
    Y @ params + armature qdd is Pinocchio's rnea, each to its round-off.  Measured (20 states
    each): |Y - Y_pin| / max|Y_pin| 5e-16 to 1e-15 (planar3, PUMA 560 with and without
    armature, UR5 upright and tilted), at most 0.04 of 12 n eps; the torques 5e-16 to 9e-16
    relative, at most 0.21 of _dot_roundoff; the parameters equal pin's to 2e-16, 0.014 of
    4 eps."""
    system = _arm_system(system_file, name)
    arm = system.arms[0]
    ref = PinocchioArm(arm, system.gravity)
    assert ref.model.njoints - 1 == arm.nq
    pin_params = np.concatenate([ref.model.inertias[j].toDynamicParameters() for j in range(1, ref.model.njoints)])
    # m, m c, I + m [c]x' [c]x from the same numbers: 4 roundings of each parameter's terms
    tol = 4 * EPS * np.abs(pin_params).max()
    _close(body_parameters(arm), pin_params, tol)
    Y, _, _ = _arm_functions(arm, system.gravity)
    armature = np.array([j.armature for j in arm.joints])
    assert (armature > 0).all() == (name == "puma560_armature")
    for q, qd, qdd in _states(system, rng, 6):
        Ym = np.array(Y(q, qd, qdd))
        Yp = pin.computeJointTorqueRegressor(ref.model, ref.data, ref.pin_q(q), qd, qdd)
        assert Ym.shape == Yp.shape == (arm.nq, 10 * arm.nq)
        # the two recursions' entries, 6 n roundings each side of the largest
        tol = 12 * arm.nq * EPS * np.abs(Yp).max()
        _close(Ym, Yp, tol)
        tau_pin = pin.rnea(ref.model, ref.data, ref.pin_q(q), qd, qdd)   # armature included
        tol = _dot_roundoff(Ym, pin_params, arm.nq) + 2 * EPS * np.abs(armature * qdd)
        _close(Ym @ pin_params + armature * qdd, tau_pin, tol)


@pytest.mark.parametrize("name", ["planar3", "puma560_armature", "ur5"])
def test_regressor_times_nominal_parameters_is_macs_rnea(system_file, rng, name):
    """Y @ body_parameters + armature qdd = mac's rnea = M qdd + C qd + G of the model, and
    arm_dynamics at the nominal parameters is rnea; at other parameters arm_dynamics is
    still Y @ p + armature qdd (linear, exact), each to its round-off: the running error
    bounds of the evaluations themselves (tests/roundoff.py), since an entry of Y can be the
    small difference of large intermediates (the last link's, where gravity and the joint
    accelerations cancel) and a bound from |Y| |p| alone misses its round-off."""
    system = _arm_system(system_file, name)
    arm = system.arms[0]
    model = mac.build_model(system)
    Y, tau, tau_p = _arm_functions(arm, system.gravity)
    p0 = body_parameters(arm)
    armature = np.array([j.armature for j in arm.joints])
    for q, qd, qdd in _states(system, rng, 5):
        (Ym,), (eY,) = running_error(Y, q, qd, qdd)
        (t,), (et,) = running_error(tau, q, qd, qdd)
        t, et = t.ravel(), et.ravel()
        n = arm.nq

        def with_armature(p):
            """Y p + armature qdd and its bound: the dot product's, one product and one sum."""
            yp = Ym @ p + armature * qdd
            return yp, dot_bound(Ym, eY, p) + U * (np.abs(armature * qdd) + np.abs(yp))

        yp, eyp = with_armature(p0)
        _close(yp, t, eyp + et)
        # M qdd + b: the product's n terms and the recursions' 6 n roundings on either side
        M, b = model.mass_matrix(q), model.bias(q, qd)
        tol = (n + 12 * n) * EPS * (np.abs(M) @ np.abs(qdd) + np.abs(b))
        _close(M @ qdd + b, t, tol)
        (tp,), (etp,) = running_error(tau_p, q, qd, qdd, p0)
        _close(tp.ravel(), t, etp.ravel() + et)
        p = p0 * rng.uniform(0.5, 2.0, p0.size) + rng.normal(0, 0.1, p0.size)
        (tp,), (etp,) = running_error(tau_p, q, qd, qdd, p)
        yp, eyp = with_armature(p)
        _close(tp.ravel(), yp, etp.ravel() + eyp)


def test_arm_regressor_of_numeric_states_is_constant(system_file, rng):
    """Numbers in, numbers out: the regressor at a numeric state carries no symbol."""
    system = _arm_system(system_file, "planar3")
    arm = system.arms[0]
    q, qd, qdd = _states(system, rng, 1)[0]
    Y = arm_regressor(arm, q, qd, qdd, system.gravity)
    assert Y.shape == (3, 30) and Y.is_constant()
    # the same recursion on numbers and on symbols then numbers: 6 n roundings a side (n = 3;
    # measured: equal)
    Yf = np.array(_arm_functions(arm, system.gravity)[0](q, qd, qdd))
    tol = 12 * 3 * EPS * np.abs(Yf).max()
    _close(np.array(ca.DM(Y)), Yf, tol)


# ----------------------------------------------------------------------------- closed chain

class _Chain:
    """A closed chain's model with numeric D, E, J_theta at closed states, and C v computed
    from E alone: for fixed theta, E - G is a quadratic form Q(theta_d, theta_d), so
    Q(x, y) = (E(x + y) - E(x - y)) / 4 exactly (polarization, no derivative, no truncation)."""

    def __init__(self, system):
        self.system = system
        self.model = mac.build_model(system)
        cc = self.model.closed_chain
        self.k = len(cc.rows)
        self.f = ca.Function("cc", [cc.theta, cc.theta_d], [cc.D, cc.E, ca.vertcat(*cc.J_theta)])

    def state(self, rng):
        """A closed configuration near the simulated object pose, its J_theta and a random nu."""
        sim = self.system.simulation
        pose = sim.object_pose + rng.normal(0, 0.03, len(sim.object_pose))
        th = mac.closure(self.system, pose, sim.q0, model=self.model)
        J = np.array(self.f(th, np.zeros_like(th))[2])
        return th, J, rng.normal(0, 0.7, self.k)

    def E(self, th, thd):
        return np.array(self.f(th, thd)[1]).ravel()

    def D(self, th):
        return np.array(self.f(th, np.zeros_like(th))[0])

    def expected(self, th, thd, J, a, v):
        """D a + C(nu) v + G with C(nu) v = 1/2 (dE/dtheta_d) J v = Q(theta_d, J v)."""
        G = self.E(th, np.zeros_like(th))
        Cv = (self.E(th, thd + J @ v) - self.E(th, thd - J @ v)) / 4
        return self.D(th) @ a + Cv + G

    def expected_tol(self, th, thd, J, a, v, Y, alpha):
        """The round-off of Y alpha against `expected`: _dot_roundoff's, and expected's own, each
        of its evaluations of D and E through the chain's recursions (6 n roundings a side, n
        the links' joints) of their sizes, D a's k terms, and the polarization's difference."""
        n = sum(arm.nq for arm in self.system.arms)
        Dm = self.D(th)
        Ep, Em, G = self.E(th, thd + J @ v), self.E(th, thd - J @ v), self.E(th, np.zeros_like(th))
        own = ((self.k + 12 * n) * np.abs(Dm) @ np.abs(a) + 12 * n * ((np.abs(Ep) + np.abs(Em)) / 4 + np.abs(G))
               + np.abs(Ep - Em) / 4) * EPS
        return _dot_roundoff(Y, alpha, n) + own


CHAINS = ["two_planar3.yaml", "two_ur5.yaml"]


@pytest.mark.parametrize("example", CHAINS)
def test_closed_chain_regressor_reproduces_the_closed_chain_model(rng, example):
    """At closed configurations with consistent rates theta_d = J_theta nu:
    Y(theta, theta_d, a, v) @ alpha_nominal = D a + C(nu) v + G of model.closed_chain, and with
    v = nu it is D a + E (C(nu) nu = E - G), to _Chain.expected_tol.  Measured (20 states):
    3.4e-16 and 3.2e-16 relative (two planar3), 2.9e-16 and 6.1e-16 (two UR5), 0.003 .. 0.01 of
    the bound: its 140 .. 270 roundings (the 70- and 130-term dot products, 12 per joint) added
    as worst cases, where their typical sum grows as the square root."""
    system = mac.load_system(EXAMPLES / example)
    chain = _Chain(system)
    Y = closed_chain_regressor(system, chain.model)
    K = closed_chain_known(system, chain.model)
    alpha = closed_chain_parameters(system)
    n_links = sum(a.nq for a in system.arms)
    assert alpha.shape == (10 * n_links + 10,)
    np.testing.assert_array_equal(alpha[-10:], object_parameters(system))
    assert object_parameters(system)[0] == system.object.mass
    for _ in range(4):
        th, J, nu = chain.state(rng)
        thd = J @ nu
        a, v = rng.normal(0, 2.0, chain.k), rng.normal(0, 0.7, chain.k)
        Yn = np.array(Y(th, thd, a, v))
        assert Yn.shape == (chain.k, 10 * n_links + 10)
        want = chain.expected(th, thd, J, a, v)
        tol = chain.expected_tol(th, thd, J, a, v, Yn, alpha)
        _close(Yn @ alpha, want, tol)
        np.testing.assert_allclose(np.array(K(th, thd, a, v)).ravel(), 0, atol=0)   # no armature
        # v = nu: the generalized force D a + E itself (E's evaluation as a term of its size)
        n = sum(arm.nq for arm in system.arms)
        Yv = np.array(Y(th, thd, a, nu))
        E = chain.E(th, thd)
        want = chain.D(th) @ a + E
        tol = _dot_roundoff(Yv, alpha, n) + ((chain.k + 12 * n) * np.abs(chain.D(th)) @ np.abs(a) + 12 * n * np.abs(E)) * EPS
        _close(Yv @ alpha, want, tol)
        # C(nu) nu = E - G, and G: no rates, no acceleration
        G = chain.E(th, np.zeros_like(th))
        Y0 = np.array(Y(th, thd, np.zeros(chain.k), nu))
        tol = _dot_roundoff(Y0, alpha, n) + 12 * n * EPS * np.abs(E)
        _close(Y0 @ alpha, E, tol)
        Yg = np.array(Y(th, np.zeros_like(th), np.zeros(chain.k), v))
        tol = _dot_roundoff(Yg, alpha, n) + 12 * n * EPS * np.abs(G)
        _close(Yg @ alpha, G, tol)


def _heavier_object(system, factor):
    return dataclasses.replace(system, object=dataclasses.replace(system.object, mass=system.object.mass * factor))


@pytest.mark.parametrize("example", CHAINS)
def test_regressor_follows_a_heavier_object(rng, example):
    """One Y (built from the nominal system) times the parameters of a system whose object is
    1.8 times heavier equals that system's own D a + C v + G: the regressor does not depend on
    the parameters, only alpha does (here m alone changes: the examples' objects have c = 0).
    Measured (20 states): 2.2e-16 (two planar3) and 3.3e-16 (two UR5) relative, 0.003 of
    _Chain.expected_tol (loose as in the test above)."""
    system = mac.load_system(EXAMPLES / example)
    chain = _Chain(system)
    Y = closed_chain_regressor(system, chain.model)
    heavy = _heavier_object(system, 1.8)
    chain2 = _Chain(heavy)
    alpha, alpha2 = closed_chain_parameters(system), closed_chain_parameters(heavy)
    changed = np.flatnonzero(alpha2 != alpha)
    assert changed.size and changed.min() >= alpha.size - 10
    assert alpha2[-10] == pytest.approx(1.8 * alpha[-10])
    for _ in range(3):
        th, J, nu = chain.state(rng)
        thd = J @ nu
        a, v = rng.normal(0, 2.0, chain.k), rng.normal(0, 0.7, chain.k)
        Yn = np.array(Y(th, thd, a, v))
        want, before = chain2.expected(th, thd, J, a, v), chain.expected(th, thd, J, a, v)
        assert np.abs(want - before).max() > 1e-3 * np.abs(want).max()   # the mass matters here
        tol = chain2.expected_tol(th, thd, J, a, v, Yn, alpha2)
        _close(Yn @ alpha2, want, tol)


def test_regressor_follows_perturbed_links_and_object(rng):
    """Every body perturbed (masses, centres of mass, inertias of the links and the object):
    Y of the nominal two-planar3 chain times the perturbed alpha equals the perturbed system's
    dynamics, and closed_chain_dynamics(alpha) is Y alpha for any alpha (linearity), to their
    round-off (measured 0.003 of _Chain.expected_tol, 0.004 of _dot_roundoff)."""
    system = mac.load_system(EXAMPLES / "two_planar3.yaml")
    chain = _Chain(system)
    Y = closed_chain_regressor(system, chain.model)
    W = closed_chain_dynamics(system, chain.model)

    def perturb(j):
        return dataclasses.replace(j, mass=j.mass * rng.uniform(0.6, 1.5), com=j.com + rng.normal(0, 0.05, 3),
                                   inertia=j.inertia * rng.uniform(0.6, 1.5))

    arms = tuple(dataclasses.replace(a, joints=tuple(perturb(j) for j in a.joints)) for a in system.arms)
    obj = dataclasses.replace(system.object, mass=55.0, com=np.array([0.03, -0.02, 0.0]),
                              inertia=system.object.inertia * 1.3)
    other = dataclasses.replace(system, arms=arms, object=obj)
    chain2 = _Chain(other)
    alpha2 = closed_chain_parameters(other)
    for _ in range(3):
        th, J, nu = chain.state(rng)
        thd = J @ nu
        a, v = rng.normal(0, 2.0, chain.k), rng.normal(0, 0.7, chain.k)
        Yn = np.array(Y(th, thd, a, v))
        want = chain2.expected(th, thd, J, a, v)
        tol = chain2.expected_tol(th, thd, J, a, v, Yn, alpha2)
        _close(Yn @ alpha2, want, tol)
        anything = rng.normal(0, 5.0, alpha2.size)
        n = sum(arm.nq for arm in system.arms)
        tol = _dot_roundoff(Yn, anything, n)
        _close(np.array(W(th, thd, a, v, anything)).ravel(), Yn @ anything, tol)


def test_known_part_is_the_armature(rng):
    """With armature on the joints, D a + C v + G = Y alpha + K, K the armature's share
    sum_i J_theta_i' diag(armature_i) (J_theta_i a + dd0_i), polarized as C; K = 0 at no
    armature (above); to the round-off (measured 0.005 of the bound)."""
    system = mac.load_system(EXAMPLES / "two_planar3.yaml")
    arms = tuple(dataclasses.replace(a, joints=tuple(dataclasses.replace(j, armature=0.4 + 0.3 * i)
                                                     for i, j in enumerate(a.joints))) for a in system.arms)
    system = dataclasses.replace(system, arms=arms)
    chain = _Chain(system)
    Y, K = closed_chain_regressor(system, chain.model), closed_chain_known(system, chain.model)
    alpha = closed_chain_parameters(system)
    for _ in range(3):
        th, J, nu = chain.state(rng)
        thd = J @ nu
        a, v = rng.normal(0, 2.0, chain.k), rng.normal(0, 0.7, chain.k)
        k = np.array(K(th, thd, a, v)).ravel()
        assert np.abs(k).max() > 0.1
        want = chain.expected(th, thd, J, a, v)
        Yn = np.array(Y(th, thd, a, v))
        n = sum(arm.nq for arm in system.arms)
        # K's own evaluation, a product of J_theta with the armature's torques: 12 n eps of it
        tol = chain.expected_tol(th, thd, J, a, v, Yn, alpha) + 12 * n * EPS * np.abs(k)
        _close(Yn @ alpha + k, want, tol)


def test_regressor_refuses_redundant_and_open_chains():
    """A redundant chain (7-joint Pandas, k = 6) has no regressor in object coordinates alone;
    an open chain has no object."""
    system = mac.load_system(EXAMPLES / "two_panda.yaml")
    with pytest.raises(NotImplementedError, match="more joints than the object's 6 coordinates"):
        closed_chain_regressor(system, mac.build_model(system))
    single = mac.load_system(EXAMPLES / "ur5.yaml")
    with pytest.raises(ValueError, match="no object"):
        closed_chain_regressor(single, mac.build_model(single))
    with pytest.raises(ValueError, match="no object"):
        object_parameters(single)

