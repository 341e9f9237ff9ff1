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


@pytest.mark.parametrize("name", list(ARMS))
def test_arm_regressor_is_pinocchios_joint_torque_regressor(system_file, rng, name):
    """Y(q, qd, qdd) column by column equals ``pin.computeJointTorqueRegressor`` of the
    reference model (its bodies' parameters in the same joint frames, the same order), and
    Y @ params + armature qdd is Pinocchio's rnea.  Measured (20 states each): |Y - Y_pin| /
    max|Y_pin| 5e-16 to 1e-15 (planar3, PUMA 560 with and without armature, UR5 upright and
    tilted), the torques 5e-16 to 9e-16 relative; the parameters equal pin's to 2e-16."""
    system = _arm_system(system_file, name)
    arm = system.arms[0]
    ref = PinocchioArm(arm, system.gravity)
    assert ref.model.njoints - 1 == arm.nq
    pin_params = np.concatenate([ref.model.inertias[j].toDynamicParameters() for j in range(1, ref.model.njoints)])
    np.testing.assert_allclose(body_parameters(arm), pin_params, rtol=0, atol=1e-12 * np.abs(pin_params).max())
    Y, _, _ = _arm_functions(arm, system.gravity)
    armature = np.array([j.armature for j in arm.joints])
    assert (armature > 0).all() == (name == "puma560_armature")
    for q, qd, qdd in _states(system, rng, 6):
        Ym = np.array(Y(q, qd, qdd))
        Yp = pin.computeJointTorqueRegressor(ref.model, ref.data, ref.pin_q(q), qd, qdd)
        assert Ym.shape == Yp.shape == (arm.nq, 10 * arm.nq)
        np.testing.assert_allclose(Ym, Yp, rtol=0, atol=1e-9 * np.abs(Yp).max())
        tau_pin = pin.rnea(ref.model, ref.data, ref.pin_q(q), qd, qdd)   # armature included
        np.testing.assert_allclose(Ym @ pin_params + armature * qdd, tau_pin, rtol=0,
                                   atol=1e-9 * np.abs(tau_pin).max())


@pytest.mark.parametrize("name", ["planar3", "puma560_armature", "ur5"])
def test_regressor_times_nominal_parameters_is_macs_rnea(system_file, rng, name):
    """Y @ body_parameters + armature qdd = mac's rnea = M qdd + C qd + G of the model, and
    arm_dynamics at the nominal parameters is rnea; at other parameters arm_dynamics is
    still Y @ p + armature qdd (linear, exact).  Measured: below 5e-16 relative."""
    system = _arm_system(system_file, name)
    arm = system.arms[0]
    model = mac.build_model(system)
    Y, tau, tau_p = _arm_functions(arm, system.gravity)
    p0 = body_parameters(arm)
    armature = np.array([j.armature for j in arm.joints])
    for q, qd, qdd in _states(system, rng, 5):
        Ym = np.array(Y(q, qd, qdd))
        t = np.array(tau(q, qd, qdd)).ravel()
        scale = np.abs(t).max()
        np.testing.assert_allclose(Ym @ p0 + armature * qdd, t, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(model.mass_matrix(q) @ qdd + model.bias(q, qd), t, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(np.array(tau_p(q, qd, qdd, p0)).ravel(), t, rtol=0, atol=1e-13 * scale)
        p = p0 * rng.uniform(0.5, 2.0, p0.size) + rng.normal(0, 0.1, p0.size)
        np.testing.assert_allclose(np.array(tau_p(q, qd, qdd, p)).ravel(), Ym @ p + armature * qdd,
                                   rtol=0, atol=1e-12 * np.abs(Ym @ p).max())


def test_arm_regressor_of_numeric_states_is_constant(system_file, rng):
    """Numbers in, numbers out: the regressor at a numeric state carries no symbol."""
    system = _arm_system(system_file, "planar3")
    arm = system.arms[0]
    q, qd, qdd = _states(system, rng, 1)[0]
    Y = arm_regressor(arm, q, qd, qdd, system.gravity)
    assert Y.shape == (3, 30) and Y.is_constant()
    np.testing.assert_allclose(np.array(ca.DM(Y)), np.array(_arm_functions(arm, system.gravity)[0](q, qd, qdd)),
                               rtol=0, atol=1e-14)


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


CHAINS = ["two_planar3.yaml", "two_ur5.yaml"]


@pytest.mark.parametrize("example", CHAINS)
def test_closed_chain_regressor_reproduces_the_closed_chain_model(rng, example):
    """At closed configurations with consistent rates theta_d = J_theta nu:
    Y(theta, theta_d, a, v) @ alpha_nominal = D a + C(nu) v + G of model.closed_chain, and with
    v = nu it is D a + E (C(nu) nu = E - G).  Measured (20 states): 3.4e-16 and 3.2e-16 relative
    (two planar3), 2.9e-16 and 6.1e-16 (two UR5)."""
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
        np.testing.assert_allclose(Yn @ alpha, want, rtol=0, atol=1e-9 * np.abs(want).max())
        np.testing.assert_allclose(np.array(K(th, thd, a, v)).ravel(), 0, atol=0)   # no armature
        # v = nu: the generalized force D a + E itself
        want = chain.D(th) @ a + chain.E(th, thd)
        np.testing.assert_allclose(np.array(Y(th, thd, a, nu)) @ alpha, want, rtol=0, atol=1e-9 * np.abs(want).max())
        # C(nu) nu = E - G, and G: no rates, no acceleration
        G = chain.E(th, np.zeros_like(th))
        np.testing.assert_allclose(np.array(Y(th, thd, np.zeros(chain.k), nu)) @ alpha, chain.E(th, thd),
                                   rtol=0, atol=1e-9 * np.abs(G).max())
        np.testing.assert_allclose(np.array(Y(th, np.zeros_like(th), np.zeros(chain.k), v)) @ alpha, G,
                                   rtol=0, atol=1e-9 * np.abs(G).max())


def _heavier_object(system, factor):
    return dataclasses.replace(system, object=dataclasses.replace(system.object, mass=system.object.mass * factor))


@pytest.mark.parametrize("example", CHAINS)
def test_regressor_follows_a_heavier_object(rng, example):
    """One Y (built from the nominal system) times the parameters of a system whose object is
    1.8 times heavier equals that system's own D a + C v + G: the regressor does not depend on
    the parameters, only alpha does (here m alone changes: the examples' objects have c = 0).
    Measured (20 states): 2.2e-16 (two planar3) and 3.3e-16 (two UR5) relative."""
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
        np.testing.assert_allclose(Yn @ alpha2, want, rtol=0, atol=1e-9 * np.abs(want).max())


def test_regressor_follows_perturbed_links_and_object(rng):
    """Every body perturbed (masses, centres of mass, inertias of the links and the object):
    Y of the nominal two-planar3 chain times the perturbed alpha equals the perturbed system's
    dynamics, and closed_chain_dynamics(alpha) is Y alpha for any alpha (linearity)."""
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
        np.testing.assert_allclose(Yn @ alpha2, want, rtol=0, atol=1e-9 * np.abs(want).max())
        anything = rng.normal(0, 5.0, alpha2.size)
        np.testing.assert_allclose(np.array(W(th, thd, a, v, anything)).ravel(), Yn @ anything,
                                   rtol=0, atol=1e-12 * np.abs(Yn @ anything).max())


def test_known_part_is_the_armature(rng):
    """With armature on the joints, D a + C v + G = Y alpha + K, K the armature's share
    sum_i J_theta_i' diag(armature_i) (J_theta_i a + dd0_i), polarized as C; K = 0 at no
    armature (above)."""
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
        np.testing.assert_allclose(np.array(Y(th, thd, a, v)) @ alpha + k, want, rtol=0, atol=1e-9 * np.abs(want).max())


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
