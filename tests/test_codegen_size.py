"""codegen.optimize: size (issue 28): the rolled LU kernels against the unrolled ones and
NumPy, the size build's torques against the speed build's, the key's refusals, and the
size-first Cortex-M4F build (compiles C)."""
from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

import mac
from mac import schema
from mac.build import CFLAGS, compiler_command
from mac.describe import DescribeError
from mac.emit import lu_kernels, lu_kernels_rolled

from conftest import EXAMPLES

jsonschema = pytest.importorskip("jsonschema")

needs_arm = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None,
                               reason="apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi")

_KERNEL_LIB = """
typedef double mac_real;
#include <math.h>
#define mac_abs fabs
{kernels}
int lu_{tag}(mac_real *a, int *piv, mac_real *x, mac_real *g) {{
  mac_real r = mac_lu(a, piv);
  mac_lu_solve(a, piv, x);
  *g = mac_lu_growth(a);
  return r > 0;
}}
"""


def _kernel_lib(tmp_path: Path, n: int) -> ctypes.CDLL:
    """Both kernel forms for an n x n system in one shared library (lu_rolled, lu_unrolled)."""
    src = tmp_path / f"lu{n}.c"
    # each form in its own translation unit: they define the same static names
    parts = []
    for tag, fn in (("rolled", lu_kernels_rolled), ("unrolled", lu_kernels)):
        p = tmp_path / f"lu{n}_{tag}.c"
        p.write_text(_KERNEL_LIB.format(kernels=fn(n), tag=tag))
        parts.append(str(p))
    so = src.with_suffix(".so")
    r = subprocess.run([*compiler_command(), *CFLAGS, "-fPIC", "-shared", *parts, "-o", str(so), "-lm"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr  # warning-free under -Wall -Wextra -Wpedantic -Werror
    return ctypes.CDLL(str(so))


def _run(lib: ctypes.CDLL, tag: str, M: np.ndarray, b: np.ndarray):
    n = len(b)
    a = np.asfortranarray(M, dtype=float).ravel(order="F").copy()
    piv = np.zeros(n, dtype=np.int32)
    x, g = b.astype(float).copy(), ctypes.c_double()
    ok = getattr(lib, f"lu_{tag}")(a.ctypes.data_as(ctypes.c_void_p), piv.ctypes.data_as(ctypes.c_void_p),
                                   x.ctypes.data_as(ctypes.c_void_p), ctypes.byref(g))
    return ok, a, piv, x, g.value


@pytest.mark.parametrize("n", [1, 2, 3, 6, 7, 12])
def test_rolled_lu_kernels_equal_the_unrolled_and_solve_like_numpy(tmp_path, n):
    """The loops do the unrolled kernels' operations in the same order, so factors, pivots,
    solution and estimate are bitwise equal (no reassociation without -ffast-math, no FMA
    contraction under -std=c99); the solution matches NumPy's LAPACK solve to a backward-stable
    bound, |x - x_np| <= 4 n eps cond(M) |x| (partial pivoting; both solvers within it)."""
    lib = _kernel_lib(tmp_path, n)
    rng = np.random.default_rng(n)
    for trial in range(40):
        M, b = rng.normal(size=(n, n)), rng.normal(size=n)
        if trial == 0 and n > 1:
            M[:, 1] = 0  # exactly singular: a zero pivot (0 - l * 0 = 0), status 0 from both
        r1, r2 = _run(lib, "rolled", M, b), _run(lib, "unrolled", M, b)
        assert r1[0] == r2[0]
        assert np.array_equal(r1[2], r2[2])
        np.testing.assert_array_equal(r1[1], r2[1])
        np.testing.assert_array_equal(r1[3], r2[3])
        assert r1[4] == r2[4] or (np.isnan(r1[4]) and np.isnan(r2[4]))
        if trial == 0 and n > 1:
            assert r1[0] == 0
            continue
        x_np = np.linalg.solve(M, b)
        bound = 4 * n * np.finfo(float).eps * np.linalg.cond(M) * np.linalg.norm(x_np)
        assert np.linalg.norm(r1[3] - x_np) <= bound
        # the estimate bounds |M^-1|_2^2 from below (LINPACK): at most sigma_min^-2 (to round-off)
        smin = np.linalg.svd(M, compute_uv=False)[-1]
        assert r1[4] <= smin ** -2 * (1 + 1e-9)


def _size_copy(tmp_path: Path, example: str) -> Path:
    doc = yaml.safe_load((EXAMPLES / example).read_text())
    doc.setdefault("codegen", {})["optimize"] = "size"
    p = tmp_path / example
    p.write_text(yaml.safe_dump(doc))
    return p


def test_size_build_gives_the_speed_builds_torques(tmp_path):
    """The float PUMA 560, compiled from the same description speed-first and size-first: the
    same status and torques at random states (a stretched wrist among them: the damped solve).
    The generated code differs only in the LU kernels' form (same operations in the same
    order), so on the host the torques agree to float round-off: |dtau| <= 64 eps_f |tau|_inf
    allows a few ulps of every term of u if the compiler schedules the loops' products
    differently."""
    speed = mac.compile(EXAMPLES / "puma560_float.yaml", tmp_path / "speed", log=lambda m: None)
    size = mac.compile(_size_copy(tmp_path, "puma560_float.yaml"), tmp_path / "size", log=lambda m: None)
    assert "rolled (codegen.optimize: size)" in (tmp_path / "size" / "c" / "puma560f_lu.h").read_text()
    assert "codegen.optimize" not in (tmp_path / "speed" / "c" / "puma560f_lu.h").read_text()
    rng = np.random.default_rng(28)
    n = 60
    q, qd = rng.uniform(-2, 2, (n, 6)), rng.uniform(-1, 1, (n, 6))
    q[-1] = [0.1, 0.7, 2.9, 0.2, 0.0, 1.4]  # q5 = 0: joints 4 and 6 aligned, status bit 1
    eps_f = np.finfo(np.float32).eps
    singular = 0
    for k in range(n):
        yd = speed.output(q[k]) + rng.normal(0, 0.01, 6)
        ydd, yddd = rng.normal(0, 0.1, 6), rng.normal(0, 1, 6)
        t1 = speed.step(0.0, q[k], qd[k], yd, ydd, yddd)
        s1 = speed.last_status
        t2 = size.step(0.0, q[k], qd[k], yd, ydd, yddd)
        assert size.last_status == s1
        singular += bool(s1 & 1)
        assert np.all(np.isfinite(t1))
        assert np.max(np.abs(t2 - t1)) <= 64 * eps_f * np.max(np.abs(t1)), k
        speed.reset()
        size.reset()
    assert singular >= 1


def test_optimize_speed_keeps_the_description_and_its_digest():
    """Writing the default is the same description as leaving it out (existing files keep
    their digest and their generated C); size is another description."""
    base = yaml.safe_load((EXAMPLES / "puma560_float.yaml").read_text())
    d0 = mac.load_system(EXAMPLES / "puma560_float.yaml").digest
    assert mac.load_system(EXAMPLES / "puma560_float.yaml").codegen.optimize == "speed"
    for value, same in (("speed", True), ("size", False)):
        doc = {**base, "codegen": {**base["codegen"], "optimize": value}}
        s = _load_doc(doc)
        assert s.codegen.optimize == value
        assert (s.digest == d0) is same


def _load_doc(doc: dict, tmp: Path | None = None):
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.yaml"
        p.write_text(yaml.safe_dump(doc))
        return mac.load_system(p)


@pytest.mark.parametrize("value", ["tiny", 1, "Size", True])
def test_a_bad_optimize_value_is_refused_by_mac_and_the_json_schema(value):
    doc = {"name": "demo", "arms": [{"name": "arm", "dh": "puma560"}], "codegen": {"optimize": value}}
    with pytest.raises(DescribeError) as e:
        _load_doc(doc)
    assert "codegen.optimize" in str(e.value) and "expected one of speed, size" in str(e.value)
    assert list(jsonschema.Draft202012Validator(schema.json_schema()).iter_errors(doc))


def test_a_bad_optimize_value_exits_2_with_one_line(tmp_path):
    import sys
    doc = {"name": "demo", "arms": [{"name": "arm", "dh": "puma560"}], "codegen": {"optimize": "tiny"}}
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(doc))
    r = subprocess.run([sys.executable, "-m", "mac", "compile", str(p), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.yaml" in lines[0] and "codegen.optimize" in lines[0], r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow  # the fast tier cross-compiles nothing (tests/tiers.py)
@needs_arm
def test_size_first_cortex_m4f_build_is_warning_free_and_meets_issue_28(tmp_path):
    """The size build cross-compiles under -Wall -Wextra -Wpedantic -Werror at -Os (a warning
    fails the compile) and meets issue 28's target for the float PUMA 560: at most 12 kB
    (12,288 B) of flash and 512 B of RAM; the speed build of the same file is larger."""
    from mac.build import cross_compile

    mac.compile(_size_copy(tmp_path, "puma560_float.yaml"), tmp_path / "size", log=lambda m: None)
    r = cross_compile(tmp_path / "size", "cortex-m4f")
    assert r["optimize"] == "size" and "-Os" in r["flags"] and "-Werror" in r["flags"]
    assert r["flash"] <= 12 * 1024 and r["ram"] <= 512, r
    assert r["flash_linked"] <= r["flash"]
    mac.compile(EXAMPLES / "puma560_float.yaml", tmp_path / "speed", log=lambda m: None)
    s = cross_compile(tmp_path / "speed", "cortex-m4f")
    assert s["optimize"] == "speed" and "-O2" in s["flags"]
    assert s["flash"] > r["flash"] and s["ram"] == r["ram"]


@pytest.mark.slow  # QEMU (tests/tiers.py: the fast tier runs no emulator)
@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None or shutil.which("qemu-system-arm") is None,
                    reason="apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm")
def test_size_first_image_on_the_emulated_chip_gives_the_hosts_torques(tmp_path):
    """The -Os image (build_image follows the folder's codegen.optimize) on the emulated
    Cortex-M4F: the host speed build's status and torques, within test_firmware's derived float
    bound 4 eps_f kappa max(1, |tau|) (two single-precision evaluations, x86 SSE against the
    M4F's FPU and newlib's libm, amplified by the condition number of the solve for w)."""
    from test_firmware import assert_chip_matches_host

    mac.compile(_size_copy(tmp_path, "puma560_float.yaml"), tmp_path / "size", log=lambda m: None, build=False)
    speed = mac.compile(EXAMPLES / "puma560_float.yaml", tmp_path / "speed", log=lambda m: None)
    model = mac.build_model(mac.load_system(EXAMPLES / "puma560_float.yaml"))
    assert_chip_matches_host(speed, model, tmp_path / "size", tmp_path / "fw", n=20, seed=5)
