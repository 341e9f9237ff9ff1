"""A payload change at run time (codegen.runtime_parameters, issue 29) and the tick it costs.

    python benchmarks/runtime_params.py [--duration 8] [--rounds 3] [--iterations 200000]

Closed loop: examples/ur5_runtime_payload.yaml's controller, compiled with the 2 kg payload of
the file, drives a Pinocchio UR5 carrying 4 kg (com and inertia as below), the C step at every
RK4 stage (dt = 1 ms, no hold: the only error left is the model's), its LQ loop off, on a
smooth reference y_d(t) = y(q0) + a sin(2 pi t / 2 s).  Until t = T/2 the controller's model
is 2 kg short (a tracking error); at T/2 the script sets the plant's payload through
``ctrl.params`` (``<name>_set_params``) and from there the error is the designed linear
response (e0 + (e0' + wn e0) s) exp(-wn s) (zeta = 1) from the error at the set, to
round-off.  Printed: the largest |position error| (m) and |angle error| (rad) over
[T/2 - 0.5 s, T/2), the largest deviation from the designed response after the set, and the
largest error over the last 0.5 s.

Tick: ``mac.harness.bench`` (the C step timed in a loop, median of 7 batches, and callgrind's
instructions per tick) of the same file compiled with the payload as a constant and as a
runtime parameter (with the poles), alternating `rounds` times; printed per round and the
ratio of the medians, and the instructions (deterministic, beside the load of the machine).
"""
from __future__ import annotations

import argparse
import copy
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the source tree's mac, as the tests use

import mac  # noqa: E402
from mac.harness.reference import PinocchioSystem  # noqa: E402
from mac.harness.simulate import simulate  # noqa: E402

EXAMPLE = ROOT / "examples" / "ur5_runtime_payload.yaml"
Q0 = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])  # rad, away from the UR5's singular poses
AMPLITUDE = np.array([0.05, -0.04, 0.03, 0.1, -0.08, 0.1])  # m (x, y, z), rad (ZYX angles)
PERIOD = 2.0  # s
CARRIED = {"mass": 4.0, "com": [0.01, -0.02, 0.08], "inertia": [0.012, 0.015, 0.009, 0.001, 0.0, -0.002]}


def payload_vector(p: dict) -> np.ndarray:
    """The 10 runtime entries (docs/system-file.md) of a file's payload mapping (6 inertia values)."""
    xx, yy, zz, xy, xz, yz = p["inertia"]
    return np.array([p["mass"], *p["com"], xx, xy, xz, yy, yz, zz], dtype=float)


class SetAt:
    """`ctrl` that takes the first len(p) parameters from `p` (the payload) at time `t_set` (its
    first step at or after it); the others (the poles) stay."""

    def __init__(self, ctrl, t_set: float, p: np.ndarray) -> None:
        self._c, self._t, self._p, self.set_at = ctrl, t_set, p, None

    def step_x(self, t, x, ref, meas=None, out=None):
        if self.set_at is None and t >= self._t:
            self._c.params = np.r_[self._p, self._c.params[len(self._p):]]
            self.set_at = float(t)
        return self._c.step_x(t, x, ref, meas, out)

    def __getattr__(self, name):
        return getattr(self._c, name)


def reference(y0: np.ndarray):
    w = 2 * np.pi / PERIOD
    return lambda t: (y0 + AMPLITUDE * np.sin(w * t), AMPLITUDE * w * np.cos(w * t), -AMPLITUDE * w * w * np.sin(w * t))


def closed_loop(duration: float, tmp: Path) -> None:
    doc = yaml.safe_load(EXAMPLE.read_text())
    plant_doc = copy.deepcopy(doc)
    plant_doc["arms"][0]["payload"] = CARRIED
    del plant_doc["codegen"]
    (tmp / "plant.yaml").write_text(yaml.safe_dump(plant_doc, sort_keys=False))
    plant = mac.load_system(tmp / "plant.yaml")
    # the example's LQ loop is off: the designed error is e'' + 2 zeta wn e' + wn^2 e = 0 (001,
    # eq. 9-10), (e0 + (e0' + wn e0) s) exp(-wn s) with zeta = 1, s the time since the set
    system = mac.load_system(EXAMPLE)
    assert system.controller.lq is None and system.controller.zeta == 1.0
    wn = system.controller.omega_n
    ctrl = mac.compile(system, tmp / "rt", log=lambda m: None)
    y0 = PinocchioSystem(plant).output(Q0)
    half = duration / 2
    run = SetAt(ctrl, half, payload_vector(CARRIED))
    res = simulate(run, plant, reference(y0), Q0, duration=duration, dt=1e-3, rate=None)
    pos, ang = ~res.angles, res.angles
    before = (res.t >= half - 0.5) & (res.t < half)
    i0 = int(np.argmax(res.t >= run.set_at))
    e0, e0d = res.e[i0], res.ed[i0]
    s = res.t[i0:] - res.t[i0]
    designed = (e0 + (e0d + wn * e0) * s[:, None]) * np.exp(-wn * s)[:, None]
    dev = np.abs(res.e[i0:] - designed)
    last = res.t >= duration - 0.5
    e = np.abs(res.e)
    print(f"plant 4 kg, controller compiled with 2 kg, set_params at t = {run.set_at:.3f} s")
    print(f"before the set, t in [{half - 0.5:g}, {half:g}) s: max |e| position {e[before][:, pos].max():.3e} m, "
          f"angle {e[before][:, ang].max():.3e} rad (the 2 kg model's error)")
    print(f"after the set: max |e - designed| position {dev[:, pos].max():.3e} m, angle {dev[:, ang].max():.3e} rad "
          f"(the designed decay from e({run.set_at:g} s) = {np.abs(e0).max():.3e})")
    print(f"last 0.5 s: max |e| position {e[last][:, pos].max():.3e} m, angle {e[last][:, ang].max():.3e} rad; "
          f"status bits over the run: {int(np.bitwise_or.reduce(res.status))}")


def tick_cost(rounds: int, iterations: int, tmp: Path) -> None:
    from mac.harness.bench import bench

    runtime = mac.load_system(EXAMPLE)
    doc = yaml.safe_load(EXAMPLE.read_text())
    del doc["codegen"]  # the same file, its payload and poles constants
    (tmp / "constant.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    constant = mac.load_system(tmp / "constant.yaml")
    ratios = []
    for i in range(rounds):
        c = bench(constant, iterations=iterations, anchor=False, rounds=1, log=print)
        r = bench(runtime, iterations=iterations, anchor=False, rounds=1, log=print)
        ratios.append(r.step_us / c.step_us)
        print(f"round {i + 1}: constant {c.step_us:.3f} us/tick ({c.instructions:,.0f} instructions), "
              f"runtime parameters {r.step_us:.3f} us/tick ({r.instructions:,.0f} instructions): "
              f"x {ratios[-1]:.3f} time, x {r.instructions / c.instructions:.3f} instructions")
    if ratios:
        print(f"median time ratio x {np.median(ratios):.3f} over {rounds} rounds")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=8.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--iterations", type=int, default=200000)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        closed_loop(args.duration, Path(tmp))
        tick_cost(args.rounds, args.iterations, Path(tmp))


if __name__ == "__main__":
    main()
