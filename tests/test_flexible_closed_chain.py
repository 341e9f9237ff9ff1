"""Two flexible-joint planar arms of seed 002's dimensions holding an object (004), on the
Pinocchio plant (compiles C): the object pose follows the designed fourth-order response and
arm 0's internal wrench, regulated from the state without a force sensor, its second-order
one; with a move, both track to integrator precision."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import mac
from mac.design import RestToRest
from mac.harness.simulate import simulate
from mac.laws.flexible_closed_chain.law import holding_torques
from mac.laws.jets import flexible_constants
from mac.model import build_model, closure

from conftest import EXAMPLES


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    system = mac.load_system(EXAMPLES / "two_planar3_flexible.yaml")
    no_lq = dataclasses.replace(system, controller=dataclasses.replace(system.controller, lq=None))
    out = tmp_path_factory.mktemp("flexible_chain")
    return (no_lq, mac.compile(no_lq, out / "nolq", log=lambda m: None),
            system, mac.compile(system, out / "lq", log=lambda m: None))


def _start(system, f0):
    """The closed chain at the simulate block's object pose, at rest, the springs holding arm
    0's internal wrench f0 (object axes): x0 = [q, 0, q + K^-1 s, 0]."""
    q = closure(system, system.simulation.object_pose, system.simulation.q0)
    K, _ = flexible_constants(system)
    s = holding_torques(system, build_model(system), q, f0)
    return q, np.r_[q, np.zeros(6), q + s / K, np.zeros(6)]


@pytest.mark.exactness("flexible_closed_chain")
def test_pose_and_internal_wrench_follow_the_designed_responses(chain):
    """LQ off, controller at every RK4 stage (dt = 1 ms): from a pose offset delta and an
    internal wrench f0 away from its command, e_pose = e0 (1 + s + s^2/2 + s^3/6) exp(-s) and
    e_f = e0 (1 + s) exp(-s), s = omega_n t (zeta = 1; relative degrees 4 and 2).  Measured
    by the plant (its free-flying object and constraint forces), not by the controller."""
    system, ctrl, _, _ = chain
    assert ctrl.relative_degree == (4, 4, 4, 2, 2, 2) and ctrl.nx == 24
    f0, f_cmd = np.array([20.0, -5.0, 3.0]), np.array([50.0, 0.0, -2.0])
    q, x0 = _start(system, f0)
    delta = np.array([0.02, -0.015, 0.03])
    yd = np.r_[np.asarray(system.simulation.object_pose) + delta, f_cmd]
    ref = lambda t: (yd, *[np.zeros(6)] * 4)
    r = simulate(ctrl, system, ref, q, duration=1.0, dt=1e-3, rate=None, x0=x0)
    e0 = np.r_[-delta, f0 - f_cmd]
    assert np.allclose(r.e[0], e0, atol=1e-9)
    s = system.controller.omega_n * r.t[:, None]
    expected = np.hstack([e0[:3] * (1 + s + s ** 2 / 2 + s ** 3 / 6), e0[3:] * (1 + s)]) * np.exp(-s)
    # the designed responses as RK4 at 1 ms integrates them (the law linearizes exactly at
    # every stage; tests/rk4_order.rk4_response of (p + wn)^4 and (p + wn)^2 in companion
    # form from [e0, 0, ...]) are RK4's own error off them, computed: 4.5e-11 (pose) and
    # 9.7e-11 (force) of e0.  The run deviates more, per channel 1.5e-9 of e0 in yaw and 1.7e-9
    # in a force (2.9e-9 to 8.6e-9 N off the RK4 response): not the integrator, nor round-off
    # (N eps pi = 7e-13); the plant's constraint solve is the suspect (in test_closed_chain.py
    # the rest is the closure's drift).  (wn dt)^4 = 1e-8 is RK4's order, the rest is not
    # derived: 1e-7 kept (issue 25 item 6: left)
    pose = np.abs(r.e[:, :3] - expected[:, :3]).max() / np.abs(delta).max()
    force = np.abs(r.e[:, 3:] - expected[:, 3:]).max() / np.abs(e0[3:]).max()
    assert pose < 1e-7 and force < 1e-7, (pose, force)
    assert set(r.status.tolist()) == {0}
    assert r.drift.max() < 1e-8


def test_a_move_is_tracked_with_the_internal_wrench_held(chain):
    """LQ on, exact plant, a 0.3 m / 0.2 m / 0.3 rad rest-to-rest move of order 4 in 1.5 s
    (y_d'''' continuous) with arm 0's internal wrench held at 40 N of squeeze: pose errors
    below 1e-6 m and internal-wrench errors below 1e-4 N while the arms carry the object."""
    _, _, system, ctrl = chain
    f_cmd = np.array([40.0, 0.0, 0.0])
    q, x0 = _start(system, f_cmd)
    y0 = np.asarray(system.simulation.object_pose, dtype=float)
    move = RestToRest(np.r_[y0, f_cmd], np.r_[y0 + np.array([0.3, 0.2, 0.3]), f_cmd], 0.0, 1.5, order=4)
    r = simulate(ctrl, system, move, q, duration=2.0, dt=1e-3, rate=None, x0=x0)
    assert np.abs(r.e[:, :3]).max() < 1e-6, np.abs(r.e[:, :3]).max(axis=0)
    assert np.abs(r.e[:, 3:]).max() < 1e-4, np.abs(r.e[:, 3:]).max(axis=0)
    assert np.abs(r.tau).max() > 100  # the arms really carry the 40 kg object
    assert set(r.status.tolist()) == {0}
