"""004's law for flexible-joint arms holding an object (``formulation: flexible_passivity`` with
``object``: the load-position law of eq. 27-33 and the internal force law of eq. 39-44,
docs/laws/flexible_passivity.md, "Arms holding an object"), on
examples/two_planar3_flexible_passivity.yaml:

* the closed loop on the exact plant (Pinocchio's constraint dynamics, which knows nothing of
  the controller's chain model), the proof's V = 1/2 s_o' D* s_o + 1/2 s_m' Jr s_m + 1/2 z' K z
  written out here in NumPy with Pinocchio (D* = sum V_i' M_i V_i + M_o, tau_d of eq. 39-40,
  its rate by differences along the plant's flow), non-increasing to a tolerance derived from
  the integrator (Richardson: the same run at dt / 2), the differences (Richardson on h, h / 2)
  and round-off; the load's error e, the motors' e_m = theta - (q + K^-1 tau_d) = -z, s_m and
  the internal force error e_f converging;
* on plants whose links and object are +-5 % off the model, beside the exact linearization of
  examples/two_planar3_flexible.yaml (``flexible_closed_chain``): both measured, 004's bounded
  and the smaller;
* what the chain variant refuses (one line naming the file and the key).
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import mac
from mac.describe import DescribeError

pin = pytest.importorskip("pinocchio")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "two_planar3_flexible_passivity.yaml"
EXACT = ROOT / "examples" / "two_planar3_flexible.yaml"
EPS = np.finfo(float).eps
PLANAR = [0, 1, 5]


def _planar_rot(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _px(r):
    """Object twist (vx, vy, wz) -> the twist of a point r away (world axes)."""
    return np.array([[1, 0, -r[1]], [0, 1, r[0]], [0, 0, 1.0]])


class ChainReference:
    """004 eq. 22, 27-28, 39-40 and 44 in NumPy with Pinocchio for two planar arms holding one
    object: per arm M_i (crba), C_i qd_i + g_i (nonLinearEffects), g_i, the tip's world-aligned
    Jacobian and drift (planar rows); the object's M_o, b_o in the plane; V_i = (P J_i)^-1 PX_i,
    G = [PX_0', PX_1'], G^+ = G' (G G')^-1."""

    def __init__(self, system):
        from mac.harness.reference import PinocchioSystem
        from mac.laws.jets import flexible_constants

        self.system = system
        self.P = PinocchioSystem(system)
        self.K, self.Jr = flexible_constants(system)
        g = system.controller.options.passivity
        self.lam, self.ko, self.km, self.kf = (np.asarray(g[k], float) for k in ("lambda", "k_o", "k_m", "k_f"))
        o = system.object
        self.m, self.com, self.Izz = o.mass, np.asarray(o.com, float), float(np.asarray(o.inertia, float).reshape(3, 3)[2, 2]) if np.size(o.inertia) == 9 else float(np.asarray(o.inertia)[2])
        self.grav = np.asarray(system.gravity, float)
        self.grasp0 = o.grasps[system.arms[0].name]

    def kin(self, x):
        """Everything at x = [q, qd, theta, theta_d] that the law's terms need."""
        n = 6
        q, qd = x[:n], x[n:2 * n]
        out = {"q": q, "qd": qd, "th": x[2 * n:3 * n], "thd": x[3 * n:]}
        arms = []
        T0 = self.P.arms[0].tip_pose(q[:3]) @ np.linalg.inv(self.grasp0)
        p_o, yaw = T0[:3, 3], np.arctan2(T0[1, 0], T0[0, 0])
        for i, (a, s) in enumerate(zip(self.P.arms, self.P.slices)):
            J6, d6 = a.jacobian(q[s], qd[s])
            r = a.tip_pose(q[s])[:3, 3] - p_o
            arms.append(dict(M=a.mass_matrix(q[s]), nle=a.bias(q[s], qd[s]), g=a.gravity(q[s]),
                             PJ=J6[PLANAR], drift=d6[PLANAR], r=r, PX=_px(r), s=s, arm=a))
        nu = np.linalg.solve(_px(arms[0]["r"]), arms[0]["PJ"] @ qd[:3])
        G = np.hstack([a["PX"].T for a in arms])
        GGi = np.linalg.inv(G @ G.T)
        for a in arms:
            a["V"] = np.linalg.solve(a["PJ"], a["PX"])
        rc = _planar_rot(yaw)[:2, :2] @ self.com[:2]
        Mo = np.array([[self.m, 0, -self.m * rc[1]], [0, self.m, self.m * rc[0]],
                       [-self.m * rc[1], self.m * rc[0], self.Izz + self.m * rc @ rc]])
        bo_g = np.array([-self.m * self.grav[0], -self.m * self.grav[1],
                         -self.m * (rc[0] * self.grav[1] - rc[1] * self.grav[0])])
        D = Mo + sum(a["V"].T @ a["M"] @ a["V"] for a in arms)
        out.update(arms=arms, y=np.array([p_o[0], p_o[1], yaw]), nu=nu, G=G, GGi=GGi, Mo=Mo, bo_g=bo_g,
                   rc=rc, D=D, R=_planar_rot(yaw))
        return out

    def _to_joints(self, k, wrench_o):
        """J' G^+ w: an object wrench distributed by G^+ to the joints."""
        mu = k["GGi"] @ wrench_o
        return np.concatenate([a["PJ"].T @ (a["PX"] @ mu) for a in k["arms"]])

    def gamma(self, k, w):
        """The joint torques' velocity terms at the load twist w (qd_i = V_i w): the arms' M_i
        qdd_i + C_i qd_i at zero load acceleration, and the object's b_o(w) through G^+."""
        out = []
        om = w[2]
        for a in k["arms"]:
            qd_i = a["V"] @ w
            J6, d6 = a["arm"].jacobian(k["q"][a["s"]], qd_i)
            c = np.array([-om ** 2 * a["r"][0], -om ** 2 * a["r"][1], 0.0])  # w x (w x r), in the plane
            qdd_i = np.linalg.solve(a["PJ"], c - d6[PLANAR])
            out.append(a["M"] @ qdd_i + a["arm"].bias(k["q"][a["s"]], qd_i) - a["g"])
        bo_v = np.array([-self.m * om ** 2 * k["rc"][0], -self.m * om ** 2 * k["rc"][1], 0.0])
        return np.concatenate(out) + self._to_joints(k, bo_v)

    def internal_pair(self, k, phi):
        """J' Lambda_f phi: arm 0's internal wrench R phi and the balancing one of arm 1."""
        a0, a1 = k["arms"]
        l0 = k["R"] @ phi
        l1 = -np.linalg.solve(a1["PX"].T, a0["PX"].T @ l0)
        return np.concatenate([a0["PJ"].T @ l0, a1["PJ"].T @ l1])

    def tau_d(self, x, ref, phi):
        """tau_d of eq. 39-40 with A2 x_r the symmetric (Christoffel) bilinear part, and
        qdot_r, s_o, e (ref rows: the pose's x_d, x_d', x_d'')."""
        k = self.kin(x)
        e = k["y"] - ref[0]
        e[2] = np.angle(np.exp(1j * e[2]))
        xr1 = ref[1] - self.lam * e
        xr2 = ref[2] - self.lam * (k["nu"] - ref[1])
        s_o = k["nu"] - xr1
        A1 = np.concatenate([a["M"] @ a["V"] @ xr2 for a in k["arms"]]) + self._to_joints(k, k["Mo"] @ xr2)
        A2 = (self.gamma(k, k["nu"] + xr1) - self.gamma(k, k["nu"] - xr1)) / 4
        A3 = np.concatenate([a["g"] for a in k["arms"]]) + self._to_joints(k, k["bo_g"])
        tau = A1 + A2 + A3 - self._to_joints(k, self.ko * s_o) + self.internal_pair(k, phi)
        qr1 = np.concatenate([a["V"] @ xr1 for a in k["arms"]])
        return tau, qr1, s_o, e, k


def _flow(plant, s, h, steps=4):
    """The plant's state a time h (either sign) on, by RK4 under zero input: the links' q, qd
    there differ from the closed loop's by O(h^4) and O(h^3) only (u enters q''''), terms of
    the differences' expansion in h that Richardson removes."""
    u = np.zeros(6)
    dt = h / steps
    for _ in range(steps):
        k1 = plant.derivative(s, u)
        k2 = plant.derivative(plant.advance(s, 0.5 * dt * k1), u)
        k3 = plant.derivative(plant.advance(s, 0.5 * dt * k2), u)
        k4 = plant.derivative(plant.advance(s, dt * k3), u)
        s = plant.advance(s, dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    return s


def _plant_state(plant, R, x):
    """The plant's state at x = [q, qd, theta, theta_d]: the chain closed from arm 0, the object's
    free-flyer velocity (local axes) its twist nu from arm 0's tip."""
    n = 6
    c, _ = plant.initial(x[:n], np.zeros(n))
    k = R.kin(x)
    Rz = k["R"]
    v_o = np.array([k["nu"][0], k["nu"][1], 0.0])
    w = np.array([0.0, 0.0, k["nu"][2]])
    v = np.concatenate([x[n:2 * n], Rz.T @ v_o, Rz.T @ w])
    return np.concatenate([c, v, x[2 * n:]])


def lyapunov(R, plant, reference, t, x, xi, h=4e-4):
    """V and the errors at time t, state x, the law's integral state xi (004 eq. 44: phi = f_d +
    K_f xi, phi' = f_d' + K_f e_f): tau_d' by centered differences along the plant's flow at
    fixed phi plus the internal pair at phi' (tau_d is linear in phi), Richardson on h and h / 2;
    returns V, its estimated difference error (|s_m' Jr ds_m| with ds_m = |D(h) - D(h/2)| / K),
    and s_o, s_m, z, e, e_f."""
    rows = lambda tt: np.array([np.asarray(r, float) for r in reference(tt)[:3]])
    ref = rows(t)
    f_d, f_d1 = ref[0][3:], ref[1][3:]
    s0 = _plant_state(plant, R, x)
    e_f = f_d - plant.internal_output(s0)
    phi = f_d + R.kf * xi
    tau, qr1, s_o, e, k = R.tau_d(x, ref[:, :3], phi)

    def D(hh):
        sp, sm = _flow(plant, s0, hh), _flow(plant, s0, -hh)
        tp = R.tau_d(plant.state(sp), rows(t + hh)[:, :3], phi)[0]
        tm = R.tau_d(plant.state(sm), rows(t - hh)[:, :3], phi)[0]
        return (tp - tm) / (2 * hh)

    d1, d2 = D(h), D(h / 2)
    tau1 = (4 * d2 - d1) / 3 + R.internal_pair(k, f_d1 + R.kf * e_f)
    s_m = k["thd"] - (qr1 + tau1 / R.K)
    z = k["q"] - k["th"] + tau / R.K
    V = 0.5 * s_o @ k["D"] @ s_o + 0.5 * s_m @ (R.Jr * s_m) + 0.5 * z @ (R.K * z)
    err = float(np.abs(s_m * R.Jr) @ (np.abs(d2 - d1) / R.K))
    terms = 0.5 * abs(s_o) @ np.abs(k["D"]) @ abs(s_o) + 0.5 * s_m ** 2 @ R.Jr + 0.5 * z ** 2 @ R.K
    return dict(V=V, err=err, terms=terms, s_o=s_o, s_m=s_m, z=z, e=e, e_f=e_f)


def reference_u(R, plant, x, ref, xi, h=4e-4):
    """u of 004 eq. 29, 39-44 at x, the references `ref` (6, 5) (pose rows x_d to its fourth
    derivative, force rows f_d, f_d', f_d'') and the integral state xi, written out with
    :class:`ChainReference`: tau_d', tau_d'' and qdot_r' by centered first and second differences
    of step h and h / 2 along the plant's flow (q, qd there; the references and phi by their
    Taylor series; phi' = f_d' + K_f e_f, phi'' = f_d'' + K_f e_f' with F_I the plant's internal
    force and F_I' its centered difference), Richardson-extrapolated; returns u and the
    differences' error estimate on u."""
    s0 = _plant_state(plant, R, x)
    f_d, f_d1, f_d2 = ref[3:, 0], ref[3:, 1], ref[3:, 2]
    F = lambda hh: plant.internal_output(_flow(plant, s0, hh))
    dF = lambda hh: (F(hh) - F(-hh)) / (2 * hh)
    F1 = (4 * dF(h / 2) - dF(h)) / 3
    e_f, e_f1 = f_d - plant.internal_output(s0), f_d1 - F1
    phi = np.array([f_d + R.kf * xi, f_d1 + R.kf * e_f, f_d2 + R.kf * e_f1])
    pose = ref[:3].T                                          # rows: x_d, x_d', ...
    flows = {}

    def at(hh):
        if hh not in flows:
            xs = x if hh == 0 else plant.state(_flow(plant, s0, hh))
            X = np.array([sum(pose[k + i] * hh ** i / math.factorial(i) for i in range(5 - k)) for k in range(3)])
            tau, qr1, *_ = R.tau_d(xs, X, phi[0] + hh * phi[1] + hh ** 2 / 2 * phi[2])
            flows[hh] = (tau, qr1)
        return flows[hh]

    def diffs(hh):
        (tp, qp), (t0, _), (tm, qm) = at(hh), at(0.0), at(-hh)
        return (tp - tm) / (2 * hh), (tp - 2 * t0 + tm) / hh ** 2, (qp - qm) / (2 * hh)

    a, b = diffs(h), diffs(h / 2)
    t1, t2, q2 = ((4 * bb - aa) / 3 for aa, bb in zip(a, b))
    tau, qr1 = at(0.0)
    n = 6
    q, th, thd = x[:n], x[2 * n:3 * n], x[3 * n:]
    s_m = thd - (qr1 + t1 / R.K)
    z = q - th + tau / R.K
    u = R.Jr * (q2 + t2 / R.K) + R.K * (th - q) - R.km * s_m + R.K * z
    err = R.Jr * (np.abs(b[1] - a[1]) / R.K + np.abs(b[2] - a[2])) + R.km * np.abs(b[0] - a[0]) / R.K
    return u, err


def _random_states(system, R, n=6, seed=2):
    """Closed-chain states near the example's start: the object moved up to 5 cm / 0.05 rad,
    joint rates from a random object twist, the springs holding a random internal wrench plus
    deflections up to 1 mrad, motor rates up to 0.5 rad/s off the links'; random references."""
    from mac.laws.flexible_closed_chain.law import holding_torques
    from mac.model import closure

    rng = np.random.default_rng(seed)
    model = mac.build_model(system)
    sim = system.simulation
    out = []
    for _ in range(n):
        y = np.asarray(sim.object_pose, float) + rng.uniform(-0.05, 0.05, 3)
        q = closure(system, y, sim.q0, model=model)
        k = R.kin(np.concatenate([q, np.zeros(18)]))
        nu = rng.uniform(-0.3, 0.3, 3)
        qd = np.concatenate([a["V"] @ nu for a in k["arms"]])
        hold = holding_torques(system, model, q, np.array([50.0, 0, 0]) + rng.uniform(-10, 10, 3))
        th = q + hold / R.K + rng.uniform(-1e-3, 1e-3, 6)
        thd = qd + rng.uniform(-0.5, 0.5, 6)
        ref = np.zeros((6, 5))
        ref[:3, 0] = y + rng.uniform(-0.02, 0.02, 3)
        ref[:3, 1:] = rng.uniform(-0.3, 0.3, (3, 4))
        ref[3:, 0] = np.array([50.0, 0, 0]) + rng.uniform(-10, 10, 3)
        ref[3:, 1:3] = rng.uniform(-5, 5, (3, 2))
        out.append((np.concatenate([q, qd, th, thd]), ref, rng.uniform(-0.1, 0.1, 3)))
    return out


@pytest.mark.exactness("flexible_passivity")
def test_the_c_step_holding_an_object_is_004s_law_written_out_with_pinocchio(chain):
    """The compiled step of the example (its default K_f = 10 1/s) against :func:`reference_u` at
    random chain states: tolerance 10 times the differences' estimated truncation plus
    round-off, 1e-12 of |u| and of the spring torques per unit of the chain's conditioning."""
    from mac.harness.plants import make_plant

    system, ctrl = chain
    assert (ctrl.nx, ctrl.nmeas, ctrl.ns, ctrl.relative_degree) == (24, 0, 3, (4, 4, 4, 2, 2, 2))
    R = ChainReference(system)
    plant = make_plant(system)
    worst = 0.0
    for x, ref, xi in _random_states(system, R):
        k = R.kin(x)
        cond = max(np.linalg.cond(a["PJ"]) for a in k["arms"]) * np.linalg.cond(k["D"])
        ctrl.reset()
        ctrl.state = xi
        u = ctrl.step_x(0.0, x, ref)
        assert ctrl.last_status == 0
        r, err = reference_u(R, plant, x, ref, xi)
        tol = 10 * err + 1e-12 * cond * (np.abs(r) + np.abs(R.K * (x[12:18] - x[:6])) + 1.0)
        assert np.all(np.abs(u - r) <= tol), (u - r, tol)
        worst = max(worst, float(np.max(np.abs(u - r))))
    assert worst < 1e-3  # N m, of torques of hundreds


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    system = mac.load_system(EXAMPLE)
    ctrl = mac.compile(system, tmp_path_factory.mktemp("fpc") / "out", log=lambda m: None)
    return system, ctrl


def _with(system, **sim):
    return dataclasses.replace(system, simulation=dataclasses.replace(system.simulation, **sim))


#: the start off the reference: 1 cm, -1 cm, 0.02 rad on the load, and the springs holding an
#: internal wrench 20 N, -10 N, 5 N m off the commanded one
OFFSET = np.array([0.01, -0.01, 0.02])
F_OFF = np.array([20.0, -10.0, 5.0])


def _start(system):
    """x0: the chain closed at the object pose, at rest, the springs' torques holding arm 0's
    internal wrench f_d + F_OFF (mac.laws.flexible_closed_chain.holding_torques: the statics
    of the chain model, not this law's)."""
    from mac.laws import internal_command
    from mac.laws.flexible_closed_chain.law import holding_torques
    from mac.laws.jets import flexible_constants
    from mac.model import closure

    sim = system.simulation
    q = closure(system, sim.object_pose, sim.q0)
    K, _ = flexible_constants(system)
    hold = holding_torques(system, mac.build_model(system), q, internal_command(system) + F_OFF)
    return np.concatenate([q, np.zeros(6), q + hold / K, np.zeros(6)])


def _closed_loop(system, ctrl, dt, duration, every):
    """The continuous closed loop (the law at every RK4 stage) on the exact plant from _start,
    the reference OFFSET off the load, K_f = 0 (the integral state then constant: the law is a
    function of the state, so the loop is one smooth ODE and RK4 of order 4), sampled every
    `every` seconds: V and the errors from :func:`lyapunov`."""
    from mac.harness.plants import make_plant
    from mac.harness.simulate import run_scenario, scenario_reference

    run = _with(system, rate=None, dt=dt, duration=duration, offset=OFFSET, move=None)
    r = run_scenario(ctrl, run, x0=_start(system))
    R = ChainReference(system)
    plant = make_plant(system)
    reference = scenario_reference(run, r.q[0], 4)
    step = int(round(every / dt))
    xs, ts = np.asarray(r.x), np.asarray(r.t)
    xi = np.asarray(r.state) if getattr(r, "state", None) is not None else np.zeros((len(ts), 3))
    rows = [lyapunov(R, plant, reference, ts[i], xs[i], xi[i]) for i in range(0, len(ts), step)]
    return r, rows


@pytest.fixture(scope="module")
def kf0(tmp_path_factory):
    import yaml

    d = yaml.safe_load(EXAMPLE.read_text())
    d["name"] = "two_planar3_fp_kf0"
    d["controller"]["passivity"] = {"k_f": 0}  # K_f = 0: the loop a function of the state
    path = tmp_path_factory.mktemp("fpc0") / "kf0.yaml"
    path.write_text(yaml.safe_dump(d))
    system = mac.load_system(path)
    return system, mac.compile(system, path.parent / "out", log=lambda m: None)


@pytest.mark.slow
def test_v_of_the_proof_decreases_and_e_em_ef_converge_on_the_exact_plant(kf0):
    system, ctrl = kf0
    dt, T, every = 2e-4, 1.5, 0.025
    r1, L1 = _closed_loop(system, ctrl, dt, T, every)
    r2, L2 = _closed_loop(system, ctrl, dt / 2, T, every)
    assert np.all(r1.status == 0) and np.all(r2.status == 0)
    V1 = np.array([a["V"] for a in L1])
    V2 = np.array([a["V"] for a in L2])
    # integrator error of V at dt (order 4: V_dt - V = (V_dt - V_dt/2) 16 / 15), the differences'
    # error, and round-off (each term of V to a few ulp of its own size: 64 eps)
    E = 16 / 15 * np.abs(V1 - V2)
    fd = np.array([a["err"] for a in L1])
    ro = 64 * EPS * np.array([a["terms"] for a in L1])
    tol = (E + fd + ro)[1:] + (E + fd + ro)[:-1]
    dV = np.diff(V1)
    assert np.all(dV <= tol), (np.max(dV - tol), np.argmax(dV - tol))
    assert V1[0] > 0.1  # J: the start is well off (measured in the doc)
    assert V1[-1] < 1e-6 * V1[0]
    first, last = L1[0], L1[-1]
    # the load's error e, the motors' e_m = -z, s_m and the internal force error e_f
    for key in ("e", "z", "s_m", "s_o", "e_f"):
        assert np.linalg.norm(last[key]) < 1e-3 * np.linalg.norm(first[key]), key
    # the plant's own measure of the internal force (its constraint forces) agrees
    assert np.abs(np.asarray(r1.e)[-1, 3:]).max() < 1e-3 * np.abs(F_OFF).max()


def _errors(r, until=None):
    """max |(x, y)| load error, max |yaw| error, max |(fx, fy)| and |mz| internal force error."""
    e = np.asarray(r.e)
    if until is not None:
        e = e[np.asarray(r.t) <= until + 1e-12]
    return (float(np.linalg.norm(e[:, :2], axis=1).max()), float(np.abs(e[:, 2]).max()),
            float(np.linalg.norm(e[:, 3:5], axis=1).max()), float(np.abs(e[:, 5]).max()))


def static_offset(R, x, p):
    """The load's error at rest on a plant whose masses are 1 + p times the model's (doc, "Numbers"):
    the plant holds (1 + p) G*, the law V' tau_d - V' K z with, at rest, s_o = Lambda e, s_m = V
    Lambda e + K^-1 tau_d' and K z = K_m s_m, where tau_d' = (A1 Lambda + J' G^+ K_o) a sees the
    acceleration a = D*^-1 p G* that the model computes from the springs' torques:
    e = -p ((K_o + V' K_m V) Lambda)^-1 (I + V' K_m K^-1 (A1 Lambda + J' G^+ K_o) D*^-1) G*,
    first order in p; at the plant's state x (its configuration at rest)."""
    k = R.kin(x)
    V = np.vstack([a["V"] for a in k["arms"]])
    Kt = np.diag(R.ko) + V.T @ np.diag(R.km) @ V
    G = V.T @ (np.concatenate([a["g"] for a in k["arms"]]) + R._to_joints(k, k["bo_g"]))
    dist = lambda W: np.vstack([a["PJ"].T @ a["PX"] @ k["GGi"] @ W for a in k["arms"]])   # J' G^+ W
    A1 = np.vstack([a["M"] @ a["V"] for a in k["arms"]]) + dist(k["Mo"])
    corr = V.T @ np.diag(R.km / R.K) @ (A1 @ np.diag(R.lam) + dist(np.diag(R.ko))) @ np.linalg.inv(k["D"])
    slow = min(np.linalg.eigvals(np.linalg.solve(k["D"], Kt)).real.min(), R.lam.min())
    return -p * np.linalg.solve(Kt @ np.diag(R.lam), G + corr @ G), slow


@pytest.fixture(scope="module")
def exact_law(tmp_path_factory):
    system = mac.load_system(EXACT)
    return system, mac.compile(system, tmp_path_factory.mktemp("fcc") / "out", log=lambda m: None)


@pytest.mark.slow
def test_on_plants_5_percent_off_004s_law_keeps_its_static_offset_beside_the_exact_linearization(chain, exact_law):
    from mac.harness.simulate import run_scenario

    system, ctrl = chain
    R = ChainReference(system)
    T = 4.0                                               # the example's move, then 2.5 s at rest
    run = _with(system, duration=T)
    ex_system, ex_ctrl = exact_law
    out = {}
    for p in (0.05, -0.05):
        r = run_scenario(ctrl, run, perturbation=p)       # 1 kHz
        assert np.all(np.isfinite(r.e)) and np.all(r.status == 0)
        rx = run_scenario(ex_ctrl, ex_system, perturbation=p)  # its example's 10 kHz, 2 s
        assert np.all(np.isfinite(rx.e))
        mine, theirs = _errors(r, until=2.0), _errors(rx)
        # every one of 004's errors below the exact linearization's on the same plant
        assert all(a < b for a, b in zip(mine, theirs)), (p, mine, theirs)
        t, e = np.asarray(r.t), np.asarray(r.e)[:, :3]
        pred, slow = static_offset(R, np.asarray(r.x)[-1], p)
        # what is left of the transient at T: e - e_inf ~ B exp(-slow t), from its change over
        # the last 0.5 s
        half = np.searchsorted(t, T - 0.5)
        transient = np.abs(e[-1] - e[half]) / np.expm1(slow * 0.5)
        out[p] = (e[-1], pred, transient)
    # the offset is first order in p: what the formula leaves is the second-order part, whose
    # size the even part of the two runs gives, (e(p) + e(-p)) / 2
    even = np.abs(out[0.05][0] + out[-0.05][0]) / 2
    for p, (e_end, pred, transient) in out.items():
        assert np.all(np.abs(e_end - pred) <= even + transient + 1e-12), (p, e_end, pred, even, transient)
        assert np.abs(pred[1]) > 3e-3  # m: the offset is millimetres (4.1 mm in y)


# ----------------------------------------------------------------------------- bad input

def _doc():
    import yaml

    return yaml.safe_load(EXAMPLE.read_text())


@pytest.mark.parametrize("change, key, words", [
    (lambda d: (d["task"].update(orientation="zyx"), d["object"].update(inertia=[2.0, 2.0, 4.0])),
     "task.orientation", "expected planar"),
    (lambda d: d["controller"].update(load_weights=2.0), "controller.load_weights", "G^+"),
    (lambda d: d["controller"].update(internal_wrench="free"), "controller.internal_wrench", "mapping"),
    (lambda d: d["controller"].update(passivity={"k_f": -1}), "controller.passivity.k_f", ""),
    (lambda d: d["controller"].update(lq={"q": 1, "r": 1}), "controller.lq", "not used"),
    (lambda d: d["controller"].update(internal_wrench={"arm1": [50, 0, 0, 0, 0, 0], "arm2": [0] * 6}),
     "controller.internal_wrench", "sum to zero"),
])
def test_what_the_chain_variant_cannot_do_is_one_line_naming_file_and_key(tmp_path, change, key, words):
    import yaml

    d = _doc()
    change(d)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key.startswith(key) and words in info.value.expected
    assert str(p) in str(info.value) and "\n" not in str(info.value)


def test_three_arms_and_a_free_arm_key_are_refused(tmp_path):
    import yaml

    d = _doc()
    arm3 = dict(d["arms"][1], name="arm3", base={"xyz": [0, 3, 0]})
    d["arms"].append(arm3)
    d["object"]["grasps"]["arm3"] = {"xyz": [0, 0.25, 0]}
    p = tmp_path / "three.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key == "arms" and "two arms" in info.value.expected
    # k_f and period mean nothing without a held object
    free = yaml.safe_load((ROOT / "examples" / "ur5_flexible_passivity.yaml").read_text())
    free["controller"]["passivity"] = {"k_f": 1.0}
    p.write_text(yaml.safe_dump(free))
    with pytest.raises(DescribeError) as info:
        mac.load_system(p)
    assert info.value.key == "controller.passivity.k_f"


def test_the_chain_variant_is_the_law_of_a_held_object_and_commands_f_d():
    from mac import laws

    s = mac.load_system(EXAMPLE)
    law = laws.law_of(s)
    assert law.holds_object and law.formulation == "flexible_passivity"
    assert np.array_equal(law.internal_command(s), [50.0, 0.0, 0.0])
    assert law.internal_outputs(s) == 3
    assert s.controller.options.passivity["k_f"].tolist() == [10.0] * 3
