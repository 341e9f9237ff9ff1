"""Status is honest for every law; sensor readings are checked for plausibility (issue 24,
items 1, 2 and 9).

* A tick whose torque comes from an ill-conditioned solve anywhere in a direct law (the arms'
  Jacobians, the load distribution, the constraint's J_r) is flagged SINGULAR, and the
  conditioning it reports is at most each arm Jacobian's, written out here independently
  (1 / (|A|_F |A^-1|_F) by numpy); at status 0 the torque is bounded by the law's own torque
  at well-conditioned states times the conditioning ratio (a reduced version of
  benchmarks/singular_fuzz.py, 10^4 calls per law and precision).
* One finite sensor spike (1e7 N) sets IMPLAUSIBLE_INPUT on its tick only, uses what a
  non-finite reading uses, and enters no persistent state: the ticks after it equal a run
  that never saw it, to round-off.
* The float builds' state setter refuses values not finite in float and shapes other than
  (ns,); the hybrid law keeps NONFINITE_INPUT when a NaN sensor value meets an internal
  overflow.
"""
from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

import mac
from mac.model import closure

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples"
SINGULAR, IMPLAUSIBLE, NONFINITE_INPUT, NONFINITE_INTERNAL, HELD = 1, 256, 2, 32, 16


def _fuzz_module():
    spec = importlib.util.spec_from_file_location("singular_fuzz", ROOT / "benchmarks" / "singular_fuzz.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("singular_fuzz", mod)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    cache = {}

    def get(name: str, real: str = "double", integral: bool = False):
        key = (name, real, integral)
        if key not in cache:
            doc = yaml.safe_load((EX / name).read_text())
            if integral:
                doc["controller"]["force_integral"] = True
            if real != "double":
                doc.setdefault("codegen", {})["real"] = real
            d = tmp_path_factory.mktemp(Path(name).stem)
            p = d / name
            p.write_text(yaml.safe_dump(doc))
            s = mac.load_system(p)
            cache[key] = (s, mac.compile(s, d / "out", log=lambda m: None))
        return cache[key]
    return get


def rcond_fro(A) -> float:
    """1 / (|A|_F |A^-1|_F): between sigma_min / sigma_max / n and sigma_min / sigma_max."""
    A = np.asarray(A, float)
    with np.errstate(all="ignore"):
        try:
            Ai = np.linalg.inv(A)
        except np.linalg.LinAlgError:
            return 0.0
        v = 1.0 / (np.linalg.norm(A) * np.linalg.norm(Ai))
    return float(v) if np.isfinite(v) else 0.0


def _arm_jacobians(system):
    m = mac.build_model(system)
    cc = m.closed_chain
    f = ca.Function("pj", [cc.theta], list(cc.P_J))
    return lambda q: [np.array(v.full()) for v in f(q)]


def _direct_tick(ctrl, x, f_n=20.0, f_nd=20.0):
    """u, status, conditioning at x with zero motion error (ref = z), f_nd, meas f_n."""
    z = ctrl.feedback_x(x)[2]
    ref = np.zeros((ctrl.ny, 3))
    for i in range(ctrl.ny - 1):
        ref[i, :2] = z[2 * i:2 * i + 2]
    ref[-1, 0] = f_nd
    ctrl.reset()
    u = ctrl.step_x(0.0, x, ref, [f_n])
    return u, ctrl.last_status, ctrl.conditioning


DIRECT = ["two_planar3_circle.yaml", "two_planar3_circle_adaptive.yaml"]


# ----------------------------------------------------------------------------- item 1


@pytest.mark.parametrize("name", DIRECT)
@pytest.mark.parametrize("q2", [1e-6, 1e-9, 0.0, np.pi - 1e-7])
def test_a_singular_arm_is_flagged(built, name, q2):
    """Arm 1's elbow straight (q2 = 0, pi) or within 1e-6 of it, the object's J_r well
    conditioned: status SINGULAR, and the reported conditioning is at most the arm
    Jacobian's own (independent estimate), as the closed_chain law on the same arms says."""
    s, ctrl = built(name)
    q = np.array(closure(s, s.simulation.object_pose, s.simulation.q0), float)
    pj = _arm_jacobians(s)
    u0, st0, c0 = _direct_tick(ctrl, np.r_[q, np.zeros(6)])
    assert st0 == 0 and c0 > 0.05
    q[1] = q2
    u, st, c = _direct_tick(ctrl, np.r_[q, np.zeros(6)])
    assert st & SINGULAR, (st, c)
    ref = min(rcond_fro(J) for J in pj(q))
    assert c <= ref * (1 + 1e-6) + 1e-300, (c, ref)


def test_the_closed_chain_law_flags_the_same_arm(built):
    """The reference the direct laws are held to: closed_chain on the same arms flags it."""
    s, ctrl = built("two_planar3.yaml")
    q = np.array(closure(s, s.simulation.object_pose, s.simulation.q0), float) \
        if s.simulation.object_pose is not None else np.array(s.simulation.q0, float)
    q[1] = 1e-6
    x = np.r_[q, np.zeros(len(q))]
    z = ctrl.feedback_x(x)[2]
    ctrl.step_x(0.0, x, np.c_[z[0::2], z[1::2], np.zeros(ctrl.ny)])
    assert ctrl.last_status & SINGULAR


@pytest.mark.parametrize("q2", [1e-6, 0.0, np.pi - 1e-7])
def test_the_flexible_closed_chain_flags_a_singular_arm(built, q2):
    """The flexible closed chain (004's arms, an exact law of relative degree 4) solves the
    arms' Jacobians inside lin and u: its conditioning covers them (it reported the object's
    A alone, 0.41, and 2.6e34 N m at status 0 in the fuzz), at most each arm Jacobian's
    independent estimate, and the tick is flagged; at the start pose it is not."""
    s, ctrl = built("two_planar3_flexible.yaml")
    refs = _fuzz_module().references
    q = np.array(closure(s, s.simulation.object_pose, s.simulation.q0), float)
    pj = _arm_jacobians(s)
    x = np.r_[q, np.zeros(6), q, np.zeros(6)]  # links at rest, springs relaxed
    ctrl.reset()
    ctrl.step_x(0.0, x, refs(ctrl, x[None], None)[0])
    c0 = min(rcond_fro(J) for J in pj(q))
    assert ctrl.last_status == 0 and c0 > 1e-2 and ctrl.conditioning > 1e-3, (ctrl.last_status, c0)
    q[1] = q2
    x = np.r_[q, np.zeros(6), q, np.zeros(6)]
    ctrl.reset()
    ctrl.step_x(0.0, x, refs(ctrl, x[None], None)[0])
    assert ctrl.last_status & SINGULAR, ctrl.last_status
    # at q2 = 0 both are round-off (1e-17 against 1e-19): 1e-12 absolute, far below the 1e-6 threshold
    assert ctrl.conditioning <= min(rcond_fro(J) for J in pj(q)) * (1 + 1e-6) + 1e-12


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("name", DIRECT)
def test_near_singular_fuzz_is_bounded_at_status_0(built, name, real):
    """10^4 states near the arms' singular sets (benchmarks/singular_fuzz.py's): wherever the
    status is 0, |u| c <= 10 max(|u| c) over the well-conditioned states (c >= 0.05) of the
    same draw: the torque grows no faster than 1 / conditioning, so a torque that the
    threshold lets through is bounded by the well-conditioned torque times the conditioning
    ratio (before issue 24: |u| up to 1e30 at a reported conditioning of 0.5)."""
    fz = _fuzz_module()
    s, ctrl = built(name, real)
    X = fz.states(s, 10_000, seed=7)
    REF = fz.references(ctrl, X, None)
    U, S, C = [], [], []
    for x, ref in zip(X, REF):
        ctrl.reset()
        U.append(np.abs(ctrl.step_x(0.0, x, ref, [fz.F_ND])).max())
        S.append(ctrl.last_status)
        C.append(ctrl.conditioning)
    U, S, C = np.array(U), np.array(S), np.array(C)
    ok = S == 0
    well = ok & (C >= 0.05)
    assert well.sum() > 100 and (S & SINGULAR).sum() > 100
    bound = 10 * np.max(U[well] * C[well])
    assert np.all(U[ok] * C[ok] <= bound), (np.max(U[ok] * C[ok]), bound)
    # and the conditioning reported is never above the arm Jacobians' (independent estimate)
    pj = _arm_jacobians(s)
    n = s.arms[0].nq + s.arms[1].nq
    tol = 1e-6 if real == "double" else 1e-2
    for k in np.flatnonzero(ok)[:300]:
        ref = min(rcond_fro(J) for J in pj(X[k, :n]))
        assert C[k] <= ref * (1 + tol) + (1e-6 if real == "float" else 0), (C[k], ref)


# ----------------------------------------------------------------------------- item 2


def _plant_case(s, ctrl):
    from mac.harness.plants import make_plant
    plant = make_plant(s)
    q = np.array(s.simulation.q0, float)
    x = np.r_[q, np.zeros(len(q))]
    meas = np.asarray(plant.wrench(q, np.zeros(len(q))), float)
    z = ctrl.feedback_x(x)[2]
    ref = np.zeros((ctrl.ny, 3))
    off = 0
    for i, r in enumerate(ctrl.relative_degree):
        ref[i, :r] = z[off:off + r]
        off += r
    return x, ref, meas, 2  # fz of the first sensor


def _direct_case(s, ctrl):
    q = np.array(closure(s, s.simulation.object_pose, s.simulation.q0), float)
    x = np.r_[q, np.zeros(len(q))]
    z = ctrl.feedback_x(x)[2]
    ref = np.zeros((ctrl.ny, 3))
    for i in range(ctrl.ny - 1):
        ref[i, :2] = z[2 * i:2 * i + 2]
    ref[-1, 0] = 20.0
    return x, ref, np.array([20.0]), 0


def _run(ctrl, x, ref, meas, idx, spikes, n=6):
    ctrl.reset()
    U, S = [], []
    for k in range(n):
        m = meas.copy()
        if k in spikes:
            m[idx] = spikes[k]
        U.append(ctrl.step_x(0.001 * k, x, ref, m).copy())
        S.append(ctrl.last_status)
    return np.array(U), S


SPIKE_CASES = [("two_planar3_circle.yaml", False), ("two_planar3_circle_adaptive.yaml", False),
               ("ur5_hybrid.yaml", False), ("ur5_hybrid.yaml", True), ("two_ur5_lf_push.yaml", False)]


@pytest.mark.parametrize("name, integral", SPIKE_CASES, ids=[f"{n[:-5]}{'-integral' if i else ''}"
                                                            for n, i in SPIKE_CASES])
@pytest.mark.parametrize("spike", [1e7, -1e7, 1e300])
def test_a_sensor_spike_is_flagged_and_forgotten(built, name, integral, spike):
    """One tick reads spike (finite, far outside the plausible range), the others the nominal
    value: IMPLAUSIBLE_INPUT on that tick only (no other bit), its torque the one a NaN
    reading gives (the contact model's wrench, or the force reference), and every later
    torque equal to a run that never saw the spike (the force integrals, the VSC's
    integral and 003's estimates did not take it)."""
    s, ctrl = built(name, integral=integral)
    x, ref, meas, idx = (_direct_case if ctrl.direct else _plant_case)(s, ctrl)
    A, SA = _run(ctrl, x, ref, meas, idx, {})
    B, SB = _run(ctrl, x, ref, meas, idx, {2: spike})
    N, SN = _run(ctrl, x, ref, meas, idx, {2: np.nan})
    assert SA == [0] * 6
    assert SB == [0, 0, IMPLAUSIBLE, 0, 0, 0], SB
    assert SN[2] == NONFINITE_INPUT
    scale = max(1.0, np.abs(A).max())
    np.testing.assert_allclose(B[2], N[2], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(B[3:], A[3:], rtol=0, atol=1e-12 * scale)
    assert np.abs(B[2]).max() < 10 * scale


def test_the_plausible_ranges_are_documented_keys(built, tmp_path):
    """The defaults: 10 m g (normal force), 10 (m g + k 0.01 m) and x 1 m (wrist sensors);
    an explicit key overrides them, and a reading within it is plausible."""
    from mac.describe import plausible_normal_force, plausible_wrench
    from mac import schema

    s, _ = built("two_planar3_circle.yaml")
    m = sum(j.mass for a in s.arms for j in a.joints) + s.object.mass
    assert plausible_normal_force(s) == pytest.approx(10 * m * 9.81)
    h, _ = built("ur5_hybrid.yaml")
    mh = sum(j.mass for a in h.arms for j in a.joints)
    f, mm = plausible_wrench(h, h.sensors[0])
    assert f == pytest.approx(10 * (mh * 9.81 + 2e4 * 0.01)) and mm == pytest.approx(f)
    for k in ("sensors[].max_force", "sensors[].max_moment", "object.constraint.max_force"):
        assert "plausible" in schema.key(k).meaning
    doc = yaml.safe_load((EX / "two_planar3_circle.yaml").read_text())
    doc["object"]["constraint"]["max_force"] = 1e5
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(doc))
    assert plausible_normal_force(mac.load_system(p)) == 1e5
    doc["object"]["constraint"]["max_force"] = -1.0
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(mac.DescribeError, match="max_force"):
        mac.load_system(p)


# ----------------------------------------------------------------------------- item 9


def test_the_float_state_setter_refuses_what_float_cannot_hold(built):
    s, ctrl = built("two_planar3_circle.yaml", "float")
    ns = ctrl.ns
    for bad in ([1e300] * ns, [3.5e38] * ns, [np.inf] * ns, [np.nan] * ns):
        with pytest.raises(ValueError, match="finite"):
            ctrl.state = bad
    for shape in [(1, ns), (ns, 1), (ns + 1,), ()]:
        with pytest.raises(ValueError, match="shape"):
            ctrl.state = np.zeros(shape)
    ctrl.state = [3.0e38] * ns
    assert np.all(np.isfinite(ctrl.state))
    ctrl.reset()
    sd, cd = built("two_planar3_circle.yaml")
    cd.state = [1e300] * cd.ns  # a double holds it
    assert cd.state[0] == 1e300
    cd.reset()


def test_a_nan_sensor_keeps_its_bit_through_an_internal_overflow(built):
    """The hybrid law: a NaN sensor value on a tick whose linearization overflows (rates of
    1e200, finite) returns NONFINITE_INPUT with NONFINITE_INTERNAL and HELD."""
    s, ctrl = built("ur5_hybrid.yaml")
    x, ref, meas, idx = _plant_case(s, ctrl)
    ctrl.step_x(0.0, x, ref, meas)
    xo = x.copy()
    xo[6:] = 1e200
    m = meas.copy()
    m[idx] = np.nan
    ctrl.step_x(0.0, xo, ref, m)
    st = ctrl.last_status
    assert st & NONFINITE_INTERNAL and st & HELD, st
    assert st & NONFINITE_INPUT, st
    m[idx] = 1e7
    ctrl.step_x(0.0, xo, ref, m)
    assert ctrl.last_status & IMPLAUSIBLE and ctrl.last_status & NONFINITE_INTERNAL
