"""004's passivity-based law for elastic joints (``formulation: flexible_passivity``, Proposition
1, docs/laws/flexible_passivity.md): the compiled C step against the law written out in NumPy
with Pinocchio, V(t) along the closed loop on the exact plant (computed here from Pinocchio's M
and the plant's states), convergence regardless of the joint stiffness, and the law beside the
exact linearization (examples/ur5_flexible.yaml) on plants whose links are 1 % and 5 % off."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import mac
from mac.harness.reference import PinocchioSystem
from mac.harness.simulate import default_simulation, run_scenario
from mac.laws.jets import flexible_constants
from mac.model import output_layout

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "ur5_flexible_passivity.yaml"
EXACT = ROOT / "examples" / "ur5_flexible.yaml"
PLANAR = {"name": "planar_passivity", "gravity": [0, -9.81, 0],
          "arms": [{"name": "arm", "dh": "planar3", "motors": {"gear": 100, "rotor_inertia": 1.0e-4},
                    "joint_stiffness": 2.0e4}],
          "task": {"orientation": "planar"}, "controller": {"formulation": "flexible_passivity"}}
OFFSET = np.array([0.01, -0.01, 0.01, 0.02, -0.02, 0.02])  # m, rad: the reference starts off the tip


class Reference:
    """004 Proposition 1 (the page's equations) in NumPy with Pinocchio: M (crba), C
    (computeCoriolisMatrix, Christoffel's), g, the ZYX output's Jacobian and drift
    (mac.harness.reference), the links' jet from the ABA and its analytic derivatives, and
    tau_d' and tau_d'' by centered differences along that jet (Richardson on h, h / 2)."""

    def __init__(self, system):
        self.P = PinocchioSystem(system)
        self.arm = self.P.arms[0]
        self.m, self.d = self.arm.model, self.arm.data
        self.K, self.Jr = flexible_constants(system)
        self.angles = output_layout(system)[0]
        g = system.controller.options.passivity
        self.lam, self.ko, self.km = (np.asarray(g[k], float) for k in ("lambda", "k_o", "k_m"))

    def jet(self, x):
        """q'' = ABA(q, qd, K (theta - q)); q''' = dABA/dq qd + dABA/dv q'' + M^-1 K (theta_d - qd)."""
        n = self.m.nv
        q, qd, th, thd = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
        tau = self.K * (th - q)
        pin.computeABADerivatives(self.m, self.d, q, qd, tau)
        qdd = self.d.ddq.copy()
        Minv = self.d.Minv.copy()
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        q3 = self.d.ddq_dq @ qd + self.d.ddq_dv @ qdd + Minv @ (self.K * (thd - qd))
        return qdd, q3

    def tau_d(self, q, qd, X):
        """tau_d, qdot_r, s_o at (q, qd) and the reference rows X[0..2]."""
        y = self.P.output(q)
        J, drift = self.P.output_jacobian_and_drift(q, qd)
        e = y - X[0]
        e[self.angles] = np.angle(np.exp(1j * e[self.angles]))
        xr1 = X[1] - self.lam * e
        s_o = J @ qd - xr1
        xr2 = X[2] - self.lam * (J @ qd - X[1])
        qr1 = np.linalg.solve(J, xr1)
        # Jdot(q, qd) v: the drift is the quadratic form y_qq[qd, qd]; polarized
        jdv = (self.P.output_jacobian_and_drift(q, qd + qr1)[1] - self.P.output_jacobian_and_drift(q, qd - qr1)[1]) / 4
        qr2 = np.linalg.solve(J, xr2 - jdv)
        M = self.P.mass_matrix(q)
        C = pin.computeCoriolisMatrix(self.m, self.d, q, qd)
        return M @ qr2 + C @ qr1 + self.P.gravity(q) - J.T @ (self.ko * s_o), qr1, qr2, s_o, e, M

    def _curve(self, x, ref, h):
        n = self.m.nv
        q, qd = x[:n], x[n:2 * n]
        qdd, q3 = self.jet(x)
        R = ref.T  # rows: x_d, x_d', ..., x_d''''
        X = [sum(R[k + i] * h ** i / math.factorial(i) for i in range(5 - k)) for k in range(3)]
        return self.tau_d(q + qd * h + qdd * h ** 2 / 2 + q3 * h ** 3 / 6, qd + qdd * h + q3 * h ** 2 / 2, X)[0]

    def derivatives(self, x, ref, h):
        """tau_d' and tau_d'' by centered differences of step h along the jet."""
        f = {s: self._curve(x, ref, s * h) for s in (-1, 0, 1)}
        return (f[1] - f[-1]) / (2 * h), (f[1] - 2 * f[0] + f[-1]) / h ** 2

    def law(self, x, ref, h=2e-4):
        """u, V, s_o, s_m, z and the differences' error estimate on u."""
        n = self.m.nv
        q, qd, th, thd = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
        R = ref.T
        tau, qr1, qr2, s_o, e, M = self.tau_d(q, qd, R[:3])
        d1h, d2h = self.derivatives(x, ref, h)
        d1, d2 = self.derivatives(x, ref, h / 2)
        # Richardson: the O(h^2) truncation removed; |D(h) - D(h/2)| bounds what is left
        t1, t2 = (4 * d1 - d1h) / 3, (4 * d2 - d2h) / 3
        err = self.Jr * np.abs(d2 - d2h) / self.K + self.km * np.abs(d1 - d1h) / self.K
        s_m = thd - (qr1 + t1 / self.K)
        z = q - th + tau / self.K
        u = self.Jr * (qr2 + t2 / self.K) + self.K * (th - q) - self.km * s_m + self.K * z
        s_q = qd - qr1
        V = 0.5 * s_q @ M @ s_q + 0.5 * s_m @ (self.Jr * s_m) + 0.5 * z @ (self.K * z)
        return dict(u=u, V=V, s_o=s_o, s_m=s_m, z=z, e=e, err=err, qr1=qr1)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    system = mac.load_system(EXAMPLE)
    ctrl = mac.compile(system, tmp_path_factory.mktemp("fp") / "out", log=lambda m: None)
    return system, ctrl, Reference(system)


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    import yaml

    path = tmp_path_factory.mktemp("fp_planar") / "planar.yaml"
    path.write_text(yaml.safe_dump(PLANAR))
    system = mac.load_system(path)
    ctrl = mac.compile(system, path.parent / "out", log=lambda m: None)
    return system, ctrl, Reference(system)


def _states(R, q0, n=8, seed=1):
    """Random states near q0 (J well conditioned), with spring deflections and motor rates, and
    random references with four derivatives."""
    rng = np.random.default_rng(seed)
    out = []
    K, nq = R.K, len(q0)
    while len(out) < n:
        q = q0 + rng.uniform(-0.3, 0.3, nq)
        J = R.P.output_jacobian_and_drift(q, np.zeros(nq))[0]
        if np.linalg.cond(J) > 100:
            continue
        qd = rng.uniform(-1, 1, nq)
        th = q + R.P.gravity(q) / K + rng.uniform(-1e-3, 1e-3, nq)
        thd = qd + rng.uniform(-0.5, 0.5, nq)
        y = R.P.output(q)
        ref = np.column_stack([y + rng.uniform(-0.02, 0.02, nq)] + [rng.uniform(-0.5, 0.5, nq) for _ in range(4)])
        out.append((np.concatenate([q, qd, th, thd]), ref, np.linalg.cond(J)))
    return out


def _check_step(ctrl, R, q0):
    """The compiled step against :class:`Reference` at random states: tolerance 10 times the
    differences' estimated truncation plus round-off, 1e-12 of |u| and of the spring torque
    K |theta - q| per unit of cond(J); returns the worst difference (N m)."""
    nq = len(q0)
    assert (ctrl.nx, ctrl.nmeas, ctrl.ns, ctrl.relative_degree) == (4 * nq, 0, 1, (4,) * nq)
    worst = 0.0
    for x, ref, cond in _states(R, q0):
        u = ctrl.step_x(0.0, x, ref)
        assert ctrl.last_status == 0
        r = R.law(x, ref)
        tol = 10 * r["err"] + 1e-12 * cond * (np.abs(r["u"]) + np.abs(R.K * (x[2 * nq:3 * nq] - x[:nq])) + 1.0)
        assert np.all(np.abs(u - r["u"]) <= tol), (u - r["u"], tol)
        worst = max(worst, float(np.max(np.abs(u - r["u"]))))
    return worst


@pytest.mark.exactness("flexible_passivity")
def test_the_c_step_is_004s_law_written_out_with_pinocchio(planar):
    # a planar 3-joint arm (x, y, yaw): fast to compile, the exactness test of the fast tier
    system, ctrl, R = planar
    assert _check_step(ctrl, R, np.array([1.2, -1.0, -0.2])) < 1e-6
    # feedback_x: z = [y, y', y'', y'''] per output; y, y' and y'' against Pinocchio's
    x, _, _ = _states(R, np.array([1.2, -1.0, -0.2]), n=1, seed=3)[0]
    q, qd = x[:3], x[3:6]
    z = ctrl.feedback_x(x)[2].reshape(3, 4)
    J, drift = R.P.output_jacobian_and_drift(q, qd)
    qdd, _ = R.jet(x)
    assert np.allclose(z[:, 0], R.P.output(q), atol=1e-12)
    assert np.allclose(z[:, 1], J @ qd, atol=1e-12)
    assert np.allclose(z[:, 2], J @ qdd + drift, atol=1e-9)


@pytest.mark.slow
def test_the_c_step_of_the_ur5_example_is_004s_law(setup):
    system, ctrl, R = setup
    worst = _check_step(ctrl, R, np.array([1, -1, 1, -1, 1, -1.0]))
    assert worst < 1e-6  # N m (measured 3.5e-7)


def _run(system, ctrl, *, rate, dt, duration, offset=OFFSET, perturbation=0.0):
    model = mac.build_model(system)
    sim = system.simulation or default_simulation(system, model)
    sim = dataclasses.replace(sim, rate=rate, dt=dt, duration=duration, offset=offset)
    run = dataclasses.replace(system, simulation=sim)
    result = run_scenario(ctrl, run, perturbation=perturbation)
    result.system = run  # the run's reference: y(q0) + offset, then the move
    return result


def _lyapunov(R, result, every):
    """V, |s_o|, |s_m|, |z| and |e| at every `every`-th recorded tick, from the plant's states."""
    from mac.harness.simulate import scenario_reference

    out = []
    xs, ts = np.asarray(result.x), np.asarray(result.t)
    reference = scenario_reference(result.system, xs[0, :6], 4)
    for k in range(0, len(ts), every):
        ref = np.column_stack(reference(ts[k])[:5])
        r = R.law(xs[k], ref)
        out.append([ts[k], r["V"], *(np.linalg.norm(r[key]) for key in ("s_o", "s_m", "z", "e"))])
    return np.array(out)


def _check_decrease(L, rel):
    """V non-increasing up to `rel` of V(0) per sample (the integrator's and the differences'
    error: RK4 at omega dt <= 0.07 keeps the energy to about 1e-8 per step)."""
    dV = np.diff(L[:, 1])
    assert np.all(dV <= rel * L[0, 1]), (dV.max() / L[0, 1])


@pytest.mark.slow
def test_v_decreases_and_the_errors_converge_under_continuous_control(setup):
    system, ctrl, R = setup
    r = _run(system, ctrl, rate=None, dt=1e-4, duration=1.5)
    L = _lyapunov(R, r, 250)
    _check_decrease(L, 1e-6)
    assert L[-1, 1] < 1e-4 * L[0, 1]
    for col in (2, 3, 4, 5):  # s_o, s_m, z, e
        assert L[-1, col] < 1e-2 * max(L[:, col].max(), 1e-12)


@pytest.mark.slow
def test_at_1khz_the_errors_converge(setup):
    system, ctrl, R = setup
    r = _run(system, ctrl, rate=1000.0, dt=1e-4, duration=2.0)
    L = _lyapunov(R, r, 100)
    assert np.all(r.status == 0)
    assert L[-1, 1] < 1e-3 * L[0, 1]
    assert L[-1, 5] < 1e-2 * L[0, 5]
    assert r.final_position_error() < 1e-4  # m
    # the report's line of V (the law's own function at the plant's states) starts at the V
    # computed here
    from mac.harness.lawharness import harness_of

    line = harness_of(system).report_lines(r.system, r)[-1]
    V0 = float(line.split(": ")[1].split(" J")[0])
    assert V0 == pytest.approx(L[0, 1], rel=1e-2)  # (printed to 3 digits)


@pytest.mark.slow
def test_convergence_regardless_of_the_joint_stiffness(tmp_path):
    # 100 times softer springs (lowest motor frequency 17 rad/s instead of 160), default gains
    import yaml

    d = yaml.safe_load(EXAMPLE.read_text())
    d["name"] = "ur5_soft_passivity"
    d["arms"][0]["joint_stiffness"] = [300.0, 300.0, 300.0, 80.0, 80.0, 80.0]
    (tmp_path / "soft.yaml").write_text(yaml.safe_dump(d))
    system = mac.load_system(tmp_path / "soft.yaml")
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    R = Reference(system)
    r = _run(system, ctrl, rate=None, dt=2e-4, duration=2.0)
    L = _lyapunov(R, r, 100)
    _check_decrease(L, 1e-6)
    assert L[-1, 1] < 1e-3 * L[0, 1]
    assert L[-1, 5] < 1e-2 * L[0, 5]


@pytest.mark.slow
@pytest.mark.parametrize("p", [0.01, -0.01, 0.05, -0.05])
def test_on_wrong_plants_the_error_stays_bounded_by_the_move(setup, p):
    # the default move is 5 cm and 0.1 rad; at 1 kHz with links p off the model
    system, ctrl, _ = setup
    r = _run(system, ctrl, rate=1000.0, dt=1e-4, duration=2.0, offset=None, perturbation=p)
    assert np.all(np.isfinite(r.e))
    assert r.max_position_error() < 0.05 and r.max_orientation_error() < 0.1
