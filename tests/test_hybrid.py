"""Hybrid position/force control (001 eq. 17-19): the contact keys, the law against the contact
plant (compiles C), exactness, a slide with a wrong stiffness and sensor noise, making and
breaking contact, and the step's sensor input."""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.linalg import expm

import mac
from mac.describe import DescribeError, system_from_dict
from mac.design import QuinticMove, design_channel
from mac.harness.plants import ContactPlant, make_plant
from mac.harness.simulate import simulate

from conftest import EXAMPLES
from ref_zoh import error_system, hold_bounds_arms
from rk4_order import rk4_response

UR5_DOWN = np.array([0, -1.57, 1.57, -1.57, -1.57, 0])          # tool0 pointing down
PUMA_Q0 = np.array([0.1, np.pi / 4, np.pi, 0.2, np.pi / 4, 0.3])
K = 20000.0   # N/m: the table's stiffness in examples/ur5_hybrid.yaml


def _ur5_doc(**over) -> dict:
    doc = yaml.safe_load((EXAMPLES / "ur5_hybrid.yaml").read_text())
    doc.pop("simulate")
    doc.update(over)
    return doc


def _system(doc: dict, name: str = "hyb"):
    doc = copy.deepcopy(doc)
    doc["name"] = name
    return system_from_dict(doc, EXAMPLES / f"{name}.yaml")


def _surface_at(doc: dict, q0, depth: float, normal=(0, 0, 1)) -> dict:
    """`doc` with its arm's plane through the tip at q0, pushed in by `depth` along the normal
    (the tip then starts `depth` m inside the surface: negative depth is above it)."""
    plain = copy.deepcopy(doc)
    plain.pop("environment"), plain.pop("sensors"), plain["task"].pop("force")
    p = mac.build_model(_system(plain, "plain")).tip_pose(np.asarray(q0, float))[:3, 3]
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    doc = copy.deepcopy(doc)
    doc["environment"][0]["surface"] = {"point": (p + depth * n).tolist(), "normal": list(normal)}
    return doc


def _lq_response(system, e0, t):
    """e(t) of the designed channel e'' + k2 e' + k1 e = -K_lq [e, e'] from [e0, 0]."""
    A = error_system(system)
    return np.array([(expm(A * tk) @ np.array([e0, 0.0]))[0] for tk in t])


# ----------------------------------------------------------------------------- the file

@pytest.mark.parametrize("change, key, words", [
    (lambda d: d.pop("environment"), "environment", "missing an entry for arm 'arm'"),
    (lambda d: d.pop("sensors"), "sensors", "missing a sensor on arm 'arm'"),
    (lambda d: d["task"].update(force=["mz"]), "task.force[0]", "no moment"),
    (lambda d: d["task"].update(force={"arm": ["x", "y"]}), "task.force.arm", "at most one force axis"),
    (lambda d: d["task"].update(force={"left": ["z"]}), "task.force.left", "name of an arm"),
    (lambda d: d["environment"][0]["surface"].update(held_by="arm"), "environment[0].surface.held_by", "another arm"),
    (lambda d: d["task"].update(force=["x", "z"]), "task.force", "at most one force axis"),
    (lambda d: d["environment"][0]["surface"].update(normal=[1, 0, 0]),
     "environment[0].surface.normal", "component along the force axis z"),
    (lambda d: d["environment"][0]["surface"].update(normal=[0, 0, 0]),
     "environment[0].surface.normal", "non-zero normal"),
    (lambda d: d["environment"][0].update(stiffness=-1), "environment[0].stiffness", "(0, 1e9] N/m"),
    (lambda d: d["environment"][0].update(arm="left"), "environment[0].arm", "name of an arm"),
    (lambda d: d["sensors"].append({"arm": "arm"}), "sensors[1].arm", "listed twice"),
    (lambda d: d["sensors"][0].update(frame="shoulder_link"), "sensors[0].frame",
     "not fixed to the last link"),
    (lambda d: d["sensors"][0].update(frame="tool9"), "sensors[0].frame", "not in"),
    (lambda d: d["arms"][0].update(joint_stiffness=1e4, motors={"gear": 50, "rotor_inertia": 1e-4}),
     "task.force", "torque-driven"),
])
def test_bad_contact_keys_are_refused_by_name(change, key, words):
    doc = _ur5_doc()
    change(doc)
    with pytest.raises(DescribeError) as err:
        _system(doc)
    assert err.value.key == key, err.value
    assert words in err.value.expected, err.value


def test_the_sensor_frame_is_tool0_on_the_last_link():
    """sensors[].frame tool0 of the UR5: its placement in the last joint frame is Pinocchio's
    (the tip frame here, so the offset to the tip is the identity)."""
    from mac.laws.hybrid.law import sensor_offset
    s = _system(_ur5_doc())
    assert np.allclose(sensor_offset(s, "arm"), np.eye(4), atol=1e-12)
    assert s.task.force == (("arm", "z"),) and s.contact("arm").stiffness == K


def test_files_without_contact_keep_their_digest():
    """The new keys enter the digest only where present (the golden code stays valid)."""
    s = mac.load_system(EXAMPLES / "ur5.yaml")
    doc = yaml.safe_load((EXAMPLES / "ur5.yaml").read_text())
    doc["environment"], doc["sensors"], doc["task"]["force"] = [], [], []
    assert system_from_dict(doc, EXAMPLES / "ur5.yaml").digest == s.digest


# ----------------------------------------------------------------------------- the law

@pytest.fixture(scope="module")
def built(tmp_path_factory):
    cache = {}

    def get(key, doc):
        if key not in cache:
            s = _system(doc, key)
            cache[key] = (s, mac.compile(s, tmp_path_factory.mktemp(key), log=lambda m: None))
        return cache[key]
    return get


def _ur5_case(depth=0.5e-3, lq=False):
    # a 5 cm tool beyond tool0, the sensor at tool0: the wrench's moment arm is exercised
    doc = _ur5_doc()
    doc["arms"][0]["tool"] = {"xyz": [0, 0, 0.05]}
    if not lq:
        doc["controller"]["lq"] = None
    return _surface_at(doc, UR5_DOWN, depth), UR5_DOWN


def _puma_case(depth=0.5e-3, lq=False):
    # a DH arm, the sensor at its tip, a tilted table (n_z = 0.95): fz = n_z k d
    doc = {"name": "p", "arms": [{"name": "arm", "dh": "puma560"}],
           "task": {"orientation": "zyx", "force": ["z"]},
           "environment": [{"arm": "arm", "surface": {"point": [0, 0, 0], "normal": [0, 0, 1]},
                            "stiffness": 1e4, "damping": 20}],
           "sensors": [{"arm": "arm", "frame": "tip"}],
           "controller": {"poles": {"zeta": 1.0, "omega_n": 10.0}, "lq": {"q": 100, "r": 0.01} if lq else None}}
    return _surface_at(doc, PUMA_Q0, depth, normal=(0.3, 0.0, 0.95)), PUMA_Q0


@pytest.mark.parametrize("case, lq", [("ur5", False), ("puma560", False), ("ur5", True)])
@pytest.mark.exactness("hybrid")
def test_errors_follow_the_designed_response_in_contact(built, case, lq):
    """Exact plant and stiffness, the controller at every RK4 stage, in contact from the start:
    the force error and the pose errors follow e'' + k2 e' + k1 e = -K_lq [e, e'] from their
    initial offsets, to RK4 tolerance (the force's rate starts at 0, as the pose's)."""
    doc, q0 = (_ur5_case if case == "ur5" else _puma_case)(lq=lq)
    s, ctrl = built(f"{case}_{lq}", doc)
    plant = make_plant(s)
    y0 = plant.measure(q0, np.zeros(6))[0]
    assert 4.0 < y0[2] < 10.5                      # n_z k d at 0.5 mm: it presses
    delta = np.array([0.01, -0.008, 3.0, 0.02, -0.015, 0.01])  # m, N, rad
    yd = y0 + delta
    r = simulate(ctrl, s, QuinticMove(yd, yd, 0, 1), q0, duration=1.0, dt=1e-3, rate=None)
    # the designed response as RK4 at 1 ms integrates it (the law linearizes exactly at every
    # stage): its distance from e^{At} e0 is the integrator's error, computed, not guessed
    # (9.7e-11 of e0 with the double pole at -10/s, 4.9e-9 with LQ's -101/s)
    rk4 = np.array([rk4_response(error_system(s), [-d, 0.0], 1e-3, r.t) for d in delta]).T
    # what is left is round-off: at most one rounding (eps) per step of states up to pi (rad,
    # m) over N = 1000 steps, N eps pi / |e0| for the pose; the force reads k d, so N eps k
    # (1 m) / |e0| (k = 1e4 N/m); measured 2.6e-11 / 1.1e-10 of the force (bound 7.4e-10),
    # 2e-11 of the pose (bound 7e-11 to 8.7e-11)
    off = np.abs(r.e - rk4).max(axis=0) / np.abs(delta)
    bound = 1000 * np.finfo(float).eps * np.where(np.arange(6) == 2, 1e4, np.pi) / np.abs(delta)
    assert np.all(off < bound), (off, bound)
    assert set(r.status.tolist()) == {0}                   # in contact all along, nothing damped
    assert r.wrench[:, 2].min() > 1.0                      # ... and it never let go


def _slide(ctrl, s, q0, *, stiffness, noise, seed=1):
    """Press 15 N and slide 10 cm along y in 2 s (from 0.5 s), 3.5 s at 1 kHz."""
    y0 = make_plant(s).measure(q0, np.zeros(6))[0]
    y0[2] = 15.0
    y1 = y0.copy()
    y1[1] += 0.10
    return simulate(ctrl, s, QuinticMove(y0, y1, 0.5, 2.5), q0, duration=3.5, dt=1e-3, rate=1000.0,
                    environment={"arm": {"stiffness": stiffness}}, sensor_noise=noise, seed=seed)


NOISE = [0.2] * 3 + [0.005] * 3   # N, N m: a wrist sensor's white noise per reading


#: measured with _slide below without noise, lq off / on: the force error's mean over the last
#: 0.5 s (the LQ weights of the example overdamp the channel: its slow pole of about 1.4 /s is
#: still decaying there).  Not derived: the free response of the channel model from the state at
#: the slide's end gives 0.020 / 0.148 N with LQ against the measured 0.015 / 0.20 N (tables 30 %
#: stiffer / softer), and 7e-7 / 2.6e-6 N without against 3e-7 / 3e-5 N: the contact damper's
#: b d' in the reading is outside that model
SLIDE = {False: {"steady": 3e-5}, True: {"steady": 0.20}}


def _noise_std(system, plant, r, scale, ks=(1000, 1500, 2000)):
    """The standard deviations of the x, y and force errors that the sensors' white noise
    (NOISE, one draw per tick) leaves in the sampled loop, the largest over the records `ks`:
    the law cancels the reading through J_s' (the noise n acts as a torque -J_s' n) and feeds
    the force row's reading back (v_f -= (k1 + K1) n_z).  Each row's error obeys e'' = g u with
    u = -K [e, e'] + w held over the tick (g = k_plant / k on the force row: the table's wrong
    stiffness scales its loop; 1 on the pose's), w = beta (-J_s' n) - g (k1 + K1) n_z with beta
    the plant's d y'' / d tau (tests/ref_zoh.py); the variance from the discrete Lyapunov
    equation of that sampled loop (scipy)."""
    import pinocchio as pin
    from scipy.linalg import solve_discrete_lyapunov

    from ref_zoh import error_system, output_gain

    K_fb, dt, sigma = -error_system(system)[1], r.t[1] - r.t[0], np.array(NOISE)
    Phi, Gam = np.array([[1.0, dt], [0.0, 1.0]]), np.array([[dt * dt / 2], [dt]])
    a, fid = plant.arms[0], plant.sensor_frames[0]
    out = np.zeros(3)
    for k in ks:
        q, qd = r.q[k], r.qd[k]
        J = pin.computeFrameJacobian(a.model, a.data, a.pin_q(q), fid, pin.LOCAL_WORLD_ALIGNED)
        Js = np.vstack([a.world.rotation @ J[:3], a.world.rotation @ J[3:]])
        W = -output_gain(plant, q, qd, r.tau[k]) @ Js.T
        for row in range(3):
            g = scale if row == 2 else 1.0
            w = W[row].copy()
            if row == 2:
                w[2] -= g * K_fb[0]
            X = solve_discrete_lyapunov(Phi - g * Gam @ K_fb[None, :], Gam @ Gam.T * np.sum((w * sigma) ** 2))
            out[row] = max(out[row], np.sqrt(X[0, 0]))
    return out


@pytest.mark.parametrize("lq", [False, True])
def test_a_ur5_slides_10_cm_pressing_15_n_with_a_wrong_stiffness(built, lq):
    """The table 30 % stiffer and 30 % softer than the controller's 20 kN/m, 0.2 N / 5 mN m of
    sensor noise: the slide stays on its line, and the noise's share of the errors is what the
    sampled loop makes of the readings' noise (_noise_std, docs/laws/hybrid.md, "Numbers").
    Without noise the measured force in the force error leaves no steady offset: the stiffness
    error only moves the channel's poles."""
    doc = _surface_at(_ur5_doc(**({} if lq else {"controller": {"poles": {"zeta": 1.0, "omega_n": 10.0},
                                                                "lq": None}})),
                      UR5_DOWN, 15 / K)
    s, ctrl = built(f"slide_{lq}", doc)
    b = SLIDE[lq]
    for scale in (1.3, 0.7):
        r = _slide(ctrl, s, UR5_DOWN, stiffness=scale * K, noise=NOISE)
        quiet = _slide(ctrl, s, UR5_DOWN, stiffness=scale * K, noise=0.0)
        P = _noise_std(s, ContactPlant(s, environment={"arm": {"stiffness": scale * K}}), r, scale)
        after = r.t >= 1.0
        noise = (r.e - quiet.e)[after, :3]
        # the noise's share (the run less the same run without noise): its rms within 1.5 P (an
        # rms over ~25 of the loop's correlation times, 0.1 s: +-14 %, and the model leaves out
        # the damper's b d' in the reading), its largest within 4 P (a Gaussian's largest of ~25
        # independent values passes 4 sigma with probability 2e-3); P = 1.3e-5 / 5e-6 m (x), 2.8e-5
        # / 1e-5 m (y), 0.58 / 0.21 N (lq off / on); measured rms 0.56 to 1.25 P, largest 1.3 to 2.5 P
        rms = np.sqrt(np.mean(noise ** 2, axis=0))
        assert np.all(rms < 1.5 * P) and np.all(np.abs(noise).max(axis=0) < 4 * P), (scale, rms / P,
                                                                                   np.abs(noise).max(axis=0) / P)
        # the totals, the run without noise plus that share (an rms's triangle inequality)
        fe, fq = r.e[after, 2], quiet.e[after, 2]
        assert np.sqrt(np.mean(fe ** 2)) < np.sqrt(np.mean(fq ** 2)) + 1.5 * P[2], (scale, np.sqrt(np.mean(fe ** 2)))
        assert np.abs(fe).max() < np.abs(fq).max() + 4 * P[2], (scale, np.abs(fe).max())
        pos, pos_q = np.linalg.norm(r.e[:, :2], axis=1), np.linalg.norm(quiet.e[:, :2], axis=1)
        assert pos.max() < pos_q.max() + 4 * np.linalg.norm(P[:2]), pos.max()   # off the line, m
        assert abs(r.y[-1, 1] - r.y[0, 1] - 0.10) < 1e-4           # the 10 cm were slid
        assert set(r.status.tolist()) == {0}
        assert r.wrench[:, 2].min() > 5.0                           # pressing all along
        steady = np.abs(quiet.e[quiet.t >= 3.0, 2]).mean()
        assert steady < 1.5 * b["steady"], (scale, steady)


def test_make_and_break_contact(built):
    """From 2 cm above the table: down, touch, press 10 N, lift back to 2 cm.  A negative force
    reference is a hover height (-f_d / (n_z k) above the surface, the approach branch); the
    status says NO_CONTACT exactly while the sensor reads none, and the torque changes per tick
    through touch-down and lift-off by no more than the contact's force does through J'."""
    doc, q0 = _ur5_case(depth=-0.02, lq=False)
    doc["controller"]["lq"] = None
    s, ctrl = built("touch", doc)
    plant = make_plant(s)
    y0 = plant.measure(q0, np.zeros(6))[0]
    assert y0[2] == pytest.approx(-0.02 * K)   # k times the height: the hover reference
    hover, press = y0.copy(), y0.copy()
    hover[2], press[2] = -0.02 * K, 10.0
    down, up = QuinticMove(hover, press, 0.2, 1.2), QuinticMove(press, hover, 2.0, 3.0)
    ref = lambda t: down(t) if t < 1.6 else up(t)
    r = simulate(ctrl, s, ref, q0, duration=3.5, dt=1e-3, rate=1000.0)
    touching = r.wrench[:, 2] > s.contact("arm").contact_threshold
    free = (r.status & 64) != 0
    # the status is the previous tick's reading at the sample (the sensor lags by the ZOH)
    assert np.count_nonzero(free[1:] != ~touching[:-1]) <= 2
    assert touching.any() and free[:150].all() and free[-100:].all()
    on = np.flatnonzero(touching)
    assert r.t[on[0]] < 1.2 and r.t[on[-1]] > 2.0
    # touch-down leaves a force error of about 0.9 N (the 1 N contact threshold: the sensor
    # takes over from the distance at 1 N), decaying with the channel's poles before the lift
    hold = (r.t > 1.1) & (r.t < 2.0)
    assert np.abs(r.e[hold, 2]).max() < 1.5, np.abs(r.e[hold, 2]).max()
    assert np.abs(r.e[(r.t > 1.95) & (r.t < 2.0), 2]).max() < 0.05
    assert np.abs(r.wrench[(r.t > 1.95) & (r.t < 2.0), 2] - 10).max() < 0.05
    # back at the hover height: 2 cm above the table (k d = -400 N), to 5 um
    assert np.abs(r.e[r.t >= 3.3, 2]).max() < 0.1
    tip_z = np.array([plant.contact_force(0, q, qd)[2][2] for q, qd in zip(r.q[-5:], r.qd[-5:])])
    assert np.allclose(tip_z, s.contact("arm").point[2] + 0.02, atol=1e-5)
    # the torque's change per tick: the law cancels the measured wrench (J' f), so at the
    # contact's onset the damper's b d' appears within one tick and in contact the spring's k d
    # grows by k d' dt per tick: |J' n| (b + k dt) max |d'| (d' the penetration rate within a
    # tick of the surface or in it): bound 0.33 N m; measured 0.18 N m at touch-down (the free
    # approach's own change per tick 1.9e-3 N m, inside that margin)
    ct, dt = s.contact("arm"), r.t[1] - r.t[0]
    near = [c for c in (plant.contact_force(0, q, qd) for q, qd in zip(r.q, r.qd)) if c[4] > -abs(c[5]) * dt]
    share = (max(np.linalg.norm(c[3][:3].T @ ct.normal) for c in near) * (ct.damping + ct.stiffness * dt)
             * max(abs(c[5]) for c in near))
    dtau = np.abs(np.diff(r.tau, axis=0)).max()
    assert dtau < share, (dtau, share)
    assert np.abs(r.e[:, [0, 1, 3, 4, 5]]).max() < 1e-4      # the pose held throughout


def test_a_non_finite_sensor_reads_the_contact_model(built):
    """NaN in one sensor value: status NONFINITE_INPUT without HELD, and the torque is the one
    for the contact model's wrench at that state (the exact plant's wrench, with the table
    where the model has it); None raises; feedback_x uses the model's wrench too."""
    doc, q0 = _ur5_case()
    s, ctrl = built("ur5_False", doc)
    plant = make_plant(s)
    qd = np.array([0.01, -0.02, 0.03, 0.0, 0.01, -0.01])
    x = np.r_[q0, qd]
    y0 = plant.measure(q0, qd)[0]
    ref = np.c_[y0 + 0.01, np.zeros(6), np.zeros(6)]
    good = ctrl.step_x(0.0, x, ref, plant.wrench(q0, qd))
    assert ctrl.last_status == 0
    bad = plant.wrench(q0, qd)
    bad[4] = np.nan
    u = ctrl.step_x(0.0, x, ref, bad)
    assert ctrl.last_status == 2
    assert np.allclose(u, good, rtol=1e-10, atol=1e-10)
    with pytest.raises(ValueError, match="meas"):
        ctrl.step_x(0.0, x, ref)
    with pytest.raises(TypeError, match="step_x"):
        ctrl.step(0.0, q0, qd, y0, np.zeros(6), np.zeros(6))
    alpha, beta, z = ctrl.feedback_x(x)
    v = np.zeros(6)
    assert np.allclose(alpha, ctrl.step_x(0.0, x, np.c_[z[0::2], z[1::2], v], plant.wrench(q0, qd)),
                       rtol=1e-9, atol=1e-9)


def test_the_measured_wrench_cancels_in_the_dynamics(built):
    """With zero error the step commands y'' = v on the plant whatever wrench the sensor
    reads (it is cancelled through J_s' F): checked with Pinocchio's forward dynamics under
    that wrench at the sensor frame, at random states."""
    import pinocchio as pin

    doc, _ = _ur5_case()
    s, ctrl = built("ur5_False", doc)
    plant = make_plant(s)
    a, fid = plant.arms[0], plant.sensor_frames[0]
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = UR5_DOWN + rng.uniform(-0.3, 0.3, 6)
        qd = rng.uniform(-0.5, 0.5, 6)
        meas = np.r_[rng.uniform(-30, 30, 3), rng.uniform(-2, 2, 3)]
        v = rng.uniform(-1, 1, 6)
        x = np.r_[q, qd]
        z = ctrl.feedback_x(x)[2]
        # the force row's z as the step forms it from this meas (mac.laws.hybrid): the measured
        # spring force in contact, k min(d, 0) below the threshold; its rate k d'
        ct = s.contact("arm")
        p, _, vel, _, _ = plant._tip(0, q, qd)
        d, dd = ct.point[2] - p[2], -vel[2]
        z[4] = meas[2] - ct.damping * dd if meas[2] > ct.contact_threshold else K * min(d, 0.0)
        tau = ctrl.step_x(0.0, x, np.c_[z[0::2], z[1::2], v], meas)  # zero error: y'' = v
        assert ctrl.last_status in (0, 64)
        pq = a.pin_q(q)
        J = pin.computeFrameJacobian(a.model, a.data, pq, fid, pin.LOCAL_WORLD_ALIGNED)
        Rw = a.world.rotation
        J_s = np.vstack([Rw @ J[:3], Rw @ J[3:]])
        qdd = pin.aba(a.model, a.data, pq, qd, tau + J_s.T @ meas)
        Jy, drift = plant.output_jacobian_and_drift(q, qd)
        ydd = Jy @ qdd + drift
        ydd[2] = -K * ydd[2]  # the force row: fz = k (point - p) . e_z, fz'' = -k p_z''
        assert np.allclose(ydd, v, rtol=1e-8, atol=1e-8), ydd - v


# ----------------------------------------------------------------------------- MuJoCo

def test_mujoco_contact_is_the_environment_spring_damper():
    """The calibrated MuJoCo contact: its sensor reads k d + b d' (to MuJoCo's inertance term,
    about 0.2 % with gravity held) at penetrations and rates around the working point, as the
    wrench on the arm in world axes (the plane moved to give each penetration, the rate from
    MuJoCo's Jacobian)."""
    mujoco = pytest.importorskip("mujoco")
    from mac.harness.mujoco_plant import SPHERE, MujocoPlant

    s = _system(_ur5_doc(), "mjcal")
    p = MujocoPlant(s)
    m, d = p.model, p.data
    ct = s.contact("arm")
    plane = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "plane0")
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "a0tip")
    for depth, rate in ((2e-4, 0.0), (7e-4, 0.0), (5e-4, 0.01), (5e-4, -0.005)):
        p.reset(UR5_DOWN, np.zeros(6))
        tip = d.site_xpos[site].copy()
        m.geom_pos[plane] = tip + (depth - SPHERE) * ct.normal   # the surface depth above the tip
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, None, site)
        p.reset(UR5_DOWN, np.linalg.pinv(jacp[2:3]) @ [-rate])  # d' = -n . v = rate
        d.qfrc_applied[:] = d.qfrc_bias   # gravity held: the tip accelerates by the contact alone
        mujoco.mj_forward(m, d)
        f = p.sensors()
        v = p.tips()[0][2]
        assert -v[2] == pytest.approx(rate, abs=1e-12)
        assert f[2] == pytest.approx(ct.stiffness * depth + ct.damping * rate, rel=0.005), (f, depth, rate)
        assert np.abs(f[:2]).max() < 1e-5 * abs(f[2])


def test_the_hybrid_ur5_on_mujoco(built):
    """The example's slide (about 10 N to 15 N while moving 10 cm) on MuJoCo's arms, contact and
    sensor, on the file's table and on one 30 % softer than the model: MuJoCo and the
    Pinocchio spring-damper plant agree to 0.02 N and 1 um (after MuJoCo's first 0.1 s), so
    the law is not only right on the model it was derived from."""
    pytest.importorskip("mujoco")
    from mac.harness.mujoco_plant import simulate_mujoco
    from mac.harness.simulate import scenario_reference

    s0 = mac.load_system(EXAMPLES / "ur5_hybrid.yaml")
    doc = yaml.safe_load((EXAMPLES / "ur5_hybrid.yaml").read_text())
    s, ctrl = built("ur5_hybrid", doc)
    q0 = s0.simulation.q0
    ref = scenario_reference(s0, q0)
    mj = simulate_mujoco(ctrl, s, ref, q0, duration=3.0)
    pin_ = simulate(ctrl, s, ref, q0, duration=3.0, dt=1e-3, rate=1000.0)
    assert set(mj.status.tolist()) == {0}
    assert mj.max_force_error() < 0.1 and mj.max_position_error() < 1e-5
    late = mj.t > 0.1  # MuJoCo's first reading carries the solver's start-up acceleration
    assert np.abs(mj.y[late, 2] - pin_.y[late, 2]).max() < 0.02
    assert np.abs(mj.y[:, :2] - pin_.y[:, :2]).max() < 1e-6
    soft = {"arm": {"stiffness": 0.7 * K}}
    mj = simulate_mujoco(ctrl, s, ref, q0, duration=3.0, environment=soft)
    pin_ = simulate(ctrl, s, ref, q0, duration=3.0, dt=1e-3, rate=1000.0, environment=soft)
    assert np.abs(mj.y[late, 2] - pin_.y[late, 2]).max() < 0.02
    assert np.abs(mj.wrench[late, 2] - pin_.wrench[late, 2]).max() < 0.02
    assert mj.max_position_error() < 1e-5 and np.abs(mj.e[:, 2]).max() < 4.0


# ----------------------------------------------------------------------------- worker / co-worker

def test_worker_and_coworker_follow_the_designed_response(built):
    """001's distinguished arms, second method (examples/two_ur5_coworker.yaml): the left arm
    holds a 3 kg box (a payload in its dynamics) and positions it, the right arm presses on
    the box's far face, whose plane moves with the left tip.  Exact plant, LQ off, the
    controller at every RK4 stage: from offsets in every output the twelve errors follow
    e'' + 20 e' + 100 e = 0 -- the coupled force row (both arms' joints) and the push's
    reaction on the left arm are exact."""
    doc = yaml.safe_load((EXAMPLES / "two_ur5_coworker.yaml").read_text())
    doc["controller"]["lq"] = None
    s, ctrl = built("coworker_exact", doc)
    q0 = s.simulation.q0
    y0 = make_plant(s).measure(q0, np.zeros(12))[0]
    assert y0[7] == pytest.approx(-15.0, abs=0.01)          # fy of the right arm: pressed back
    delta = np.array([0.01, -0.008, 0.006, 0.02, -0.015, 0.01, 0.007, 2.0, -0.005, -0.01, 0.02, 0.015])
    yd = y0 + delta
    r = simulate(ctrl, s, QuinticMove(yd, yd, 0, 1), q0, duration=1.0, dt=1e-3, rate=None)
    # the designed response as RK4 integrates it (tests/rk4_order.py; RK4's own error 9.7e-11
    # of e0); off it, round-off: N eps pi / |e0| for the pose, N eps k (1 m) / |e0| for the
    # force row (k = 2e4 N/m), N = 1000 (bounds 1.4e-10 to 1.4e-11 and 2.2e-9); measured at
    # most 4e-12 (pose) and 2.3e-10 (force)
    rk4 = np.array([rk4_response(error_system(s), [-d, 0.0], 1e-3, r.t) for d in delta]).T
    off = np.abs(r.e - rk4).max(axis=0) / np.abs(delta)
    bound = 1000 * np.finfo(float).eps * np.where(np.arange(12) == 7, 2e4, np.pi) / np.abs(delta)
    assert np.all(off < bound), (off, bound)
    assert set(r.status.tolist()) == {0}


def test_worker_and_coworker_carry_the_box(built):
    """The example's run at 1 kHz with its LQ loop: the box moves 5 cm along x and 5 cm up in
    1.5 s while the right arm keeps 15 N on it; the pose and force errors are the hold's,
    bounded through the designed loop (tests/ref_zoh.py)."""
    doc = yaml.safe_load((EXAMPLES / "two_ur5_coworker.yaml").read_text())
    s, ctrl = built("two_ur5_coworker", doc)
    from mac.harness.simulate import run_scenario
    r = run_scenario(ctrl, s)
    assert set(r.status.tolist()) == {0}
    # per row ||h||_1 max |beta dtau| (beta = J_y d qdd / d tau from the contact plant; ||h||_1
    # = 1 / (k1 + K1) = 7.1e-3 s^2) and round-off's N eps pi for the rows the move leaves at 0:
    # bounds 6.6e-6 m per position row, 0.175 N on the push; measured 1.55e-6 m (Euclidean,
    # against 1.05e-5), 2.9e-6 rad (against 1.03e-5), 0.047 N (3.7x: the sawtooth's mean is half
    # its peak, and the peak torque rate is brief against the LQ loop's slow pole)
    rows, _ = hold_bounds_arms(s, make_plant(s), r, every=10)
    rows = rows + 1000 * np.finfo(float).eps * np.pi
    pos = max(np.linalg.norm(rows[p]) for p in r.position_rows)
    ang = max(np.linalg.norm(rows[a]) for a in r.angle_rows())
    assert r.max_position_error() < pos and r.max_orientation_error() < ang, (r.max_position_error(), pos, ang)
    assert np.all(np.abs(r.e) < rows), (np.abs(r.e).max(axis=0), rows)
    assert r.max_force_error() < rows[7], (r.max_force_error(), rows[7])
    # the push held all along: the sensor reads k d + b d' = 15 N + the force error + b d'
    # (d' = the force row's rate / k): measured 15 +- 0.05 N
    ct = s.contact("right")
    push = 15 - rows[7] - ct.damping * np.abs(r.ed[:, 7]).max() / ct.stiffness
    assert r.wrench[:, 1].max() < -push, (r.wrench[:, 1].max(), push)
    # the box's 5 cm: the left tip's move, off by its errors at the start and at the end
    box = r.y[-1, :3] - r.y[0, :3]
    assert np.all(np.abs(box - [0.05, 0, 0.05]) < 2 * rows[:3]), (box, rows[:3])
    from mac.harness.simulate import report   # what mac simulate prints: the right arm's push
    lines = report(r, s)
    assert any(ln.strip().startswith("contact force 15 to 15 N, in contact 100 %") for ln in lines), lines


@pytest.mark.parametrize("arm", [{"name": "arm", "dh": "puma560"},
                                 {"name": "arm", "urdf": "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf",
                                  "tip": "tool0"}])
def test_a_payload_adds_its_rigid_body_to_the_mass_matrix(arm):
    """arms[].payload: M(q) gains m Jc' Jc + Jw' I_w Jw of the load (its centre of mass and
    inertia in the tip frame, a 2 cm / 0.1 rad tool offset), in mac's model (the inertia folded
    into the last joint's body) and in Pinocchio's (a URDF arm: pin.Inertia added to its last
    body) alike; gravity gains m g through Jc."""
    from mac.harness.reference import PinocchioSystem
    plain = {"name": "p", "arms": [dict(arm, tool={"xyz": [0, 0, 0.02], "rpy": [0.1, 0, 0]})]}
    loaded = copy.deepcopy(plain)
    m, c, I = 2.5, np.array([0.01, -0.02, 0.06]), np.array([[0.01, 0.001, 0], [0.001, 0.02, 0], [0, 0, 0.015]])
    loaded["arms"][0]["payload"] = {"mass": m, "com": c.tolist(), "inertia": [0.01, 0.02, 0.015, 0.001, 0, 0]}
    s0, s1 = _system(plain, "p0"), _system(loaded, "p1")
    m0, m1, ref = mac.build_model(s0), mac.build_model(s1), PinocchioSystem(s1)
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.uniform(-2, 2, 6)
        T = m0.tip_pose(q)
        J, _ = m0.jacobian(q, np.zeros(6))
        R = T[:3, :3]
        r = R @ c                                       # com - tip, world
        rx = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        Jc = J[:3] - rx @ J[3:]
        extra = m * Jc.T @ Jc + J[3:].T @ (R @ I @ R.T) @ J[3:]
        assert np.allclose(m1.mass_matrix(q) - m0.mass_matrix(q), extra, rtol=1e-10, atol=1e-10)
        assert np.allclose(ref.mass_matrix(q), m1.mass_matrix(q), rtol=1e-10, atol=1e-10)
        assert np.allclose(m1.gravity(q) - m0.gravity(q), -m * Jc.T @ s1.gravity, rtol=1e-10, atol=1e-10)


# ----------------------------------------------------------------------------- squeezing a box

def test_two_arms_squeeze_and_carry_a_free_box(built):
    """000 sec. 4 (examples/two_ur5_squeeze.yaml): each arm regulates its squeeze force (15 N
    along y, its own sensor) and its tip's x, z and orientation; the box is not in the
    controller -- a free 1 kg body in the plant (BoxPlant) that hangs on the two contacts.
    Carried 5 cm along x and up in 1.1 s: the squeeze stays within 0.1 N, the tips within
    20 um, each arm's sensor carries half the weight, and the box follows the tips but for its
    sag on the contacts' tangential springs (m g / (2 k_t) = 0.25 mm)."""
    from mac.harness.simulate import scenario_reference

    doc = yaml.safe_load((EXAMPLES / "two_ur5_squeeze.yaml").read_text())
    s, ctrl = built("two_ur5_squeeze", doc)
    q0 = s.simulation.q0
    y0 = scenario_reference(s, q0)(0)[0]
    y1 = y0 + np.r_[0.05, 0, 0.05, 0, 0, 0, 0.05, 0, 0.05, 0, 0, 0]
    T = np.eye(4)
    T[:3, 3] = [0.3, 0, 0.3]
    box = {"mass": 1.0, "inertia": np.diag([0.005, 0.003, 0.005]), "pose": T}
    r = simulate(ctrl, s, QuinticMove(y0, y1, 0.1, 1.2), q0, duration=1.5, dt=1e-3, rate=1000.0, box=box)
    assert set(r.status.tolist()) == {0}
    assert r.max_force_error() < 0.1 and r.max_position_error() < 2e-5
    assert np.abs(r.wrench[:, 1] - 15).max() < 0.1 and np.abs(r.wrench[:, 7] + 15).max() < 0.1
    g = 9.81
    assert np.abs(r.wrench[-100:, [2, 8]] + g / 2).max() < 0.1             # half the weight each
    sag = g / (2 * 20000.0)
    assert np.allclose(r.box[-1, :3] - r.box[0, :3], [0.05, 0, 0.05 - sag], atol=2e-5)
    assert np.abs(r.box[:, 3:]).max() < 1e-3                               # barely turned (rad)


# ----------------------------------------------------------------------------- integral action

def _integral_response(system, e0, t):
    """e(t) of the force channel with integral action: the chain [int(e), e, e'] closed by the
    r = 3 design (k0 int(e) + k1 e + k2 e' and its LQ gain), from [0, e0, 0]."""
    c = system.controller
    ch = design_channel(3, c.zeta, c.omega_n, c.lq)
    A = ch.A_cl - np.outer([0.0, 0.0, 1.0], ch.lq_gain[0])
    return np.array([(expm(A * tk) @ np.array([0.0, e0, 0.0]))[1] for tk in t])


@pytest.mark.parametrize("lq", [False, True])
def test_force_integral_follows_its_designed_response(built, lq):
    """controller.force_integral: the force error follows the third-order channel
    (s^2 + 2 zeta wn s + wn^2)(s + wn) (with its LQ gain), the pose the second-order one.  The
    integral is the runtime's forward Euler over one call; with the controller at every RK4
    stage the harness calls it five times per step (its record at t, then t, t + dt/2 twice,
    t + dt), so the period is dt / 5 and the quadrature first order: the force follows to
    3.1e-4 of its offset at dt = 1 ms (1.5e-4 at 0.5 ms), the pose as without the integral."""
    doc, q0 = _ur5_case(lq=lq)
    doc["controller"].update(force_integral=True, period=0.2e-3)
    s, ctrl = built(f"integral_{lq}", doc)
    y0 = make_plant(s).measure(q0, np.zeros(6))[0]
    delta = np.array([0.01, -0.008, 3.0, 0.02, -0.015, 0.01])
    yd = y0 + delta
    r = simulate(ctrl, s, QuinticMove(yd, yd, 0, 1), q0, duration=1.0, dt=1e-3, rate=None)
    pose = [0, 1, 3, 4, 5]
    expected = np.array([_lq_response(s, -d, r.t) for d in delta[pose]]).T
    assert np.all(np.abs(r.e[:, pose] - expected).max(axis=0) / np.abs(delta[pose]) < 1e-7)
    force = _integral_response(s, -delta[2], r.t)
    dev = np.abs(r.e[:, 2] - force).max() / abs(delta[2])
    assert dev < 6e-4, dev
    assert set(r.status.tolist()) == {0}


def test_force_integral_removes_the_offsets_of_a_wrong_model(built):
    """With a stiff contact a model error is a large force error: 10 % heavier or lighter links
    give about +-206 N (the lighter arm lifts off the table) and a 0.5 N sensor bias 29 N
    without the integral, since the measured wrench's J' F and the channel's k1 = wn^2 see the
    disturbance through k / k1.  With it (1 kHz, the same poles) the force settles: within 0.05
    N after 2 s, and a bias leaves exactly itself (the true force is the reference minus it)."""
    doc, q0 = _ur5_case()
    s0, plain = built("ur5_False", doc)
    doc = copy.deepcopy(doc)
    doc["controller"]["force_integral"] = True
    s, ctrl = built("integral_1khz", doc)
    y0 = make_plant(s).measure(q0, np.zeros(6))[0]
    ref = QuinticMove(y0, y0, 0, 1)
    run = lambda c, sys_, **kw: simulate(c, sys_, ref, q0, duration=2.0, dt=1e-3, rate=1000.0, **kw)
    bias = np.zeros(6)
    bias[2] = 0.5
    for kw in ({"perturbation": 0.1}, {"perturbation": -0.1}, {"sensor_bias": bias}):
        without, with_ = run(plain, s0, **kw), run(ctrl, s, **kw)
        target = -0.5 if "sensor_bias" in kw else 0.0
        assert abs(without.e[-1, 2] - target) > 20, (kw, without.e[-1, 2])
        assert np.abs(with_.e[-100:, 2] - target).max() < 0.05, (kw, with_.e[-100:, 2])
        assert np.abs(with_.e[:, [0, 1]]).max() < 5e-4  # the pose's own PD error (0.25 mm at 10 %)


def test_force_integral_fuzzed_under_sanitizers(tmp_path):
    """The persistent integral under random, extreme and non-finite states, references and
    wrenches (csrc/mac_fuzz.c with ASan and UBSan): the torque and every status stay as the
    rigid laws' checks demand, and the integral never becomes non-finite (a non-finite
    candidate is dropped: the next ticks' torques stay finite)."""
    from test_firmware import fuzz_clean

    doc = _ur5_doc()
    doc["controller"]["force_integral"] = True
    fuzz_clean(_system(doc, "ur5_fi"), tmp_path)
