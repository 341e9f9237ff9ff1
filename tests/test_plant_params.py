"""Per-sample plant parameters (``params`` of make_plant / simulate, nominal_params): the
nominal values give the nominal plant exactly, masses and inertias x (1 + p) give the
``perturbation`` plant exactly."""
from __future__ import annotations

import copy

import numpy as np
import pinocchio as pin
import pytest

import mac
from mac.harness.plants import make_plant, nominal_params

from conftest import EXAMPLES

SYSTEMS = ["ur5", "puma560_voltage", "ur5_flexible", "two_planar3", "two_planar3_flexible"]


def _scaled(params: dict, p: float) -> dict:
    out = copy.deepcopy(params)
    for v in out.values():
        v["mass"] = v["mass"] * (1 + p)
        v["inertia"] = v["inertia"] * (1 + p)
    return out


def _state(plant, rng):
    s = plant.initial_state(np.zeros(plant.nq) + 0.3, np.zeros(plant.nq))
    s = s + 0.0
    nc = plant._nc
    s[:plant.nq] += rng.uniform(-0.2, 0.2, plant.nq)
    s[nc:nc + plant.nq] += rng.uniform(-0.5, 0.5, plant.nq) if nc == plant.nq else 0.0
    return s


@pytest.mark.parametrize("name", SYSTEMS)
def test_nominal_and_scaled_params_are_exact(name, rng):
    system = mac.load_system(EXAMPLES / f"{name}.yaml")
    nom = nominal_params(system)
    assert set(nom) == {a.name for a in system.arms} | ({"object"} if system.object is not None and
                                                         system.controller.formulation == "closed_chain" else set())
    for a in system.arms:
        assert nom[a.name]["mass"].shape == (a.nq,) and nom[a.name]["inertia"].shape == (a.nq, 3, 3)
    ref, same = make_plant(system), make_plant(system, params=nom)
    pert, scaled = make_plant(system, 0.3), make_plant(system, params=_scaled(nom, 0.3))
    s = _state(ref, rng)
    u = rng.uniform(-1, 1, ref.nq)
    np.testing.assert_array_equal(ref.derivative(s, u), same.derivative(s, u))
    np.testing.assert_array_equal(pert.derivative(s, u), scaled.derivative(s, u))
    assert not np.array_equal(ref.derivative(s, u), pert.derivative(s, u))


def test_one_mass_changes_one_link(rng):
    system = mac.load_system(EXAMPLES / "ur5.yaml")
    nom = nominal_params(system)
    arm = system.arms[0].name
    plant = make_plant(system, params={arm: {"mass": nom[arm]["mass"] * np.r_[1, 1, 1, 1, 1, 2.0]}})
    m = plant.param_slots()[arm]
    assert m[0].inertias[6].mass == 2 * nom[arm]["mass"][5]
    np.testing.assert_array_equal(m[0].inertias[6].lever, nom[arm]["com"][5])
    np.testing.assert_array_equal(m[0].inertias[5].mass, nom[arm]["mass"][4])


def test_bad_params_are_refused():
    system = mac.load_system(EXAMPLES / "ur5.yaml")
    arm = system.arms[0].name
    with pytest.raises(ValueError, match="neither an arm"):
        make_plant(system, params={"nope": {}})
    with pytest.raises(ValueError, match=r"expected shape \(6,\)"):
        make_plant(system, params={arm: {"mass": np.ones(5)}})
    with pytest.raises(ValueError, match="unknown field"):
        make_plant(system, params={arm: {"masses": np.ones(6)}})


def test_simulate_with_params_equals_perturbation(example_controller):
    from mac.harness.simulate import scenario_reference, simulate

    system = mac.load_system(EXAMPLES / "puma560.yaml")
    ctrl = example_controller("puma560")
    q0 = np.array([0.0, np.pi / 4, np.pi, 0.0, np.pi / 4, np.pi / 2])
    ref = scenario_reference(system, q0)
    run = lambda **kw: simulate(ctrl, system, ref, q0, duration=0.2, dt=1e-3, rate=1000.0, **kw)
    a, b = run(perturbation=0.2), run(params=_scaled(nominal_params(system), 0.2))
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    c = run(params=nominal_params(system))
    np.testing.assert_array_equal(run().q, c.q)


# ----------------------------------------------------------------------------- friction

def _energy(plant, s):
    a = plant.arms[0]
    q, qd = s[:plant.nq], s[plant.nq:2 * plant.nq]
    pq = a.pin_q(q)
    return (pin.computeKineticEnergy(a.model, a.data, pq, qd) + pin.computePotentialEnergy(a.model, a.data, pq))


def test_friction_dissipates_its_power(tmp_path):
    """Unforced UR5 links (u = 0) with viscous and Coulomb friction: Pinocchio's energy falls
    by the friction's work, dE/dt = -qd . (b qd + fc tanh(qd / eps)), integrated along the
    RK4 run (Simpson on the fine grid), and stays constant without friction."""
    from mac.harness.plants import joint_friction, make_plant

    system = mac.load_system(EXAMPLES / "ur5.yaml")
    n = 6
    fr = {"viscous": np.linspace(0.5, 2.0, n), "coulomb": np.linspace(0.2, 1.0, n)}

    def balance(plant, params, h, steps):
        """(E(T) - E(0), the friction's work, every power sample) of the RK4 run at step h."""
        s, u = np.r_[0.3, -1.2, 1.5, -0.8, 1.2, 0.4, 1.0, -0.5, 0.8, 1.5, -1.0, 2.0], np.zeros(n)
        E0, power = _energy(plant, s), []
        for _ in range(steps):
            qd = s[n:]
            power.append(-qd @ joint_friction(qd, fr["viscous"], fr["coulomb"]) if params else 0.0)
            k1 = plant.derivative(s, u)
            k2 = plant.derivative(s + 0.5 * h * k1, u)
            k3 = plant.derivative(s + 0.5 * h * k2, u)
            k4 = plant.derivative(s + h * k3, u)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        qd = s[n:]
        power.append(-qd @ joint_friction(qd, fr["viscous"], fr["coulomb"]) if params else 0.0)
        p = np.array(power)
        work = h / 3 * (p[0] + p[-1] + 4 * p[1:-1:2].sum() + 2 * p[2:-1:2].sum())
        return _energy(plant, s) - E0, work, p, E0

    eps = np.finfo(float).eps
    worked = {}
    for case, params in (("frictionless", None), ("friction", {system.arms[0].name: fr})):
        plant = make_plant(system, params=params)
        fine, coarse = balance(plant, params, 1e-4, 3000), balance(plant, params, 2e-4, 1500)
        worked[case] = fine, coarse
    # what the balance may miss: RK4's energy error and Simpson's, both O(h^4), so the run at
    # 2 h misses 16 x as much: |miss(h)| <= |miss(h) - miss(2 h)| / 15, x 2 for the estimate's
    # constant; and round-off, an ulp of E per step over N = 3000 steps (N eps |E|)
    (dE, _, _, E0), (dE2, _, _, _) = worked["frictionless"]
    bound = 2 * abs(dE - dE2) / 15 + 3000 * eps * abs(E0)
    # measured 2.8e-14 J (6.6e-13 at 2 h) against 3.5e-11, its round-off share: N eps |E| is
    # the worst case (every rounding of one sign); a random walk is sqrt(N) of it
    assert abs(dE) < bound, (dE, bound)
    (dE, work, p, E0), (dE2, work2, _, _) = worked["friction"]
    # the friction only takes energy out: -qd . (b qd + fc tanh(qd / eps)) <= 0 sample by
    # sample (b, fc >= 0), so its work is negative (measured -3.030 J)
    assert np.all(p <= 0) and work < 0, work
    bound = 2 * abs((dE - work) - (dE2 - work2)) / 15 + 3000 * eps * abs(E0)
    # measured dE - work = 1.33e-10 J, 2.17e-9 at 2 h (16.3 x: RK4's and Simpson's h^4), 0.43
    # of the bound 3.1e-10 J
    assert abs(dE - work) < bound, (dE, work, bound)


def test_friction_params_are_checked():
    from mac.harness.plants import make_plant

    system = mac.load_system(EXAMPLES / "ur5.yaml")
    name = system.arms[0].name
    with pytest.raises(ValueError, match=r"viscous.*shape \(6,\)"):
        make_plant(system, params={name: {"viscous": np.ones(5)}})
    with pytest.raises(ValueError, match=r"coulomb.*>= 0"):
        make_plant(system, params={name: {"coulomb": -np.ones(6)}})
