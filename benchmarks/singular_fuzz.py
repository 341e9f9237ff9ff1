"""Near-singular fuzz (issue 24, item 1): random joint states concentrated near each arm's
singular set, every law family, double and float, through the compiled C library
(``Controller.step_many``); reports per law the calls, the ticks flagged SINGULAR and the
largest |u| among the ticks that returned status 0 (a fresh torque the law calls well
conditioned; NO_CONTACT, which only says that a force channel approaches, is not counted as a
flag: the wrench sensors read 0 here).

A state: every joint uniform within its limits (+-pi where none), rates uniform in [-1, 1]
rad/s; then 1 to 3 joints of one arm (the elbow and wrist singularities of the planar,
PUMA 560 and UR5 arms lie at a joint angle of 0 or +-pi, or, for the PUMA's elbow, at
-atan2(a3, d4) from it, which the uniform draw covers) put at 0, pi or -pi plus a signed
distance 10^U(-13, -1) rad.  The references are the measured outputs (z of feedback_x, rates
too, accelerations 0; the force references the sensor values), so that the torque is the
law's own at zero error: what grows near a singularity is the model's inverse, not a gain on
an error.  Sensor values: the sliding laws' f_n at f_nd = 20 N, the wrench sensors 0.

    python benchmarks/singular_fuzz.py [--calls 1000000] [--laws vsc,asm,...] [--real double,float]

Measured (issue 24; 10^6 calls per row; largest |u| at status 0, N m), before -> after the
sliding laws' conditioning covered every solve (the exact laws' runtime is unchanged):

    law                       double              float
    variable_structure        3.8e30 -> 6.5e7     5.8e22 -> 5.3e4
    variable_structure_puma   2.3e70 -> 6.8e5     5.1e26 -> 3.0e3
    adaptive_sliding_mode     4.9e47 -> 2.3e5     1.7e31 -> 3.3e4
    closed_chain              8.1e7               9.4e4
    task_space (PUMA 560)     2.1e5               6.1e2
    hybrid (UR5)              2.5e7               2.6e4
    leader_follower_push      1.4e8               2.5e5
    leader_follower           6.2e8               3.9e5
    redundant_closed_chain    1.1e4               2.7e3
    task_space_redundant      9.1e4               3.0e2
    motor_voltage (PUMA 560)  2.9e4               3.3e1
    flexible_joint (UR5)      1.2e8               1.3e5
    flexible_closed_chain     2.6e34 -> 6.1e5     3.7e33 -> 6.2e3   (its conditioning covered the
                                                                   object's A only; now also the
                                                                   arms' Jacobians: ControlLaw.solve_cond)

A law's torque near a singularity grows as 1 / conditioning (tests/test_status_honesty.py: |u| c
at status 0 stays within 10 x its well-conditioned value), so at status 0 it is bounded by
about the well-conditioned torque over controller.singular_threshold (1e-6 double, 1e-3 float).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import mac  # noqa: E402
from mac.model import joint_bounds  # noqa: E402

#: law -> example file
LAWS = {
    "variable_structure": "two_planar3_circle.yaml",
    "variable_structure_puma": "two_puma560_slide.yaml",
    "adaptive_sliding_mode": "two_planar3_circle_adaptive.yaml",
    "closed_chain": "two_planar3.yaml",
    "task_space": "puma560.yaml",
    "hybrid": "ur5_hybrid.yaml",
    "leader_follower_push": "two_ur5_lf_push.yaml",
    "leader_follower": "two_ur5_leader_follower.yaml",
    "redundant_closed_chain": "two_panda.yaml",
    "task_space_redundant": "panda.yaml",
    "motor_voltage": "puma560_voltage.yaml",
    "flexible_joint": "ur5_flexible.yaml",
    "flexible_closed_chain": "two_planar3_flexible.yaml",
}
F_ND = 20.0
NO_CONTACT = 64


def states(system, n: int, seed: int, nx: int | None = None) -> np.ndarray:
    """n states x = [q, qd] near the arms' singular sets (see the module); with `nx` = 3 nq
    (voltage input) the currents uniform in [-2, 2] A after them, with 4 nq (flexible joints)
    the motor angles within 1 mrad of q and their rates qd."""
    rng = np.random.default_rng(seed)
    lo, hi = joint_bounds(system)
    lo, hi = np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi)
    nq = len(lo)
    q = rng.uniform(lo, hi, (n, nq))
    slices, start = [], 0
    for a in system.arms:
        slices.append(np.arange(start, start + a.nq))
        start += a.nq
    arm = rng.integers(len(slices), size=n)
    for k in range(n):
        joints = slices[arm[k]]
        m = rng.integers(1, min(3, len(joints)) + 1)
        for j in rng.choice(joints, m, replace=False):
            q[k, j] = rng.choice([0.0, np.pi, -np.pi]) + rng.choice([-1, 1]) * 10 ** rng.uniform(-13, -1)
    qd = rng.uniform(-1, 1, (n, nq))
    extra = []
    if nx == 3 * nq:
        extra = [rng.uniform(-2, 2, (n, nq))]
    elif nx == 4 * nq:
        extra = [q + rng.uniform(-1e-3, 1e-3, (n, nq)), qd]
    return np.hstack([q, qd, *extra])


def compile_law(law: str, real: str, outdir: Path):
    system = mac.load_system(ROOT / "examples" / LAWS[law])
    if real != system.codegen.real:
        system = dataclasses.replace(system, codegen=dataclasses.replace(system.codegen, real=real))
        o = system.controller.options
        # the precision's own default threshold unless the file sets one
        if o.singular_threshold is not None and o.singular_threshold == mac.schema.SINGULAR_THRESHOLD["double"]:
            system = dataclasses.replace(system, controller=dataclasses.replace(
                system.controller, options=dataclasses.replace(o, singular_threshold=None)))
    return system, mac.compile(system, outdir, log=lambda m: None)


def references(ctrl, X: np.ndarray, meas: np.ndarray | None) -> np.ndarray:
    """ref (N, ny, rmax + 1) = the measured outputs at each state (zero error)."""
    ny, rmax = ctrl.ny, int(max(ctrl.relative_degree))
    REF = np.zeros((len(X), ny, rmax + 1))
    r = list(ctrl.relative_degree)
    for k, x in enumerate(X):
        z = ctrl.feedback_x(x)[2]  # (a direct law: alpha = beta = 0, NOT_AFFINE, z all the same)
        off = 0
        for i, ri in enumerate(r):
            REF[k, i, :ri] = z[off:off + ri]
            off += ri
    if ctrl.meta.get("law") == "direct":
        REF[:, -1, 0] = F_ND
    return REF


def fuzz(law: str, real: str, calls: int, seed: int = 0, chunk: int = 20000) -> dict:
    with tempfile.TemporaryDirectory() as d:
        system, ctrl = compile_law(law, real, Path(d) / "out")
        worst, worst_x, n0, nsing = 0.0, None, 0, 0
        for c0 in range(0, calls, chunk):
            n = min(chunk, calls - c0)
            X = states(system, n, seed + c0, ctrl.nx)
            meas = None
            if ctrl.nmeas:
                meas = np.full((n, ctrl.nmeas), F_ND) if ctrl.meta.get("law") == "direct" else np.zeros((n, ctrl.nmeas))
            REF = references(ctrl, X, meas)
            U, S = ctrl.step_many(0.0, X, REF, meas)
            ctrl.reset()  # every chunk from the initial persistent state
            S = np.asarray(S)
            ok = (S & ~NO_CONTACT) == 0  # a fresh torque no bit flags (NO_CONTACT: the channel's mode)
            n0 += int(ok.sum())
            nsing += int(np.sum(S & 1 != 0))
            if ok.any():
                mags = np.abs(U[ok]).max(axis=1)
                i = int(np.argmax(mags))
                if mags[i] > worst:
                    worst, worst_x = float(mags[i]), X[np.flatnonzero(ok)[i]]
        return {"law": law, "real": real, "calls": calls, "status0": n0, "singular": nsing,
                "max_u_status0": worst, "x": worst_x}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--calls", type=int, default=1_000_000)
    p.add_argument("--laws", default=",".join(LAWS))
    p.add_argument("--real", default="double,float")
    a = p.parse_args(argv)
    print(f"{'law':26s} {'real':6s} {'calls':>8s} {'status 0':>9s} {'SINGULAR':>9s} {'max |u| at 0':>13s}")
    for law in a.laws.split(","):
        for real in a.real.split(","):
            t0 = time.time()
            r = fuzz(law, real, a.calls)
            print(f"{law:26s} {real:6s} {r['calls']:8d} {r['status0']:9d} {r['singular']:9d} "
                  f"{r['max_u_status0']:13.3g}   ({time.time() - t0:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
