"""The benchmark's Pinocchio reference (csrc/reference/mac_reference.cpp, built by
``mac bench`` on first use): it computes the same controller as the generated ``<name>_step``,
so the benchmark compares like with like; its torques equal the step's to round-off.

Slow: the first build of the reference compiles Pinocchio's templates (minutes; cached in
``$XDG_CACHE_HOME/mac`` afterwards)."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

import mac
from mac.harness.bench import bench, reference_binary, reference_torques, write_reference_config
from mac.model import output_layout

from conftest import EXAMPLES

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def reference():
    # not a skip: `pip install '.[test]'` brings the headers (pin, cmeel-eigen,
    # cmeel-urdfdom-headers), so a missing reference is a failure
    return reference_binary()


def _states(system, model, rng, n=8):
    """n states (q, qd, yd, yd_dot, yd_ddot): random joint states for one arm, closed-chain
    states near the simulated object pose for a closed chain; targets near the output, and
    one state's angle targets a turn away (the wrapped error)."""
    angles, _ = output_layout(system)
    closed = system.controller.formulation == "closed_chain"
    rows = []
    for i in range(n):
        if closed:
            pose = np.asarray(system.simulation.object_pose, float) + rng.normal(0, 0.03, 6)
            q = mac.closure(system, pose, system.simulation.q0, model=model)
        else:
            q = rng.uniform(-2.0, 2.0, system.nq)
        qd = rng.uniform(-1.0, 1.0, system.nq)
        yd = model.output(q) + rng.normal(0, 0.02, angles.size)
        if i == 0:
            yd[angles] += 2 * np.pi * np.sign(rng.normal(size=angles.sum()))
        rows.append((q, qd, yd, rng.normal(0, 0.2, angles.size), rng.normal(0, 1.0, angles.size)))
    return rows


@pytest.mark.parametrize("example", ["puma560.yaml", "ur5.yaml", "two_puma560.yaml", "two_panda.yaml"])
def test_reference_torques_equal_the_generated_step(reference, example, tmp_path, rng, example_controller):
    """PUMA 560 (DH, handed over as a written URDF), UR5 (its URDF), two PUMA 560 holding a
    box (closed chain), two Pandas holding a box (a redundant closed chain, each arm's
    self-motion damped): the reference's torques equal <name>_step's to 1e-9 at states where
    the step returns status 0 (the exact law, which is all the reference computes)."""
    system = mac.load_system(EXAMPLES / example)
    model = mac.build_model(system)
    ctrl = example_controller(example.removesuffix(".yaml"))
    used, taus = [], []
    for s in _states(system, model, rng):
        ctrl.reset()
        tau = ctrl.step(0.0, *s)
        if ctrl.last_status == 0:
            used.append(s)
            taus.append(tau)
    assert len(used) >= 6, len(used)
    taus = np.array(taus)
    ref = reference_torques(reference, write_reference_config(system, tmp_path), *[np.array(c) for c in zip(*used)])
    assert ref.shape == taus.shape
    for r, t in zip(ref, taus):
        np.testing.assert_allclose(r, t, rtol=1e-9, atol=1e-9 * np.abs(t).max())


def test_timing_mode_and_bench_report_the_reference(reference, tmp_path):
    """The timing mode prints a per-tick time on the states of csrc/mac_bench.c, and
    `mac bench` reports the reference beside the step (a ratio)."""
    system = mac.load_system(EXAMPLES / "puma560.yaml")
    cfg = write_reference_config(system, tmp_path)
    out = subprocess.run([str(reference), str(cfg), "2000", "3"], capture_output=True, text=True, check=True).stdout
    assert "reference_tick_us=" in out, out
    res = bench(system, iterations=2000, rounds=1, log=lambda m: pytest.fail(m))
    assert res.anchor_us is not None and res.anchor_us > 0 and res.ratio > 0
    assert "Pinocchio reference" in res.summary()
