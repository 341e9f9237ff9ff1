"""Firmware-grade C: sanitizers, fuzzing, singular configurations (compiles C)."""
from __future__ import annotations

import dataclasses
import subprocess
from pathlib import Path

import numpy as np
import pytest

import mac
from mac.build import CFLAGS, compiler_command, driver_defines
from mac.emit import CSRC

import ref_surface
from conftest import EXAMPLES, damped_solve
from refsolve import condition_estimate

SAN = ["-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]


def _fuzz_binary(outdir: Path, name: str, exe: Path) -> Path:
    cdir = outdir / "c"
    r = subprocess.run([*compiler_command(), *CFLAGS, *SAN, *driver_defines(name), "-I", str(cdir), str(CSRC / "mac_fuzz.c"),
                        *sorted(str(p) for p in cdir.glob("*.c")), "-o", str(exe), "-lm"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return exe


#: the laws without <name>_step (issue 11): DC motors with voltage input (relative degree 3,
#: x = [q, qd, i]), elastic joints (r = 4, x = [q, qd, theta, theta_d]), two elastic arms holding
#: an object (the pose r = 4, arm 0's internal wrench r = 2), a hybrid position/force UR5 (its
#: step reads a wrist wrench, fuzzed too) and the worker / co-worker pair (a force row coupling
#: both arms, one 12 x 12 block); each goes through the rigid
#: examples' checks, double and float (":float")
STATE_SPACE_LAWS = ["puma560_voltage", "ur5_flexible", "two_planar3_flexible", "ur5_hybrid", "two_ur5_coworker",
                    "two_ur5_leader_follower", "two_ur5_lf_push"]
Q_PUMA_WRIST = [0.1, 0.7, 2.9, 0.2, 0.0, 1.4]   # q5 = 0: joints 4 and 6 aligned
Q_UR5_WRIST = [0.3, -1.2, 1.5, -0.4, 0.0, 0.2]  # q5 = 0: joints 4 and 6 parallel
SINGULAR_Q = {"puma560_voltage": Q_PUMA_WRIST, "ur5_flexible": Q_UR5_WRIST, "two_planar3_flexible": None,
              "ur5_hybrid": Q_UR5_WRIST, "two_ur5_coworker": None, "two_ur5_leader_follower": None,
              "two_ur5_lf_push": None}


def system_of(example: str):
    """The system of examples/<example>.yaml; ``<example>:float`` is its single-precision build,
    ``<example>:size`` its size-first one (``codegen.optimize``), ``<example>:float:size`` both."""
    name, *flags = example.split(":")
    system = mac.load_system(EXAMPLES / f"{name}.yaml")
    if "float" in flags:
        system = dataclasses.replace(system, codegen=dataclasses.replace(system.codegen, real="float"))
    if "size" in flags:
        system = dataclasses.replace(system, codegen=dataclasses.replace(system.codegen, optimize="size"))
    return system


#: the laws of an object sliding on a surface (002, 003)
CONSTRAINED_LAWS = [("two_planar3_circle", None), ("two_planar3_circle_adaptive", None), ("two_puma560_slide", None)]


def fuzz_clean(system, tmp_path: Path, singular=None) -> subprocess.CompletedProcess:
    """`system` compiled and run by csrc/mac_fuzz.c (4000 ticks of random, extreme and
    non-finite states, references and readings) under ASan and UBSan: no sanitizer report,
    every check of the driver passed ("failures 0"); the run, for its status counts."""
    mac.compile(system, tmp_path / "out", log=lambda m: None, build=False)
    exe = _fuzz_binary(tmp_path / "out", system.name, tmp_path / "fuzz")
    args = [str(exe), "4000"] + ([str(v) for v in singular] if singular else [])
    r = subprocess.run(args, capture_output=True, text=True, env={"ASAN_OPTIONS": "detect_leaks=0",
                                                                  "UBSAN_OPTIONS": "print_stacktrace=1"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr
    assert r.stdout.strip().endswith("failures 0"), r.stdout
    return r


@pytest.mark.parametrize("example, singular", [
    # PUMA 560 with the wrist stretched (q5 = 0: joints 4 and 6 aligned)
    ("puma560", Q_PUMA_WRIST),
    ("two_puma560", None),
    # the float build under the sanitizers too, at the stretched wrist
    ("puma560_float", Q_PUMA_WRIST),
    # the first arm's wrist stretched: its Jacobian block goes to damped least squares
    ("two_puma560", [0.1, 0.7, 2.9, 0.2, 0.0, 1.4, 0.3, 0.5, 2.5, 0.1, 0.8, 0.2]),
    # a redundant closed chain (issue 14): each arm's (J J') block, the first arm stretched
    # straight up (q2 = q4 = q6 = 0: joints 1, 3, 5, 7 on one line, J J' singular)
    ("two_panda", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.8, 0.1, 0.2, 0.1, -2.0, 0.1, 2.0, 0.8]),
    # hinge grasps (001's chain): the passive joints' exact zero torque, the projected grasp
    # inverse; the slow tier
    pytest.param("two_puma560_hinge", None, marks=pytest.mark.slow),
    # step_x and feedback_x of the laws without step (random currents, motor angles and rates
    # in [-5, 5]); the float builds in the slow tier
    *[(e, SINGULAR_Q[e]) for e in STATE_SPACE_LAWS],
    # the plan follower (001 Fig. 3, runtime_plan.inc): the leader's references feed the follower
    ("two_puma560_table2", None),
    *[pytest.param(f"{e}:float", SINGULAR_Q[e], marks=pytest.mark.slow) for e in STATE_SPACE_LAWS],
    # the direct laws of an object on a surface (issue 15): 002's force integral and 003's 71
    # estimates as persistent state (checked finite after every tick), random (unclosed) joint
    # states where J_r can be singular
    *CONSTRAINED_LAWS, *[pytest.param(f"{e}:float", None, marks=pytest.mark.slow) for e, _ in CONSTRAINED_LAWS],
    # the size-first build's run-time solves and stages (mac.laws.base.staged), float as on a chip
    pytest.param("two_puma560_slide:float:size", None, marks=pytest.mark.slow),
    # 003 in space: 130 estimates (two PUMA 560 and the box); not on the chip (its law is 2.4x
    # the slide's instructions)
    ("two_puma560_slide_adaptive", None), pytest.param("two_puma560_slide_adaptive:float", None, marks=pytest.mark.slow),
])
def test_fuzz_under_sanitizers(tmp_path, example, singular):
    system = system_of(example)
    r = fuzz_clean(system, tmp_path, singular)
    counts = {int(l.split()[1].rstrip(":")): int(l.split()[2]) for l in r.stdout.splitlines() if l.startswith("status")}
    assert counts.get(0, 0) > 0                                  # ordinary ticks
    injected = int(r.stdout.split("non-finite inputs")[1].split()[0])
    assert injected > 300                                        # a quarter of the ticks, about half invalid
    assert sum(v for s, v in counts.items() if s & 2) >= injected  # every non-finite input flagged
    constrained = system.object is not None and system.object.constraint is not None
    if not system.sensors and not constrained:
        assert all(s & 16 for s in counts if s & 2)               # ... and its torque marked held
    elif constrained:  # a non-finite force reading alone: its reference instead, a fresh torque
        assert sum(v for s, v in counts.items() if s & 2 and not s & 16) > 50
    else:  # a non-finite sensor value alone: the contact model's wrench, a fresh torque
        assert sum(v for s, v in counts.items() if s & 2 and not s & 16) > 50
        assert any(s & 64 for s in counts) and any(not s & 64 for s in counts)  # NO_CONTACT
    if singular:
        assert sum(v for s, v in counts.items() if s & 1) > 0    # the stretched wrist is reported


needs_arm = pytest.mark.skipif(__import__("shutil").which("arm-none-eabi-gcc") is None
                               or __import__("shutil").which("qemu-system-arm") is None,
                               reason="apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm "
                                      "(.ci/run does)")


def assert_chip_matches_host(ctrl, model, out, work, *, n: int, seed: int) -> None:
    """Run the float image of the controller folder `out` on the emulated Cortex-M4F over n random
    states (the last one a stretched wrist: SINGULAR on the chip too) and check each tick's status
    and torques against the host float build `ctrl`."""
    from mac.harness.firmware import build_image, run_image, write_states

    rng = np.random.default_rng(seed)
    q, qd = rng.uniform(-2, 2, (n, 6)), rng.uniform(-1, 1, (n, 6))
    q[-1] = [0.1, 0.7, 2.9, 0.2, 0.0, 1.4]  # a stretched wrist: singular status on the chip too
    yd = np.array([ctrl.output(x) + 0.01 for x in q])
    ydd, yddd = rng.normal(0, 0.1, (n, 6)), rng.normal(0, 1, (n, 6))
    t = np.arange(n) * 1e-3
    work.mkdir()
    write_states(work / "states.h", "float", t, q, qd, yd, ydd, yddd)
    res = run_image(build_image(out, work), timeout=120)
    assert len(res) == n
    ctrl.reset()
    for k, (status, tau) in enumerate(res):
        host = ctrl.step(t[k], q[k], qd[k], yd[k], ydd[k], yddd[k])
        assert status == ctrl.last_status
        # float tolerance: two single-precision evaluations (x86 SSE vs the M4F's FPU and
        # newlib's sinf/atan2f) differ by a few ulps amplified by the condition number kappa of
        # the system the runtime solves for w (a backward-stable solve: relative error ~ eps_f
        # kappa). Measured |dtau| / (eps_f kappa max|tau|) <= 0.61 (kappa 21; at the stretched
        # wrist 0.37, kappa 2.9e4, 6.4e-4 relative): bound 4 eps_f kappa, where the old flat
        # 2e-3 was 20x the float-vs-double bound and 1e4x the error at a well-conditioned state
        kappa = _float_solve_condition(model.output_jacobian(q[k]), 1e-3)
        assert np.abs(tau - host).max() <= 4 * 2.0 ** -24 * kappa * max(1.0, np.abs(host).max()), (k, kappa, tau, host)
    assert res[-1][0] & ctrl.status_codes["SINGULAR"]


def _float_solve_condition(A, eps):
    """Condition number of the system the runtime solves for w: A itself (LU), or, when the
    runtime's conditioning estimate c of A (refsolve.condition_estimate) is below the
    threshold `eps`, the damped A A' + l^2 I of conftest.damped_solve."""
    import warnings

    from scipy.linalg import LinAlgWarning, lu_factor

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LinAlgWarning)  # an exactly singular A (c = 0) is meant
        exactly_singular = np.any(np.diag(lu_factor(A)[0]) == 0)
    c = 0.0 if exactly_singular else condition_estimate(A)
    if c >= eps:
        return np.linalg.cond(A)
    AAt = A @ A.T
    n = len(AAt)
    return np.linalg.cond(AAt + 1e-4 * np.trace(AAt) / n * (1 - (c / eps) ** 2) * np.eye(n))


@needs_arm
def test_cortex_m4f_footprint_and_emulated_run(tmp_path):
    """The float PUMA controller cross-compiles warning-free, fits 64 KiB flash / 8 KiB RAM,
    and on the emulated chip gives the host float build's torques."""
    from mac.build import cross_compile

    out = tmp_path / "out"
    ctrl = mac.compile(EXAMPLES / "puma560_float.yaml", out, log=lambda m: None)
    model = mac.build_model(mac.load_system(EXAMPLES / "puma560_float.yaml"))
    r = cross_compile(out, "cortex-m4f")
    assert r["flash"] < 64 * 1024 and r["ram"] < 8 * 1024, r
    assert_chip_matches_host(ctrl, model, out, tmp_path / "fw", n=25, seed=0)


def _closed_loop_states(ctrl, system, n: int, rng):
    """States x near consistent ones and their reference rows: the samples of a short
    closed-loop run of `ctrl` on the system's plant (mac.harness.simulate.run_scenario at
    1 kHz; the motors start where they hold the arm), then `n // 4` of them perturbed (joint
    angles by 0.05 rad, rates by 0.1 rad/s, the state beyond (q, qd) by 1 %); with wrist
    sensors also the wrenches they read (the run's, then 1 N / 0.01 N m of noise on the
    perturbed copies), else None."""
    from mac.harness.simulate import default_simulation, run_scenario, scenario_reference

    model = mac.build_model(system)
    if system.controller.formulation == "closed_chain":
        return (*_closed_chain_states(ctrl, system, model, n, rng), None)
    m = n - n // 4
    sim = dataclasses.replace(system.simulation or default_simulation(system, model), duration=(m - 1) * 1e-3,
                              dt=1e-3, rate=1000.0)
    system = dataclasses.replace(system, simulation=sim)
    res = run_scenario(ctrl, system)
    assert res.x.shape == (m, ctrl.nx) and np.all(res.status == 0), np.unique(res.status)
    rmax = max(ctrl.relative_degree)
    q0 = res.q[0]
    ref = scenario_reference(system, q0, rmax)
    refs = np.array([np.array([np.asarray(r, float) for r in ref(t)[:rmax + 1]]).T for t in res.t])
    x, t = res.x.copy(), res.t.copy()
    pick = rng.choice(m, n // 4)
    nq = ctrl.nq
    dx = np.concatenate([rng.normal(0, 0.05, (len(pick), nq)), rng.normal(0, 0.1, (len(pick), nq)),
                         x[pick, 2 * nq:] * rng.normal(0, 0.01, (len(pick), ctrl.nx - 2 * nq))], axis=1)
    meas = None
    if res.normal_force is not None:  # an object on a surface: its force sensor, then 1 N of noise
        meas = np.r_[res.normal_force, res.normal_force[pick] + rng.normal(0, 1, (len(pick), 1))]
    elif system.sensors:
        noise = np.tile([1.0] * 3 + [0.01] * 3, len(system.sensors))
        meas = np.r_[res.wrench, res.wrench[pick] + rng.normal(0, 1, (len(pick), noise.size)) * noise]
    return (np.r_[t, t[-1] + 1e-3 * np.arange(1, len(pick) + 1)], np.r_[x, x[pick] + dx], np.r_[refs, refs[pick]],
            meas)


def _closed_chain_states(ctrl, system, model, n: int, rng):
    """A closed chain's states at rest near consistent ones (the closed-loop harness does not
    give the internal-wrench outputs' references yet): object poses 2 cm / 0.02 rad around the
    simulate: block's, the arms closed by mac.closure, the motors where they hold the chain
    (the plant's initial_state), motor rates N(0, 0.05) rad/s; references 1 cm / 0.01 rad off
    the pose, at rest, internal wrench 0."""
    from mac.harness.plants import make_plant

    plant, sim = make_plant(system), system.simulation
    pose0 = np.asarray(sim.object_pose, float)
    rmax = max(ctrl.relative_degree)
    xs, refs = [], []
    for _ in range(n):
        pose = pose0 + rng.normal(0, 0.02, pose0.size)
        q = mac.closure(system, pose, sim.q0, model=model)
        x = plant.state(plant.initial_state(q, np.zeros(ctrl.nq)))
        x[3 * ctrl.nq:] += rng.normal(0, 0.05, ctrl.nq)
        ref = np.zeros((ctrl.ny, rmax + 1))
        ref[:pose0.size, 0] = pose + 0.01
        xs.append(x)
        refs.append(ref)
    return 1e-3 * np.arange(n), np.array(xs), np.array(refs)


def _run_on_chip(out: Path, work: Path, t, x, refs, meas) -> list:
    """step_x of the float controller in `out` on the emulated Cortex-M4F at every state: the
    image's (status, u) per state (mac.harness.firmware)."""
    from mac.harness.firmware import build_image, run_image, write_states_x

    work.mkdir()
    write_states_x(work / "states.h", "float", t, x, refs, meas)
    res = run_image(build_image(out, work), timeout=300)
    assert len(res) == len(t)
    return res


@needs_arm
@pytest.mark.parametrize("example", [*STATE_SPACE_LAWS[:2], "ur5_hybrid", "two_ur5_lf_push",
                                     pytest.param("two_planar3_flexible", marks=pytest.mark.slow)])
def test_cortex_m4f_state_space_laws(tmp_path, example, rng, record_property):
    """The float builds of the laws without <name>_step cross-compile warning-free for the
    Cortex-M4F (-Werror), fit 128 KiB flash / 8 KiB RAM (ur5_flexible's -O2 controller, 71 kB,
    does not fit the rigid PUMA's 64 KiB), and on the emulated chip step_x gives the host float
    build's inputs and status bits along a short closed-loop run (write_states_x), and at a
    stretched wrist SINGULAR on the chip too."""
    from mac.build import cross_compile

    system = system_of(f"{example}:float")
    out = tmp_path / "out"
    ctrl = mac.compile(system, out, log=lambda m: None)
    r = cross_compile(out, "cortex-m4f")
    c, rt = r["objects"][f"{system.name}_control"], r["objects"][f"{system.name}_runtime"]
    footprint = {"flash": r["flash"], "ram": r["ram"], "work": r["work"],
                 "text": c["text"] + rt["text"], "rodata": c["rodata"] + rt["rodata"],
                 "data": c["data"] + rt["data"], "bss": c["bss"] + rt["bss"]}
    record_property("cortex_m4f_footprint", footprint)
    print(f"{example} float Cortex-M4F -O2: {footprint}")
    assert r["flash"] < 128 * 1024 and r["ram"] < 8 * 1024, footprint
    t, x, refs, meas = _closed_loop_states(ctrl, system, 24, rng)
    singular = SINGULAR_Q[example]
    if singular is not None:  # the last state's arm at a stretched wrist (theta keeps its deflection)
        xs = x[-1].copy()
        nq = ctrl.nq
        if ctrl.nx > 2 * nq and ctrl.state_names[2 * nq].startswith("theta"):
            xs[2 * nq:3 * nq] += np.asarray(singular) - xs[:nq]
        xs[:nq] = singular
        t, x, refs = np.r_[t, t[-1] + 1e-3], np.r_[x, [xs]], np.r_[refs, refs[-1:]]
        meas = None if meas is None else np.r_[meas, meas[-1:]]
    res = _run_on_chip(out, tmp_path / "fw", t, x, refs, meas)
    ctrl.reset()
    for k, (status, u) in enumerate(res):
        host = ctrl.step_x(t[k], x[k], refs[k], None if meas is None else meas[k])
        assert status == ctrl.last_status, (k, status, ctrl.last_status)
        assert np.all(np.isfinite(u))
        if status & ctrl.status_codes["SINGULAR"]:
            continue  # the damped solve's own sensitivity (the rigid test bounds it); status checked
        # as the rigid test: a backward-stable solve, relative error ~ eps_f kappa, kappa from
        # the runtime's conditioning estimate of the systems the tick solved (measured
        # |du| / (eps_f kappa max|u|) <= 0.14 on ur5_flexible, 0.05 on puma560_voltage)
        kappa = 1.0 / ctrl.conditioning
        assert np.abs(u - host).max() <= 4 * 2.0 ** -24 * kappa * max(1.0, np.abs(host).max()), (k, kappa, u, host)
    if singular is not None:
        assert res[-1][0] & ctrl.status_codes["SINGULAR"]


def test_torque_limits_saturate_with_a_status(tmp_path, system_file):
    import numpy as np

    doc = {"name": "ur5l", "arms": [{"name": "arm", "tip": "tool0",
                                     "urdf": "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"}],
           "controller": {"torque_limits": True}}
    system = mac.load_system(system_file(doc))
    lim = system.controller.options.torque_limits
    np.testing.assert_allclose(lim, [150, 150, 150, 28, 28, 28])  # the URDF's effort limits
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    q = np.array([0.3, -1.2, 1.5, -0.8, 1.2, 0.4])
    tau = ctrl.step(0.0, q, np.zeros(6), ctrl.output(q), np.zeros(6), np.zeros(6))
    assert ctrl.last_status == 0 and np.all(np.abs(tau) < lim)
    tau = ctrl.step(0.0, q, np.zeros(6), ctrl.output(q) + 0.5, np.zeros(6), np.zeros(6))
    assert ctrl.last_status == ctrl.status_codes["SATURATED"]
    assert np.all(np.abs(tau) <= lim) and np.any(np.abs(tau) == lim)
    doc = {"name": "p", "arms": [{"name": "arm", "dh": "puma560"}], "controller": {"torque_limits": True}}
    with pytest.raises(mac.DescribeError, match="missing for arm.joint1"):
        mac.load_system(system_file(doc, "p.yaml"))


def test_singular_decoupling_matrix_falls_back_to_damped_least_squares(tmp_path, system_file):
    """Below the conditioning threshold eps the runtime solves w = A' (A A' + l^2 I)^-1 (v - b)
    with l^2 = 1e-4 trace(A A') / n (1 - (c / eps)^2), c the runtime's conditioning estimate
    (conftest.condition_estimate; a damping continuous at the threshold), and says so in the status."""
    import numpy as np

    from mac.design import design_channel

    doc = {"name": "pu", "arms": [{"name": "arm", "dh": "puma560"}], "controller": {"singular_threshold": 0.9}}
    system = mac.load_system(system_file(doc))
    ctrl = mac.compile(system, tmp_path / "out", log=lambda m: None)
    model = mac.build_model(system)
    q, qd = np.array([0.1, 0.7, 2.9, 0.2, 0.6, 1.4]), np.array([0.1, -0.2, 0.3, 0.1, 0.0, -0.1])
    yd = ctrl.output(q) + 0.01
    tau = ctrl.step(0.0, q, qd, yd, np.zeros(6), np.zeros(6))
    assert ctrl.last_status == ctrl.status_codes["SINGULAR"]
    A, b = model.output_jacobian(q), model.output_drift(q, qd)
    ch = design_channel(2, system.controller.zeta, system.controller.omega_n, system.controller.lq)
    e, ed = model.output(q) - yd, A @ qd
    v = -(ch.k[0] + ch.lq_gain[0][0]) * e - (ch.k[1] + ch.lq_gain[0][1]) * ed
    c = condition_estimate(A)
    assert c < 0.9
    w = damped_solve(A, v - b, c, 0.9)
    # round-off of two backward-stable solves of A A' + l^2 I (n eps cond each) carried into
    # M w + bias's terms; measured 7.1e-15 N m (half an ulp of |tau| = 70 N m), 5e-4 of the
    # bound 1.5e-11: cond = 66 is the worst case, and the damping keeps the solve benign
    M, h = model.mass_matrix(q), model.bias(q, qd)
    AAt, n = A @ A.T, len(q)
    l2 = 1e-4 * np.trace(AAt) / n * (1 - (c / 0.9) ** 2)
    bound = 2 * n * np.finfo(float).eps * np.linalg.cond(AAt + l2 * np.eye(n)) * (np.abs(M) @ np.abs(w) + np.abs(h)).max()
    np.testing.assert_allclose(tau, M @ w + h, rtol=0, atol=bound)
    with pytest.raises(mac.DescribeError, match="threshold in"):
        mac.load_system(system_file({**doc, "controller": {"singular_threshold": 2}}, "bad.yaml"))


def test_singular_output_map_in_float_never_gives_nan(tmp_path):
    """At the ZYX gimbal lock the float build's rotation entries are the float cosine of the
    float angle, cos(fl(pi/2)) = -4.4e-8 (not 0: the joint rotations carry c itself, not
    1 - (1 - c), which rounds to 0 in float), so the Euler rates' 1 / cos(pitch) is finite and
    the decoupling matrix's conditioning about 4e-8, far below the float threshold 1e-3: a
    fresh damped torque with SINGULAR, as in double.  Finite inputs that overflow inside
    (joint rates of 1e20 rad/s: their squares pass float's 3.4e38) report NONFINITE_INTERNAL,
    hold the last torque and write no NaN (step and feedback)."""
    import numpy as np

    ctrl = mac.compile(EXAMPLES / "puma560_float.yaml", tmp_path / "out", log=lambda m: None)
    codes = ctrl.status_codes
    q_ok, q_lock = np.array([0.1, 0.7, 2.9, 0.2, 0.6, 1.4]), np.array([0, 0, 0, 0, np.pi / 2, 0])
    good = ctrl.step(0.0, q_ok, np.zeros(6), ctrl.output(q_ok), np.zeros(6), np.zeros(6))
    assert ctrl.last_status == codes["OK"]
    tau = ctrl.step(0.001, q_lock, np.full(6, 0.1), ctrl.output(q_ok), np.zeros(6), np.zeros(6))
    assert ctrl.last_status == codes["SINGULAR"]
    assert np.all(np.isfinite(tau)) and not np.array_equal(tau, good)
    huge = np.full(6, 1e20)
    held = ctrl.step(0.002, q_ok, huge, ctrl.output(q_ok), np.zeros(6), np.zeros(6))
    assert ctrl.last_status == codes["NONFINITE_INTERNAL"] | codes["HELD"]
    np.testing.assert_array_equal(held, tau)
    for f in (ctrl.alpha, ctrl.beta):
        assert np.all(np.isfinite(f(q_ok, huge)))
        assert ctrl.last_status == codes["NONFINITE_INTERNAL"]


_LU_DRIVER = """
#include <stdio.h>
typedef double mac_real;
static mac_real mac_abs(mac_real x) { return x < 0 ? -x : x; }
#include "lu.h"
int main(void) {
  mac_real a[N * N], x[N];
  int piv[N], i;
  for (i = 0; i < N * N; ++i) if (scanf("%lf", &a[i]) != 1) return 1;
  for (i = 0; i < N; ++i) if (scanf("%lf", &x[i]) != 1) return 1;
  printf("%.17g\\n", mac_lu(a, piv));
  for (i = 0; i < N; ++i) printf("%d\\n", piv[i]);
  for (i = 0; i < N * N; ++i) printf("%.17g\\n", a[i]);
  mac_lu_solve(a, piv, x);
  for (i = 0; i < N; ++i) printf("%.17g\\n", x[i]);
  printf("%.17g\\n", mac_lu_growth(a));
  return 0;
}
"""


@pytest.mark.parametrize("n", [1, 2, 6, 12, 13])
def test_unrolled_lu_matches_lapack(tmp_path, n):
    """The emitted LU (switch swaps up to n = 12, a swap loop above) pivots as LAPACK's
    getrf, keeps 1 / u_kk on the diagonal, solves to round-off and reports a zero pivot; its
    LINPACK growth is refsolve's and a lower bound of |A^-1|^2."""
    import scipy.linalg

    from mac.emit import lu_kernels

    (tmp_path / "lu.h").write_text(lu_kernels(n))
    (tmp_path / "drv.c").write_text(_LU_DRIVER)
    exe = tmp_path / "drv"
    r = subprocess.run([*compiler_command(), *CFLAGS, *SAN, f"-DN={n}", "-I", str(tmp_path), str(tmp_path / "drv.c"),
                        "-o", str(exe), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rng = np.random.default_rng(n)

    def run(A, b):
        inp = " ".join(f"{v:.17g}" for v in np.r_[A.ravel(order="F"), b])
        out = subprocess.run([str(exe)], input=inp, capture_output=True, text=True, check=True).stdout.split()
        vals = np.array(out, dtype=float)
        run.growth = vals[-1]
        return (vals[0], vals[1:1 + n].astype(int), vals[1 + n:1 + n + n * n].reshape((n, n), order="F"),
                vals[1 + n + n * n:-1])

    eps = np.finfo(float).eps
    for _ in range(4):
        A, b = rng.normal(size=(n, n)), rng.normal(size=n)
        cond, piv, lu, x = run(A, b)
        lu_ref, piv_ref = scipy.linalg.lu_factor(A)
        np.testing.assert_array_equal(piv, piv_ref)
        # round-off: with the same pivots both factorizations are backward stable, L U = P A + E
        # with |E| <= n eps |L| |U| (Higham, Thm 9.3), summed in different orders: two such
        # errors, and an entry of L divides by u_jj; the forward error of a factor is E's
        # through the factorization's own sensitivity, which for these well-conditioned
        # leading minors stays within cond(A) (x 2: 4 n eps cond(A) |L| |U|); 1 / u_kk adds an
        # ulp.  Measured, of these bounds: diagonal <= 0.11 (n = 1: one ulp of 1 / u), the rest
        # <= 0.003 for n >= 6, the solve <= 0.23 (n = 1) and 0.002 (n >= 6), the growth <= 0.08:
        # cond(A) (up to 264) is the worst case of the forward error, which these random
        # matrices' factors do not approach
        L, U = np.tril(lu_ref, -1) + np.eye(n), np.triu(lu_ref)
        kappa = np.linalg.cond(A)
        LU = np.abs(L) @ np.abs(U)
        bound = 4 * n * eps * kappa * LU / np.where(np.tril(np.ones((n, n)), -1) > 0, np.abs(np.diag(U))[None, :], 1.0)
        u = np.abs(np.diag(lu_ref))
        rel_u = (bound.diagonal() / u).max()
        assert abs(cond - u.min() / u.max()) <= 2 * rel_u * u.min() / u.max() + eps
        rd = np.abs(1 / np.diag(lu) - np.diag(lu_ref)) / (bound.diagonal() + eps * u)
        off = ~np.eye(n, dtype=bool)
        ro = np.r_[0.0, np.abs(lu[off] - lu_ref[off]) / bound[off]]
        # the solve: backward stable too, |x - x_ref| <= 2 n eps cond(A) |x| (x 2: 4 n eps)
        rx = np.abs(x - np.linalg.solve(A, b)).max() / (4 * n * eps * kappa * np.abs(x).max())
        assert rd.max() <= 1 and ro.max() <= 1 and rx <= 1, (rd.max(), ro.max(), rx)
        # the growth: 1 / (|A|_F^2 c^2) from the same LU and the same LINPACK recurrence as
        # refsolve's: the recurrence's sums of n terms rounded (4 n eps) on inputs of U's
        # precision, rel_u
        g_ref = 1 / (np.sum(A * A) * condition_estimate(A) ** 2)
        assert abs(run.growth / g_ref - 1) <= 4 * n * eps + 2 * rel_u, (run.growth, g_ref)
        assert run.growth <= np.linalg.norm(np.linalg.inv(A), 2) ** 2 * (1 + 4 * n * eps + 2 * rel_u)
    A = rng.normal(size=(n, n))
    A[:, n // 2] = 0  # singular: a zero pivot in column n // 2
    cond, piv, _, x = run(A, np.ones(n))
    # pivots as LAPACK's up to the zero column (which pivots on itself), identity after it
    with pytest.warns(scipy.linalg.LinAlgWarning):  # LAPACK too finds the zero pivot
        piv_ref = scipy.linalg.lu_factor(A)[1]
    np.testing.assert_array_equal(piv[:n // 2 + 1], piv_ref[:n // 2 + 1])
    assert cond == 0 and all(piv[n // 2 + 1:] == np.arange(n // 2 + 1, n))
    assert not np.all(np.isfinite(x))  # a solve with those factors cannot look valid


@needs_arm
@pytest.mark.parametrize("example", [e for e, _ in CONSTRAINED_LAWS])
def test_cortex_m4f_constrained_laws(tmp_path, example, rng, record_property):
    """The float builds of 002's and 003's direct laws cross-compile warning-free for the
    Cortex-M4F and fit 128 KiB flash (two PUMA 560: 256 KiB) / 8 KiB RAM; on the emulated chip step_x gives the host
    float build's status bits and inputs along a short closed-loop run on the surface plant,
    each tick's persistent state carried to the next on both."""
    from mac.build import cross_compile

    system = system_of(f"{example}:float")
    out = tmp_path / "out"
    ctrl = mac.compile(system, out, log=lambda m: None)
    r = cross_compile(out, "cortex-m4f")
    footprint = {"flash": r["flash"], "ram": r["ram"], "work": r["work"]}
    record_property("cortex_m4f_footprint", footprint)
    print(f"{example} float Cortex-M4F -O2: {footprint}")
    # two 6-joint arms: the law's 14,400 instructions unrolled (the planar chains: 16-28 kB)
    flash = 256 * 1024 if example == "two_puma560_slide" else 128 * 1024
    assert r["flash"] < flash and r["ram"] < 8 * 1024, footprint
    t, x, refs, meas = _closed_loop_states(ctrl, system, 24, rng)
    res = _run_on_chip(out, tmp_path / "fw", t, x, refs, meas)
    # round-off: each float build is off from the law by < 8 eps_f kappa scale (the double
    # tests' argument: T's terms' magnitudes `scale` rounded, through the solves of largest
    # condition kappa), so the two differ by < 16 eps_f kappa scale, scale and kappa from the
    # numpy references of the planar laws (tests/ref_surface.py, tests/asm_reference.py); the
    # spatial slide has none: there kappa is the runtime's conditioning estimate and scale
    # max(1, |u|), as the rigid laws' test.  Measured, of these bounds: 0.49 (002's circle;
    # 2.2e-5 relative), 0.37 (the slide), 0.003 (003's adaptive law: its scale carries the
    # boundary layer's beta / epsilon on sigma's rounding, the worst case, which these states'
    # sigma, mostly outside the linear zone, do not reach)
    from asm_reference import Reference

    reference = Reference(system) if example != "two_puma560_slide" else None
    eps_f = 2.0 ** -24
    ctrl.reset()
    worst = 0.0
    for k, (status, u) in enumerate(res):
        state = ctrl.state.copy()
        host = ctrl.step_x(t[k], x[k], refs[k], meas[k])
        assert status == ctrl.last_status == 0, (k, status, ctrl.last_status)
        if reference is None:
            bound = 4 * eps_f * max(1.0, np.abs(host).max()) / ctrl.conditioning
        elif system.controller.options.adaptation is None:
            scale, kappa = ref_surface.roundoff_scale(system, reference.numbers, x[k], refs[k], meas[k][0], state[0])
            bound = 16 * eps_f * kappa * scale
        else:
            tick = reference.tick(x[k], refs[k], meas[k], state)
            bound = 16 * eps_f * tick.kappa * tick.scale
        worst = max(worst, np.abs(u - host).max() / bound)
    print(f"{example}: chip against host float, at most {worst:.3f} of the round-off bound")
    assert worst < 1, worst


#: hand-written Thumb-2 functions whose instruction counts follow from the ISA alone:
#: mac_probe_loop(n) runs movs, then n times (adds, cmp, bne), then bx lr: 3 n + 2;
#: mac_probe_call: push, bl, the leaf's movs and bx lr, pop {pc}: 5 whatever the argument;
#: mac_probe_it(a): cmp, it eq, moveq (issued, skipped or not), vdiv.f32, bx lr: 5
PROBE_C = r"""
#include <stdio.h>
unsigned mac_probe_loop(unsigned n);
unsigned mac_probe_call(unsigned n);
unsigned mac_probe_it(unsigned a);
__asm(".syntax unified\n .thumb\n .text\n"
      ".global mac_probe_loop\n .thumb_func\n .type mac_probe_loop, %function\n"
      "mac_probe_loop:\n movs r1, #0\n 1: adds r1, r1, #1\n cmp r1, r0\n bne 1b\n bx lr\n"
      " .size mac_probe_loop, .-mac_probe_loop\n"
      ".thumb_func\n .type mac_probe_leaf, %function\n mac_probe_leaf:\n movs r0, #7\n bx lr\n"
      " .size mac_probe_leaf, .-mac_probe_leaf\n"
      ".global mac_probe_call\n .thumb_func\n .type mac_probe_call, %function\n"
      "mac_probe_call:\n push {lr}\n bl mac_probe_leaf\n pop {pc}\n"
      " .size mac_probe_call, .-mac_probe_call\n"
      ".global mac_probe_it\n .thumb_func\n .type mac_probe_it, %function\n"
      "mac_probe_it:\n cmp r0, #0\n it eq\n moveq r0, #1\n vdiv.f32 s0, s0, s1\n bx lr\n"
      " .size mac_probe_it, .-mac_probe_it\n");
static const unsigned ns[] = {1, 2, 10, 1000, 12345};
int main(void) {
  unsigned k, s = 0;
  for (k = 0; k < 5; ++k) s += mac_probe_loop(ns[k]);
  for (k = 0; k < 3; ++k) s += mac_probe_call(k);
  for (k = 0; k < 2; ++k) s += mac_probe_it(k);
  printf("%u\ndone\n", s);
  return 0;
}
"""


@needs_arm
def test_instruction_count_of_known_functions(tmp_path):
    """mac.harness.firmware.count_calls (the tick count of `mac compile --target cortex-m4f`)
    counts, per call, exactly the instructions the Thumb-2 ISA says hand-written functions
    execute on the emulated Cortex-M4F: a loop of n iterations, a call through a leaf, an IT
    block whose conditional move is skipped or not (it is issued either way)."""
    from mac.build import CROSS_CC, run_compiler, target_cflags
    from mac.harness.firmware import count_calls

    fw = CSRC / "firmware"
    (tmp_path / "probe.c").write_text(PROBE_C)
    elf = tmp_path / "probe.elf"
    run_compiler([CROSS_CC, *target_cflags("cortex-m4f"), "--specs=rdimon.specs", "-nostartfiles", "-T",
                  fw / "mps2.ld", "-Wl,--gc-sections", fw / "startup.c", tmp_path / "probe.c", "-o", elf, "-lm"],
                 tmp_path)
    ns = np.array([1, 2, 10, 1000, 12345])
    np.testing.assert_array_equal(count_calls(elf, "mac_probe_loop"), 3 * ns + 2)
    np.testing.assert_array_equal(count_calls(elf, "mac_probe_call"), [5, 5, 5])
    np.testing.assert_array_equal(count_calls(elf, "mac_probe_it"), [5, 5])


@needs_arm
def test_compile_target_prints_the_tick(tmp_path, capsys):
    """`mac compile --target cortex-m4f` prints the instructions of one tick on the emulated
    chip, mean and max, and what they mean at 168 MHz: the numbers it prints obey the
    budget's definitions written out here (1 instruction per cycle; the tick may fill half the
    period); the count is of the order of the controller's code, which a tick runs about once
    (straight-line generated code: 14 kB of flash, 3,600 to 7,200 Thumb-2 instructions of 4
    or 2 bytes, plus libm's sinf/cosf), so between 2,000 and 10,000; VDIV/VSQRT a few dozen."""
    import re

    from mac.cli import main

    assert main(["compile", str(EXAMPLES / "puma560_float.yaml"), "-o", str(tmp_path / "out"),
                 "--target", "cortex-m4f"]) == 0
    out = capsys.readouterr().out
    m = re.search(r"puma560f_step_x executes ([\d,]+) instructions mean, ([\d,]+) max \((\d+) of them VDIV/VSQRT\)\n"
                  r"  at 168 MHz: at least ([\d.]+) us a tick \(mean ([\d.]+) us\) and a control rate of at most "
                  r"([\d.]+) kHz with 50 % headroom", out)
    assert m, out
    mean, mx, long = (int(m.group(i).replace(",", "")) for i in (1, 2, 3))
    t_max, t_mean, rate = (float(m.group(i)) for i in (4, 5, 6))
    assert 2000 < mean <= mx < 10000 and 0 < long < 100
    assert abs(t_max - mx / 168.0) <= 0.05 and abs(t_mean - mean / 168.0) <= 0.05 + 0.5 / 168  # printed to 0.1 us
    assert abs(rate - 0.5 * 168e3 / mx) <= 0.05  # kHz, printed to 0.1
    assert "an instruction count, not a cycle count" in out


def test_tick_summary_without_qemu(monkeypatch):
    """Without qemu-system-arm the tick line says so (and compiles nothing)."""
    from mac.harness import firmware

    monkeypatch.setattr(firmware, "have_qemu", lambda: False)
    assert firmware.tick_summary(None, Path("/nonexistent")) == (
        "tick: qemu-system-arm not found, no instruction count (apt-get install qemu-system-arm)")


@needs_arm
def test_example_firmware_ticks_in_the_timer_interrupt(tmp_path):
    """The example firmware (csrc/firmware/example_tick.c): SysTick at 1 kHz, its handler
    reading the feedback struct a simulated driver fills and calling puma560f_step_x.  On the
    emulated Cortex-M4F (QEMU's instruction counter: 8 ns of virtual time per instruction)

    * every tick answers its own sample (none stale, none missed) and its torques and status
      are the host float build's (reference: the host library on the same states, in the same
      order), within the float bound of the rigid test, 4 eps_f kappa max|tau|;
    * the worst tick it prints, in SysTick counts of the 25 MHz core clock, is QEMU's count of
      the instructions between the handler's two reads of the counter over 5 (40 ns per count,
      8 ns per instruction): that of one puma560f_step_x and the handler's copies, so within
      test_compile_target_prints_the_tick's bounds of a tick from the code's size (2,000 to
      10,000 instructions) plus the copies (2 nq + nref + nu = 36 values, at most 10
      instructions each: 360), and under the period (no tick stale).  (QEMU's instruction
      trace of this image, count_calls, took over 10 min under the machine's load: left out.)"""
    from mac.harness.firmware import run_example, tick_states

    out = tmp_path / "out"
    system = mac.load_system(EXAMPLES / "puma560_float.yaml")
    ctrl = mac.compile(system, out, log=lambda m: None)
    t, x, refs, _ = tick_states(ctrl, system, 20)
    work = tmp_path / "fw"
    work.mkdir()
    res, worst = run_example(out, work, t, x, refs)
    assert len(res) == len(t) and worst["ticks"] == len(t) and worst["stale"] == 0, worst
    assert worst["period"] == 25_000 and worst["rate"] == 1000
    ctrl.reset()
    for k, (status, tau) in enumerate(res):
        host = ctrl.step_x(t[k], x[k], refs[k])
        assert status == ctrl.last_status == 0
        kappa = 1.0 / ctrl.conditioning
        assert np.abs(tau - host).max() <= 4 * 2.0 ** -24 * kappa * max(1.0, np.abs(host).max()), (k, tau, host)
    assert 2_000 <= 5 * worst["counts"] <= 10_000 + 360 and worst["counts"] < worst["period"], worst
