"""The DC motors' constants differ from the model's (issue 26: motor constant errors): the
``torque_constant``, ``back_emf``, ``resistance`` and ``inductance`` fields of a plant's params
and ``mac campaign --motor-error``, each checked against the plant built from a file whose
motors have those constants (the motor model's own reading of its keys)."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

import mac
from mac import campaign as C
from mac.cli import main
from mac.harness.plants import MOTOR_FIELDS, make_plant
from mac.harness.simulate import run_scenario

from conftest import EXAMPLES

VOLTAGE = EXAMPLES / "puma560_voltage.yaml"


@pytest.fixture(scope="module")
def voltage():
    return mac.load_system(VOLTAGE)


def _scaled(system, factors: dict) -> dict:
    a = system.arms[0]
    return {a.name: {f: np.broadcast_to(np.asarray(getattr(a.motors, f), float), (a.nq,)) * k
                     for f, k in factors.items()}}


FACTORS = {"torque_constant": 1.07, "back_emf": 0.95, "resistance": 1.04, "inductance": 0.9}


def test_the_plant_takes_its_motors_from_params(voltage, tmp_path):
    # the same motors written into the file: motors: {<each key>: [...]} over the built-in table
    a = voltage.arms[0]
    doc = yaml.safe_load(VOLTAGE.read_text())
    table = {k: np.asarray(getattr(a.motors, k), float).tolist()
             for k in ("gear", "rotor_inertia", "viscous", *MOTOR_FIELDS)}
    table.update({f: (np.asarray(table[f]) * k).tolist() for f, k in FACTORS.items()})
    doc["arms"][0]["motors"] = [{k: v[j] for k, v in table.items()} for j in range(a.nq)]
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(doc))
    written = make_plant(mac.load_system(tmp_path / "m.yaml"))
    drawn = make_plant(voltage, params=_scaled(voltage, FACTORS))
    rng = np.random.default_rng(3)
    for _ in range(4):
        s, u = rng.uniform(-1, 1, written.nx), rng.uniform(-5, 5, a.nq)
        assert np.array_equal(drawn.derivative(s, u), written.derivative(s, u))


def test_both_loops_run_the_plants_motors(voltage, tmp_path):
    # a run with every constant off agrees between the loops (RK4 on the same equations) and
    # differs from the nominal run: the loops read the plant's motors, not the model's
    import dataclasses

    short = dataclasses.replace(voltage, simulation=dataclasses.replace(
        C.prepare(voltage).simulation, duration=0.05))
    ctrl = mac.compile(short, tmp_path / "c", log=lambda m: None)
    p = _scaled(short, FACTORS)
    r = run_scenario(ctrl, short, params=p, fast=True)
    ref = run_scenario(ctrl, short, params=p, fast=False)
    nominal = run_scenario(ctrl, short, fast=True)
    from mac.harness.fastsim import fallback_reason

    assert fallback_reason(ctrl, short) is None  # fast=True ran the compiled loop
    # the loops: the same RK4 step on the same numbers, rounding apart (nq-term sums, |x| ~ 10)
    assert np.allclose(r.x, ref.x, rtol=0, atol=1e-12 * max(1.0, np.abs(ref.x).max()))
    assert np.abs(r.x - nominal.x).max() > 1e-6


def test_a_campaign_draws_the_motors_after_everything_else(voltage):
    base, _ = C.draw_params(voltage, 0.1, 5, 2, viscous=0.3)
    p, err = C.draw_params(voltage, 0.1, 5, 2, viscous=0.3, motor=0.2)
    a = voltage.arms[0]
    for k, v in base[a.name].items():  # the rest is what a campaign without it drew
        assert np.array_equal(p[a.name][k], v)
    for f in MOTOR_FIELDS:
        d = err[a.name][f]
        assert d.shape == (a.nq,) and np.all(np.abs(d) <= 0.2) and np.ptp(d) > 0
        assert np.allclose(p[a.name][f], np.asarray(getattr(a.motors, f), float) * (1 + d), rtol=1e-15, atol=0)


def test_the_option_needs_voltage_driven_arms_and_a_range(capsys):
    assert main(["campaign", str(EXAMPLES / "ur5.yaml"), "--samples", "2", "--param-error", "0.1",
                 "--motor-error", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--motor-error" in err and "voltage" in err
    assert main(["campaign", str(VOLTAGE), "--samples", "2", "--param-error", "0.1", "--motor-error", "1.5"]) == 2
    assert "expected a relative error in [0, 1)" in capsys.readouterr().err
