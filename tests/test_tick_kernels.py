"""The tick's small kernels cut for issue 28 ("the tick"), each against a reference it did not
produce: the runtime's finite check (mac_finite's sign-bit sum) against NumPy's isfinite on
the values that matter (the largest finite, subnormals, signed zeros, infinities, NaNs with
payloads), in double and float; the unrolled A A' of a redundant block
(mac.emit.gram_kernel) against NumPy's product; the joint rotation written entry by entry
(mac.model._axis_rotation) against SciPy's rotation vector."""
from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mac.build import CFLAGS, compiler_command
from mac.emit import gram_kernel
from mac.files import CSRC
from mac.model import _axis_rotation


def _shared(tmp_path: Path, name: str, source: str) -> ctypes.CDLL:
    src = tmp_path / f"{name}.c"
    src.write_text(source)
    so = tmp_path / f"{name}.so"
    r = subprocess.run([*compiler_command(), *CFLAGS, "-fPIC", "-shared", "-I", str(CSRC), str(src), "-o", str(so),
                        "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr  # warning-free under -Wall -Wextra -Wpedantic -Werror
    return ctypes.CDLL(str(so))


_FINITE = """
typedef {real} mac_real;
#define MAC_REAL_IS_FLOAT {is_float}
#include "mac_runtime.inc"
int finite_of(const mac_real *x, int n) {{ return mac_finite(x, n); }}
"""


@pytest.mark.parametrize("real", ["double", "float"])
def test_mac_finite_matches_isfinite(tmp_path, real):
    dt = np.float64 if real == "double" else np.float32
    lib = _shared(tmp_path, f"finite_{real}", _FINITE.format(real=real, is_float=int(real == "float")))
    fi = np.finfo(dt)
    bits = np.uint64 if real == "double" else np.uint32
    quiet_payload = np.array([0x7ff8000000000001 if real == "double" else 0x7fc00001], dtype=bits).view(dt)[0]
    signal_neg = np.array([0xfff0000000000001 if real == "double" else 0xff800001], dtype=bits).view(dt)[0]
    finite = [0.0, -0.0, 1.0, -2.5, fi.max, -fi.max, fi.tiny, fi.smallest_subnormal, -fi.smallest_subnormal,
              fi.tiny * 0.5, 1e30]
    bad = [np.inf, -np.inf, np.nan, quiet_payload, signal_neg]
    fn = lib.finite_of
    ptr = ctypes.POINTER(ctypes.c_double if real == "double" else ctypes.c_float)
    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 7, 36, 66):
        for trial in range(40):
            x = rng.choice(np.array(finite, dtype=dt), n)
            if trial % 2:
                x[rng.integers(n)] = rng.choice(np.array(bad, dtype=dt))
            x = np.ascontiguousarray(x, dtype=dt)
            expect = bool(np.all(np.isfinite(x)))
            assert bool(fn(x.ctypes.data_as(ptr), n)) == expect, (n, x)
    assert fn(np.zeros(1, dt).ctypes.data_as(ptr), 0) == 1  # nothing to check: finite


_GRAM = """
typedef double mac_real;
{kernel}
int gram_of(const mac_real *A, int nw, mac_real *G, mac_real *tr) {{ return mac_lu_gram(A, nw, G, tr); }}
"""


def test_gram_kernel_against_numpy(tmp_path):
    n, widths = 6, [7, 9]
    lib = _shared(tmp_path, "gram", _GRAM.format(kernel=gram_kernel(n, widths)))
    rng = np.random.default_rng(1)
    dp = ctypes.POINTER(ctypes.c_double)
    for nw in widths:
        for _ in range(10):
            A = rng.normal(size=(n, nw)) * rng.uniform(0.1, 10, size=(1, nw))
            a = np.asfortranarray(A).ravel(order="F").copy()
            G, tr = np.zeros(n * n), np.zeros(1)
            assert lib.gram_of(a.ctypes.data_as(dp), nw, G.ctypes.data_as(dp), tr.ctypes.data_as(dp)) == 1
            ref = A @ A.T
            np.testing.assert_allclose(G.reshape(n, n, order="F"), ref, rtol=1e-14, atol=1e-14 * np.abs(ref).max())
            assert np.array_equal(G.reshape(n, n), G.reshape(n, n).T)  # mirrored exactly
            assert tr[0] == pytest.approx(np.trace(ref), rel=1e-14)
    # a width it was not unrolled for is left to the runtime's loop
    A = np.zeros(n * 8)
    assert lib.gram_of(A.ctypes.data_as(dp), 8, np.zeros(n * n).ctypes.data_as(dp), np.zeros(1).ctypes.data_as(dp)) == 0
    assert gram_kernel(n, []) == ""


@pytest.mark.parametrize("axis", [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 0, -1), (0, -1, 0),
                                  (0.6, 0.0, 0.8), (1 / np.sqrt(3), -1 / np.sqrt(3), 1 / np.sqrt(3))])
def test_axis_rotation_against_scipy(axis):
    axis = np.asarray(axis, float)
    q = ca.SX.sym("q")
    f = ca.Function("R", [q], [_axis_rotation(axis, ca.cos(q), ca.sin(q))])
    for angle in (-2.9, -0.7, 0.0, 0.3, 1.5707963267948966, 3.1):
        R = np.array(f(angle))
        # an entry is at most three rounded unit-bounded terms (c a_ij, (1 - c) a_i a_j, s k_ij) on
        # each side: 4 eps covers both roundings
        np.testing.assert_allclose(R, Rotation.from_rotvec(angle * axis).as_matrix(), rtol=0,
                                   atol=4 * np.finfo(float).eps)
    if np.count_nonzero(axis) == 1:  # a coordinate axis: entries c, +-s, 0 and an exact 1
        k = int(np.flatnonzero(axis)[0])
        R = np.array(f(0.37))
        assert R[k, k] == 1.0 and R[(k + 1) % 3, (k + 1) % 3] == np.cos(0.37)
