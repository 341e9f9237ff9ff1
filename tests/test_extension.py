"""The controller's CPython extension (csrc/mac_pyext.c, built by mac.build.build_shared)
against the controller's C library called through ctypes: the same numbers bit for bit,
out= in place, step_many as N step_x calls, the argument rules and their messages, and
independent work structs (compiles C)."""
from __future__ import annotations

import ctypes
import re

import numpy as np
import pytest

import mac

from conftest import EXAMPLES

SYSTEMS = ["puma560", "ur5", "two_ur5", "puma560_voltage", "puma560_float"]


@pytest.fixture(scope="module")
def ctrls(example_controller):
    cache: dict = {}

    def get(name):
        if name not in cache:
            system = mac.load_system(EXAMPLES / f"{name}.yaml")
            ctrl = example_controller(name)
            cache[name] = (ctrl, system, ctrl.outdir)
        return cache[name]
    return get


class LibCalls:
    """The C library's own entry points through ctypes, on a work struct of its own."""

    def __init__(self, ctrl):
        self.ctrl, lib, n = ctrl, ctrl._lib, ctrl.name
        self.real = ctypes.c_float if ctrl.abi["real"] == "float" else ctypes.c_double
        self.np = np.float32 if ctrl.abi["real"] == "float" else np.float64
        R = ctypes.POINTER(self.real)
        self.work = ctypes.create_string_buffer(ctrl.abi["work"])
        self.init = getattr(lib, f"{n}_init")
        self.init.argtypes = [ctypes.c_void_p]
        self._step_x = getattr(lib, f"{n}_step_x")
        self._step_x.argtypes, self._step_x.restype = [ctypes.c_void_p, self.real, R, R, R, R], ctypes.c_int
        self._step = getattr(lib, f"{n}_step", None)
        if self._step is not None:
            self._step.argtypes, self._step.restype = [ctypes.c_void_p, self.real, R, R, R, R, R, R], ctypes.c_int
        self._fb = getattr(lib, f"{n}_feedback_x")
        self._fb.argtypes, self._fb.restype = [ctypes.c_void_p, R, R, R, R], ctypes.c_int
        self.init(self.work)

    def p(self, a):
        return a.ctypes.data_as(ctypes.POINTER(self.real))

    def arr(self, a):
        return np.ascontiguousarray(a, dtype=self.np)

    def step_x(self, t, x, ref):
        u = np.zeros(self.ctrl.nu, self.np)
        s = self._step_x(self.work, t, self.p(self.arr(x)), self.p(self.arr(ref)), None, self.p(u))
        return u.astype(float), s

    def step(self, t, q, qd, yd, ydd, yddd):
        u = np.zeros(self.ctrl.nu, self.np)
        a = [self.arr(v) for v in (q, qd, yd, ydd, yddd)]
        s = self._step(self.work, t, *map(self.p, a), self.p(u))
        return u.astype(float), s

    def feedback_x(self, x):
        c = self.ctrl
        al, be, z = np.zeros(c.nu, self.np), np.zeros(c.nu * c.ny, self.np), np.zeros(c.nz, self.np)
        s = self._fb(self.work, self.p(self.arr(x)), self.p(al), self.p(be), self.p(z))
        return al.astype(float), be.reshape(c.ny, c.nu).T.astype(float), z.astype(float), s


def states(ctrl, system, rng, n=6):
    """n measured states and references near the simulate: start (or a PUMA pose)."""
    model = mac.build_model(system)
    sim = system.simulation
    if sim is not None and sim.object_pose is not None:
        q0 = mac.closure(system, sim.object_pose, sim.q0, model=model)
    elif sim is not None and sim.q0 is not None:
        q0 = np.asarray(sim.q0, float)
    else:
        q0 = np.array([0.3, -1.2, 1.5, -0.4, 1.1, 0.2])[:ctrl.nq]
    out = []
    for k in range(n):
        q = q0 + 0.01 * k
        x = np.r_[q, rng.uniform(-0.3, 0.3, ctrl.nx - ctrl.nq)]
        ref = np.column_stack([model.output(q) + 0.01, rng.uniform(-0.1, 0.1, (ctrl.ny, ctrl.nref // ctrl.ny - 1))])
        out.append((0.01 * k, x, ref))
    return out


@pytest.mark.parametrize("name", SYSTEMS)
def test_the_extension_is_the_library_bit_for_bit(ctrls, name, rng):
    ctrl, system, _ = ctrls(name)
    lib = LibCalls(ctrl)
    ctrl.reset()
    for t, x, ref in states(ctrl, system, rng):
        u = ctrl.step_x(t, x, ref)
        u_lib, s_lib = lib.step_x(t, x, ref)
        assert ctrl.last_status == s_lib and u.dtype == np.float64 and u.shape == (ctrl.nu,)
        np.testing.assert_array_equal(u, u_lib)
        cond = getattr(ctrl._lib, f"{ctrl.name}_conditioning")
        cond.argtypes, cond.restype = [ctypes.c_void_p], lib.real
        assert ctrl.conditioning == cond(lib.work) > 0
        alpha, beta, z = ctrl.alpha(x), ctrl.beta(x), ctrl.transform(x)
        a_lib, b_lib, z_lib, s_fb = lib.feedback_x(x)
        assert ctrl.last_status == s_fb
        np.testing.assert_array_equal(alpha, a_lib)
        np.testing.assert_array_equal(beta, b_lib)
        np.testing.assert_array_equal(z, z_lib)
        assert beta.shape == (ctrl.nu, ctrl.ny) and beta.flags.c_contiguous
        fx = ctrl.feedback_x(x)
        for a, b in zip(fx, (a_lib, b_lib, z_lib)):
            np.testing.assert_array_equal(a, b)
        if name != "puma560_voltage":  # (q, qd) as two arguments
            q, qd = x[:ctrl.nq], x[ctrl.nq:]
            np.testing.assert_array_equal(ctrl.alpha(q, qd), a_lib)
            tau = ctrl.step(t, q, qd, *ref.T)
            tau_lib, s = lib.step(t, q, qd, *ref.T)
            assert ctrl.last_status == s
            np.testing.assert_array_equal(tau, tau_lib)
            np.testing.assert_array_equal(tau, u)  # the same tick as step_x (no held state changed)


def test_a_law_without_step(ctrls, rng):
    """puma560_voltage (relative degree 3, x = [q, qd, i]): step_x only; (q, qd) refused."""
    ctrl, system, _ = ctrls("puma560_voltage")
    assert ctrl.relative_degree == (3,) * 6 and ctrl.nx == 18 and not hasattr(ctrl._x, "step")
    t, x, ref = states(ctrl, system, rng, 1)[0]
    with pytest.raises(TypeError, match="step_x"):
        ctrl.step(t, x[:6], x[6:12], *ref[:, :3].T)
    with pytest.raises(TypeError, match="pass the state x alone"):
        ctrl.alpha(x[:6], x[6:12])
    assert ctrl.step_x(t, x, ref).shape == (6,)


@pytest.mark.parametrize("name", ["ur5", "puma560_float"])
def test_out_is_written_in_place_and_returned(ctrls, name, rng):
    ctrl, system, _ = ctrls(name)
    t, x, ref = states(ctrl, system, rng, 1)[0]
    q, qd = x[:ctrl.nq], x[ctrl.nq:]
    ctrl.reset()
    want = ctrl.step_x(t, x, ref)
    for call in (lambda o: ctrl.step_x(t, x, ref, out=o), lambda o: ctrl.step(t, q, qd, *ref.T, out=o),
                 lambda o: ctrl.step_x(t, x, ref, None, o)):
        o = np.full(ctrl.nu, np.nan)
        assert call(o) is o
        np.testing.assert_array_equal(o, want)
    for f, shape in ((ctrl.alpha, (ctrl.nu,)), (ctrl.beta, (ctrl.nu, ctrl.ny)), (ctrl.transform, (ctrl.nz,))):
        o = np.full(shape, np.nan)
        assert f(x, out=o) is o
        np.testing.assert_array_equal(o, f(x))
        o2 = np.full(shape, np.nan)
        assert f(q, qd, out=o2) is o2
        np.testing.assert_array_equal(o2, o)
    X, R = np.stack([x, x]), np.stack([ref, ref])
    o = np.zeros((2, ctrl.nu))
    U, status = ctrl.step_many(t, X, R, out=o)
    assert U is o and status.dtype == np.int32


@pytest.mark.parametrize("name", ["ur5", "two_ur5", "puma560_voltage", "puma560_float"])
def test_step_many_is_n_step_x_calls(ctrls, name, rng):
    ctrl, system, _ = ctrls(name)
    cases = states(ctrl, system, rng, 7)
    t = np.array([c[0] for c in cases])
    X = np.stack([c[1] for c in cases])
    REF = np.stack([c[2] for c in cases])
    X[3, 0] = np.nan  # a non-finite state in the middle: held from the tick before it
    ctrl.reset()
    want = [ctrl.step_x(t[k], X[k], REF[k]) for k in range(len(t))]
    want_s = []
    ctrl.reset()
    for k in range(len(t)):
        ctrl.step_x(t[k], X[k], REF[k])
        want_s.append(ctrl.last_status)
    ctrl.reset()
    U, status = ctrl.step_many(t, X, REF)
    assert U.shape == (7, ctrl.nu) and status.shape == (7,) and status.tolist() == want_s
    assert want_s[3] & ctrl.status_codes["HELD"] and ctrl.last_status == want_s[-1]
    np.testing.assert_array_equal(U, np.array(want))
    np.testing.assert_array_equal(U[3], U[2])  # the held torque carried through the work struct
    # one time for every state; lists work too
    ctrl.reset()
    U1, _ = ctrl.step_many(0.5, X.tolist(), REF)
    ctrl.reset()
    np.testing.assert_array_equal(U1, [ctrl.step_x(0.5, X[k], REF[k]) for k in range(7)])
    U0, s0 = ctrl.step_many(0.0, np.zeros((0, ctrl.nx)), np.zeros((0,) + REF.shape[1:]))
    assert U0.shape == (0, ctrl.nu) and s0.shape == (0,)


def test_argument_errors_name_the_argument_and_the_shape(ctrls):
    ctrl, _, _ = ctrls("ur5")
    q, z, ref = np.zeros(6), np.zeros(6), np.zeros((6, 3))
    x = np.zeros(12)
    real = "expected real numbers (float64; ints and other float widths are converted), got dtype"
    cases = [
        (lambda: ctrl.step(0.0, q.reshape(6, 1), z, z, z, z),
         "q: expected shape (6,) (nq joint coordinates), got shape (6, 1)"),
        (lambda: ctrl.step(0.0, q, np.zeros((2, 3)), z, z, z),
         "qd: expected shape (6,) (nq joint rates), got shape (2, 3)"),
        (lambda: ctrl.step(0.0, q, z, np.zeros(5), z, z), "yd: expected shape (6,) (ny outputs), got shape (5,)"),
        (lambda: ctrl.step(0.0, q, z, z, z + 0j, z),
         f"yd_dot: {real} complex128 (complex values are refused, not truncated)"),
        (lambda: ctrl.step(0.0, q, z, z, z, [True] * 6), f"yd_ddot: {real} bool (bool is refused)"),
        (lambda: ctrl.step(0.0, np.array([None] * 6), z, z, z, z), f"q: {real} object"),
        (lambda: ctrl.step_x(0.0, x, np.zeros((6, 2))),
         "ref: expected shape (6, 3) (a row per output: y, y', ..., y^(2)), got shape (6, 2)"),
        (lambda: ctrl.step_x(0.0, x, ref.ravel()),
         "ref: expected shape (6, 3) (a row per output: y, y', ..., y^(2)), got shape (18,)"),
        (lambda: ctrl.step_x(0.0, np.zeros(13), ref), "x: expected shape (12,) (nx states: state_names), got shape (13,)"),
        (lambda: ctrl.step_x(0.0, x, ref, out=np.zeros(6, np.float32)), "out: expected dtype float64, got float32"),
        (lambda: ctrl.step_x(0.0, x, ref, out=np.zeros(7)), "out: expected shape (6,), got shape (7,)"),
        (lambda: ctrl.step_x(0.0, x, ref, out=np.zeros(12)[::2]),
         "out: expected a C-contiguous, aligned, writeable array"),
        (lambda: ctrl.step_x(0.0, x, ref, out=[0.0] * 6), "out: expected a float64 numpy array, got list"),
        (lambda: ctrl.step_x(0.0, x, ref, out=x[:6]),
         "out: shares memory with an input (outputs must not overlap the inputs)"),
        (lambda: ctrl.step_x(1j, x, ref), "t: expected a real number (s), got complex"),
        (lambda: ctrl.step_x(True, x, ref), "t: expected a real number (s), got bool"),
        (lambda: ctrl.step_x(0.0, x, ref, np.zeros(1)), "meas: expected shape (0,) (the sensor values), got shape (1,)"),
        (lambda: ctrl.step_many(0.0, x, ref), "X: expected shape (N, 12) (a state per row), got shape (12,)"),
        (lambda: ctrl.step_many(0.0, np.zeros((4, 12)), np.zeros((3, 6, 3))),
         "REF: expected shape (4, 6, 3) (N = len(X); per state a row per output), got shape (3, 6, 3)"),
        (lambda: ctrl.step_many(np.zeros(3), np.zeros((4, 12)), np.zeros((4, 6, 3))),
         "t: expected shape (4,) (a time per state, or one time), got shape (3,)"),
        (lambda: ctrl.step_many(0.0, np.zeros((4, 12)), np.zeros((4, 6, 3)), out=np.zeros((4, 5))),
         "out: expected shape (4, 6), got shape (4, 5)"),
        (lambda: ctrl.alpha(np.zeros(6), np.zeros(7)), "qd: expected shape (6,) (nq joint rates), got shape (7,)"),
        (lambda: ctrl.beta(x, out=np.zeros((6, 6), order="F")), "out: expected a C-contiguous, aligned, writeable array"),
        (lambda: ctrl.transform(np.zeros((12, 1))), "x: expected shape (12,) (nx states: state_names), got shape (12, 1)"),
        (lambda: ctrl.step(0.0, "abcdef", z, z, z, z), f"q: {real} <U6"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError) as info:
            call()
        assert str(info.value) == message
    with pytest.raises(TypeError, match="missing required argument 'ref'"):
        ctrl._x.step_x(0.0, x)
    with pytest.raises(TypeError, match="unexpected keyword argument 'outt'"):
        ctrl._x.step_x(0.0, x, ref, outt=None)


def test_what_is_converted(ctrls, rng):
    """Lists of floats, ints, float32 and non-contiguous float64 convert; the numbers are those
    of the float64 array."""
    ctrl, system, _ = ctrls("ur5")
    t, x, ref = states(ctrl, system, rng, 1)[0]
    ctrl.reset()
    want = ctrl.step_x(t, x, ref)
    np.testing.assert_array_equal(ctrl.step_x(t, x.tolist(), ref.tolist()), want)
    np.testing.assert_array_equal(ctrl.step_x(np.float64(t), np.repeat(x, 2)[::2], np.asfortranarray(ref)), want)
    xi = np.round(x * 0).astype(int)
    np.testing.assert_array_equal(ctrl.step_x(0, xi, ref), ctrl.step_x(0.0, xi.astype(float), ref))
    x32 = x.astype(np.float32)
    np.testing.assert_array_equal(ctrl.step_x(t, x32, ref), ctrl.step_x(t, x32.astype(float), ref))


def test_the_float_controller_converts(ctrls, rng):
    ctrl, system, _ = ctrls("puma560_float")
    assert ctrl.abi["real"] == "float"
    t, x, ref = states(ctrl, system, rng, 1)[0]
    u = ctrl.step_x(t, x, ref)
    assert u.dtype == np.float64
    u32 = ctrl.step_x(t, x.astype(np.float32), ref.astype(np.float32))  # read in place
    np.testing.assert_array_equal(u, u32)
    assert np.array_equal(u, u.astype(np.float32).astype(float))  # float32 values


def test_controllers_loaded_at_once_are_independent(ctrls, rng):
    ctrl, system, out = ctrls("ur5")
    other = mac.load(out)  # the same module, another work struct
    puma = ctrls("puma560")[0]
    assert other._ext is ctrl._ext and other._x is not ctrl._x
    assert re.fullmatch(r"_macx_ur5_[0-9a-f]{16}", ctrl._ext.__name__) and ctrl._ext.__name__ != puma._ext.__name__
    (ta, xa, ra), (tb, xb, rb) = states(ctrl, system, rng, 2)
    ctrl.reset()
    other.reset()
    ua, ub = ctrl.step_x(ta, xa, ra), other.step_x(tb, xb, rb)
    assert not np.array_equal(ua, ub)
    bad = xa.copy()
    bad[0] = np.nan
    np.testing.assert_array_equal(ctrl.step_x(ta, bad, ra), ua)   # each holds its own last torque
    np.testing.assert_array_equal(other.step_x(tb, bad, rb), ub)
    assert ctrl.last_status == other.last_status == ctrl.status_codes["NONFINITE_INPUT"] | ctrl.status_codes["HELD"]
    other.reset()  # resets other's work struct alone
    np.testing.assert_array_equal(other.step_x(tb, bad, rb), np.zeros(6))
    np.testing.assert_array_equal(ctrl.step_x(ta, bad, ra), ua)
    # ctypes sees the extension's work struct (_work): the library's step_x on it holds ua too
    lib = LibCalls(ctrl)
    u = np.zeros(6)
    s = lib._step_x(ctrl._work, ta, lib.p(bad), lib.p(np.ascontiguousarray(ra)), None, lib.p(u))
    assert s == ctrl.last_status and np.array_equal(u, ua) and len(ctrl._work) == ctrl.abi["work"]


def test_the_extension_checks_its_abi(ctrls):
    ctrl, _, out = ctrls("ur5")
    assert mac.build.parse_abi(ctrl._ext.abi()) == ctrl.abi and ctrl._ext.work_size() == ctrl.abi["work"]
    assert ctrl.extension.parent == out / "lib" / "py" and ctrl.extension.exists()
