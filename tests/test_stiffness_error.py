"""The plant's springs differ from the model's (issue 26: stiffness errors of +-20 %): the
``joint_stiffness`` field of a plant's params, ``simulate.plant.joint_stiffness`` and ``mac
campaign --stiffness-error``, each checked against the spring's definition tau = K (theta - q)
with the plant's K, and the default start against Pinocchio's gravity over that K."""
from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
import yaml

import mac
from mac import campaign as C
from mac.describe import DescribeError
from mac.harness.plants import make_plant
from mac.harness.simulate import run_scenario, with_stiffness

from conftest import EXAMPLES

FLEX = EXAMPLES / "ur5_flexible_passivity.yaml"
Q0 = [0.3, -1.2, 1.5, -1.4, -1.57, 0.2]


def _system(tmp_path, error: float, duration: float = 0.2):
    doc = yaml.safe_load(FLEX.read_text())
    doc["simulate"] = {"q0": Q0, "rate": 1000, "duration": duration, "move": [0.01, 0, 0, 0, 0, 0],
                       "move_time": [0, duration], "plant": {"joint_stiffness": error}}
    p = tmp_path / f"flex_{error:+g}.yaml"
    p.write_text(yaml.safe_dump(doc))
    return mac.load_system(p)


def test_the_plant_takes_its_springs_from_params(tmp_path):
    """K of the plant is params' joint_stiffness; the default start deflects each spring by
    g(q0) / K with that K (Pinocchio's generalized gravity of the plant's links)."""
    system = _system(tmp_path, 0.0)
    K = np.array([3e4, 3e4, 3e4, 8e3, 8e3, 8e3])
    plant = make_plant(system, 0.0, with_stiffness(system, None, -0.2))
    np.testing.assert_array_equal(plant.K, 0.8 * K)
    s0 = plant.initial_state(np.array(Q0), np.zeros(6))
    q, theta = s0[:6], s0[12:18]
    arm = plant.arms[0]
    g = pin.computeGeneralizedGravity(arm.model, arm.data, np.array(Q0))
    # theta0 - q0 = g / K (one division and one subtraction: 2 eps of theta, rad)
    np.testing.assert_allclose(theta - q, g / (0.8 * K), rtol=0, atol=4 * np.finfo(float).eps * np.abs(theta).max())
    with pytest.raises(ValueError, match="stiffnesses > 0"):
        make_plant(system, 0.0, {"arm": {"joint_stiffness": -K}})


@pytest.fixture(scope="module")
def stiffer(tmp_path_factory):
    """The passivity UR5 on a plant with springs 20 % stiffer, compiled once (13-28 s)."""
    tmp = tmp_path_factory.mktemp("stiffer")
    system = _system(tmp, 0.2)
    return system, mac.compile(system, tmp / "out", log=lambda m: None)


@pytest.mark.parametrize("fast", [False, True], ids=["python", "compiled"])
def test_both_loops_run_the_plants_springs(stiffer, fast):
    """simulate.plant.joint_stiffness: +20 %: the recorded link torque is K (1 + 0.2) (theta - q)
    at every record (one multiplication and a subtraction: a few eps of the torque), in the
    Python loop and in the compiled one alike."""
    system, ctrl = stiffer
    r = run_scenario(ctrl, system, fast=fast)
    K = 1.2 * np.array([3e4, 3e4, 3e4, 8e3, 8e3, 8e3])
    want = K * (r.theta - r.q)
    scale = K * np.abs(r.theta).max(axis=0)  # the product's rounding before the cancellation
    assert np.all(np.abs(r.tau - want) <= 4 * np.finfo(float).eps * scale), np.abs(r.tau - want).max()
    assert r.diverged() is None


def test_the_key_needs_elastic_joints_and_a_range(tmp_path):
    doc = yaml.safe_load((EXAMPLES / "ur5.yaml").read_text())
    doc["simulate"] = {"plant": {"joint_stiffness": 0.1}}
    p = tmp_path / "rigid.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key == "simulate.plant.joint_stiffness" and "rigid joints" in info.value.expected
    with pytest.raises(DescribeError) as info:
        _system(tmp_path, -1.0)
    assert info.value.key == "simulate.plant.joint_stiffness"
    assert _system(tmp_path, 0.0).simulation.plant_stiffness == 0.0


def test_a_campaign_draws_the_springs_after_everything_else(tmp_path):
    """--stiffness-error S: each joint's K x (1 + d), |d| <= S, the relative errors recorded;
    the links' and the friction's draws are those of the campaign without it (drawn after)."""
    system = _system(tmp_path, 0.0)
    K = np.array([3e4, 3e4, 3e4, 8e3, 8e3, 8e3])
    for i in range(5):
        base, _ = C.draw_params(system, 0.1, 7, i, viscous=0.5)
        got, err = C.draw_params(system, 0.1, 7, i, viscous=0.5, stiffness=0.2)
        d = err["arm"]["joint_stiffness"]
        assert np.all(np.abs(d) <= 0.2) and np.ptp(d) > 0
        np.testing.assert_array_equal(got["arm"]["joint_stiffness"], K * (1 + d))
        for k in ("mass", "com", "inertia", "viscous"):
            np.testing.assert_array_equal(got["arm"][k], base["arm"][k])
    rigid = mac.load_system(EXAMPLES / "ur5.yaml")
    with pytest.raises(C.CampaignError, match="joint_stiffness"):
        C.draw_params(rigid, 0.1, 0, 0, stiffness=0.2)
    with pytest.raises(C.CampaignError) as info:
        C.run_campaign(rigid, 2, 0.1, stiffness=0.2)
    assert info.value.option == "--stiffness-error"
    with pytest.raises(C.CampaignError):
        C.run_campaign(system, 2, 0.1, stiffness=1.5)
    assert dataclasses.replace(system.simulation, plant_stiffness=0.0) == system.simulation
