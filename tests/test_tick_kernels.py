"""The tick's small kernels cut for issue 28 ("the tick"), each against a reference it did not
produce: the runtime's finite check (mac_finite's sign-bit sum) against NumPy's isfinite on
the values that matter (the largest finite, subnormals, signed zeros, infinities, NaNs with
payloads), in double and float, and lin's results' check by one sum (mac_finite_sum); the unrolled A A' of a redundant block
(mac.emit.gram_kernel) against NumPy's product; the LDL' of a positive definite system
(mac.emit.ldl_kernel) against NumPy's solve and Cholesky factor, rolled and unrolled; the
joint rotation written entry by entry (mac.model._axis_rotation) against SciPy's rotation
vector."""
from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mac.build import CFLAGS, compiler_command
from mac.emit import gram_kernel, ldl_kernel, lu_kernels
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


def _finite_sum_source() -> str:
    """mac_finite_sum's C, cut out of csrc/mac_linearizing.inc (which needs a whole controller's
    configuration to include)."""
    text = (CSRC / "mac_linearizing.inc").read_text()
    start = text.index("static int mac_finite_sum(")
    return text[start:text.index("\n}\n", start) + 3]


@pytest.mark.parametrize("real", ["double", "float"])
def test_mac_finite_sum_catches_every_nonfinite_value(tmp_path, real):
    """lin's results are checked by one sum: every NaN or inf is caught, whatever the other
    values are (inf and -inf together give NaN); the documented false alarm is finite values
    near the largest finite whose sum overflows; values a factor n below it never alarm."""
    dt = np.float64 if real == "double" else np.float32
    src = _FINITE.format(real=real, is_float=int(real == "float")) + _finite_sum_source() + (
        "int finite_sum_of(const mac_real *x, int n) { return mac_finite_sum(x, n); }\n")
    lib = _shared(tmp_path, f"finite_sum_{real}", src)
    fi = np.finfo(dt)
    ptr = ctypes.POINTER(ctypes.c_double if real == "double" else ctypes.c_float)
    fn = lib.finite_sum_of
    rng = np.random.default_rng(2)
    for n in (1, 2, 3, 4, 5, 7, 42, 81):
        big = fi.max / (2 * n)
        for trial in range(60):
            x = np.ascontiguousarray(rng.choice(np.array([0.0, -0.0, 1.0, -3.5, big, -big, fi.tiny,
                                                          fi.smallest_subnormal], dtype=dt), n))
            expect = True
            if trial % 2:
                for _ in range(rng.integers(1, 3)):
                    x[rng.integers(n)] = rng.choice(np.array([np.inf, -np.inf, np.nan], dtype=dt))
                expect = False
            assert bool(fn(x.ctypes.data_as(ptr), n)) == expect, (n, x)
    x = np.array([fi.max, fi.max], dtype=dt)
    assert fn(x.ctypes.data_as(ptr), 2) == 0  # the false alarm: finite, but the sum overflows
    assert fn(np.zeros(1, dt).ctypes.data_as(ptr), 0) == 1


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


_LDL = """
typedef double mac_real;
#define mac_abs fabs
#include <math.h>
{lu}
{ldl}
int lu_only_{tag}(mac_real *a, int *piv) {{ return mac_lu(a, piv) > 0; }}
int ldl_{tag}(mac_real *a, int *piv, mac_real *x, mac_real *g) {{
  int ok = mac_ldl(a, piv);
  if (ok) {{
    mac_lu_solve(a, piv, x);
    *g = mac_lu_growth(a);
  }}
  return ok;
}}
"""


@pytest.mark.parametrize("n", [1, 2, 6, 7])
def test_ldl_kernel_against_numpy(tmp_path, n):
    """mac_ldl factors a positive definite G in mac_lu's layout (so mac_lu_solve and
    mac_lu_growth take its factors): D is the square of Cholesky's diagonal, the solve matches
    NumPy's, the estimate bounds |G^-1|^2 from below, the pivots are the identity; the rolled
    form does the same operations (bitwise equal); a pivot <= 0 or NaN returns 0."""
    libs = {}
    for tag, rolled in (("rolled", True), ("unrolled", False)):
        libs[tag] = _shared(tmp_path, f"ldl{n}_{tag}", _LDL.format(lu=lu_kernels(n), ldl=ldl_kernel(n, rolled=rolled),
                                                                   tag=tag))
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    rng = np.random.default_rng(n)

    def run(tag, G, b):
        a = np.asfortranarray(G).ravel(order="F").copy()
        piv, x, g = np.full(n, -1, dtype=np.intc), b.copy(), np.zeros(1)
        ok = getattr(libs[tag], f"ldl_{tag}")(a.ctypes.data_as(dp), piv.ctypes.data_as(ip), x.ctypes.data_as(dp),
                                              g.ctypes.data_as(dp))
        return ok, a.reshape(n, n, order="F"), piv, x, g[0]

    eps = np.finfo(float).eps
    for trial in range(20):
        A = rng.normal(size=(n, n + 1)) * rng.uniform(0.1, 10, size=(1, n + 1))
        G, b = A @ A.T + (trial % 2) * 1e-3 * np.eye(n), rng.normal(size=n)
        r1, r2 = run("unrolled", G, b), run("rolled", G, b)
        assert r1[0] == r2[0] == 1
        for u, v in zip(r1[1:], r2[1:]):
            np.testing.assert_array_equal(u, v)
        ok, a, piv, x, g = r1
        assert np.array_equal(piv, np.arange(n))
        C = np.linalg.cholesky(G)
        d = np.diag(C) ** 2
        kappa = np.linalg.cond(G)
        np.testing.assert_allclose(1 / np.diag(a), d, rtol=8 * n * eps * kappa)
        Lu = np.tril(a, -1) + np.eye(n)
        np.testing.assert_allclose(np.triu(a, 1), np.triu((Lu * d[None, :]).T, 1), rtol=0,
                                   atol=8 * n * eps * kappa * np.abs(G).max())
        x_np = np.linalg.solve(G, b)
        assert np.linalg.norm(x - x_np) <= 8 * n * eps * kappa * np.linalg.norm(x_np)
        lmin = np.linalg.eigvalsh(G)[0]
        assert g <= lmin ** -2 * (1 + 1e-9)
    if n > 1:
        G = np.eye(n)
        G[n - 1, n - 1] = -1e-300  # not positive definite: the last pivot fails
        assert run("unrolled", G, np.ones(n))[0] == 0 and run("rolled", G, np.ones(n))[0] == 0
        G = np.ones((n, n))  # rank one: the second pivot is 0 exactly
        assert run("unrolled", G, np.ones(n))[0] == 0
    G = np.full((n, n), np.nan)
    assert run("unrolled", G, np.ones(n))[0] == 0 and run("rolled", G, np.ones(n))[0] == 0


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
        # the entry is CasADi's own cos, not 1 - (1 - c) (CasADi's libm, not NumPy's: they may
        # differ in the last bit)
        assert R[k, k] == 1.0 and R[(k + 1) % 3, (k + 1) % 3] == float(ca.cos(0.37))
