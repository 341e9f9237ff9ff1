"""Each law's campaign measures its own quantities beside every law's (issue 26), through its
harness (LawHarness.metrics): each metric against its definition computed here from a run's
records, and every registered law's list."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mac.harness.lawharness import BASE_METRICS, harness_of
from mac.harness.loop import SimResult
from mac.laws import REGISTRY

EXTRA = {"task_space": (), "motor_voltage": ("current",), "flexible_joint": ("deflection",),
         "hybrid": ("force",), "closed_chain": ("internal", "drift"),
         "flexible_closed_chain": ("internal", "drift", "deflection"), "leader_follower": ("relative", "relative_final", "force"),
         "variable_structure": ("force", "phi"), "adaptive_sliding_mode": ("force", "phi", "estimates"),
         "flexible_passivity": ("deflection",), ("flexible_passivity", True): ("internal_error", "deflection")}


@pytest.mark.parametrize("law", REGISTRY, ids=lambda law: f"{law.name}{'+contact' if law.contact else ''}")
def test_every_law_measures_its_own(law):
    keys = tuple(m.key for m in harness_of(law).metrics())
    base = tuple(m.key for m in BASE_METRICS)
    assert keys[:len(base)] == base and keys[len(base):] == EXTRA.get((law.name, law.holds_object), EXTRA[law.name])


def _run(rng, k=50, **extra) -> SimResult:
    e = rng.normal(size=(k, 3)) * 1e-3
    z = np.zeros((k, 3))
    return SimResult(t=1e-3 * np.arange(k), q=rng.normal(size=(k, 2)), qd=np.zeros((k, 2)), tau=rng.normal(size=(k, 2)),
                     e=e, ed=z, status=np.zeros(k, dtype=int), drift=np.abs(rng.normal(size=k)) * 1e-6,
                     internal=extra.pop("internal", np.zeros((k, 0))), position_rows=np.array([[0, 1]]),
                     y=z, yd=z, **extra)


def _metric(law_name: str, key: str):
    law = next(law for law in REGISTRY if law.name == law_name)
    return next(m for m in harness_of(law).metrics() if m.key == key)


def test_the_metrics_are_their_definitions():
    rng = np.random.default_rng(1)
    k = 50
    current = rng.normal(size=(k, 2))
    r = _run(rng, current=current)
    assert _metric("motor_voltage", "current").value(r) == np.abs(current).max()
    theta = rng.normal(size=(k, 2))
    r = _run(rng, theta=theta, theta_d=np.zeros((k, 2)))
    assert _metric("flexible_joint", "deflection").value(r) == np.abs(theta - r.q).max()
    r = _run(rng, force_rows=np.array([2]))
    assert _metric("hybrid", "force").value(r) == np.abs(r.e[1:, 2]).max()  # after the first sample
    # a planar chain of two arms: [fx, fy, mz] each; the excursion of |f_i| from its start
    w = rng.normal(size=(k, 6))
    r = _run(rng, internal=w)
    f = np.c_[np.hypot(w[:, 0], w[:, 1]), np.hypot(w[:, 3], w[:, 4])]
    assert _metric("closed_chain", "internal").value(r) == pytest.approx(np.abs(f - f[0]).max(), rel=1e-15)
    assert _metric("closed_chain", "drift").value(r) == r.drift.max()
    # 004's law holding an object: e = [x, y, yaw, fx, fy, mz], the largest |(fx, fy)| error
    e6 = rng.normal(size=(k, 6))
    r = dataclasses.replace(_run(rng), e=e6)
    held = next(law for law in REGISTRY if law.name == "flexible_passivity" and law.holds_object)
    m = next(m for m in harness_of(held).metrics() if m.key == "internal_error")
    assert m.value(r) == np.hypot(e6[:, 3], e6[:, 4]).max()
    phi = rng.normal(size=(k, 1)) * 1e-9
    r = _run(rng, phi=phi, force_rows=np.array([2]))
    assert _metric("variable_structure", "phi").value(r) == np.abs(phi).max()
    assert _metric("adaptive_sliding_mode", "force").value(r) == np.abs(r.e[1:, 2]).max()
    # leader/follower: e_rel's position rows (x, y of the relative output), its max and its end
    rel = rng.normal(size=(k, 3)) * 1e-3
    r = _run(rng, rel=rel, rel_positions=np.array([[0, 1]]))
    # (hypot against norm: one rounding apart)
    assert _metric("leader_follower", "relative").value(r) == pytest.approx(np.hypot(rel[:, 0], rel[:, 1]).max(),
                                                                            rel=4e-16)
    assert _metric("leader_follower", "relative_final").value(r) == pytest.approx(np.hypot(rel[-1, 0], rel[-1, 1]),
                                                                                  rel=4e-16)
    # adaptive sliding mode: the estimates' largest relative move from their start (the
    # state's last entry is the force integral; a parameter starting at 0 is left out)
    beta = np.abs(rng.normal(size=(k, 4))) + 0.5
    beta[:, 2] = np.linspace(0.0, 0.3, k)  # starts at 0
    st = np.c_[beta, rng.normal(size=k) * 100]
    r = _run(rng, state=st)
    live = [0, 1, 3]
    want = (np.abs(beta[:, live] - beta[0, live]) / beta[0, live]).max()
    assert _metric("adaptive_sliding_mode", "estimates").value(r) == want
    # a run without such records has no such metric (the table leaves the row out)
    bare = _run(rng)
    for law, key in (("motor_voltage", "current"), ("flexible_joint", "deflection"), ("hybrid", "force"),
                     ("closed_chain", "internal"), ("variable_structure", "phi"),
                     ("adaptive_sliding_mode", "estimates")):
        assert _metric(law, key).value(bare) is None, (law, key)
