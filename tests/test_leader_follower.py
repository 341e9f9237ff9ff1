"""Two arms in leader/follower mode with the optimal coordinator (001, eq. 24-31): the keys,
the step against the law written out in numpy, the relative error against its designed
response on the exact plant, and the coordinator against parameter errors (compiles C)."""
from __future__ import annotations

import copy
import dataclasses
import sys

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import mac
from mac.describe import DescribeError, system_from_dict
from mac.design import QuinticMove, design_channel
from mac.harness.plants import scaled_params
from mac.harness.reference import PinocchioSystem
from mac.harness.simulate import leader_rows, simulate, wrap_angles

from conftest import EXAMPLES
from rk4_order import rk4_response

EXAMPLE = EXAMPLES / "two_ur5_leader_follower.yaml"


def _doc(**controller) -> dict:
    doc = yaml.safe_load(EXAMPLE.read_text())
    doc["controller"].update(controller)
    return doc


def _system(doc: dict, name: str = "lf"):
    doc = copy.deepcopy(doc)
    doc["name"] = name
    return system_from_dict(doc, EXAMPLES / f"{name}.yaml")


# ----------------------------------------------------------------------------- the file

@pytest.mark.parametrize("change, key, words", [
    (lambda d: d["controller"].pop("leader"), "controller.leader", "leader arm's name"),
    (lambda d: d["controller"].update(leader="middle"), "controller.leader", "one of the arms"),
    (lambda d: d["controller"].update(offset=[0, 1]), "controller.offset", "list of 6 numbers"),
    (lambda d: d["controller"].update(coordinator={"q": 1e8, "r": 1e-6}), "controller.coordinator", "q / r"),
    (lambda d: d["controller"].update(coordinator={"q": 1, "r": 1, "horizn": 2}), "controller.coordinator.horizn",
     "did you mean 'horizon'?"),
    (lambda d: d["arms"].pop(), "arms", "two arms or more"),
    (lambda d: d["controller"].update(follower="desired"), "controller.follower", "one of measured, plan"),
    (lambda d: d["controller"].update(corrector={"q": 10, "r": 0.01}), "controller.corrector",
     "expected follower: plan"),
    (lambda d: d["controller"].update(follower="plan", corrector=False), "controller.corrector",
     "expected a mapping"),
    (lambda d: d["controller"].update(follower="plan", corrector={"q": 1, "r": 1, "qq": 2}),
     "controller.corrector.qq", "expected one of"),
    (lambda d: d["controller"].update(formulation="task_space"), "controller.leader", "leader_follower only"),
    (lambda d: d["controller"].update(internal_wrench="free"), "controller.internal_wrench", "closed_chain or variable_structure or adaptive_sliding_mode or "
     "flexible_passivity only"),
])
def test_bad_leader_follower_keys_are_refused_by_name(change, key, words):
    doc = _doc()
    change(doc)
    with pytest.raises(DescribeError) as err:
        _system(doc)
    assert err.value.key == key, err.value
    assert words in err.value.expected, err.value


def test_an_unknown_coordinator_key_lists_the_schemas_keys():
    """A misspelt coordinator key is refused with the keys the published schema
    (schema/mac-system.schema.json, controller.coordinator's properties) allows, all and only
    those, and the nearest of them suggested."""
    import json
    import re

    schema = json.loads((EXAMPLES.parent / "schema" / "mac-system.schema.json").read_text())
    keys = set(schema["properties"]["controller"]["properties"]["coordinator"]["properties"])
    assert {"q", "r", "horizon"} <= keys
    doc = _doc()
    doc["controller"]["coordinator"] = {"q": 1, "r": 1, "horizn": 2}
    with pytest.raises(DescribeError) as err:
        _system(doc)
    assert err.value.key == "controller.coordinator.horizn"
    listed = re.search(r"expected one of (.*)$", err.value.expected).group(1)
    assert set(listed.split(", ")) == keys, (listed, keys)
    assert "did you mean 'horizon'?" in err.value.expected


def test_the_cli_refuses_a_bad_leader_in_one_line(tmp_path):
    import subprocess
    import sys
    doc = _doc(leader="middle")
    f = tmp_path / "lf.yaml"
    f.write_text(yaml.safe_dump(doc))
    r = subprocess.run([sys.executable, "-m", "mac", "compile", str(f), "-o", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "controller.leader" in r.stderr and "lf.yaml" in r.stderr
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- the step

@pytest.fixture(scope="module")
def finite(tmp_path_factory):
    """The example with a finite-horizon LQ loop and coordinator (different horizons), compiled."""
    doc = _doc(lq={"q": 100, "r": 0.01, "horizon": 3.0}, coordinator={"q": 400, "r": 0.01, "horizon": 2.0})
    system = _system(doc, "lf_finite")
    return system, mac.compile(system, tmp_path_factory.mktemp("lf") / "out", log=lambda m: None)


#: which of one arm's outputs (x, y, z, yaw, pitch, roll) are angles (errors wrapped)
ANGLE = np.array([0, 0, 0, 1, 1, 1], bool)


def _wrapped(e):
    """[e, e'] per output (6, 2) with the angles' e wrapped to (-pi, pi]."""
    e = np.array(e, dtype=float)
    e[:, 0] = wrap_angles(e[:, 0], ANGLE)
    return e


def _step_error(system, ctrl, times, seed: int, v_follower) -> float:
    """The largest difference of the C step from alpha + beta v (relative to |alpha + beta v|)
    at random states (q0 + U(-0.2, 0.2) rad, rates U(-1, 1) rad/s) and references U(-1, 1),
    one per t of `times`: v the leader's v_a = y_d'' - k e_a - K_lq(t) e_a (001 eq. 14-16,
    e_a = z_a - [y_d, y_d']) and the follower's ``v_follower(t, Z, ref, v_a)``, Z (12, 2) the
    measured [y, y'] of feedback_x, alpha and beta feedback_x's; every step with status 0."""
    c = system.controller
    lq = design_channel(2, c.zeta, c.omega_n, c.lq, lq_grid="log")
    la, fo = leader_rows(system)
    rng = np.random.default_rng(seed)
    q0 = np.array(system.simulation.q0)
    worst = 0.0
    for t in times:
        x = np.r_[q0 + rng.uniform(-0.2, 0.2, 12), rng.uniform(-1, 1, 12)]
        ref = rng.uniform(-1, 1, (6, 3))
        alpha, beta, z = ctrl.feedback_x(x)
        assert beta.shape == (12, 12)
        Z = z.reshape(12, 2)
        e_a = _wrapped(Z[la] - ref[:, :2])
        v_a = ref[:, 2] - e_a @ lq.k - e_a @ lq.gain_at(t)
        v = np.zeros(12)
        v[la], v[fo] = v_a, v_follower(t, Z, ref, v_a)
        u = ctrl.step_x(t, x, ref)
        assert ctrl.last_status == 0
        expected = alpha + beta @ v
        worst = max(worst, np.abs(u - expected).max() / np.abs(expected).max())
    return worst


def test_the_step_is_the_law_of_eq_28_to_31(finite):
    """step_x = alpha + beta v with the leader's v_a = y_d'' - k e_a - K_lq(t) e_a and the
    follower's v_b = v_a - k e_rel - K_co(t) e_rel, e_rel = z_b - z_a - d (angles wrapped):
    the C step against the law written out here from feedback_x, at random states and times."""
    system, ctrl = finite
    c = system.controller
    assert (ctrl.ny, ctrl.nv, ctrl.nref, ctrl.nz, ctrl.leader) == (6, 12, 18, 24, "left")
    co = design_channel(2, c.zeta, c.omega_n, c.options.coordinator, lq_grid="log")
    la, fo = leader_rows(system)
    d = np.c_[c.options.offset, np.zeros(6)]

    def v_b(t, Z, ref, v_a):
        e_r = _wrapped(Z[fo] - Z[la] - d)
        return v_a - e_r @ co.k - e_r @ co.gain_at(t)

    # the same double-precision sums in another order: round-off of the largest terms
    worst = _step_error(system, ctrl, (0.0, 0.7, 1.9, 2.5, 4.0), 3, v_b)
    assert worst < 1e-10, worst


# ----------------------------------------------------------------------------- the closed loop

def _exact_run(system, ctrl, duration=1.5):
    """Exact plant, the controller at every RK4 stage: the leader from 1 cm / 0.02 rad off its
    quintic, the follower from the example's joint offset."""
    q0 = np.array(system.simulation.q0)
    la, _ = leader_rows(system)
    y0 = PinocchioSystem(system).output(q0)[la]
    delta = np.array([0.01, -0.008, 0.006, 0.02, -0.015, 0.01])
    ref = QuinticMove(y0 + delta, y0 + delta + np.array([0.1, 0, 0.05, 0.2, 0, 0]), 0.0, 1.0)
    # dt = 0.5 ms: the LQ loops' fast pole (-317 /s) leaves RK4 about (317 dt)^4 / 120
    return simulate(ctrl, system, ref, q0, duration=duration, dt=5e-4, rate=None), delta


@pytest.mark.exactness("leader_follower")
def test_relative_error_follows_the_coordinated_response(tmp_path):
    """Exact model: the leader's error obeys e'' + (k2 + K2) e' + (k1 + K1) e = 0 (PD and
    steady-state LQ, 001 eq. 16) and the relative error the same with the coordinator's gains
    (eq. 29-31), channel by channel, along a quintic move of the leader."""
    system = mac.load_system(EXAMPLE)
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    r, delta = _exact_run(system, ctrl)
    c = system.controller
    lq = design_channel(2, c.zeta, c.omega_n, c.lq)
    co = design_channel(2, c.zeta, c.omega_n, c.options.coordinator)
    A_lq = lq.A_cl - np.outer([0.0, 1.0], lq.lq_gain[0])
    A_co = co.A_cl - np.outer([0.0, 1.0], co.lq_gain[0])
    e_rel0 = r.rel[0]
    lead = np.array([expm(A_lq * t)[0, 0] for t in r.t])[:, None] * -delta[None, :]
    rel = np.array([expm(A_co * t)[0, 0] for t in r.t])[:, None] * e_rel0[None, :]
    assert np.abs(e_rel0[:3]).max() > 5e-3  # the follower does start off its target
    err_lead = np.abs(r.e - lead).max() / np.abs(delta).max()
    err_rel = np.abs(r.rel - rel).max() / np.abs(e_rel0).max()
    # the designed responses as RK4 at dt = 0.5 ms integrates them (the law linearizes exactly
    # at every stage): their distance from e^{At} e0 is RK4's own error, computed (7.28e-9 of
    # e0 on every channel, the LQ loops' fast pole's; the run's err_lead, err_rel: 7.20e-9 and
    # 7.28e-9)
    dt = r.t[1] - r.t[0]
    lead_rk4 = np.stack([rk4_response(A_lq, [-d, 0.0], dt, r.t) for d in delta], axis=1)
    rel_rk4 = np.stack([rk4_response(A_co, [e, 0.0], dt, r.t) for e in e_rel0], axis=1)
    rk4_lead = np.abs(lead_rk4 - lead).max() / np.abs(delta).max()
    rk4_rel = np.abs(rel_rk4 - rel).max() / np.abs(e_rel0).max()
    assert err_lead < rk4_lead + 1e-9 and err_rel < rk4_rel + 1e-9, (err_lead, rk4_lead, err_rel, rk4_rel)
    # off the RK4 response is left what RK4 does to the plant's coordinates beyond the error's
    # (the leader moves along its quintic) and round-off: measured 2.6e-12 (m, rad; 1.3e-10 of
    # e0) for the leader, 1e-13 for the relative error; 1e-9 of e0 not derived (left)
    assert set(r.status.tolist()) == {0}


def test_finite_horizon_coordinator_follows_its_riccati_response(finite):
    """The same with P(t) of the finite-horizon Riccati equation (eq. 31, P(T) = 0): the
    relative error obeys e'' = -(k + K_co(t)) [e, e'], integrated here from the design's table."""
    system, ctrl = finite
    r, _ = _exact_run(system, ctrl, duration=2.5)
    c = system.controller
    co = design_channel(2, c.zeta, c.omega_n, c.options.coordinator, lq_grid="log")

    def f(t, s):
        K = co.k + co.gain_at(t)
        return [s[1], -K[0] * s[0] - K[1] * s[1]]

    e0 = r.rel[0]
    worst = 0.0
    for i in range(6):
        sol = solve_ivp(f, (0, r.t[-1]), [e0[i], r.rel_rate[0, i]], t_eval=r.t, rtol=1e-11, atol=1e-14,
                        max_step=2e-3)
        worst = max(worst, np.abs(sol.y[0] - r.rel[:, i]).max() / np.abs(e0).max())
    assert worst < 1e-6, worst


@pytest.mark.slow
def test_the_coordinator_cuts_the_relative_error_under_parameter_errors(tmp_path):
    """Leader's links 10 % lighter, follower's 10 % heavier, 1 kHz along the example's move (the
    follower's joints 0.01-0.02 rad off the leader's: e_rel starts 9.8 mm off): the relative
    error with the optimal coordinator is the one without passed through the coordinated
    channel, and it cuts the largest relative position and velocity errors (001, Table 2's
    'with' against 'without')."""
    system = mac.load_system(EXAMPLE)
    off = dataclasses.replace(system, controller=dataclasses.replace(
        system.controller, options=dataclasses.replace(system.controller.options, coordinator=None)))
    params = scaled_params(system, {"left": -0.1, "right": 0.1})
    out, runs = {}, {}
    from mac.harness.simulate import scenario_reference
    for label, s in (("with", system), ("without", off)):
        ctrl = mac.compile(s, tmp_path / label, log=lambda m: None)
        q0 = np.array(s.simulation.q0)
        r = simulate(ctrl, s, scenario_reference(s, q0), q0, duration=2.5, params=params)
        out[label] = (r.max_relative_error(), r.max_relative_velocity_error())
        runs[label] = r
    # e_rel'' + k2 e_rel' + k1 e_rel = d_b - d_a without the coordinator, with + K_co [e, e']:
    # the disturbance (the parameter errors' share of each arm's acceleration) is that of the
    # same motion in both runs (the arms' paths differ by the mm of e_rel), so the coordinated
    # error is its free response from the start's e_rel(0) plus G = (s^2 + k2 s + k1) / (s^2 +
    # (k2 + K2) s + (k1 + K1)) applied to the uncoordinated run's forced part (its error less its
    # own free response): computed here (scipy.signal.lsim)
    from scipy.linalg import expm
    from scipy.signal import lsim

    c = system.controller
    co = design_channel(2, c.zeta, c.omega_n, c.options.coordinator)
    k1, k2 = co.k
    K1, K2 = co.lq_gain[0]
    A_wo, A_w = np.array([[0, 1], [-k1, -k2]]), np.array([[0, 1], [-k1 - K1, -k2 - K2]])
    wo, w = runs["without"], runs["with"]
    pos = wo.rel_positions[0]
    G = ([1.0, k2, k1], [1.0, k2 + K2, k1 + K1])
    pred, pred_v = [], []
    for j in pos:
        x0 = np.array([wo.rel[0, j], wo.rel_rate[0, j]])
        free_wo = np.array([expm(A_wo * t) @ x0 for t in wo.t])
        free_w = np.array([expm(A_w * t) @ x0 for t in wo.t])
        pred.append(free_w[:, 0] + lsim(G, wo.rel[:, j] - free_wo[:, 0], wo.t)[1])
        pred_v.append(free_w[:, 1] + lsim(G, wo.rel_rate[:, j] - free_wo[:, 1], wo.t)[1])
    pred, pred_v = np.array(pred).T, np.array(pred_v).T
    # the coordinated run is that prediction but for the disturbance's change with the motion
    # (the follower's path off by the cm of e_rel over the arm's 0.8 m reach: 2 % of the
    # forced response) and the 1 kHz hold against the design's fast pole: within 2 % of the
    # uncoordinated error; measured 3.1e-5 m (0.15 %) and 5.3e-4 m/s (0.7 %)
    assert np.abs(pred - w.rel[:, pos]).max() < 0.02 * np.abs(wo.rel[:, pos]).max()
    assert np.abs(pred_v - w.rel_rate[:, pos]).max() < 0.02 * np.abs(wo.rel_rate[:, pos]).max()
    # ... which cuts the largest relative errors (001, Table 2's 'with' against 'without'):
    # measured 9.8 against 21.6 mm (the start's 9.8 mm, which the coordinator's slow pole,
    # -1.05 /s, keeps longest) and 11.2 against 79.7 mm/s
    assert out["with"][0] < out["without"][0] and out["with"][1] < out["without"][1], out


# ----------------------------------------------------------------------------- follower: plan

#: the loop combinations of 001 Fig. 3 on the follower: (coordinator = loop 1, corrector = loop 3)
LOOPS = {"1": ({"q": 1000, "r": 0.01, "horizon": None}, None),
         "3": (None, {"q": 400, "r": 0.01, "horizon": None}),
         "1+3": ({"q": 1000, "r": 0.01, "horizon": None}, {"q": 400, "r": 0.01, "horizon": None}),
         "none": (None, None)}


@pytest.fixture(scope="module")
def plan_finite(tmp_path_factory):
    """follower: plan with loops 1 and 3 on finite horizons (all three tables different)."""
    doc = _doc(follower="plan", lq={"q": 100, "r": 0.01, "horizon": 3.0},
               coordinator={"q": 400, "r": 0.01, "horizon": 2.0}, corrector={"q": 900, "r": 0.02, "horizon": 1.5})
    system = _system(doc, "lf_plan_finite")
    return system, mac.compile(system, tmp_path_factory.mktemp("lfp") / "out", log=lambda m: None)


def test_the_plan_followers_step_is_fig_3s_law(plan_finite):
    """follower: plan (001 Fig. 3): v_a as measured mode's, and the follower's
    v_b = y_d'' - k e_b - K_3(t) e_b - K_co(t) e_rel with its own error e_b = z_b - [y_d + d, y_d']
    (the leader's references) and e_rel = z_b - z_a - d, written out here from feedback_x."""
    system, ctrl = plan_finite
    c = system.controller
    co = design_channel(2, c.zeta, c.omega_n, c.options.coordinator, lq_grid="log")
    c3 = design_channel(2, c.zeta, c.omega_n, c.options.corrector, lq_grid="log")
    la, fo = leader_rows(system)
    d = np.c_[c.options.offset, np.zeros(6)]

    def v_b(t, Z, ref, v_a):
        e_b = _wrapped(Z[fo] - ref[:, :2] - d)
        e_r = _wrapped(Z[fo] - Z[la] - d)
        return ref[:, 2] - e_b @ c3.k - e_b @ c3.gain_at(t) - e_r @ co.gain_at(t)

    # the same double-precision sums in another order: round-off of the largest terms
    worst = _step_error(system, ctrl, (0.0, 0.4, 1.2, 1.9, 2.7, 4.0), 5, v_b)
    assert worst < 1e-10, worst


def _plan_matrix(k, L, Kc, K3):
    """[e_rel, e_rel', e_a, e_a']' = A [...] of one channel, follower: plan (001 Fig. 3): the
    leader e_a'' = -(k + L) [e_a, e_a'] (PD and its LQ L); the follower's own error e_b = e_rel + e_a
    obeys e_b'' = -(k + K3) [e_b, e_b'] - Kc [e_rel, e_rel'], so
    e_rel'' = -(k + K3 + Kc) [e_rel, e_rel'] + (L - K3) [e_a, e_a']."""
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    A[1, :2] = -(k + K3 + Kc)
    A[1, 2:] = L - K3
    A[3, 2:] = -(k + L)
    return A


@pytest.mark.parametrize("loops", sorted(LOOPS))
def test_plan_followers_relative_error_follows_the_closed_form(tmp_path, loops):
    """follower: plan on the exact plant, the controller at every RK4 stage, each loop
    combination of Fig. 3 (1, 3, 1 + 3, none): the leader starts 1 cm / 0.02 rad off its
    quintic, the follower about 1 cm off its target, and per channel the relative error is the
    first entry of e^{At} [e_rel, e_rel', e_a, e_a'](0) with A of :func:`_plan_matrix` (the
    leader's error, which the follower does not see, drives it unless K3 = L)."""
    co, c3 = LOOPS[loops]
    system = _system(_doc(follower="plan", coordinator=co, corrector=c3), f"lf_plan_{loops.replace('+', '_')}")
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    r, delta = _exact_run(system, ctrl)
    c = system.controller
    lq = design_channel(2, c.zeta, c.omega_n, c.lq)
    k = lq.k
    gain = lambda block: np.zeros(2) if block is None else design_channel(2, c.zeta, c.omega_n, block).lq_gain[0]
    A = _plan_matrix(k, lq.lq_gain[0], gain(co), gain(c3))
    dt = r.t[1] - r.t[0]
    x0 = np.c_[r.rel[0], r.rel_rate[0], r.e[0], r.ed[0]]
    assert np.abs(r.rel[0, :3]).max() > 5e-3 and np.abs(r.e[0] + delta).max() < 1e-12
    closed = np.stack([[(expm(A * t) @ x)[0] for t in r.t] for x in x0], axis=1)
    rk4 = np.stack([rk4_response(A, x, dt, r.t) for x in x0], axis=1)
    scale = np.abs(x0[:, [0, 2]]).max()
    err = np.abs(r.rel - closed).max() / scale
    rk4_err = np.abs(rk4 - closed).max() / scale
    # as measured mode's test: the run is RK4's integration of the designed response (its
    # distance from e^{At} x0 is RK4's own error, computed), plus round-off and what RK4 does
    # to the plant's coordinates beyond the error's (1e-9 of the start's error, not derived)
    assert err < rk4_err + 1e-9, (err, rk4_err)
    if loops == "none":  # the follower's PD alone leaves the leader's LQ share in e_rel
        assert np.abs(r.rel).max() > 0.5 * scale
    assert set(r.status.tolist()) == {0}


def test_the_plan_followers_finite_tables_follow_their_riccati_response(plan_finite):
    """follower: plan with the three finite-horizon tables: the 4-state channel integrated here
    from the design's tables (k + L(t) on the leader, k + K3(t) + Kc(t) and L(t) - K3(t) on
    e_rel, :func:`_plan_matrix` at every t)."""
    system, ctrl = plan_finite
    r, _ = _exact_run(system, ctrl, duration=2.5)
    c = system.controller
    lq = design_channel(2, c.zeta, c.omega_n, c.lq, lq_grid="log")
    co = design_channel(2, c.zeta, c.omega_n, c.options.coordinator, lq_grid="log")
    c3 = design_channel(2, c.zeta, c.omega_n, c.options.corrector, lq_grid="log")
    f = lambda t, s: _plan_matrix(lq.k, lq.gain_at(t), co.gain_at(t), c3.gain_at(t)) @ s
    scale = max(np.abs(r.rel[0]).max(), np.abs(r.e[0]).max())
    worst = 0.0
    for i in range(6):
        x0 = [r.rel[0, i], r.rel_rate[0, i], r.e[0, i], r.ed[0, i]]
        sol = solve_ivp(f, (0, r.t[-1]), x0, t_eval=r.t, rtol=1e-11, atol=1e-14, max_step=2e-3)
        worst = max(worst, np.abs(sol.y[0] - r.rel[:, i]).max() / scale)
    # the tables' interpolation is the same in both (gain_at is the runtime's); left: RK4 at
    # 0.5 ms against solve_ivp's 1e-11 (the measured-mode test's bound)
    assert worst < 1e-6, worst


# ----------------------------------------------------------------------------- loop 2

PUSH = EXAMPLES / "two_ur5_lf_push.yaml"


@pytest.mark.parametrize("change, key, words", [
    (lambda d: d["task"].update(force={"left": ["y"], "right": ["y"]}), "task.force.left", "follower only"),
    (lambda d: d["sensors"].append({"arm": "left"}), "sensors[1].arm", "expected the follower"),
])
def test_force_feedback_is_at_the_followers_hand(change, key, words):
    doc = yaml.safe_load(PUSH.read_text())
    change(doc)
    with pytest.raises(DescribeError) as err:
        _system(doc, "push")
    assert err.value.key == key, err.value
    assert words in err.value.expected, err.value


def _contact_response(system, tmp_path, lq):
    """`system` compiled and run 1 s on the exact contact plant (RK4 at 0.5 ms, the controller
    at every stage), and the designed response e(t) / e(0) = [e^{A t}]_00 of the channel
    e'' = -(k + K_lq) [e, e'] with the LQ weights `lq` (its PD the file's, K_lq steady)."""
    from mac.harness.simulate import scenario_reference

    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    q0 = np.array(system.simulation.q0)
    r = simulate(ctrl, system, scenario_reference(system, q0), q0, duration=1.0, dt=5e-4, rate=None)
    c = system.controller
    K = design_channel(2, c.zeta, c.omega_n, lq)
    A = K.A_cl - np.outer([0.0, 1.0], K.lq_gain[0])
    return r, np.array([expm(A * t)[0, 0] for t in r.t])


def _assert_one_follower_follows(r, resp):
    """The follower started 3 N and 5 mm off (f(0) = -3 N, e_rel,x(0) = 5 mm, q0 to 6 digits):
    its force error and relative x error are e(0) resp(t) within 1e-6 of the start (RK4 at
    0.5 ms on the slowest pole and round-off), the leader on its quintic, status 0 throughout."""
    f = r.force_errors()[:, 0]
    assert abs(f[0] + 3.0) < 1e-2 and abs(r.rel[0, 0] - 0.005) < 1e-6
    assert np.abs(f - f[0] * resp).max() / 3.0 < 1e-6, np.abs(f - f[0] * resp).max()
    assert np.abs(r.rel[:, 0] - r.rel[0, 0] * resp).max() / 0.005 < 1e-6
    assert r.max_position_error() < 1e-6 and set(r.status.tolist()) == {0}


def test_coordinator_with_force_feedback_follows_its_designed_response(tmp_path):
    """001 Fig. 3 loops 1 and 2 on the exact contact plant, the controller at every RK4 stage:
    the follower pushes on the face of the box the leader holds; started 3 N and 5 mm off its
    targets, its force error and relative x error follow the coordinated response, while the
    leader moves the box along its quintic."""
    doc = yaml.safe_load(PUSH.read_text())
    doc["controller"]["offset"][0] = -0.005      # the follower's target 5 mm behind its start
    doc["controller"]["offset"][1] = -12.0       # 12 N instead of the 15 N it starts with
    system = _system(doc, "push")
    _assert_one_follower_follows(*_contact_response(system, tmp_path, system.controller.options.coordinator))


@pytest.mark.parametrize("loops", ["1+2", "3+2"])
def test_plan_follower_with_force_feedback_follows_its_designed_response(tmp_path, loops):
    """follower: plan with loop 2 (001 Fig. 3's two named combinations: the optimal
    coordinator with force feedback, 1 + 2, and the follower's optimal error corrector with
    force feedback, 3 + 2) on the exact contact plant: started 3 N and 5 mm off, the force error
    follows e'' = -(k + K) [e, e'] with loop 3's gains K where it is on, loop 1's otherwise, and
    the relative x error, the leader being on its plan (e_a = 0), e_rel'' = -(k + K3 + Kc) [e, e']."""
    doc = yaml.safe_load(PUSH.read_text())
    doc["controller"]["offset"][0] = -0.005
    doc["controller"]["offset"][1] = -12.0
    doc["controller"]["follower"] = "plan"
    weights = {"q": 1000, "r": 0.01, "horizon": None}
    if loops == "3+2":
        doc["controller"]["coordinator"] = None
        doc["controller"]["corrector"] = {"q": 400, "r": 0.01, "horizon": None}
    system = _system(doc, "push_plan")
    _assert_one_follower_follows(*_contact_response(
        system, tmp_path, weights if loops == "1+2" else system.controller.options.corrector))


def _push_three(follower: str, name: str):
    """examples/two_ur5_lf_push.yaml with a third UR5 0.8 m beyond the right one in the same
    joint angles, pressing on a fixed wall (normal -y, stiffness 10 kN/m, 1.5 mm into it: 15 N)
    behind its tool: two followers with force feedback (loop 2), one on the face of the box the
    leader holds (the two arms one decoupling block), one on the world.  Their own offsets:
    right 5 mm behind its start and 12 N (3 N off), third 4 mm ahead and 10 N (5 N off)."""
    doc = yaml.safe_load(PUSH.read_text())
    doc["controller"]["follower"] = follower
    doc["controller"]["offset"] = [-0.005, -12.0, 0, 0, 0, -np.pi, 0.004, -10.0, 0, 0, 0, -np.pi]
    third = copy.deepcopy(doc["arms"][1])
    third["name"] = "third"
    third["base"] = {"xyz": [0, -1.4, 0], "rpy": [0, 0, np.pi / 2]}
    doc["arms"].append(third)
    doc["simulate"]["q0"] = doc["simulate"]["q0"] + doc["simulate"]["q0"][6:]
    # the third tool's position from Pinocchio: the wall 1.5 mm behind it, along -y
    bare = copy.deepcopy(doc)
    bare["controller"]["offset"] = bare["controller"]["offset"][:6]
    tip = PinocchioSystem(_system(bare, f"{name}_bare")).arms[2].tip_pose(np.array(doc["simulate"]["q0"][12:]))
    doc["task"]["force"]["third"] = ["y"]
    doc["environment"].append({"arm": "third", "surface": {"point": (tip[:3, 3] - [0, 0.0015, 0]).tolist(),
                                                           "normal": [0, -1, 0]},
                               "stiffness": 10000, "damping": 30})
    doc["sensors"].append({"arm": "third", "frame": "tool0"})
    return _system(doc, name)


@pytest.mark.parametrize("follower", ["measured", "plan"])
def test_two_followers_with_force_feedback_follow_their_designed_response(tmp_path, follower):
    """001 Fig. 3 loops 1 and 2 for two followers of one leader on the exact contact plant, the
    controller at every RK4 stage: each follower's force error and relative x error follow the
    coordinator's closed form e^{A t} e(0) from their own start (3 N and 5 mm, 5 N and 4 mm),
    as the one-follower test above (with follower: plan the leader is on its plan, e_a = 0, so
    the closed form is the same: loop 1's gains, no loop 3)."""
    system = _push_three(follower, f"push3_{follower}")
    r, resp = _contact_response(system, tmp_path, system.controller.options.coordinator)
    f = r.force_errors()
    assert f.shape[1] == 2 and r.rel.shape[1] == 12
    # q0 to 6 digits (the closure's), the wall placed from the same q0
    np.testing.assert_allclose(f[0], [-3.0, -5.0], atol=1e-2)
    np.testing.assert_allclose(r.rel[0, [0, 6]], [0.005, -0.004], atol=1e-6)
    # the one-follower test's bounds: RK4 at 0.5 ms on the slowest pole and round-off
    for j, (f0, x0) in enumerate(((3.0, 0.005), (5.0, 0.004))):
        assert np.abs(f[:, j] - f[0, j] * resp).max() / f0 < 1e-6, (j, np.abs(f[:, j] - f[0, j] * resp).max())
        assert np.abs(r.rel[:, 6 * j] - r.rel[0, 6 * j] * resp).max() / x0 < 1e-6, j
    assert r.max_position_error() < 1e-6 and set(r.status.tolist()) == {0}


# ----------------------------------------------------------------------------- several followers

def _three(follower: str, name: str):
    """The example with a third UR5 0.8 m beyond the right one: two followers of the left arm,
    each with its own offset (file order: right's, then third's)."""
    doc = _doc(follower=follower, offset=[0, -0.8, 0, 0, 0, 0, 0, -1.6, 0, 0, 0, 0])
    third = copy.deepcopy(doc["arms"][1])
    third["name"], third["base"] = "third", {"xyz": [0, -1.2, 0]}
    doc["arms"].append(third)
    doc["simulate"]["q0"] = doc["simulate"]["q0"] + [0.29, -1.19, 1.52, -0.79, 1.21, 0.38]
    return _system(doc, name)


def test_one_offset_serves_every_follower_and_bad_lengths_are_refused():
    doc = _doc()
    third = copy.deepcopy(doc["arms"][1])
    third["name"], third["base"] = "third", {"xyz": [0, -1.2, 0]}
    doc["arms"].append(third)
    doc["simulate"]["q0"] = doc["simulate"]["q0"] + [0.29, -1.19, 1.52, -0.79, 1.21, 0.38]
    s = _system(doc, "lf3_one")
    assert np.array_equal(s.controller.options.offset, np.tile([0, -0.8, 0, 0, 0, 0], 2))
    doc["controller"]["offset"] = [0, 1, 0, 0, 0, 0, 0, 1]
    with pytest.raises(DescribeError) as err:
        _system(doc, "lf3_bad")
    assert err.value.key == "controller.offset" and "6 or 12" in err.value.expected, err.value
    doc["arms"] = doc["arms"][:1]
    with pytest.raises(DescribeError) as err:
        _system(doc, "lf1")
    assert err.value.key == "arms" and "two arms or more" in err.value.expected


@pytest.mark.parametrize("follower", ["measured", "plan"])
def test_two_followers_of_one_leader_follow_their_closed_forms(tmp_path, follower):
    """Three UR5, the left one leading, the right and the third following with their own
    offsets (001 Fig. 3 for each follower), on the exact plant: the step is the law written out
    here for both followers, and every follower's relative error follows its own closed form,
    measured e^{A_co t} e_rel(0) (eq. 29-31), plan the 4-state channel of :func:`_plan_matrix`."""
    system = _three(follower, f"lf3_{follower}")
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    c = system.controller
    assert (ctrl.ny, ctrl.nv, ctrl.leader) == (6, 18, "left")
    lq = design_channel(2, c.zeta, c.omega_n, c.lq)
    co = design_channel(2, c.zeta, c.omega_n, c.options.coordinator)
    d = np.array([0, -0.8, 0, 0, 0, 0, 0, -1.6, 0, 0, 0, 0]).reshape(2, 6)
    # the step: x random, the references random
    rng = np.random.default_rng(11)
    q0 = np.array(system.simulation.q0)
    x = np.r_[q0 + rng.uniform(-0.1, 0.1, 18), rng.uniform(-1, 1, 18)]
    ref = rng.uniform(-1, 1, (6, 3))
    alpha, beta, z = ctrl.feedback_x(x)
    Z = z.reshape(18, 2)
    angle = np.array([0, 0, 0, 1, 1, 1], bool)
    e_a = Z[:6] - ref[:, :2]
    e_a[:, 0] = wrap_angles(e_a[:, 0], angle)
    v = np.zeros(18)
    v[:6] = ref[:, 2] - e_a @ lq.k - e_a @ lq.lq_gain[0]
    for j in range(2):
        rows = slice(6 * (j + 1), 6 * (j + 2))
        e_r = Z[rows] - Z[:6] - np.c_[d[j], np.zeros(6)]
        e_r[:, 0] = wrap_angles(e_r[:, 0], angle)
        if follower == "measured":
            v[rows] = v[:6] - e_r @ co.k - e_r @ co.lq_gain[0]
        else:
            e_b = Z[rows] - ref[:, :2] - np.c_[d[j], np.zeros(6)]
            e_b[:, 0] = wrap_angles(e_b[:, 0], angle)
            v[rows] = ref[:, 2] - e_b @ co.k - e_r @ co.lq_gain[0]
    u = ctrl.step_x(1.0, x, ref)
    expected = alpha + beta @ v
    assert np.abs(u - expected).max() / np.abs(expected).max() < 1e-10  # round-off, as above
    # the closed loop
    r, delta = _exact_run(system, ctrl)
    assert r.rel.shape[1] == 12 and r.rel_positions.tolist() == [[0, 1, 2], [6, 7, 8]]
    dt = r.t[1] - r.t[0]
    if follower == "measured":
        A = co.A_cl - np.outer([0.0, 1.0], co.lq_gain[0])
        x0 = np.c_[r.rel[0], r.rel_rate[0]]
    else:
        A = _plan_matrix(lq.k, lq.lq_gain[0], co.lq_gain[0], np.zeros(2))
        x0 = np.c_[r.rel[0], r.rel_rate[0], np.tile(r.e[0], 2), np.tile(r.ed[0], 2)]
    closed = np.stack([[(expm(A * t) @ s)[0] for t in r.t] for s in x0], axis=1)
    rk4 = np.stack([rk4_response(A, s, dt, r.t) for s in x0], axis=1)
    scale = max(np.abs(r.rel[0]).max(), np.abs(r.e[0]).max())
    assert np.abs(r.rel[0, 6:9]).max() > 5e-3  # the third arm starts off its target too
    # as the two-arm tests: RK4's own error of the designed response, plus 1e-9 (not derived)
    err, rk4_err = np.abs(r.rel - closed).max() / scale, np.abs(rk4 - closed).max() / scale
    assert err < rk4_err + 1e-9, (err, rk4_err)
    assert set(r.status.tolist()) == {0}


def test_the_three_arm_examples_offsets_are_its_tips_relative_poses():
    """examples/three_ur5_leader_follower.yaml: with every arm at the leader's joints (the IK
    solution of the layout, the same for all three by symmetry) each follower's tip is at the
    leader's plus its offset (e_rel = 0, angles wrapped), from Pinocchio's forward kinematics;
    the tips at radius 0.2 m around [0, 0, 0.35], pointing down.  The 6 digits of q0 (5e-7
    rad per joint) move a tip by at most 6 columns of |J| <= 0.95 m (the UR5's reach) or 1
    (an angular column): 3e-6 m and rad."""
    system = mac.load_system(EXAMPLES / "three_ur5_leader_follower.yaml")
    q = np.tile(np.array(system.simulation.q0)[:6], 3)
    y = PinocchioSystem(system).output(q).reshape(3, 6)
    d = system.controller.options.offset.reshape(2, 6)
    angle = np.array([0, 0, 0, 1, 1, 1], bool)
    for j in (1, 2):
        np.testing.assert_allclose(wrap_angles(y[j] - y[0] - d[j - 1], angle), 0.0, atol=3e-6)
    np.testing.assert_allclose(np.hypot(y[:, 0], y[:, 1]), 0.2, atol=3e-6)
    np.testing.assert_allclose(y[:, 2], 0.35, atol=3e-6)
    np.testing.assert_allclose(np.abs(wrap_angles(y[:, 3:] - [0, 0, np.pi], angle[3:]))[:, 1:], 0.0, atol=3e-6)


# ----------------------------------------------------------------------------- the loops' table

def _modes_script():
    """benchmarks/leader_follower.py (benchmarks/ is not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("lf_bench", EXAMPLES.parent / "benchmarks" / "leader_follower.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # (its dataclass looks its module up there)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_the_modes_table_is_a_direct_simulation_of_the_law(tmp_path, capsys):
    """``benchmarks/leader_follower.py --modes`` on one row (the UR5 pair, plan follower, loops
    1 + 3, leader -10 % / follower +10 %, 0.6 s) prints the numbers of mac.harness.simulate's
    run of the same system written here from the example: the follower on the plan, the
    example's coordinator, a corrector with the leader's LQ weights, both arms in the
    leader's joints (on target), 1 kHz."""
    _modes_script().main(["--modes", "--systems", "pair", "--followers", "plan", "--loops", "1+3",
                          "--errors=-0.1,0.1", "--duration", "0.6"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 3 and lines[0].startswith("link masses and inertias: leader -10%, followers +10%")
    cells = [c.strip() for c in lines[2].split("|")]
    assert cells[:3] == ["two UR5", "plan", "1+3"], cells
    doc = _doc(follower="plan", corrector={"q": 1000, "r": 0.01, "horizon": None})
    system = _system(doc, "lf_modes")
    ctrl = mac.compile(system, tmp_path / "direct", log=lambda m: None)
    from mac.harness.simulate import scenario_reference
    q0 = np.tile(np.array(system.simulation.q0)[:6], 2)
    r = simulate(ctrl, system, scenario_reference(system, q0), q0, duration=0.6, dt=1e-3, rate=1000.0,
                 params=scaled_params(system, {"left": -0.1, "right": 0.1}))
    # the same C step on the same plant from the same start: the same floating-point operations,
    # so the printed 3 digits are equal (the table cannot drift from the law)
    want = [f"{1e3 * r.max_relative_error():.3g}", f"{1e3 * r.max_relative_velocity_error():.3g}",
            f"{1e3 * r.max_position_error():.3g}", "-", f"0 on all {len(r.t)} ticks"]
    assert cells[3:] == want, (cells, want)
    assert set(r.status.tolist()) == {0} and len(r.t) == 601
    # and they are the parameter errors' (not round-off): the leader's own 10 % error moves it
    # by mm within 0.6 s; the relative error is of the same order (loop 3 has the leader's gains)
    assert 1e-4 < r.max_position_error() < 1e-2 and 1e-5 < r.max_relative_error() < 1e-2
