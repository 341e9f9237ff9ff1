"""The zero-order hold's tracking error, bounded from the run's own torques (an independent
computation for the sampled-data tolerances of the closed chains).

With exact linearization the output's acceleration equals the commanded v at each sample;
over the hold that follows, the torque stays tau_k while the law, evaluated at each instant,
would give tau(t), so the error obeys the designed dynamics driven by

    d(t) = beta(x) (tau_k - tau(t)),   |d| <= |beta_k (tau_{k+1} - tau_k)|

(beta = d y'' / d tau, the plant's; tau(t) runs from tau_k to about tau_{k+1} over the tick).
Through the designed error system h(s) = 1 / (s^2 + k2 s + k1) (its LQ gain included) this
gives sup |e| <= ||h||_1 max_k |beta_k dtau_k|; for real poles h >= 0 and ||h||_1 = 1 / k1.
The disturbance is a sawtooth whose mean is half its peak, so the run's error sits near half
this bound (a factor 2, the sawtooth's, is the margin the bound explains).

beta is taken from Pinocchio's constrained dynamics (the test's plant, not mac's model): the
constrained acceleration is affine in tau, so beta is exact from nth + 1 evaluations.
"""
from __future__ import annotations

import contextlib

import numpy as np
from scipy.linalg import expm


def l1_norm(A, horizon: float | None = None, n: int = 200001) -> float:
    """int_0^inf |[1 0] e^{A s} [0 1]'| ds, the L1 norm of the error channel's impulse
    response from an acceleration disturbance (trapezoid to 40 time constants of the
    slowest pole, where what is left is below e^-40)."""
    A = np.asarray(A, float)
    slow = -np.max(np.linalg.eigvals(A).real)
    T = 40.0 / slow if horizon is None else horizon
    s = np.linspace(0.0, T, n)
    Phi = expm(A * (s[1] - s[0]))
    x, h = np.array([0.0, 1.0]), np.empty(n)
    for i in range(n):
        h[i] = x[0]
        x = Phi @ x
    return float(np.trapezoid(np.abs(h), s))


def zyx_rate_matrix(e):
    """omega (world) = E(e) [yaw', pitch', roll'] for ZYX angles, written out."""
    yaw, pitch = e[0], e[1]
    return np.array([[0.0, -np.sin(yaw), np.cos(yaw) * np.cos(pitch)],
                     [0.0, np.cos(yaw), np.sin(yaw) * np.cos(pitch)],
                     [1.0, 0.0, -np.sin(pitch)]])


@contextlib.contextmanager
def closed_chain_states():
    """Collect (configuration, velocity, torque) of the closed-chain plant at every record of
    mac.harness.simulate (the plant's full state: the arms and the free-flying object), by
    wrapping ClosedChainPlant.internal_state (called once per record) for the block."""
    from mac.harness.plants.closed_chain import ClosedChainPlant

    out: list = []
    orig = ClosedChainPlant.internal_state

    def rec(self, s, u):
        c, v, _ = self._split(s)
        out.append((c.copy(), v.copy(), np.array(self.joint_torque(s, u), float)))
        return orig(self, s, u)

    ClosedChainPlant.internal_state = rec
    try:
        yield out
    finally:
        ClosedChainPlant.internal_state = orig


def object_gain(plant, c, v, tau):
    """beta (6, nth): the object's pose output acceleration (position, ZYX angles) per unit
    joint torque, from the plant's constrained forward dynamics."""
    import pinocchio as pin

    a0 = plant.acceleration(c, v, tau)
    A = np.column_stack([plant.acceleration(c, v, tau + e) - a0 for e in np.eye(len(tau))])[plant.nth:]
    R = pin.XYZQUATToSE3(c[plant.nth:plant.nth + 7]).rotation
    e = np.array(pin.rpy.matrixToRpy(R))[::-1]   # (roll, pitch, yaw) -> ZYX (yaw, pitch, roll)
    return np.vstack([R @ A[:3], np.linalg.solve(zyx_rate_matrix(e), R @ A[3:])])


def hold_disturbance(plant, states, every: int = 1) -> np.ndarray:
    """|beta_k (tau_{k+1} - tau_k)| per output row, (K - 1, 6), from the recorded states and
    torques (`every`: beta at every such sample, held in between: it varies on the motion's
    scale, not the tick's)."""
    taus = np.array([s[2] for s in states])
    dtau = np.diff(taus, axis=0)
    out = np.empty((len(dtau), 6))
    beta = None
    for k in range(len(dtau)):
        if k % every == 0:
            c, v, tau = states[k]
            beta = object_gain(plant, c, v, tau)
        out[k] = beta @ dtau[k][:beta.shape[1]]
    return out


def error_system(system):
    """A of the designed error channel [e, e']' = A [e, e'] (PD poles and the steady-state LQ
    gain, used by the tests of the hybrid law, the task frame and the face), from mac.design's channel."""
    from mac.design import design_channel

    c = system.controller
    ch = design_channel(2, c.zeta, c.omega_n, c.lq)
    return ch.A_cl - (np.outer([0.0, 1.0], ch.lq_gain[0]) if c.lq is not None else 0.0)


def hold_bounds(system, plant, states, every: int = 1):
    """(position, angle, per-row) bounds on sup |e| from the hold: ||h||_1 max_k |beta_k dtau_k|
    over the Euclidean position and angle parts and per output row."""
    d = hold_disturbance(plant, states, every)
    L1 = l1_norm(error_system(system))
    return (L1 * np.linalg.norm(d[:, :3], axis=1).max(), L1 * np.linalg.norm(d[:, 3:], axis=1).max(),
            L1 * np.abs(d).max(axis=0))


def assert_within_hold_bounds(system, plant, states, r) -> None:
    """The run `r`'s largest position and orientation errors and its final error per row
    within :func:`hold_bounds` of the states recorded during it."""
    pos, ang, rows = hold_bounds(system, plant, states)
    assert r.max_position_error() < pos, (r.max_position_error(), pos)
    assert r.max_orientation_error() < ang, (r.max_orientation_error(), ang)
    assert np.all(np.abs(r.e[-1]) < rows), (np.abs(r.e[-1]), rows)


def half_step_run(ctrl, system):
    """The simulate: block's run again at half its RK4 step and twice its rate (the same ticks'
    instants and half as long a hold): the reference of the order checks."""
    import mac
    from mac.harness.simulate import scenario_reference, simulate

    sim = system.simulation
    q0 = mac.closure(system, sim.object_pose, sim.q0)
    return simulate(ctrl, system, scenario_reference(system, q0), q0, duration=sim.duration, dt=sim.dt / 2,
                    rate=2 * sim.rate)


def contact_wrench_max(plant, states, every: int = 10) -> float:
    """The largest contact-wrench entry |lambda| (N, N m) at every `every`-th record."""
    return max(float(np.abs(plant.contact_wrenches(*states[k])).max()) for k in range(0, len(states), every))


def internal_per_torque(plant, c, v, tau) -> np.ndarray:
    """S = d (internal wrench) / d tau at a state (the plant's constrained dynamics, affine in
    tau): what a torque off the law's by dtau does to the internal wrench."""
    w0 = plant.internal_wrench(c, v, tau)
    return np.column_stack([plant.internal_wrench(c, v, tau + e) - w0 for e in np.eye(len(tau))])


def lever(system) -> float:
    """The shortest grasp lever |p| (object origin to a grasp), m."""
    return min(float(np.linalg.norm(np.asarray(g)[:3, 3])) for g in system.object.grasps.values())


def internal_bounds(system, plant, states, drift_max: float):
    """(fresh, last): bounds on |internal - command| at the records whose torque the law
    computed at that state (every one but the last) and at the last record (its torque the
    last tick's, held: mac.harness.loop records the torque acting at the end).

    fresh: the plant's chain is closed only to its drift d (m): its tips sit up to d off their
    grasps, so the contact wrenches are resolved in frames turned by up to d / lever against
    the controller's closure (a hinge, held at two points HINGE_POINT apart: 2 d /
    HINGE_POINT), |lambda| d / lever (the Baumgarte correction Kp d + Kd d' is a part of this
    share).  last: that plus the held torque's internal share, S (tau_K - tau_law)
    with tau_law - tau_K about one tick's change tau_K - tau_{K-1}: 2 |S dtau| (the factor 2
    for the torque's rate changing over the tick)."""
    from mac.harness.plants.closed_chain import HINGE_POINT

    turn = 1.0 / lever(system)
    if any(u is not None for u in (getattr(system.object, "hinges", None) or {}).values()):
        turn = max(turn, 2.0 / HINGE_POINT)   # a hinge: two points HINGE_POINT apart, each off by d
    fresh = contact_wrench_max(plant, states) * drift_max * turn
    c, v, tau = states[-1]
    S = internal_per_torque(plant, c, v, tau)
    return fresh, fresh + 2 * np.abs(S @ (states[-2][2] - states[-3][2])).max()


def output_gain(plant, q, qd, tau):
    """beta (ny, nq) = d y'' / d tau of a free (or contact) arm plant: y' = J_y(q) qd is linear
    in the rates (the pose's and a force row's n k d alike, through the plant's measure), so
    J_y's columns are y' at unit rates, and qdd is affine in tau (a contact's force depends on
    the state only): beta = J_y d qdd / d tau, both from the plant (Pinocchio)."""
    n = len(q)
    Jy = np.column_stack([plant.measure(q, e)[1] for e in np.eye(n)])
    a0 = plant.acceleration(q, qd, tau)
    return Jy @ np.column_stack([plant.acceleration(q, qd, tau + e) - a0 for e in np.eye(n)])


def hold_bounds_arms(system, plant, r, every: int = 5) -> np.ndarray:
    """Per output row, ||h||_1 max_k |beta_k dtau_k| for a run r of free or contact arms
    (its records x = [q, qd] and tau; beta held over `every` records)."""
    n = r.q.shape[1]
    dtau = np.diff(r.tau, axis=0)
    d = np.empty((len(dtau), len(r.e[0]) if r.e.ndim == 2 else 1))
    beta = None
    for k in range(len(dtau)):
        if k % every == 0:
            beta = output_gain(plant, r.x[k][:n], r.x[k][n:2 * n], r.tau[k])
        d[k] = beta @ dtau[k]
    return l1_norm(error_system(system)) * np.abs(d).max(axis=0), d


def task_hold_bound(system, r, ticks, h: float = 1e-3) -> np.ndarray:
    """Per output, the zero-order hold's tracking error bound of a one-arm task-space run `r`
    (held for `h` s): within a hold the output's acceleration drifts from the continuous
    law's by at most the step the next tick applies, J M^-1 (tau_{k+1} - tau_k) (Pinocchio's
    J and M along the run, over the indices `ticks`), and the error channel (with its LQ gain,
    as ``system``'s controller designs it) passes at most that step times the L1 norm of its
    impulse response, summed here over 20 time constants (the tail is e^-20 of it)."""
    from mac.harness.reference import PinocchioSystem

    c = system.controller
    E, x, L1 = expm(error_system(system) * h), np.array([0.0, 1.0]), 0.0
    for _ in range(int(20 / (c.omega_n * h))):
        L1 += abs(x[0]) * h
        x = E @ x
    pin = PinocchioSystem(system)
    dtau = np.diff(r.tau, axis=0)
    step = np.max([np.abs(pin.output_jacobian_and_drift(r.q[k], 0 * r.q[k])[0]
                          @ np.linalg.solve(pin.mass_matrix(r.q[k]), dtau[k])) for k in ticks], axis=0)
    return step * L1
