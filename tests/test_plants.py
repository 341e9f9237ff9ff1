"""The motor and flexible-joint plants (mac.harness.plants) against independent physics:
energy conservation, power balance, the rigid limits, and the closed chain's closure.  Fast
(no C compiler): the plants are integrated with a plain RK4 here, and simulate() is driven
by small Python controllers."""
from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from mac.describe import Motors, load_system
from mac.harness.plants import ClosedChainPlant, FlexibleClosedChainPlant, FlexiblePlant, MotorPlant, Plant
from mac.harness.reference import PinocchioSystem
from mac.harness.simulate import report, simulate
from mac.model import closure

from conftest import EXAMPLES

# PUMA 560 motors (mac/data/puma560_motors.yaml's values): G, Jm, B of Corke & Armstrong-Helouvry
G = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
JM = np.array([200e-6] * 3 + [33e-6] * 3)
B = np.array([1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6])
KT = np.array([0.228] * 3 + [0.07] * 3)   # = ke (SI): the power balance needs kt = ke
R = np.array([2.0] * 3 + [5.0] * 3)
L = np.full(6, 2.5e-3)
Q0 = np.array([0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, np.pi / 2])


def puma(*, inductance=L, stiffness=None, gravity=None, inp="voltage"):
    s = load_system(EXAMPLES / "puma560.yaml")
    m = Motors(gear=G, rotor_inertia=JM, viscous=B, torque_constant=KT, back_emf=KT,
               resistance=R, inductance=inductance)
    arm = dataclasses.replace(s.arms[0], motors=m, joint_stiffness=stiffness)
    s = dataclasses.replace(s, arms=(arm,), controller=dataclasses.replace(s.controller, input=inp))
    return s if gravity is None else dataclasses.replace(s, gravity=np.asarray(gravity, float))


def planar_chain(K, gravity=None):
    """The two planar 3-link arms holding the 40 kg object, elastic joints K, G = 50, Jm = 1e-4."""
    s = load_system(EXAMPLES / "two_planar3.yaml")
    m = Motors(gear=np.full(3, 50.0), rotor_inertia=np.full(3, 1e-4))
    s = dataclasses.replace(s, arms=tuple(dataclasses.replace(a, motors=m, joint_stiffness=np.full(3, K))
                                          for a in s.arms))
    return s if gravity is None else dataclasses.replace(s, gravity=np.asarray(gravity, float))


def rk4(plant, s, u, dt, n):
    """Classical RK4 on the plant's state with u(t, s); all n + 1 states."""
    out = [s]
    f = lambda t, x: plant.derivative(x, u(t, x))
    for k in range(n):
        t = k * dt
        k1 = f(t, s)
        k2 = f(t + dt / 2, plant.advance(s, dt / 2 * k1))
        k3 = f(t + dt / 2, plant.advance(s, dt / 2 * k2))
        k4 = f(t + dt, plant.advance(s, dt * k3))
        s = plant.advance(s, dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        out.append(s)
    return np.array(out)


def test_flexible_plant_conserves_energy():
    """u = 0, no gravity: links' kinetic (crba of a links-only model) + springs' potential +
    rotors' kinetic energy is constant to RK4's error, which falls as dt^4 (measured: 7.5e-7
    relative at dt = 0.2 ms, 2.4e-8 at 0.1 ms over 0.25 s): no leak beyond it."""
    K = np.array([2e4, 2e4, 1e4, 100, 50, 20.0])
    system = puma(stiffness=K, gravity=[0, 0, 0], inp="torque")
    plant, links = FlexiblePlant(system), PinocchioSystem(system)
    Jr = G ** 2 * JM

    def energy(s):
        q, qd, th, thd = np.split(s, 4)
        return 0.5 * qd @ links.mass_matrix(q) @ qd + 0.5 * np.sum(K * (th - q) ** 2) + 0.5 * np.sum(Jr * thd ** 2)

    s0 = np.concatenate([Q0, [0.5, -0.3, 0.4, 1, -1, 2], Q0 + [0.01, -0.01, 0.02, 0.05, -0.05, 0.05],
                         [0, 0.2, 0, 0, 0, 0.5]])
    drift = {}
    for dt in (2e-4, 1e-4):
        tr = rk4(plant, s0, lambda t, x: np.zeros(6), dt, int(round(0.25 / dt)))
        E = np.array([energy(x) for x in tr])
        drift[dt] = (E - E[0]) / E[0]
        assert np.abs(tr[:, 6:12]).max() > 0.3  # it moved
    # the integrator's error, not the model's: an error of order p >= 3 (RK4's is 4) at dt is
    # at most |its change from 2 dt| / (2^3 - 1) (Richardson), plus round-off (N eps |E|, N =
    # 2500 steps); measured 2.4e-8 relative (7.5e-7 at 2 dt), 0.23 of that bound
    n = len(drift[1e-4]) - 1
    bound = np.abs(drift[2e-4] - drift[1e-4][::2]).max() / 7 + n * np.finfo(float).eps
    assert np.abs(drift[1e-4]).max() < bound, (np.abs(drift[1e-4]).max(), bound)
    # and its order: halving dt divides it by more than 12, between 2^3.5 and RK4's 2^4 (not
    # derived, a criterion: measured 31; it sees a leak of 5e-8, the bound above one of 8e-8)
    d1, d2 = np.abs(drift[1e-4]).max(), np.abs(drift[2e-4]).max()
    assert d2 / d1 > 12, (d2, d1)


def test_stiff_springs_approach_the_rigid_plant_with_rotor_armature():
    """Same open-loop torques u(t) = g(q0) + sines from a held start: q of the flexible plant
    approaches the rigid plant's with armature G^2 Jm as 1/K (measured max |dq| over 0.2 s:
    6.3e-4, 5.8e-5, 5.7e-6 rad for K x 1, 10, 100; the arm moves 0.105 rad).

    With theta = q + tau_s / K the rotor's equation J_r theta'' = u - tau_s makes the links'
    (M + J_r) q'' + b = u - J_r tau_s'' / K: the rigid arm forced by O(1/K), whose response,
    integrated twice, is to leading order dq ~ J_r / (M + J_r) (tau_s(t) - tau_s(0)) / K per
    joint, at most the change of the spring torque (the links' load u - J_r q'' along the rigid
    run) over K."""
    base = puma(inp="torque")
    arm = base.arms[0]
    rigid_arm = dataclasses.replace(arm, motors=None, joints=[dataclasses.replace(j, armature=g * g * jm)
                                                              for j, g, jm in zip(arm.joints, G, JM)])
    rigid = Plant(dataclasses.replace(base, arms=(rigid_arm,)))
    g0 = rigid.nonlinear(Q0, np.zeros(6))
    u = lambda t, x: g0 + np.array([20, 20, 10, 1, 1, 0.5]) * np.sin(2 * np.pi * t / 0.4)
    T = 0.2
    ref = rk4(rigid, np.concatenate([Q0, np.zeros(6)]), u, 1e-4, int(round(T / 1e-4)))
    assert np.abs(ref[:, :6] - Q0).max() > 0.05
    ts = 1e-4 * np.arange(len(ref))
    load = np.array([u(t, x) - G ** 2 * JM * rigid.derivative(x, u(t, x))[6:] for t, x in zip(ts, ref)])
    dload = np.abs(load - load[0]).max(axis=0)   # 15, 9.9, 5.2, 0.005, 0.026, 3e-4 N m
    err = []
    for k, dt in ((1e3, 1e-4), (1e4, 1e-4), (1e5, 5e-5)):
        K = k * np.array([10, 10, 10, 0.1, 0.1, 0.01])
        plant = FlexiblePlant(puma(stiffness=K, inp="torque"))
        tr = rk4(plant, plant.initial_state(Q0, np.zeros(6)), u, dt, int(round(T / dt)))
        dq = np.abs(tr[::int(round(1e-4 / dt)), :6] - ref[:, :6]).max(axis=0)
        # dload / K per joint, x 2 for what the estimate leaves out (M's coupling of the joints,
        # the O(1/K^2) rest, the start's layer: the spring holds tau_s' = 0 at t = 0, the rigid
        # limit not); measured 0.13 .. 1.55 of dload / K (joint 4 at K x 1), 0.78 of the bound
        assert np.all(dq < 2 * dload / K), (k, dq, dload / K)
        err.append(dq.max())
    # and the order: the ratios tend to K's 10 as the O(1/K^2) share falls (10.9, then 10.2)
    assert abs(err[1] / err[2] - 10) < abs(err[0] / err[1] - 10) < 10, err


def test_motor_plant_power_balance():
    """u i = R i^2 + d/dt(kinetic (M + G^2 Jm) + potential + L i^2 / 2) + G^2 B qd^2 summed
    over the joints (kt = ke), integrated along a 0.3 s run with sine voltages: the energy
    change equals the work to the integrators' error (measured 1.5e-9 J of 1.23 J)."""
    system = puma()
    plant, links = MotorPlant(system), PinocchioSystem(system)
    assert np.array_equal(plant.arms[0].model.armature, G ** 2 * JM)
    la = links.arms[0]
    i_hold = plant.holding_current(Q0, np.zeros(6))
    volts = lambda t, x: 5 * np.sin(2 * np.pi * np.array([1, 1.5, 2, 3, 2.5, 4]) * t) + R * i_hold

    def energy(s):
        q, qd, i = np.split(s, 3)
        V = pin.computePotentialEnergy(la.model, la.data, la.pin_q(q))
        return 0.5 * qd @ (links.mass_matrix(q) + np.diag(G ** 2 * JM)) @ qd + V + 0.5 * np.sum(L * i ** 2)

    from scipy.integrate import cumulative_simpson

    residual = {}
    for dt, n in ((1e-4, 3000), (2e-4, 1500)):
        tr = rk4(plant, plant.initial_state(Q0, np.zeros(6)), volts, dt, n)
        t = dt * np.arange(n + 1)
        E = np.array([energy(x) for x in tr])
        P = np.array([volts(tt, x) @ x[12:] - np.sum(R * x[12:] ** 2) - np.sum(G ** 2 * B * x[6:12] ** 2)
                      for tt, x in zip(t, tr)])
        residual[dt], E_max = E - E[0] - cumulative_simpson(P, x=t, initial=0), np.abs(E).max()
        assert np.abs(E - E[0]).max() > 1.0 and np.abs(tr[:, 12:]).max() > 1.0  # it did something
    # RK4 and Simpson are both 4th order: the residual at dt is at most |its change from 2 dt|
    # / (2^3 - 1) for any order >= 3 (Richardson), plus round-off (N eps max|E|, N = 3000,
    # |E| up to 22 J); measured 1.5e-9 J (2.6e-8 at 2 dt), 0.42 of that bound
    r = residual[1e-4]
    bound = np.abs(residual[2e-4] - r[::2]).max() / 7 + 3000 * np.finfo(float).eps * E_max
    assert np.abs(r).max() < bound, (np.abs(r).max(), bound)


def test_motor_plant_without_inductance_is_the_rigid_plant():
    """L = 0: x = [q, qd] and the arm is the rigid one driven by tau = G kt (u - ke G qd) / R
    - G^2 B qd with M + G^2 Jm, here solved with crba and nonLinearEffects (not aba): equal
    to roundoff over 0.5 s."""
    system = puma(inductance=np.zeros(6))
    plant, ref = MotorPlant(system), PinocchioSystem(system)
    assert plant.nx == 12 and plant.state_names[-1] == "qd[5]"

    class Rigid:
        def derivative(self, s, u):
            q, qd = np.split(s, 2)
            tau = G * KT * (u - KT * G * qd) / R - G ** 2 * B * qd
            return np.concatenate([qd, np.linalg.solve(ref.mass_matrix(q) + np.diag(G ** 2 * JM), tau - ref.bias(q, qd))])

        def advance(self, s, ds):
            return s + ds

    u = lambda t, x: 5 * np.sin(2 * np.pi * np.array([1, 1.5, 2, 3, 2.5, 4]) * t) + R * plant.holding_current(Q0, np.zeros(6))
    a = rk4(plant, plant.initial_state(Q0, np.zeros(6)), u, 1e-3, 500)
    b = rk4(Rigid(), np.concatenate([Q0, np.zeros(6)]), u, 1e-3, 500)
    assert np.abs(a[:, :6] - Q0).max() > 0.1
    # the same RK4 on two evaluations of qdd, aba against a solve with M + G^2 Jm (backward
    # stable: n eps cond(M) |qdd| apart, n = 6), added over T = 0.5 s into qd (q gets T times
    # less) without growing: the back-emf damping G^2 kt ke / R (5 .. 300 N m s) makes the
    # motion overdamped.  Measured 1.1e-16, 0.0004 of the bound: its cond(M) (up to 27) and
    # 6 eps per solve are the worst case, the solvers' typical error is about eps |qdd|
    eps = np.finfo(float).eps
    cond_qdd = max(np.linalg.cond(ref.mass_matrix(x[:6]) + np.diag(G ** 2 * JM)) * np.abs(Rigid().derivative(x, u(k * 1e-3, x))[6:]).max()
                   for k, x in enumerate(b))
    bound = 0.5 * 6 * eps * cond_qdd
    assert np.abs(a - b).max() < bound, (np.abs(a - b).max(), bound)


def test_flexible_closed_chain_keeps_the_closure_and_conserves_energy():
    """Two planar arms with elastic joints holding the object, no gravity, u = 0, released with
    the motors turned against the links: closure drift stays below 1e-8 m (Baumgarte) and the
    arms' + object's kinetic (crba of the rigid chain's model) + springs' + rotors' energy is
    constant to RK4's error (measured: 9.3e-6 at dt = 1 ms, 2.9e-7 at 0.5 ms over 1 s;
    drift 4.5e-9 m, 1.1e-9 m)."""
    K = 2000.0
    system = planar_chain(K, [0, 0, 0])
    qc = closure(system, system.simulation.object_pose, system.simulation.q0)
    plant, rigid = FlexibleClosedChainPlant(system), ClosedChainPlant(system)
    x0 = np.concatenate([qc, np.zeros(6), qc + [0.02, -0.03, 0.04, -0.02, 0.01, 0.03], np.zeros(6)])
    s0 = plant.initial_state(qc, np.zeros(6), x0)
    assert np.array_equal(plant.state(s0), x0)

    def energy(s):
        c, v, e = plant._split(s)
        M = pin.crba(rigid.model, rigid.data, c)
        M = np.triu(M) + np.triu(M, 1).T
        return 0.5 * v @ M @ v + 0.5 * np.sum(K * (e[:6] - c[:6]) ** 2) + 0.5 * np.sum(plant.Jr * e[6:] ** 2)

    rel, drift = {}, {}
    for dt in (1e-3, 5e-4):
        tr = rk4(plant, s0, lambda t, x: np.zeros(6), dt, int(round(1.0 / dt)))
        E = np.array([energy(x) for x in tr])
        rel[dt] = (E - E[0]) / E[0]
        drift[dt] = max(plant.drift_state(x) for x in tr)
        assert np.abs(tr[:, :6] - qc).max() > 5e-3
    # RK4's error, no leak: at 0.5 ms at most |its change from 1 ms| / (2^3 - 1) for any order
    # >= 3 (Richardson), plus round-off (N eps, N = 2000); measured 2.9e-7 relative (9.3e-6 at
    # 1 ms), 0.22 of that bound
    bound = np.abs(rel[1e-3] - rel[5e-4][::2]).max() / 7 + 2000 * np.finfo(float).eps
    assert np.abs(rel[5e-4]).max() < bound, (np.abs(rel[5e-4]).max(), bound)
    # and its order, as in test_flexible_plant_conserves_energy (not derived; measured 32)
    assert np.abs(rel[1e-3]).max() / np.abs(rel[5e-4]).max() > 12, rel
    assert max(drift.values()) < 1e-8, drift


def test_flexible_closed_chain_default_start_holds_still():
    """With gravity, the default theta0 = q0 + K^-1 tau0 (tau0 the holding torques that carry
    the commanded internal wrench, 0 here) and u = tau0 keep the chain at rest over 0.5 s, to
    what the closure's own residual sets off (below); the plant's own constraint forces show arm 0's
    internal wrench at its command, and tau0 is the arms' real load (the least-norm holding
    torques, by the plant's own lstsq, differ from it by an internal squeeze only)."""
    system = planar_chain(2000.0)
    qc = closure(system, system.simulation.object_pose, system.simulation.q0)
    plant = FlexibleClosedChainPlant(system)
    s0 = plant.initial_state(qc, np.zeros(6))
    tau0 = plant.joint_torque(s0, None)
    # the start's only imbalance is the closure's own residual e (mac.closure's): Baumgarte's
    # corrector asks the constraints for the acceleration -Kp e at rest, so |qdd| <= Kp |e| /
    # sigma (sigma the constraint Jacobian's smallest nonzero singular value; planar, three are
    # 0), supplied by constraint forces |f| <= lambda_max(M) / sigma^2 Kp |e|, the internal
    # wrench's error (its command is 0 here); f opens the springs by at most 2 |Jc| |f| / K (a
    # step's overshoot), and the corrector, critically damped (Kd = 2 sqrt(Kp)), closes e
    # without overshoot, moving the joints by |e| / sigma: the drift stays within e, x 2 for
    # RK4's share; plus the torques' round-off, n eps |tau0| / lambda_min(M).  Measured with
    # e = 8.3e-13 m: the wrench 2.9e-9 N, ds/dt 1.9e-10, the motion 2.5e-12 rad, the drift e
    # itself at the start: 0.15, 0.52, 0.045, 0.5 of the bounds
    c, v, _ = plant._split(s0)
    plant.acceleration(c, v, tau0)
    e = max(np.abs(pin.log6(d.c1Mc2).vector).max() for d in plant.cdatas)
    Jc = pin.getConstraintsJacobian(plant.model, plant.data, plant.cmodels, plant.cdatas)
    sv = np.linalg.svd(Jc, compute_uv=False)
    sigma = sv[sv > 1e-9 * sv[0]].min()
    M = pin.crba(plant.model, plant.data, c)
    lam = np.linalg.eigvalsh(np.triu(M) + np.triu(M, 1).T)
    kp, eps = plant.baumgarte[0], np.finfo(float).eps
    assert plant.baumgarte[1] == 2 * np.sqrt(kp)   # critically damped, as the argument takes
    acc = kp * e / sigma + 6 * eps * np.abs(tau0).max() / lam[0]
    force = lam[-1] / sigma ** 2 * kp * e + 6 * eps * np.abs(tau0).max() / sigma
    assert np.abs(plant.internal_output(s0)).max() <= force
    least = plant.holding_torque(plant._split(s0)[0])
    assert 50 < np.abs(least).max() < 200, least   # a magnitude (the 40 kg object's load), not a tolerance
    assert np.abs(plant.derivative(s0, tau0)).max() <= acc
    tr = rk4(plant, s0, lambda t, x: tau0, 1e-3, 500)
    assert np.abs(tr[:, :6] - qc).max() <= e / sigma + 2 * sv[0] * force / plant.K.min()
    assert max(plant.drift_state(x) for x in tr) <= 2 * e


class HoldController:
    """A stand-in for mac.Controller: a constant input u, checking what simulate() hands it."""

    def __init__(self, nx, r, ny, u):
        self.nx, self.relative_degree, self.u = nx, (r,) * ny, np.asarray(u, float)
        self.state_names = [f"x{i}" for i in range(nx)]
        self.last_status, self.calls = 0, 0

    def reset(self):
        pass

    def step_x(self, t, x, ref, meas=None):
        assert x.shape == (self.nx,) and ref.shape == (len(self.relative_degree), max(self.relative_degree) + 1)
        self.calls += 1
        return self.u


@pytest.mark.parametrize("rate", [1000.0, None])
def test_simulate_holds_the_motor_arm_with_the_default_current(rate):
    """simulate() on the voltage plant: x = [q, qd, i] starts at the holding current, and the
    voltage R i0 keeps the arm still; the currents and volts are recorded and reported."""
    system = puma()
    i0 = MotorPlant(system).holding_current(Q0, np.zeros(6))
    ctrl = HoldController(18, 3, 6, R * i0)
    yd = PinocchioSystem(system).output(Q0)
    hold = lambda t: (yd, *[np.zeros(6)] * 3)
    r = simulate(ctrl, system, hold, Q0, duration=0.05, dt=1e-3, rate=rate)
    assert r.actuation == "voltage" and r.x.shape == (51, 18) and r.current.shape == (51, 6)
    # an equilibrium to round-off: i = u / R back from u = R i0 and the update's sums, a few
    # eps of i0; tau = G kt i two roundings more; the torques' imbalance (the holding current's
    # gravity against the plant's aba, n eps of |g| each, n = 6) moves the arm by at most
    # dtau T^2 / 2 lambda_min(M + G^2 Jm) in T, carried to y by |J|.  Measured 2.2e-16 A,
    # 7.1e-15 N m (0.2 of their bounds); q 6.4e-19 rad, 0.001 of its 6.2e-16 (the back-emf
    # damping and a typical, not worst, imbalance); y exactly (the same q: 0)
    eps, T = np.finfo(float).eps, 0.05
    dtau = 2 * 6 * eps * np.abs(G * KT * i0).max()
    ref = PinocchioSystem(system)
    dq = dtau * T ** 2 / 2 / np.linalg.eigvalsh(ref.mass_matrix(Q0) + np.diag(G ** 2 * JM)).min()
    np.testing.assert_allclose(r.current, np.tile(i0, (51, 1)), rtol=0, atol=4 * eps * np.abs(i0).max())
    np.testing.assert_allclose(r.tau, np.tile(G * KT * i0, (51, 1)), rtol=0, atol=6 * eps * np.abs(G * KT * i0).max())
    assert np.abs(r.q - Q0).max() <= dq
    J = ref.output_jacobian_and_drift(Q0, np.zeros(6))[0]
    assert r.max_position_error() <= np.abs(J).sum(axis=1).max() * dq + 6 * eps * np.abs(yd).max()
    text = "\n".join(report(r, system))
    assert "V (" in text and f"peak |i| {np.abs(i0).max():.3g} A" in text
    with pytest.raises(ValueError, match="need y_d and 3 derivatives"):
        simulate(ctrl, system, lambda t: (yd, np.zeros(6), np.zeros(6)), Q0, duration=0.01)
    with pytest.raises(ValueError, match="measures 12 states"):
        simulate(HoldController(12, 2, 6, R * i0), system, hold, Q0, duration=0.01)


def test_simulate_flexible_arm_default_start_and_x0():
    """simulate() on the flexible plant: theta0 = q0 + K^-1 g(q0) and u = g(q0) hold it still
    (relative degree 4: ref has 5 columns); x0 overrides the start and the report prints the
    peak spring deflection."""
    K = np.array([2e4, 2e4, 1e4, 100, 50, 20.0])
    system = puma(stiffness=K, inp="torque")
    g0 = FlexiblePlant(system).nonlinear(Q0, np.zeros(6))
    yd = PinocchioSystem(system).output(Q0)
    hold = lambda t: (yd, *[np.zeros(6)] * 4)
    r = simulate(HoldController(24, 4, 6, g0), system, hold, Q0, duration=0.05, dt=1e-3, rate=None)
    # round-off: theta0 = q0 + g0 / K rounded (eps |theta|), and the torques' imbalance dtau (g0
    # against the plant's, n eps |g| each) moves the arm and rotors together by at most
    # dtau T^2 / 2 lambda_min(M + G^2 Jm) and opens the springs by at most 2 dtau / K (a step's
    # overshoot; K = 20 dominates, 8.4e-15).  Measured 4.2e-17 and 7.2e-17 rad, 0.004 and
    # 0.008 of the bounds: the imbalance's worst case n eps |g| is rarely met
    eps, T = np.finfo(float).eps, 0.05
    dtau = 2 * 6 * eps * np.abs(g0).max()
    M = PinocchioSystem(system).mass_matrix(Q0) + np.diag(G ** 2 * JM)
    dq = dtau * T ** 2 / 2 / np.linalg.eigvalsh(M).min() + 2 * dtau / K.min()
    np.testing.assert_allclose(r.theta - r.q, np.tile(g0 / K, (51, 1)), rtol=0,
                               atol=eps * np.abs(r.theta).max() + 2 * dtau / K.min())
    assert np.abs(r.q - Q0).max() <= dq
    text = "\n".join(report(r, system))
    assert f"peak spring deflection |theta - q| {1e3 * np.abs(g0 / K).max():.3g} mrad" in text
    x0 = np.concatenate([Q0, np.zeros(6), Q0 + g0 / K + 0.01, np.zeros(6)])
    r = simulate(HoldController(24, 4, 6, g0), system, hold, Q0, duration=0.05, dt=1e-3, x0=x0)
    np.testing.assert_array_equal(r.x[0], x0)
    assert np.abs(r.q - Q0).max() > 1e-4


def test_plants_refuse_the_table_armature_and_perturb_only_the_links():
    """armature: true would count the rotor twice; a perturbation scales the links' masses,
    never G^2 Jm."""
    system = puma()
    arm = system.arms[0]
    doubled = dataclasses.replace(system, arms=(dataclasses.replace(
        arm, joints=[dataclasses.replace(j, armature=1.0) for j in arm.joints]),))
    with pytest.raises(ValueError, match="armature"):
        MotorPlant(doubled)
    p = MotorPlant(system, perturbation=0.1)
    exact = PinocchioSystem(system).arms[0].model
    # one rounding of the product (eps/2; abs=0, or approx's default 1e-12 would rule)
    assert p.arms[0].model.inertias[2].mass == pytest.approx(1.1 * exact.inertias[2].mass, rel=np.finfo(float).eps / 2, abs=0)
    assert np.array_equal(p.arms[0].model.armature, G ** 2 * JM)
