"""``controller.lq.integral`` (issue 26): each output's error integral in the LQ corrector's
state, the channel one degree up on [int(e), e, ..., e^(r-1)] (docs/laws/task_space.md,
"Integral action").  Every number against a reference of its own: the augmented chain's LQ
gain from python-control's ``lqr`` (not mac's design code), RK4's error from a run at dt/2,
a type-1 loop's zero steady error, the saturation flag of each tick."""
from __future__ import annotations

import copy
import dataclasses
import json
import subprocess
import sys

import control
import numpy as np
import pytest
import yaml
from scipy.linalg import expm

import mac
from mac.build import compiler_command
from mac.describe import DescribeError, system_from_dict
from mac.harness.reference import PinocchioSystem
from mac.harness.simulate import default_simulation, run_scenario, simulate

from conftest import EXAMPLES, ROOT

UR5_Q0 = np.array([0.3, -1.2, 1.5, -0.8, 1.2, 0.4])
LQ = {"q": 100.0, "r": 0.01, "horizon": None}


def _ur5_doc(name: str, *, integral: bool | None = True, **controller) -> dict:
    """examples/ur5.yaml as a dict, its LQ block with ``integral`` (None: without the key)."""
    doc = yaml.safe_load((EXAMPLES / "ur5.yaml").read_text())
    doc["name"] = name
    doc["controller"]["lq"] = {**LQ, **({} if integral is None else {"integral": integral})}
    doc["controller"].update(controller)
    return doc


def _system(doc: dict):
    return system_from_dict(copy.deepcopy(doc), EXAMPLES / f"{doc['name']}.yaml")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    cache = {}

    def get(doc):
        key = doc["name"]
        if key not in cache:
            s = _system(doc)
            cache[key] = (s, mac.compile(s, tmp_path_factory.mktemp(key), log=lambda m: None))
        return cache[key]
    return get


def _augmented_chain(zeta: float, wn: float, q: float, r: float) -> np.ndarray:
    """A of x = [int e, e, e'] closed by the degree-3 pole placement
    (s^2 + 2 zeta wn s + wn^2)(s + wn) and the LQ gain of that chain, K = lqr(A_pp, b, q I, r)
    by python-control (001 eq. 14-16 on the augmented chain): A_pp - b K."""
    poly = np.polymul([1.0, 2 * zeta * wn, wn ** 2], [1.0, wn])  # [1, c2, c1, c0]
    A = np.zeros((3, 3))
    A[0, 1] = A[1, 2] = 1.0
    A[2, :] = -poly[1:][::-1]  # e''' = -c0 int(e) - c1 e - c2 e' + dv
    b = np.array([[0.0], [0.0], [1.0]])
    K, _, _ = control.lqr(A, b, q * np.eye(3), np.array([[r]]))
    return A - b @ np.asarray(K).reshape(1, 3)


# ----------------------------------------------------------------------------- exactness

def test_error_follows_the_augmented_chain(built):
    """Exact plant, the controller at every RK4 stage: each output's error from an initial
    offset follows the augmented chain [int e, e, e'] from [0, e0, 0] (its A from ``lqr``
    above).  The harness calls the controller five times per RK4 step (its record at t, then
    the stages at t, t + dt/2 twice, t + dt), so controller.period = dt / 5 and the integral's
    forward Euler is a first-order quadrature: the deviation halves with dt (measured 1.445e-4 of
    the offset at dt = 1 ms, 7.23e-5 at 0.5 ms, on all six outputs), and Richardson's
    2 |e_dt - e_dt/2| (1.4448e-4) gives it to 1e-3 of itself."""
    c = mac.load_system(EXAMPLES / "ur5.yaml").controller
    A = _augmented_chain(c.zeta, c.omega_n, LQ["q"], LQ["r"])
    delta = np.array([0.02, -0.015, 0.01, 0.03, -0.02, 0.025])  # m and rad
    runs = {}
    for dt in (1e-3, 5e-4):
        s, ctrl = built(_ur5_doc(f"ur5_li_exact_{int(dt * 1e6)}", period=dt / 5))
        yd = PinocchioSystem(s).output(UR5_Q0) + delta
        zero = np.zeros(6)
        runs[dt] = simulate(ctrl, s, lambda t: (yd, zero, zero), UR5_Q0, duration=1.0, dt=dt, rate=None)
        assert set(runs[dt].status.tolist()) == {0}
    full, half = runs[1e-3], runs[5e-4]
    ref = np.array([[(expm(A * tk) @ [0.0, -d, 0.0])[1] for d in delta] for tk in full.t])
    dev = np.abs(full.e - ref).max(axis=0) / np.abs(delta)
    dev_half = np.abs(half.e[::2] - ref).max(axis=0) / np.abs(delta)
    rich = 2 * np.abs(full.e - half.e[::2]).max(axis=0) / np.abs(delta)
    assert np.all(dev < 1e-3), dev
    assert np.all((dev_half / dev > 0.4) & (dev_half / dev < 0.6)), dev_half / dev  # first order
    assert np.all(dev < 1.1 * rich), (dev, rich)
    print("exactness: dev", dev, "dev at dt/2", dev_half, "Richardson", rich)


# ----------------------------------------------------------------------------- a wrong model

def test_integral_removes_the_error_of_heavier_links(built):
    """examples/ur5.yaml's default run (quintic +5 cm x, +0.1 rad yaw over 1 s at 1 kHz; the
    run of ``mac simulate`` lasts 2 s, here 4 s, the same run for its first 2 s) on links 10 %
    heavier.  At rest the gravity mismatch is a constant disturbance on every channel: the LQ
    loop alone (type 0) keeps a steady error, 7.1 mm at 2 s and still growing towards it (7.6
    mm at 4 s: its slowest pole, about -1 /s, is slow); with lq.integral (type 1: no steady
    error to a constant disturbance) 0.032 mm at 2 s, the remaining transient of the augmented
    loop, whose slowest poles -2.43 +- 2.0j /s (lqr above) shrink it: its peak over 3-4 s is
    0.034 of its peak over 1.5-2.5 s (exp(-2.43 * 1.5) = 0.026 for the envelope alone)."""
    plain, plain_ctrl = built(_ur5_doc("ur5_plain", integral=None))  # the example's own LQ block
    s, ctrl = built(_ur5_doc("ur5_li"))
    runs = []
    for sys_, c in ((plain, plain_ctrl), (s, ctrl)):
        sim = default_simulation(sys_, mac.build_model(sys_))
        assert (sim.duration, sim.rate) == (2.0, 1000.0)
        r = run_scenario(c, dataclasses.replace(sys_, simulation=dataclasses.replace(sim, duration=4.0)), 0.1)
        assert set(r.status.tolist()) == {0}
        runs.append((r, np.linalg.norm(r.e[:, :3], axis=1)))
    peak = lambda r, pos, a, b: pos[(r.t >= a - 1e-9) & (r.t <= b + 1e-9)].max()
    at = lambda r, pos, t: pos[int(np.argmin(np.abs(r.t - t)))]
    (r0, pos0), (r1, pos1) = runs
    assert at(r0, pos0, 2.0) > 1e-3, at(r0, pos0, 2.0)   # the 7-8 mm
    assert at(r1, pos1, 2.0) < 1e-4, at(r1, pos1, 2.0)   # within 0.1 mm
    # type 0: the error settles on its steady value; type 1: the transient decays to 0
    assert peak(r0, pos0, 3.0, 4.0) > peak(r0, pos0, 1.5, 2.5)
    A = _augmented_chain(s.controller.zeta, s.controller.omega_n, LQ["q"], LQ["r"])
    slow = np.max(np.linalg.eigvals(A).real)
    assert -2.5 < slow < -2.4, slow
    ratio = peak(r1, pos1, 3.0, 4.0) / peak(r1, pos1, 1.5, 2.5)
    assert ratio < 2 * np.exp(slow * 1.5), (ratio, np.exp(slow * 1.5))
    assert at(r1, pos1, 4.0) < 1e-6, at(r1, pos1, 4.0)



def test_closed_chain_with_heavier_links(built):
    """The closed chain (examples/two_planar3.yaml, its own run: 2 s at 1 kHz, the object
    moved over 1.5 s; controller.period its default 1 ms) on links and object 10 % heavier:
    6.8 mm of final position error with the LQ loop alone, 0.05 mm with lq.integral; the
    exact plant's run stays at its micrometres either way."""
    out = {}
    for integral in (None, True):
        doc = yaml.safe_load((EXAMPLES / "two_planar3.yaml").read_text())
        doc["name"] = f"two_planar_li_{integral}"
        if integral:
            doc["controller"]["lq"]["integral"] = True
        s, ctrl = built(doc)
        out[integral] = [run_scenario(ctrl, s, p) for p in (0.0, 0.1)]
        assert all(set(r.status.tolist()) == {0} for r in out[integral])
        assert out[integral][0].max_position_error() < 2e-5
    assert out[None][1].final_position_error() > 5e-3, out[None][1].final_position_error()
    assert out[True][1].final_position_error() < 1e-4, out[True][1].final_position_error()


def test_hybrid_force_and_pose_with_heavier_links(tmp_path):
    """The hybrid law (tests/test_hybrid.py's UR5 pressing on a table, its LQ loop on) with
    links 10 % heavier, 2 s at 1 kHz: lq.integral takes the force output with the pose's
    (the force integral of controller.force_integral, the LQ corrector on [int(e), e, e']);
    the force error 136 N without it (the stiff contact turns the weight into force), -0.67 N
    at 2 s with it (still settling on the slow pair), the pose's 0.072 mm down to 0.005 mm."""
    from test_hybrid import _system as hybrid_system, _ur5_case
    from mac.design import QuinticMove
    from mac.harness.plants import make_plant

    out = {}
    for integral in (False, True):
        doc, q0 = _ur5_case(lq=True)
        if integral:
            doc["controller"]["lq"]["integral"] = True
        s = hybrid_system(doc, f"hyb_li_{integral}")
        ctrl = mac.compile(s, tmp_path / s.name, log=lambda m: None)
        y0 = make_plant(s).measure(q0, np.zeros(6))[0]
        r = simulate(ctrl, s, QuinticMove(y0, y0, 0, 1), q0, duration=2.0, dt=1e-3, rate=1000.0, perturbation=0.1)
        assert set(r.status.tolist()) == {0}
        out[integral] = (abs(r.e[-1, 2]), np.abs(r.e[-1, [0, 1, 3, 4, 5]]).max())
    assert out[False][0] > 100 and out[True][0] < 1, out
    assert out[False][1] > 5e-5 and out[True][1] < 1e-5, out

# ----------------------------------------------------------------------------- anti-windup

class _Recorder:
    """`ctrl` as the harness sees it, recording every call's status and the integrals w->xi
    before and after it (read from the work struct at offsetof(<name>_work, xi))."""

    def __init__(self, ctrl, offset: int):
        self._ctrl, self._offset, self.calls = ctrl, offset, []

    def __getattr__(self, name):
        return getattr(self._ctrl, name)

    def xi(self) -> np.ndarray:
        return np.frombuffer(self._ctrl._work, dtype=np.float64, count=6, offset=self._offset).copy()

    def step_x(self, *args, **kw):
        before = self.xi()
        u = self._ctrl.step_x(*args, **kw)
        self.calls.append((self._ctrl.last_status, before, self.xi()))
        return u


def _xi_offset(ctrl, tmp_path) -> int:
    """offsetof(<name>_work, xi) as the C compiler lays the generated struct out."""
    name = ctrl.name
    src = tmp_path / "off.c"
    src.write_text(f'#include <stddef.h>\n#include <stdio.h>\n#include "{name}.h"\n'
                   f'int main(void) {{ printf("%zu\\n", offsetof({name}_work, xi)); return 0; }}\n')
    exe = tmp_path / "off"
    subprocess.run(compiler_command() + ["-std=c99", f"-I{ctrl.outdir / 'c'}", str(src), "-o", str(exe)], check=True)
    return int(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)


def test_integral_holds_while_a_torque_is_clipped_or_the_tick_is_held(built, tmp_path):
    """controller.torque_limits with the shoulder-lift joint at 46.2 N m (on links 10 % heavier
    it needs 46.4 N m at 0.84 s, 45.7 N m at rest): on every tick whose torque was clipped
    (SATURATED: 288 ticks, 0.75-1.04 s) the integrals are exactly those before it (no windup),
    on every other tick they moved; the arm recovers to 0.08 mm at 2 s (the LQ loop alone,
    clipped alike, sags 46 mm by then: its steady error asks for more torque than the limit).
    A held tick (a non-finite state: HELD) leaves them too."""
    s, ctrl = built(_ur5_doc("ur5_li_limits", torque_limits=[150, 46.2, 150, 28, 28, 28]))
    rec = _Recorder(ctrl, _xi_offset(ctrl, tmp_path))
    r = run_scenario(rec, s, 0.1)
    sat = ctrl.status_codes["SATURATED"]
    clipped = [(b, a) for st, b, a in rec.calls if st & sat]
    free = [(b, a) for st, b, a in rec.calls[1:] if not st & sat]
    assert len(clipped) > 20, len(clipped)
    assert all(np.array_equal(b, a) for b, a in clipped)
    assert sum(not np.array_equal(b, a) for b, a in free) == len(free)
    assert set(r.status.tolist()) == {0, sat}
    assert r.final_position_error() < 1e-4, r.final_position_error()
    # a held tick: the state not finite
    before = rec.xi()
    x = np.r_[UR5_Q0, np.zeros(6)]
    x[0] = np.nan
    ctrl.step_x(2.0, x, np.zeros((6, 3)))
    assert ctrl.last_status & ctrl.status_codes["HELD"]
    assert np.array_equal(rec.xi(), before) and np.any(before != 0)


# ----------------------------------------------------------------------------- describe

def test_the_key_is_off_by_default_and_keeps_the_digest():
    """controller.lq.integral defaults to false (the schema's key); a file without it, and one
    with integral: false, have the digest they had before the key existed (the LQ block holds
    the key only where true), and integral: true changes it."""
    from mac import schema

    key = schema.key("controller.lq.integral")
    assert key.default is False and key.kind == "bool"
    assert "integral" not in [c.name for c in schema.key("controller.coordinator").children]
    # the golden controller of examples/ur5.yaml, generated before the key existed
    golden = json.loads((ROOT / "generated" / "ur5" / "controller.json").read_text())["digest"]
    without, off, on = (_system(_ur5_doc("ur5", integral=v)) for v in (None, False, True))
    assert mac.load_system(EXAMPLES / "ur5.yaml").digest == golden
    assert golden == without.digest == off.digest != on.digest
    assert "integral" not in off.controller.lq and on.controller.lq["integral"] is True


def _lf_doc() -> dict:
    doc = yaml.safe_load((EXAMPLES / "two_ur5_leader_follower.yaml").read_text())
    doc["controller"]["lq"]["integral"] = True
    return doc


REFUSED = [
    (lambda: _ur5_doc("ur5", poles=[-10, -10]), "controller.lq.integral",
     "expected poles {zeta, omega_n} with the integral (each channel has one pole more than the list gives)"),
    (_lf_doc, "controller.lq.integral", "not for leader_follower"),
    (lambda: _ur5_doc("ur5", integral="yes"), "controller.lq.integral", "expected true or false; got 'yes'"),
    (lambda: {**_lf_doc(), "controller": {**_lf_doc()["controller"],
                                          "coordinator": {**LQ, "integral": True}}},
     "controller.coordinator.integral", ""),
]


@pytest.mark.parametrize("make, key, words", REFUSED, ids=["poles", "leader_follower", "not bool", "coordinator"])
def test_refusals_name_the_key(tmp_path, make, key, words):
    """Refused with explicit poles (the channel needs one pole more), for leader_follower (its
    follower channels are of degree 2), a non-boolean and on the coordinator's block (no
    such key): describe's error names the key; ``mac verify`` exits 2 with one line."""
    doc = make()
    if key == "controller.coordinator.integral":
        doc["controller"]["lq"].pop("integral")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(DescribeError) as info:
        mac.load_system(path)
    assert info.value.key == key and words in info.value.expected, str(info.value)
    r = subprocess.run([sys.executable, "-m", "mac", "verify", str(path)], capture_output=True, text=True)
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stderr.strip() == f"mac: error: {info.value}" and "\n" not in r.stderr.strip(), r.stderr



def test_simulate_warns_when_the_period_is_not_the_tick():
    """The integral sums e * controller.period per call: a run ticking at another rate (the
    voltage law's default run, 10 kHz, against the default 1 ms) moves the channels' poles,
    and ``mac simulate`` says so; not with the matching period, nor without an integral."""
    from mac.cli import _period_warning

    doc = yaml.safe_load((EXAMPLES / "puma560_voltage.yaml").read_text())
    plain = system_from_dict(copy.deepcopy(doc), EXAMPLES / "puma560_voltage.yaml")
    doc["controller"]["lq"]["integral"] = True
    s = system_from_dict(copy.deepcopy(doc), EXAMPLES / "puma560_voltage.yaml")
    assert _period_warning(s, 1e4) == ("controller.period is 0.001 s, this run ticks every 0.0001 s "
                                       "(10000 Hz): the integrals sum 10 times too fast, which moves the "
                                       "channels' poles (set controller.period: 0.0001)")
    assert _period_warning(s, 1e3) is None and _period_warning(s, None) is None
    assert _period_warning(plain, 1e4) is None

# ----------------------------------------------------------------------------- C

CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]


@pytest.mark.parametrize("example, real", [("ur5", "double"), ("ur5", "float"),
                                           ("puma560_voltage", "double"), ("ur5_flexible", "float")])
def test_the_c_is_warning_free(tmp_path, example, real):
    """With lq.integral every output's chain is one degree up (r + 1 = 3, 4, 5: the rigid,
    voltage-driven and flexible laws): the C compiles warning-free as C99 in both reals, with
    no .data or .bss, and the gain tables have the degrees r and r + 1."""
    doc = yaml.safe_load((EXAMPLES / f"{example}.yaml").read_text())
    doc["controller"]["lq"]["integral"] = True
    doc["codegen"] = {"real": real}
    s = system_from_dict(doc, EXAMPLES / f"{example}.yaml")
    res = mac.compile(s, tmp_path / "out", log=lambda m: None, build=False)
    r0 = max(res.law.linearization.r)
    assert sorted(res.channels) == [r0, r0 + 1] and res.law.integral_rows == list(range(res.law.nv))
    cdir = tmp_path / "out" / "c"
    for src in sorted(cdir.glob("*.c")):
        o = tmp_path / f"{src.stem}.o"
        r = subprocess.run([*compiler_command(), *CFLAGS, "-c", str(src), "-o", str(o)], cwd=cdir,
                           capture_output=True, text=True)
        assert r.returncode == 0 and r.stderr == "", r.stderr
        sizes = subprocess.run(["size", "-A", str(o)], capture_output=True, text=True, check=True).stdout
        assert not [l for l in sizes.splitlines() if l.startswith((".data", ".bss")) and int(l.split()[1])], sizes
    assert f"#define MAC_NFI {res.law.nv}" in (cdir / f"{s.name}_config.h").read_text()


def test_the_integrals_fuzzed_under_sanitizers(tmp_path):
    """Random, extreme and non-finite states and references (csrc/mac_fuzz.c with ASan and
    UBSan) on the UR5 with lq.integral: every torque and status as the rigid laws' checks
    demand, and the six integrals never non-finite (a non-finite candidate is dropped: the
    next ticks' torques stay finite)."""
    from test_firmware import fuzz_clean

    fuzz_clean(_system(_ur5_doc("ur5_li_fuzz")), tmp_path)
