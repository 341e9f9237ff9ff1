"""The generated C: agreement with CasADi and Pinocchio, the C API on its own, the float build,
byte-identical output, atomic output folders, status codes (compiles C)."""
from __future__ import annotations

import dataclasses
import filecmp
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import mac
from mac.build import CFLAGS, BuildError, build_shared, compiler_command
from mac.design import design_channel
from mac.harness.reference import PinocchioSystem

from conftest import EXAMPLES, riccati_gain
from ref_numeric import hamiltonian_roundoff, lsoda_riccati_error


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    out = {}
    for ex in ("puma560", "ur5"):
        d = tmp_path_factory.mktemp(ex) / "out"
        out[ex] = (mac.compile(EXAMPLES / f"{ex}.yaml", d, log=lambda m: None), d)
    return out


def _states(rng, n=8):
    return [(rng.uniform(-2.5, 2.5, 6), rng.uniform(-1.5, 1.5, 6)) for _ in range(n)]


@pytest.mark.parametrize("ex", ["puma560", "ur5"])
def test_c_model_functions_equal_casadi(compiled, ex, rng):
    ctrl, _ = compiled[ex]
    model = mac.build_model(mac.load_system(EXAMPLES / f"{ex}.yaml"))
    # the C is CasADi's code of the same expression graph, one IEEE operation per statement in
    # the graph's order, built -std=c99 (ISO C: GCC contracts no a * b + c into an FMA), so the
    # same operations on the same inputs give the same bits (measured: equal, all 8 states)
    for q, qd in _states(rng):
        np.testing.assert_array_equal(ctrl.mass_matrix(q), model.mass_matrix(q))
        np.testing.assert_array_equal(ctrl.bias(q, qd), model.bias(q, qd))
        np.testing.assert_array_equal(ctrl.gravity(q), model.gravity(q))
        np.testing.assert_array_equal(ctrl.output(q), model.output(q))
        np.testing.assert_array_equal(ctrl.output_jacobian(q), model.output_jacobian(q))
        np.testing.assert_array_equal(ctrl.output_drift(q, qd), model.output_drift(q, qd))
        np.testing.assert_array_equal(ctrl.tip_pose(q, "arm"), model.tip_pose(q, "arm"))


@pytest.mark.parametrize("ex", ["puma560", "ur5"])
def test_c_feedback_equals_computed_torque_from_pinocchio(compiled, ex, rng):
    ctrl, _ = compiled[ex]
    system = mac.load_system(EXAMPLES / f"{ex}.yaml")
    ref = PinocchioSystem(system)
    ch = design_channel(2, system.controller.zeta, system.controller.omega_n, system.controller.lq)
    used = 0
    for q, qd in _states(rng):
        J, drift = ref.output_jacobian_and_drift(q, qd)
        if np.linalg.cond(J) > 1e6:
            continue
        used += 1
        M, b = ref.mass_matrix(q), ref.bias(q, qd)
        alpha = b - M @ np.linalg.solve(J, drift)   # seed 001, eq. 5
        beta = M @ np.linalg.inv(J)
        # both sides solve with J (backward stable): n eps cond(J) relative, n = 6 (measured at
        # most 1.6 eps cond(J), 0.27 of the bound; 2.3e-13 relative)
        tol = 6 * np.finfo(float).eps * np.linalg.cond(J)
        assert np.abs(ctrl.alpha(q, qd) - alpha).max() <= tol * np.abs(alpha).max()
        assert np.abs(ctrl.beta(q, qd) - beta).max() <= tol * np.abs(beta).max()
        # z = [y, y'] (zyx Euler angles): the two kinematics' roundings, n eps with n = 36 (two
        # sides, six joints, three per joint's product and trigonometry), of the reach for the
        # positions; the angles' of 1 over cos(pitch) (yaw and roll are atan2s of a pair of length
        # cos(pitch)), their rates' of |y'| over cos^2 (B^-1's 1 / cos and its derivative along
        # the angle's error).  Measured at most 0.055 of those (4.4e-16 rad at cos 0.40)
        z = ctrl.transform(q, qd)
        y, yd_ref = ref.output(q), J @ qd
        n_eps, cb = 36 * np.finfo(float).eps, abs(np.cos(y[4]))
        tol_y = n_eps * np.r_[np.full(3, max(1.0, np.abs(y[:3]).max())), np.full(3, 1 / cb)]
        tol_yd = n_eps * max(1.0, np.abs(yd_ref).max()) * np.r_[np.ones(3), np.full(3, 1 / cb ** 2)]
        assert np.all(np.abs(z[0::2] - y) <= tol_y), (z[0::2] - y, tol_y)
        assert np.all(np.abs(z[1::2] - yd_ref) <= tol_yd), (z[1::2] - yd_ref, tol_yd)
        # one step: tau = alpha + beta v, v = yd'' - k1 e - k2 e' - K_lq e  (001, eq. 9-16)
        y = ref.output(q)
        yd, yd_dot, yd_ddot = y + rng.normal(0, 0.01, 6), rng.normal(0, 0.1, 6), rng.normal(0, 0.5, 6)
        e, ed = y - yd, J @ qd - yd_dot
        v = yd_ddot - ch.k[0] * e - ch.k[1] * ed - ch.lq_gain[0][0] * e - ch.lq_gain[0][1] * ed
        tau = ctrl.step(0.0, q, qd, yd, yd_dot, yd_ddot)
        assert ctrl.last_status == 0
        # alpha's and beta's bound on the scale of tau's terms (measured at most 0.28 eps
        # cond(J) of |alpha| + |beta| |v|, 0.05 of the bound; 5.9e-15 relative)
        scale = np.abs(alpha).max() + np.abs(beta).max() * np.abs(v).max()
        np.testing.assert_allclose(tau, alpha + beta @ v, rtol=0, atol=tol * scale)
    # the skip must not empty the check: cond(J) > 1e6 is rare (0.2 % of PUMA states, measured
    # over 2000); both examples' seeds use all 8 states (measured)
    assert used >= 6, used


def test_generated_c_compiles_alone_and_matches_the_extension(compiled, tmp_path):
    ctrl, out = compiled["puma560"]
    main = tmp_path / "main.c"
    main.write_text(textwrap.dedent("""\
        #include <stdio.h>
        #include "puma560.h"
        int main(void) {
          puma560_work w;
          puma560_real q[6] = {0.1, 0.7, 2.9, 0.2, 0.6, 1.4}, qd[6] = {0.1, -0.2, 0.3, 0.1, 0, -0.1};
          puma560_real yd[6] = {0.55, -0.1, 0.0, 1.5, 0.1, 1.6}, z6[6] = {0};
          puma560_real tau[6];
          int i, s;
          puma560_init(&w);
          s = puma560_step(&w, 0.0, q, qd, yd, z6, z6, tau);
          printf("%d", s);
          for (i = 0; i < 6; ++i) printf(" %.17g", tau[i]);
          printf("\\n");
          return 0;
        }
        """))
    exe = tmp_path / "ctl"
    sources = sorted(str(p) for p in (out / "c").glob("*.c"))
    r = subprocess.run([*compiler_command(), *CFLAGS, "-I", str(out / "c"), str(main), *sources, "-o", str(exe), "-lm"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # not a single warning
    got = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    ctrl.reset()
    tau = ctrl.step(0.0, [0.1, 0.7, 2.9, 0.2, 0.6, 1.4], [0.1, -0.2, 0.3, 0.1, 0, -0.1],
                    [0.55, -0.1, 0.0, 1.5, 0.1, 1.6], np.zeros(6), np.zeros(6))
    assert int(got[0]) == ctrl.last_status == 0
    # the same C source built with the same floating-point flags (-std=c99 -O2; the extension
    # adds -fno-strict-aliasing only), and %.17g prints a double exactly: the same bits
    # (measured: equal)
    np.testing.assert_array_equal([float(v) for v in got[1:]], tau)


def test_same_input_same_bytes_and_file_banner(tmp_path):
    a = mac.compile(EXAMPLES / "puma560.yaml", tmp_path / "a", log=lambda m: None)
    mac.compile(EXAMPLES / "puma560.yaml", tmp_path / "b", log=lambda m: None, build=False)
    names = sorted(p.name for p in (tmp_path / "a" / "c").iterdir())
    match, mismatch, errors = filecmp.cmpfiles(tmp_path / "a" / "c", tmp_path / "b" / "c", names, shallow=False)
    assert mismatch == [] and errors == [] and len(match) == len(names) >= 8
    assert (tmp_path / "a" / "controller.json").read_bytes() == (tmp_path / "b" / "controller.json").read_bytes()
    digest = mac.load_system(EXAMPLES / "puma560.yaml").digest
    for n in names:
        head = (tmp_path / "a" / "c" / n).read_text().splitlines()[0]
        mark = "#" if n == "CMakeLists.txt" or n.endswith(".mk") else "/*"
        assert head.startswith(f"{mark} Generated by mac {mac.__version__} from puma560.yaml; description sha256 {digest}")
    assert a.name == "puma560"


def test_failed_compile_leaves_no_output_folder(tmp_path, system_file):
    bad = system_file({"name": "p3", "arms": [{"name": "a", "dh": "planar3"}], "task": {"orientation": "zyx"}})
    with pytest.raises(mac.DescribeError, match="6 outputs for 3 joints"):
        mac.compile(bad, tmp_path / "out", log=lambda m: None)
    assert list(tmp_path.iterdir()) == [bad]
    # an existing folder is replaced only by a complete one
    mac.compile(EXAMPLES / "puma560.yaml", tmp_path / "out", log=lambda m: None, build=False)
    before = sorted(p.name for p in (tmp_path / "out" / "c").iterdir())
    with pytest.raises(mac.DescribeError):
        mac.compile(bad, tmp_path / "out", log=lambda m: None)
    assert sorted(p.name for p in (tmp_path / "out" / "c").iterdir()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "system.yaml"]


def test_build_error_carries_command_folder_and_stderr(compiled, tmp_path):
    _, out = compiled["puma560"]
    c = tmp_path / "c"
    c.mkdir()
    for p in (out / "c").iterdir():
        (c / p.name).write_bytes(p.read_bytes())
    (c / "puma560_runtime.c").write_text((c / "puma560_runtime.c").read_text() + "\nint unused_fn(int x) { }\n")
    with pytest.raises(BuildError) as info:
        build_shared(c, tmp_path / "lib", "puma560")
    err = info.value
    assert err.folder == c and "-Werror" in err.command and "unused_fn" in err.stderr


def test_load_in_a_fresh_process(compiled):
    _, out = compiled["ur5"]
    code = ("import mac, numpy as np; c = mac.load(%r); q = np.array([0.3, -1.2, 1.5, -0.8, 1.2, 0.4]);"
            "print(repr(c.step(0.0, q, np.zeros(6), c.output(q), np.zeros(6), np.zeros(6)).tolist()), c.last_status)" % str(out))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert r.returncode == 0, r.stderr
    tau_txt, status = r.stdout.rsplit(" ", 1)
    ctrl = compiled["ur5"][0]
    q = np.array([0.3, -1.2, 1.5, -0.8, 1.2, 0.4])
    # at rest on target tau = alpha = b - M J^-1 drift with qd = 0 is G(q) itself: against
    # Pinocchio's gravity torque, the two recursions' 6 n roundings each of the largest torque
    # (measured 7.4e-16 N m, 0.0015 of that: a worst case of 72 roundings at full size, where
    # gravity's few terms per body mostly round exactly)
    G = PinocchioSystem(mac.load_system(EXAMPLES / "ur5.yaml")).gravity(q)
    np.testing.assert_allclose(eval(tau_txt), G, rtol=0, atol=12 * 6 * np.finfo(float).eps * np.abs(G).max())
    np.testing.assert_allclose(eval(tau_txt), ctrl.step(0.0, q, np.zeros(6), ctrl.output(q), np.zeros(6), np.zeros(6)),
                               rtol=0, atol=0)  # the same library in this process, to the bit
    assert int(status) == 0


def test_nonfinite_input_holds_last_torque(compiled):
    ctrl, _ = compiled["puma560"]
    q, qd = np.array([0.1, 0.7, 2.9, 0.2, 0.6, 1.4]), np.zeros(6)
    ctrl.reset()
    good = ctrl.step(0.0, q, qd, ctrl.output(q), np.zeros(6), np.zeros(6))
    for bad in (np.nan, np.inf, -np.inf):
        qb = q.copy()
        qb[2] = bad
        tau = ctrl.step(0.001, qb, qd, ctrl.output(q), np.zeros(6), np.zeros(6))
        assert ctrl.last_status == ctrl.status_codes["NONFINITE_INPUT"] | ctrl.status_codes["HELD"]
        np.testing.assert_array_equal(tau, good)
    tau = ctrl.step(np.nan, q, qd, ctrl.output(q), np.zeros(6), np.zeros(6))
    assert ctrl.last_status == ctrl.status_codes["NONFINITE_INPUT"] | ctrl.status_codes["HELD"]
    assert np.all(np.isfinite(tau))


def test_float_build_tracks_the_double_build(tmp_path, rng, example_controller):
    system = mac.load_system(EXAMPLES / "puma560.yaml")
    fsys = dataclasses.replace(system, codegen=dataclasses.replace(system.codegen, real="float"))
    cf = mac.compile(fsys, tmp_path / "f", log=lambda m: None)
    cd = example_controller("puma560")
    assert "typedef float puma560_real" in (tmp_path / "f" / "c" / "puma560.h").read_text()
    worst, used = 0.0, 0
    ref = PinocchioSystem(system)
    for q, qd in _states(rng, 20):
        y = cd.output(q)
        td = cd.step(0.0, q, qd, y + 0.01, np.zeros(6), np.zeros(6))
        tf = cf.step(0.0, q, qd, y + 0.01, np.zeros(6), np.zeros(6))
        if cd.last_status == 0 and cf.last_status == 0:
            # the float build's solve with J (backward stable): n eps_float cond(J) relative,
            # n = 6, cond(J) from Pinocchio's Jacobian (the double build's error is 2^-29 of it)
            J, _ = ref.output_jacobian_and_drift(q, qd)
            bound = 6 * np.finfo(np.float32).eps * np.linalg.cond(J)
            worst = max(worst, np.abs(tf - td).max() / np.abs(td).max() / bound)
            used += 1
    # measured at most 0.14 of the bound over 200 states (5e-6 relative, cond(J) up to 800)
    assert used >= 10 and worst < 1, (used, worst)


def test_finite_horizon_lq_table_in_c(tmp_path):
    """With lq.horizon the C step interpolates the tabulated Riccati gain in t (on the
    log-warped grid the compiler uses: rows dense near the horizon)."""
    system = mac.load_system(EXAMPLES / "puma560.yaml")
    lq = {"q": 100.0, "r": 0.01, "horizon": 1.0}
    fh = dataclasses.replace(system, controller=dataclasses.replace(system.controller, lq=lq))
    ctrl = mac.compile(fh, tmp_path / "fh", log=lambda m: None)
    ch = design_channel(2, system.controller.zeta, system.controller.omega_n, lq, lq_grid="log")
    assert ch.lq_warp > 0 and 50 < len(ch.lq_times) < 150  # measured 62 rows
    q, qd = np.array([0.1, 0.7, 2.9, 0.2, 0.6, 1.4]), np.array([0.1, -0.2, 0.3, 0.1, 0.0, -0.1])
    alpha, beta, z = ctrl.alpha(q, qd), ctrl.beta(q, qd), ctrl.transform(q, qd)
    yd = z[0::2] + 0.01
    e, ed = z[0::2] - yd, z[1::2]
    for t in (0.0, 0.3333, 0.8, 0.999, 1.5):
        K = ch.gain_at(t)
        v = -ch.k[0] * e - ch.k[1] * ed - K[0] * e - K[1] * ed
        tau = ctrl.step(t, q, qd, yd, np.zeros(6), np.zeros(6))
        # the same alpha and beta: round-off of tau's sums (6 terms) and of the C's warped
        # interpolation weight (an exp and a log, 2 each), 10 eps of |alpha| + |beta| |v|
        # (measured at most 4.5 eps of it, 8.5e-14 N m)
        scale = np.abs(alpha).max() + np.abs(beta).max() * np.abs(v).max()
        np.testing.assert_allclose(tau, alpha + beta @ v, rtol=0, atol=10 * np.finfo(float).eps * scale)
    np.testing.assert_allclose(ch.gain_at(1.5), 0, atol=1e-9)  # P(T) = S = 0, held past T
    # the table the C interpolates, at all its interior times, against the exact Hamiltonian
    # propagation of the Riccati equation (conftest.riccati_gain), to LSODA's error at design's
    # tolerances (ref_numeric.lsoda_riccati_error: an independent solve at them against one 1000x
    # tighter, x 2 for design's own step sequence) plus the reference's round-off: measured
    # 1.6e-10 of the largest gain, 0.50 of the bound
    c = system.controller
    K_ref = riccati_gain(c.zeta, c.omega_n, lq["q"], lq["r"], lq["horizon"], ch.lq_times)
    err = np.abs(ch.lq_gain - K_ref).max() / np.abs(K_ref).max()
    bound = (2 * lsoda_riccati_error(ch.A_cl, lq["q"], lq["r"], lq["horizon"], ch.lq_times).max()
             + hamiltonian_roundoff(lq["horizon"]))
    assert err < bound, (err, bound)
    assert np.abs(K_ref[len(K_ref) // 2]).min() > 1.0  # mid-horizon, a gain far from P(T) = 0


def test_cli_compile_and_simulate(tmp_path):
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-m", "mac", "compile", str(EXAMPLES / "ur5.yaml"), "-o", str(out)],
                       capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert r.returncode == 0, r.stderr
    assert "describe" in r.stdout and "build" in r.stdout and (out / "c" / "ur5.h").is_file()
    png = tmp_path / "err.png"
    r = subprocess.run([sys.executable, "-m", "mac", "simulate", str(EXAMPLES / "puma560_table1.yaml"),
                        "-o", str(tmp_path / "s"), "--plot", str(png)],
                       capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert r.returncode == 0, r.stderr
    assert "max position error" in r.stdout and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    err_mm = float(r.stdout.split("max position error ")[1].split(" mm")[0])
    # exact model along the trajectory at the fitted 166.7 Hz: seed 001, Table 1 prints 0.008 mm,
    # which the zero-order hold cannot meet at the 3.2 s move the paper's velocity / position
    # ratio gives (docs/verification.md, reading D): within tests/test_paper.py's ZERO_BAND of
    # it, 1.7x (measured 0.00499 mm, 0.62x)
    assert 0.008 / 1.7 <= err_mm < 0.008 * 1.7, err_mm
    assert "(max over 10-13.2 s, simulate.window)" in r.stdout


def test_redundant_panda_feedback_equals_the_engine(tmp_path, rng):
    """7 joints, 6 outputs: the C alpha, beta (minimum-norm inverse plus the null-space
    damping term) equal the engine's symbolic ones, and A beta = I, A alpha = -b."""
    from mac.compiler import control_law

    system = mac.load_system(EXAMPLES / "panda.yaml")
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    model = mac.build_model(system)
    lin = control_law(system, model).linearization
    eps = np.finfo(float).eps
    for _ in range(5):
        q, qd = rng.uniform(-1.5, 1.5, 7), rng.uniform(-1, 1, 7)
        x = np.r_[q, qd]
        alpha, beta = lin("alpha", x).ravel(), lin("beta", x)
        M, b, J, dr = model.mass_matrix(q), model.bias(q, qd), model.output_jacobian(q), model.output_drift(q, qd)
        # the same expressions in two evaluation orders, the minimum-norm inverse a solve with
        # J J' (backward stable: n eps cond(J)^2, n = 6) of their largest entry; measured at most
        # 1.5e-14 relative (cond(J) 20 .. 39), 0.008 of the bound
        tol = 6 * eps * np.linalg.cond(J) ** 2
        np.testing.assert_allclose(ctrl.alpha(q, qd), alpha, rtol=0, atol=tol * np.abs(alpha).max())
        np.testing.assert_allclose(ctrl.beta(q, qd), beta, rtol=0, atol=tol * np.abs(beta).max())
        # decoupling: y'' = Jy M^-1 (tau - b) + drift = v for tau = alpha + beta v: the solve
        # with M here (n eps cond(M) of x = M^-1 (tau - b), n = 7) through |J|, and tau - b's
        # error (alpha's and beta's above, 3 roundings of its sum) through |J M^-1|, plus eps
        # |drift| (the engine's alpha and beta held to the C's tolerance above).  Measured at most
        # 5e-14, 1e-5 of the bound: it stacks worst cases, n eps cond(J)^2 (cond^2 400 .. 1500) on
        # alpha and beta, and |J M^-1| (150 .. 210) on that; their real error is 0.008 of the first
        # (above) and not along J M^-1's large directions
        v = rng.normal(size=6)
        tau_b = alpha + beta @ v - b
        xs = np.linalg.solve(M, tau_b)
        ydd = J @ xs + dr
        JMi = np.linalg.norm(J @ np.linalg.inv(M), 2)
        tol_ydd = (np.linalg.norm(J, 2) * 7 * eps * np.linalg.cond(M) * np.linalg.norm(xs)
                   + JMi * (tol * (np.linalg.norm(alpha) + np.linalg.norm(beta, 2) * np.linalg.norm(v))
                            + 3 * eps * (np.linalg.norm(alpha) + np.linalg.norm(beta, 2) * np.linalg.norm(v) + np.linalg.norm(b)))
                   + eps * np.abs(dr).max())
        np.testing.assert_allclose(ydd, v, rtol=0, atol=tol_ydd)


def test_independent_arms_are_decoupled_block_by_block(tmp_path, system_file):
    """Arms in task space are factored one block each: a singular wrist on one arm damps that
    arm only (status bit 1), and the other arm's torques are those of its own controller."""
    left = {"name": "l", "dh": "puma560", "base": {"xyz": [0, 0.6, 0]}}
    right = {"name": "r", "dh": "puma560", "base": {"xyz": [0, -0.6, 0]}}
    two = mac.compile(mac.load_system(system_file({"name": "two", "arms": [left, right]}, "two.yaml")),
                      tmp_path / "two", log=lambda m: None)
    one = mac.compile(mac.load_system(system_file({"name": "one", "arms": [right]}, "one.yaml")),
                      tmp_path / "one", log=lambda m: None)
    assert "two_lu.h" in {p.name for p in (tmp_path / "two" / "c").iterdir()}
    assert "LU of the 6 x 6" in (tmp_path / "two" / "c" / "two_lu.h").read_text()
    q_l, q_r = np.array([0.1, 0.7, 2.9, 0.2, 0.0, 1.4]), np.array([0.3, 0.5, 2.5, 0.1, 0.8, 0.2])
    qd = np.linspace(-0.2, 0.2, 12)
    q = np.r_[q_l, q_r]
    yd = two.output(q) + 0.01
    zero = np.zeros(12)
    tau = two.step(0.0, q, qd, yd, zero, zero)
    assert two.last_status == two.status_codes["SINGULAR"]
    tau_r = one.step(0.0, q_r, qd[6:], yd[6:], zero[6:], zero[6:])
    assert one.last_status == 0
    # block by block: the right arm's rows are the one-arm controller's expressions of its own
    # states, the same operations in the same order (no cross terms to sum), so the same bits
    # (measured: equal, both checks)
    np.testing.assert_array_equal(tau[6:], tau_r)
    # the left wrist bent: nothing is damped, and the right arm's torques are unchanged
    q[4] = 0.6
    tau = two.step(0.0, q, qd, yd, zero, zero)
    assert two.last_status == 0
    np.testing.assert_array_equal(tau[6:], tau_r)
