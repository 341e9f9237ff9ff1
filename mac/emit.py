"""Stage 5, emit: C99 source for a controller.

``OUTDIR/c/`` receives

* ``<name>.h`` -- the public API (docs/c-api.md): sizes, ``mac_real``, status codes, the
  fixed-size ``<name>_work`` struct, ``<name>_init``, ``<name>_step_x``, ``<name>_feedback_x``
  (and ``<name>_step``, ``<name>_feedback`` where x = [q, qd]);
* ``<name>_control.c/.h`` -- CasADi code of the linearization
  ``lin(q, qd[, xe]) -> (A, b, z[, H][, aux][, K, P, c][, A^-1, cond])`` and of the input map
  ``u(q, qd[, xe], w[, aux][, x, K, P]) -> tau`` (xe: the state beyond (q, qd), such as motor
  currents; aux: values lin computes for u, such as cos and
  sin of q; K, P, c: a closed chain's per-arm systems K_i x_i = P_i w + c_i that the runtime
  solves in between);
* ``<name>_model.c/.h`` -- CasADi code of the model functions for checks from Python
  (``mass_matrix``, ``bias``, ``gravity``, ``output``, ``output_jacobian``, ``tip_pose``);
  firmware may leave this file out;
* ``<name>_config.h`` -- the numbers of the design (gains, LQ table, limits) as constant
  tables; ``<name>_lu.h`` -- the LU of the NY x NY decoupling system, unrolled for its size
  (:func:`lu_kernels`); ``<name>_runtime.c`` includes both and ``mac_runtime.inc``, the
  hand-written runtime of this controller's law, assembled from its parts
  (:func:`runtime_source`, :meth:`mac.laws.protocol.Law.runtime`): ``csrc/mac_runtime.inc``,
  the law's tick (``csrc/mac_linearizing.inc``, or ``csrc/mac_direct.inc`` for a direct law) and
  the parts that fill the tick's slots, the law's own (``mac/laws/<law>/runtime.inc``) and the
  shared ones its flags select (``csrc/mac_xe.inc``, ``mac_meas.inc`` or ``mac_meas_groups.inc``,
  ``mac_contact.inc``, ``mac_force_integral.inc``), then ``csrc/mac_params.inc`` with runtime
  parameters (``codegen.runtime_parameters``): a controller holds only the runtime its law
  uses.

Every file starts with a comment naming the source file, the hash of the normalized
description and the mac version; the same description gives the same bytes.  Files are
written to a temporary folder that the caller moves into place (:func:`emit`).
"""
from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import casadi as ca
import numpy as np

from . import __version__
from .describe import System, plausible_normal_force, plausible_wrench
from .design import ChannelDesign
from .laws import formulation
from .laws.base import LQTable
from .model import Model, output_layout
from .schema import MAX_INERTIA, MAX_LENGTH, MAX_MASS, MAX_ZETA, OMEGA_N

from .files import CSRC

__all__ = ["EmitResult", "emit_c", "emit_direct", "CSRC", "banner", "ldl_kernel", "lu_kernels",
           "lu_kernels_rolled", "runtime_source"]

STATUS = {"OK": 0, "SINGULAR": 1, "NONFINITE_INPUT": 2, "SATURATED": 4, "BAD_ARGUMENT": 8, "HELD": 16,
          "NONFINITE_INTERNAL": 32, "IMPLAUSIBLE_INPUT": 256}
STATUS_DOC = {
    "OK": "a fresh torque from the exact linearizing law",
    "SINGULAR": "A(x) ill-conditioned: a fresh damped least-squares torque",
    "NONFINITE_INPUT": "an input was NaN or inf (the torque is held: HELD)",
    "SATURATED": "a torque was clipped to its limit",
    "BAD_ARGUMENT": "a null pointer; nothing was written",
    "HELD": "the torque is the last good tick's, not a fresh one",
    "NONFINITE_INTERNAL": "finite inputs gave a non-finite value inside (a singular output map, "
                          "overflow); the torque is held: HELD",
    "IMPLAUSIBLE_INPUT": "a sensor reading was finite but outside its plausible range (sensors[]."
                         "max_force, max_moment): read as a non-finite one, kept out of every integral",
}
# what changes with runtime parameters (codegen.runtime_parameters): <name>_set_params' refusals
STATUS_DOC_PARAMS = {
    "NONFINITE_INPUT": "an input was NaN or inf (the torque is held: HELD); set_params: a "
                       "parameter was (nothing changed)",
    "IMPLAUSIBLE_INPUT": "set_params: a parameter was finite but outside its range (a payload's "
                         "mass, centre of mass or inertia; docs/c-api.md): nothing changed",
}
# what changes where the step reads sensors (meas)
STATUS_DOC_CONTACT = {
    "NONFINITE_INPUT": "an input was NaN or inf: x or ref (the torque is held: HELD), or a sensor's "
                       "values (that sensor's wrench is the contact model's this tick; a fresh torque)",
    "NO_CONTACT": "a force output's sensor reads no contact: that channel tracks the model's "
                  "distance to the surface (approach) instead of the measured force",
}


def _struct_size(fields: Sequence[tuple[str, str, int, str]], real_size: int) -> int:
    """sizeof of a struct of `fields` (C type, name, length, comment) under natural alignment
    (each field at a multiple of its element size, the total padded to the largest): the
    layout of every C ABI mac targets (x86-64, AArch64, ARM EABI); checked at compile time."""
    size, align = 0, 1
    for ctype, _, n, _ in fields:
        e = real_size if ctype == "mac_real" else 4
        size = -(-size // e) * e + e * n
        align = max(align, e)
    return -(-size // align) * align


@dataclass
class EmitResult:
    """What emit wrote: file names and the metadata the Python binding needs."""
    files: list[str]
    meta: dict


def banner(system: System) -> str:
    src = system.path.name if system.path is not None else "<memory>"
    return (f"/* Generated by mac {__version__} from {src}; description sha256 {system.digest}.\n"
            f" * Do not edit: regenerate with `mac compile`. */\n")


def _c_number(x: float, real: str) -> str:
    s = repr(float(x))
    if "e" not in s and "." not in s and "inf" not in s and "nan" not in s:
        s += ".0"
    return s + ("f" if real == "float" else "")


def meta_digests(meta: dict) -> dict[str, str]:
    """One short sha256 per key of controller.json's metadata (its value as canonical JSON:
    sorted keys, no spaces), the fingerprint that ``<name>_meta()`` returns and
    :class:`mac.build.Controller` checks every key of controller.json against."""
    import json

    return {k: hashlib.sha256(json.dumps(v, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:16]
            for k, v in sorted(meta.items())}


def meta_function(name: str, meta: dict) -> str:
    """``const char *<name>_meta(void)``: "KEY SHA; KEY SHA; ..." of :func:`meta_digests`, so
    that a loader checks every field of controller.json against the library it loads."""
    text = "; ".join(f"{k} {h}" for k, h in meta_digests(meta).items())
    return ("\n/* controller.json's keys, each with the first 16 hex digits of the sha256 of its value\n"
            " * as canonical JSON (sorted keys, no spaces): what this build was compiled with */\n"
            f"const char *{name}_meta(void);\n"
            f"const char *{name}_meta(void) {{ return \"{text}\"; }}\n")


def _c_array(name: str, values: Sequence[float], real: str, ctype: str = "mac_real") -> str:
    vals = [_c_number(v, real) if ctype == "mac_real" else str(int(v)) for v in values]
    lines, line = [], "  "
    for v in vals:
        if len(line) + len(v) > 96:
            lines.append(line.rstrip())
            line = "  "
        line += v + ", "
    lines.append(line.rstrip().rstrip(","))
    return f"static const {ctype} {name}[{len(vals)}] = {{\n" + "\n".join(lines) + "\n};\n"


_UNUSED_FN = re.compile(r"^(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
                        r"casadi_int\* iw, casadi_real\* w, int mem\) \{)$", re.M)
_RELEASE = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{)$", re.M)
_SIGNATURE = re.compile(r"^(CASADI_SYMBOL_EXPORT int \w+\(const casadi_real\*\* arg, casadi_real\*\* res, "
                        r"casadi_int\* iw, casadi_real\* w, int mem\)\{)$", re.M)


_MATH = re.compile(r"\b(sin|cos|tan|asin|acos|atan|atan2|sqrt|exp|log|pow|fabs|floor|ceil|fmin|fmax|"
                   r"sinh|cosh|tanh|fmod|copysign)\(")
_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)(?![\w.])")


def _single_precision(code: str) -> str:
    """Float builds: call the float math functions and write float literals, so that a
    Cortex-M4F never falls back to software double precision (CasADi writes sin(), 0.5)."""
    out = []
    for line in code.splitlines(keepends=True):
        if line.lstrip().startswith(("#", "/*", "*")) or "casadi_real_size" in line:
            out.append(line)
            continue
        line = _MATH.sub(lambda m: m.group(1) + "f(", line)
        out.append(_LITERAL.sub(lambda m: m.group(1) + "f", line))
    return "".join(out)


_OPTIONAL_RES = re.compile(r"if \(res\[\d+\]!=0\) ")
_OPTIONAL_ARG = re.compile(r"arg\[(\d+)\]\? (arg\[\1\]\[\d+\]) : 0")


def _casadi_source(functions: list[ca.Function], stem: str, real: str, outdir: Path, head: str, *,
                   every_io: bool = False) -> None:
    """CasADi C code for `functions` as ``stem.c``/``stem.h``, made warning-free under
    -Wall -Wextra -Wpedantic: CasADi leaves the work arguments of small functions unused.

    With `every_io` (the control functions, which only the runtime calls, always with every
    argument and result) CasADi's null tests of optional arguments and results are dropped:
    one test and branch less per input read and output written (about 10 % of a closed-chain
    tick)."""
    cg = ca.CodeGenerator(f"{stem}.c", {"with_header": True, "casadi_real": real,
                                        "casadi_int": "int", "prefix": f"{stem}_"})
    for f in functions:
        cg.add(f)
    cg.generate(str(outdir) + "/")
    c = (outdir / f"{stem}.c").read_text()
    c = _UNUSED_FN.sub(r"\1\n  (void)arg; (void)res; (void)iw; (void)w; (void)mem;", c)
    c = _RELEASE.sub(r"\1\n  (void)mem;", c)
    c = _SIGNATURE.sub(r"\1\n  (void)iw; (void)w; (void)mem;", c)
    if every_io:
        head = head + ("/* Called by the runtime only (step, feedback): every argument and result "
                       "pointer must be non-null. */\n")
        c = _OPTIONAL_ARG.sub(r"\2", _OPTIONAL_RES.sub("", c))
    if real == "float":
        c = _single_precision(c)
    (outdir / f"{stem}.c").write_text(head + c)
    h = (outdir / f"{stem}.h").read_text()
    (outdir / f"{stem}.h").write_text(head + h)


# row swaps become cases of a switch up to this size; larger systems swap in a loop
_LU_SWITCH_MAX = 12


def lu_kernels_rolled(n: int, growth: bool = True) -> str:
    """The kernels of :func:`lu_kernels` as loops (``codegen.optimize: size``): the same
    algorithm, pivot choice and operation order term by term (every sum starts at 0 and adds
    its terms left to right, as the unrolled expressions do; 0 + t == t exactly), so the two
    forms give the same factors, solutions and estimate; a few hundred bytes of code instead of
    a few kilobytes (6 x 6 float on a Cortex-M4F: mac_lu and mac_lu_solve 506 B at -Os, 3,888 B
    unrolled at -O2)."""
    L = [f"/* LU of the {n} x {n} decoupling system, rolled (codegen.optimize: size) by",
         " * mac.emit.lu_kernels_rolled: the algorithm of mac.emit.lu_kernels, as loops */",
         f"#define MAC_LU_N {n}",
         "#define MAC_LU_A(i, j) a[(j) * MAC_LU_N + (i)]",
         "static mac_real mac_lu(mac_real *a, int *piv) {",
         "  mac_real umax = 0, umin = 0, best, r, v, t;",
         "  int i, j, k, p;",
         "  for (k = 0; k < MAC_LU_N; ++k) {",
         "    p = k;",
         "    best = mac_abs(MAC_LU_A(k, k));",
         "    for (i = k + 1; i < MAC_LU_N; ++i) {",
         "      v = mac_abs(MAC_LU_A(i, k));",
         "      if (v > best) { best = v; p = i; }",
         "    }",
         "    piv[k] = p;",
         "    if (p != k) {",
         "      for (j = 0; j < MAC_LU_N; ++j) { t = MAC_LU_A(k, j); MAC_LU_A(k, j) = MAC_LU_A(p, j); MAC_LU_A(p, j) = t; }",
         "    }",
         "    /* a zero (or NaN) pivot: its reciprocal goes on the diagonal too (inf or NaN), so a",
         "     * solve with these factors gives non-finite values that the runtime's checks catch */",
         "    if (!(best > 0)) {",
         "      MAC_LU_A(k, k) = 1 / MAC_LU_A(k, k);",
         "      for (j = k + 1; j < MAC_LU_N; ++j) piv[j] = j;",
         "      return 0;",
         "    }",
         "    if (k == 0) {",
         "      umax = umin = best;",
         "    } else {",
         "      if (best > umax) umax = best;",
         "      if (best < umin) umin = best;",
         "    }",
         "    r = 1 / MAC_LU_A(k, k);",
         "    MAC_LU_A(k, k) = r;",
         "    for (i = k + 1; i < MAC_LU_N; ++i) MAC_LU_A(i, k) *= r;",
         "    for (j = k + 1; j < MAC_LU_N; ++j)",
         "      for (i = k + 1; i < MAC_LU_N; ++i) MAC_LU_A(i, j) -= MAC_LU_A(i, k) * MAC_LU_A(k, j);",
         "  }",
         "  return umin / umax;",
         "}",
         "",
         "/* solve with the factors of mac_lu: x <- A^-1 x */",
         "static void mac_lu_solve(const mac_real *a, const int *piv, mac_real *x) {",
         "  mac_real t;",
         "  int i, j;",
         "  for (i = 0; i < MAC_LU_N - 1; ++i) {",
         "    if (piv[i] != i) { t = x[i]; x[i] = x[piv[i]]; x[piv[i]] = t; }",
         "  }",
         "  for (i = 1; i < MAC_LU_N; ++i) {",
         "    t = x[i];",
         "    for (j = 0; j < i; ++j) t -= MAC_LU_A(i, j) * x[j];",
         "    x[i] = t;",
         "  }",
         "  for (i = MAC_LU_N - 1; i >= 0; --i) {",
         "    t = x[i];",
         "    for (j = i + 1; j < MAC_LU_N; ++j) t -= MAC_LU_A(i, j) * x[j];",
         "    x[i] = t * MAC_LU_A(i, i);",
         "  }",
         "}",
         ""]
    if growth:
        L += ["/* LINPACK's conditioning estimate from the factors of mac_lu (dgeco; see",
              " * mac.emit.lu_kernels), as loops: max(|v|^2 / |e|^2, |z|^2 / |v|^2) */",
              "static mac_real mac_lu_growth(const mac_real *a) {",
              "  mac_real x[MAC_LU_N], s, n1, n2, g;",
              "  int i, j;",
              "  for (i = 0; i < MAC_LU_N; ++i) {",
              "    s = 0;",
              "    for (j = 0; j < i; ++j) s += MAC_LU_A(j, i) * x[j];",
              "    x[i] = ((s > 0 ? (mac_real)-1 : (mac_real)1) - s) * MAC_LU_A(i, i);",
              "  }",
              "  for (i = MAC_LU_N - 2; i >= 0; --i) {",
              "    s = 0;",
              "    for (j = i + 1; j < MAC_LU_N; ++j) s += MAC_LU_A(j, i) * x[j];",
              "    x[i] -= s;",
              "  }",
              "  n1 = 0;",
              "  for (i = 0; i < MAC_LU_N; ++i) n1 += x[i] * x[i];",
              "  for (i = 1; i < MAC_LU_N; ++i) {",
              "    s = 0;",
              "    for (j = 0; j < i; ++j) s += MAC_LU_A(i, j) * x[j];",
              "    x[i] -= s;",
              "  }",
              "  for (i = MAC_LU_N - 1; i >= 0; --i) {",
              "    s = x[i];",
              "    for (j = i + 1; j < MAC_LU_N; ++j) s -= MAC_LU_A(i, j) * x[j];",
              "    x[i] = s * MAC_LU_A(i, i);",
              "  }",
              "  n2 = 0;",
              "  for (i = 0; i < MAC_LU_N; ++i) n2 += x[i] * x[i];",
              f"  g = n2 / n1;\n  n1 *= (mac_real){1 / n!r};\n  return !(g <= n1) ? g : n1; /* NaN: NaN */\n}}\n"]
    L += ["#undef MAC_LU_A", "#undef MAC_LU_N", ""]
    return "\n".join(L)


def ldl_kernel(n: int, rolled: bool = False) -> str:
    """C of ``mac_ldl(a, piv)``: G = L D L' of an n x n symmetric positive (semi)definite G
    (a redundant block's A A', or a damped system's A A' + l^2 I), without pivoting, in the
    layout of ``mac_lu``'s factors, so that ``mac_lu_solve`` and ``mac_lu_growth`` take them
    as they are: unit L below the diagonal, 1 / d_k on it, U = D L' above it, ``piv`` the
    identity.  It is the LU of G without row swaps (stable without pivoting for a positive
    definite matrix: Golub & Van Loan, sec. 4.2), with each Schur update done on the lower
    triangle only and copied to row k when column k is final: 35 updates instead of the
    LU's 55 at n = 6, and no pivot search or swap.

    The C function returns 1, or 0 at the first pivot d_k that is not positive (NaN
    included; in exact arithmetic d_k >= lambda_min(G) >= 0): the caller reads that as
    singular to working precision, as ``mac_lu``'s zero pivot, and the factors are left
    unfinished.

    Parameters
    ----------
    n : int
        The system's size (the decoupling block's NYB).
    rolled : bool
        The same operations in the same order as loops (``codegen.optimize: size``), so
        both forms give bitwise equal factors.

    Returns
    -------
    str
        C99 source of the static function, for ``<name>_lu.h``.
    """
    def a(i: int, j: int) -> str:
        return f"a[{j * n + i}]"

    L = [f"/* LDL' of the {n} x {n} positive definite decoupling system in mac_lu's layout, by mac.emit.ldl_kernel",
         " * (see there): 1, or 0 at a pivot that is not positive */",
         "static int mac_ldl(mac_real *a, int *piv) {"]
    if rolled:
        L += [f"#define MAC_LDL_A(i, j) a[(j) * {n} + (i)]",
              "  mac_real r;",
              "  int i, j, k;",
              f"  for (k = 0; k < {n}; ++k) piv[k] = k;",
              f"  for (k = 0; k < {n}; ++k) {{",
              "    if (!(MAC_LDL_A(k, k) > 0)) return 0;",
              "    r = 1 / MAC_LDL_A(k, k);",
              "    MAC_LDL_A(k, k) = r;",
              f"    for (i = k + 1; i < {n}; ++i) {{",
              "      MAC_LDL_A(k, i) = MAC_LDL_A(i, k); /* U = D L' */",
              "      MAC_LDL_A(i, k) *= r;",
              "    }",
              f"    for (j = k + 1; j < {n}; ++j)",
              f"      for (i = j; i < {n}; ++i) MAC_LDL_A(i, j) -= MAC_LDL_A(i, k) * MAC_LDL_A(k, j);",
              "  }",
              "#undef MAC_LDL_A",
              "  return 1;",
              "}",
              ""]
        return "\n".join(L)
    L += ["  mac_real r;",
          "  " + " ".join(f"piv[{k}] = {k};" for k in range(n))]
    for k in range(n):
        L.append(f"  /* column {k} */")
        L.append(f"  if (!({a(k, k)} > 0)) return 0;")
        L.append(f"  r = 1 / {a(k, k)};")
        L.append(f"  {a(k, k)} = r;")
        L.extend(f"  {a(k, i)} = {a(i, k)};" for i in range(k + 1, n))
        L.extend(f"  {a(i, k)} *= r;" for i in range(k + 1, n))
        L.extend(f"  {a(i, j)} -= {a(i, k)} * {a(k, j)};" for j in range(k + 1, n) for i in range(j, n))
    L.append("  return 1;\n}\n")
    return "\n".join(L)


def gram_kernel(n: int, widths: Sequence[int]) -> str:
    """C of ``mac_lu_gram(A, nw, G, &trace)``: G = A A' (n x n) of an n x nw column-major
    block, unrolled for each width of `widths` (a redundant block's joints), returning 1 where
    it computed G, 0 for any other width (the runtime's loop, ``mac_gram``, then does).  Each
    entry below the diagonal is one dot product over k = 0 .. nw - 1, in the loop's order, and
    mirrored: the same numbers as the loop, in about half its instructions (7 joints)."""
    if not widths:
        return ""
    L = ["/* G = A A' of the redundant decoupling blocks, unrolled by mac.emit.gram_kernel (see there) */",
         "#define MAC_LU_GRAM 1",
         "static int mac_lu_gram(const mac_real *A, int nw, mac_real *G, mac_real *trace) {",
         "  switch (nw) {"]
    for nw in sorted(set(widths)):
        L.append(f"  case {nw}:")
        for j in range(n):
            for i in range(j, n):
                dot = " + ".join(f"A[{k * n + i}] * A[{k * n + j}]" for k in range(nw))
                L.append(f"    G[{j * n + i}] = " + (f"G[{i * n + j}] = " if i != j else "") + f"{dot};")
        L.append("    *trace = " + " + ".join(f"G[{i * n + i}]" for i in range(n)) + ";")
        L.append("    return 1;")
    L.append("  default:\n    return 0;\n  }\n}\n")
    return "\n".join(L)


def lu_kernels(n: int, growth: bool = True) -> str:
    """C of ``mac_lu``, ``mac_lu_solve`` and (with `growth`) ``mac_lu_growth``, the
    conditioning estimate's lower bound of |M^-1|^2, for the n x n decoupling system, unrolled.

    LU with partial pivoting (the first largest |a_ik| of the column, as LAPACK's getrf) of
    a column-major matrix in place; the diagonal keeps 1 / u_kk, so that the elimination and
    the back substitution multiply (the divisions of a column run in parallel) and
    ``mac_lu_solve`` divides nowhere.  Every row swap is a case of a switch on the pivot
    row (up to n = 12): the elimination then depends on a predicted branch, not on an
    address computed from the pivot search, so the search is off the critical path.  A
    6 x 6 factor and solve runs in about half the time of the loop form (-O3 -march=native).
    ``mac_lu`` returns min |u_kk| / max |u_kk|, 0 when a pivot is zero or NaN (then the
    remaining pivots are left as the identity, so ``piv`` stays valid, and that pivot's
    reciprocal, inf or NaN, makes any solve with the factors non-finite).
    """
    def a(i: int, j: int) -> str:
        return f"a[{j * n + i}]"

    L = [f"/* LU of the {n} x {n} decoupling system, unrolled by mac.emit.lu_kernels (see there) */",
         "static mac_real mac_lu(mac_real *a, int *piv) {",
         "  mac_real umax = 0, umin = 0, best, r" + (", v, t;" if n > 1 else ";"), "  int p;"]
    if n > _LU_SWITCH_MAX:
        L.append("  int j;")
    for k in range(n):
        L.append(f"  /* column {k} */")
        L.append(f"  p = {k};")
        L.append(f"  best = mac_abs({a(k, k)});")
        for i in range(k + 1, n):
            L.append(f"  v = mac_abs({a(i, k)});")
            L.append(f"  if (v > best) {{ best = v; p = {i}; }}")
        L.append(f"  piv[{k}] = p;")
        if k < n - 1 and n <= _LU_SWITCH_MAX:
            L.append("  switch (p) {")
            for i in range(k + 1, n):
                L.append(f"  case {i}:")
                L.extend(f"    t = {a(k, j)}; {a(k, j)} = {a(i, j)}; {a(i, j)} = t;" for j in range(n))
                L.append("    break;")
            L.append("  default:\n    break;\n  }")
        elif k < n - 1:
            L.append(f"  if (p != {k}) {{")
            L.append(f"    for (j = 0; j < {n}; ++j) {{ t = a[j * {n} + {k}]; "
                     f"a[j * {n} + {k}] = a[j * {n} + p]; a[j * {n} + p] = t; }}\n  }}")
        rest = " ".join(f"piv[{j}] = {j};" for j in range(k + 1, n))
        # a zero (or NaN) pivot: its reciprocal goes on the diagonal too (inf or NaN), so a
        # solve with these factors gives non-finite values that the runtime's checks catch
        L.append(f"  if (!(best > 0)) {{ {a(k, k)} = 1 / {a(k, k)}; {rest} return 0; }}")
        if k == 0:
            L.append("  umax = umin = best;")
        else:
            L.append("  if (best > umax) umax = best;")
            L.append("  if (best < umin) umin = best;")
        L.append(f"  r = 1 / {a(k, k)};")
        L.append(f"  {a(k, k)} = r;")
        L.extend(f"  {a(i, k)} *= r;" for i in range(k + 1, n))
        L.extend(f"  {a(i, j)} -= {a(i, k)} * {a(k, j)};" for j in range(k + 1, n) for i in range(k + 1, n))
    L.append("  return umin / umax;\n}\n")
    L.append("/* solve with the factors of mac_lu: x <- A^-1 x */")
    L.append("static void mac_lu_solve(const mac_real *a, const int *piv, mac_real *x) {")
    L.append("  mac_real t;" if n > 1 else "  (void)piv;")
    for i in range(n - 1):
        L.append(f"  if (piv[{i}] != {i}) {{ t = x[{i}]; x[{i}] = x[piv[{i}]]; x[piv[{i}]] = t; }}")
    for i in range(1, n):
        L.append(f"  x[{i}] = x[{i}]" + "".join(f" - {a(i, j)} * x[{j}]" for j in range(i)) + ";")
    for i in reversed(range(n)):
        L.append(f"  x[{i}] = (x[{i}]" + "".join(f" - {a(i, j)} * x[{j}]" for j in range(i + 1, n))
                 + f") * {a(i, i)};")
    L.append("}\n")
    if not growth:  # nothing factored needs a conditioning estimate (closed-form A^-1)
        return "\n".join(L)
    # the conditioning estimate: LINPACK's (dgeco; Cline, Moler, Stewart & Wilkinson 1979)
    L += ["/* A lower bound of |M^-1|_2^2 from the factors of mac_lu (P M = L U), LINPACK's",
          " * estimate (dgeco; Cline, Moler, Stewart & Wilkinson 1979): v = L^-T U^-T e with each",
          " * e_i = +-1 signed against the sum so far, so that v grows towards the direction of the",
          " * smallest singular value, then z = U^-1 L^-1 v (= M^-1 P' v: |P' v| = |v|, so the row",
          " * swaps drop out).  Returns max(|v|^2 / |e|^2, |z|^2 / |v|^2): inf or NaN when M is",
          " * singular to working precision.  No normalization on the way: the two solves are one",
          " * dependency chain and the norms run beside it. */",
          "static mac_real mac_lu_growth(const mac_real *a) {",
          f"  mac_real x[{n}], s, n1, n2, g;"]
    for i in range(n):
        terms = " + ".join(f"{a(j, i)} * x[{j}]" for j in range(i))
        L.append(f"  s = {terms or '0'};")
        L.append(f"  x[{i}] = ((s > 0 ? (mac_real)-1 : (mac_real)1) - s) * {a(i, i)};")
    for i in reversed(range(n - 1)):
        L.append(f"  x[{i}] -= " + " + ".join(f"{a(j, i)} * x[{j}]" for j in range(i + 1, n)) + ";")
    L.append("  n1 = " + " + ".join(f"x[{i}] * x[{i}]" for i in range(n)) + ";")
    for i in range(1, n):
        L.append(f"  x[{i}] -= " + " + ".join(f"{a(i, j)} * x[{j}]" for j in range(i)) + ";")
    for i in reversed(range(n)):
        L.append(f"  x[{i}] = (x[{i}]" + "".join(f" - {a(i, j)} * x[{j}]" for j in range(i + 1, n))
                 + f") * {a(i, i)};")
    L.append("  n2 = " + " + ".join(f"x[{i}] * x[{i}]" for i in range(n)) + ";")
    L.append(f"  g = n2 / n1;\n  n1 *= (mac_real){1 / n!r};\n  return !(g <= n1) ? g : n1; /* NaN: NaN */\n}}\n")
    return "\n".join(L)


_SLOT = re.compile(r"^[ \t]*/\*@ slot (\w+)( \{)? \*/[ \t]*$")
_SLOT_END = "/*@ } */"
_SECTION = re.compile(r"^/\*@ (\w+) \*/[ \t]*\n", re.M)


def _part_label(p: Path) -> str:
    """A part's name in the assembled runtime's comment: the same for a checkout and an install."""
    p, pkg = Path(p).resolve(), Path(__file__).resolve().parent
    if p.is_relative_to(CSRC.resolve()):
        return f"csrc/{p.relative_to(CSRC.resolve()).as_posix()}"
    return f"mac/{p.relative_to(pkg).as_posix()}" if p.is_relative_to(pkg) else p.name


def runtime_source(parts: Sequence[Path]) -> str:
    """The C runtime of one controller (``OUTDIR/c/mac_runtime.inc``) from its parts, in order
    (:meth:`mac.laws.protocol.Law.runtime`).

    A part without sections is appended as it is (``csrc/mac_runtime.inc``, the tick).  A part
    with sections (a line ``/*@ NAME */`` starts one, which runs to the next; the text before
    the first is the part's own comment) fills the slots of that text: the line
    ``/*@ slot NAME */`` becomes the sections NAME of every part, in the order of the parts;
    ``/*@ slot NAME { */`` .. ``/*@ } */`` keeps its lines where no part has a section NAME.  A
    section without its slot is an error (a part written for another tick).  The parts are plain
    C text: no preprocessing, so the compiler sees what the parts say, and only that.
    """
    plain, fills = [], {}
    for p in parts:
        src = Path(p).read_text()
        marks = list(_SECTION.finditer(src))
        if not marks:
            plain.append(src)
            continue
        for m, nxt in zip(marks, marks[1:] + [None]):
            body = re.sub(r"\s+\Z", "", src[m.end():nxt.start() if nxt else len(src)])
            fills.setdefault(m.group(1), []).append(body + "\n" if body else "")
    out, used, default = [], set(), None
    for line in "".join(plain).splitlines(keepends=True):
        if default is not None:  # inside the default lines of slot `name`
            if line.strip() != _SLOT_END:
                default.append(line)
                continue
            out += default if name not in fills else []
            default = None
            continue
        m = _SLOT.match(line)
        if m is None:
            out.append(line)
            continue
        name = m.group(1)
        if name in used:
            raise ValueError(f"runtime slot {name} appears twice")
        used.add(name)
        out += fills.get(name, [])
        if m.group(2):
            default = []
    if default is not None:
        raise ValueError(f"runtime slot {name}: no {_SLOT_END}")
    if set(fills) - used:
        raise ValueError(f"runtime parts fill slots the tick does not have: {sorted(set(fills) - used)}")
    lines, line = [], "/* This controller's runtime, assembled by mac.emit.runtime_source from"
    for i, label in enumerate(_part_label(p) for p in parts):
        word = f" {label}{'.' if i == len(parts) - 1 else ','}"
        if len(line) + len(word) > 96:
            lines.append(line)
            line = " *"
        line += word
    return "\n".join(lines + [line + " */\n"]) + "".join(out)


def _write_runtime(outdir: Path, head: str, parts: Sequence[Path], fields: Sequence[tuple[str, str, int, str]]) -> None:
    """``mac_runtime.inc`` from `parts` (:func:`runtime_source`), refused where a field of the
    work struct is used by none of them: lin or u would then have a result or argument that the
    runtime never hands over (a part of the law missing from :meth:`mac.laws.protocol.Law.runtime`)."""
    src = runtime_source(parts)
    unused = [n for _, n, _, _ in fields if f"->{n}" not in src]
    if unused:
        raise ValueError(f"no runtime part uses the work fields {unused} (parts: "
                         f"{', '.join(_part_label(p) for p in parts)}): the law's runtime misses a part")
    (outdir / "mac_runtime.inc").write_text(head + src)


_DECLARED = r"CASADI_SYMBOL_EXPORT int {fn}_work\(.*?\*sz_iw = (\d+);.*?\*sz_w = (\d+);"


def _declared_work(code: str, names: Sequence[str]) -> dict[str, int]:
    """The work sizes the generated functions declare (``<fn>_work``), which is what their
    code uses: CasADi's Python-side sz_w counts the work of its virtual machine, which the
    generated code keeps in local variables instead (PUMA 560: 118 doubles never touched)."""
    iw = w = 0
    for fn in names:
        m = re.search(_DECLARED.format(fn=re.escape(fn)), code, re.S)
        if m is None:
            raise ValueError(f"no work sizes declared for {fn} in the generated code")
        iw, w = max(iw, int(m.group(1))), max(w, int(m.group(2)))
    return {"sz_iw": iw, "sz_w": w}


def _output_units(system: System) -> str:
    """The units of y, for the header: per arm (or the object) m then rad."""
    o = system.task.orientation
    per = {"zyx": "x, y, z in m, then ZYX angles yaw, pitch, roll in rad", "none": "x, y, z in m",
           "planar": "x, y in m, yaw in rad"}[o]
    who = "the object" if formulation(system).holds_object else "per arm in file order"
    return f"{who}: {per}"


def _build_files(outdir: Path, name: str, head: str, extra: Sequence[str] = ()) -> None:
    """``CMakeLists.txt`` and ``<name>.mk``, so that ``OUTDIR/c/`` drops into a CMake or make
    firmware tree: a static library named after the controller, from the controller's two
    sources and `extra` (the planner's, :func:`emit_planner`; ``<name>_model.c``, the checks'
    model functions, only when asked for)."""
    NAME = name.upper()
    srcs = " ".join([f"{name}_control.c", f"{name}_runtime.c", *extra])
    deps = ["mac_runtime.inc"] + (["mac_plan.inc"] if extra else [])
    cm = head.replace("/*", "#").replace(" * ", "# ").replace(" */", "")
    (outdir / "CMakeLists.txt").write_text(
        cm + "# add_subdirectory(<this folder>) and target_link_libraries(app PRIVATE "
        f"{name}), or build it alone.\n"
        "cmake_minimum_required(VERSION 3.13)\n"
        f"project({name}_controller LANGUAGES C)\n"
        f"option({NAME}_WITH_MODEL \"also compile {name}_model.c (model functions for checks)\" OFF)\n"
        f"add_library({name} STATIC {srcs})\n"
        f"if({NAME}_WITH_MODEL)\n  target_sources({name} PRIVATE {name}_model.c)\nendif()\n"
        f"target_include_directories({name} PUBLIC ${{CMAKE_CURRENT_SOURCE_DIR}})\n"
        f"set_target_properties({name} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)\n"
        f"if(NOT MSVC)\n  target_link_libraries({name} PUBLIC m)\nendif()\n")
    (outdir / f"{name}.mk").write_text(
        cm + f"# include this file from a Makefile: it defines {NAME}_SRCS, {NAME}_CFLAGS (the include\n"
        f"# path), {NAME}_OBJS and a rule for $({NAME}_BUILD)/lib{name}.a, built with your $(CC),\n"
        f"# $(CFLAGS) and $(AR).  Set {NAME}_BUILD (default build/{name}) before including it.\n"
        f"# It leaves make's default goal as it found it: included at the top, the includer's\n"
        f"# first target stays the one plain make builds.\n"
        f"{NAME}_GOAL := $(.DEFAULT_GOAL)\n"
        f"{NAME}_DIR := $(patsubst %/,%,$(dir $(lastword $(MAKEFILE_LIST))))\n"
        f"{NAME}_BUILD ?= build/{name}\n"
        f"{NAME}_SRCS := $(addprefix $({NAME}_DIR)/,{srcs})\n"
        f"{NAME}_MODEL_SRCS := $({NAME}_DIR)/{name}_model.c\n"
        f"{NAME}_CFLAGS := -I$({NAME}_DIR) -std=c99\n"
        f"{NAME}_OBJS := $(patsubst $({NAME}_DIR)/%.c,$({NAME}_BUILD)/%.o,$({NAME}_SRCS))\n"
        f"{NAME}_LIB := $({NAME}_BUILD)/lib{name}.a\n\n"
        f"$({NAME}_BUILD)/%.o: $({NAME}_DIR)/%.c $(wildcard $({NAME}_DIR)/*.h) "
        + " ".join(f"$({NAME}_DIR)/{d}" for d in deps) + "\n"
        f"\t@mkdir -p $(@D)\n\t$(CC) $(CFLAGS) $({NAME}_CFLAGS) -c $< -o $@\n\n"
        f"$({NAME}_LIB): $({NAME}_OBJS)\n\t$(AR) rcs $@ $^\n\n"
        f".DEFAULT_GOAL := $({NAME}_GOAL)\n")


def planner_tables(rs: int) -> dict[str, np.ndarray]:
    """The constant tables of the C planner (csrc/mac_plan.inc) for splines of degree
    D = 2 rs + 1, exact in rational arithmetic.

    On a segment of length h in u, with s = (u - u_i) / h, the polynomial
    ``p(s) = sum_j c_j s^j`` whose m-th s-derivatives at s = 0 and 1 are the scaled data
    ``a_m = y^(m)(u_i) h^m`` and ``b_m = y^(m)(u_i+1) h^m`` (m = 0..rs) is ``c = herm [a; b]``
    (the Hermite interpolant of degree D).

    Returns
    -------
    dict
        ``herm`` (D + 1, 2 rs + 2); ``e0``, ``e1`` (rs, 2 rs + 2): the s-derivatives
        k = rs + 1..2 rs of p at s = 0 and at s = 1 as maps of [a; b] (the continuity equations
        at a via point); ``falling`` (D + 1, D + 1): j! / (j - k)! (zero for k > j), the
        k-th derivative's factor of s^j.
    """
    import sympy  # (exact inverse; loaded when a planner is emitted)

    D, n = 2 * rs + 1, 2 * rs + 2
    fall = [[sympy.ff(j, k) if k <= j else 0 for k in range(D + 1)] for j in range(D + 1)]
    # rows: p^(m)(0) = m! c_m, then p^(m)(1) = sum_j j! / (j - m)! c_j
    M = sympy.Matrix(n, D + 1, lambda r, j: (fall[j][r] if j == r else 0) if r <= rs else fall[j][r - rs - 1])
    H = M.inv()

    def ends(at_one: bool) -> "sympy.Matrix":
        return sympy.Matrix(rs, D + 1, lambda i, j: fall[j][rs + 1 + i] if at_one or j == rs + 1 + i else 0) * H

    f = lambda m: np.array(m.tolist(), dtype=float)
    return {"herm": f(H), "e0": f(ends(False)), "e1": f(ends(True)), "falling": np.array(fall, dtype=float)}


def emit_planner(system: System, outdir: Path, ny: int, rmax: int, head: str) -> list[str]:
    """With ``codegen.planner``: the reference generator ``<name>_plan.c`` / ``.h`` (and the
    CasADi function of the ZYX frames' angles, ``<name>_plan_jet.c``) beside the controller:
    mac.planning's planned move (001, eq. 35-38) in C, for at most ``codegen.planner`` via
    points, writing ``ref`` in the layout of ``<name>_step_x`` (NY rows of RMAX + 1).

    Parameters
    ----------
    system : System
    outdir : Path
        The controller's C folder.
    ny, rmax : int
        The references' outputs (the public NY) and the derivatives each row holds.
    head : str
        The files' banner.

    Returns
    -------
    list of str
        The sources written (empty without ``codegen.planner``).
    """
    max_via = system.codegen.planner
    if max_via is None:
        return []
    from .laws import law_of
    from .planning import PEAK_SAMPLES, PlannedMove, angle_groups, zyx_jet  # (scipy: only for a planner)

    name, real = system.name, system.codegen.real
    NAME, R = name.upper(), f"{name}_real"
    rs, K = max(rmax, 2), max(rmax, 3)
    D = 2 * rs + 1
    # the outputs that are angles, as mac.harness.simulate.planned_reference finds them
    angles = output_layout(system)[0]
    lf = law_of(system).reference_rows(system)
    angles = np.r_[angles[lf[0]] if lf is not None else angles, np.zeros(ny)][:ny]
    rot, yaws = angle_groups(angles, system.task.orientation)
    nrot, nyaw = len(rot), len(yaws)
    ncol, nu = ny + 3 * nrot, rs * max_via
    tab = planner_tables(rs)
    # a straight leg's peaks of the time-scaling's first three derivatives (exact: mac.planning's)
    peak = PlannedMove(np.array([[0.0], [1.0]]), 0.0, 1.0, rmax).peaks()[:, 0]
    srcs = [f"{name}_plan.c"]
    jet_sz = {"sz_arg": 1, "sz_res": 1, "sz_iw": 0, "sz_w": 0}
    if nrot:
        R0, jet = ca.SX.sym("R0", 3, 3), ca.SX.sym("jet", 3, K + 1)
        f = ca.Function(f"{name}_plan_zyx", [R0, jet], [zyx_jet(K)(R0, jet)], ["R0", "jet"], ["e"])
        _casadi_source([f], f"{name}_plan_jet", real, outdir, head, every_io=True)
        jet_sz = {k: int(getattr(f, k)()) for k in jet_sz}
        srcs.append(f"{name}_plan_jet.c")
    (outdir / "mac_plan.inc").write_text((CSRC / "mac_plan.inc").read_text())
    h = (f"#ifndef {NAME}_PLAN_H\n#define {NAME}_PLAN_H\n\n#include <stddef.h>\n#include \"{name}.h\"\n\n"
         "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n"
         "/* The reference generator (codegen.planner): mac.planning's planned move in C (001,\n"
         " * eq. 35-38), a rest-to-rest move from y0 through at most PLAN_MAX_VIA via points to\n"
         " * the goal, every output's path of degree 2 max(RMAX, 2) + 1 with its first\n"
         " * max(RMAX, 2) derivatives zero at both ends and continuous through every via point;\n"
         " * with PLAN_SHORTEST every ZYX frame turns along the shortest rotation (eq. 38) and a\n"
         " * planar yaw by the wrapped difference.  docs/c-api.md, \"The reference generator\". */\n"
         f"#define {NAME}_PLAN_MAX_VIA {max_via}  /* codegen.planner */\n"
         f"#define {NAME}_PLAN_EULER 0  /* every output (each ZYX angle too) as a coordinate */\n"
         f"#define {NAME}_PLAN_SHORTEST 1  /* ZYX frames along the shortest rotation, yaws wrapped */\n\n"
         "/* Caller-owned, fixed size, no malloc; written by plan and retime, read by ref and\n"
         " * plan_duration (which may run concurrently on one plan; plan and retime must not). */\n"
         "typedef struct {\n"
         f"  {R} coef[{(max_via + 1) * ncol * (D + 1)}];  /* per segment, per column: s^0 .. s^{D} */\n"
         f"  {R} knot[{max_via + 2}];  /* u of the start, the via points and the goal */\n"
         f"  {R} val[{(max_via + 2) * ncol}];  /* the points' coordinates */\n"
         f"  {R} der[{(max_via + 2) * rs * ncol}];  /* their u-derivatives 1..{rs} */\n"
         f"  {R} lu[{max(nu * nu, 1)}];  /* scratch of plan: the via points' linear system */\n"
         f"  {R} rhs[{max(nu * ncol, 1)}];\n"
         f"  int piv[{max(nu, 1)}];\n"
         f"  {R} R0[{max(9 * nrot, 1)}];  /* every ZYX frame's start orientation (column-major) */\n"
         f"  {R} t0, T;  /* start (s) and duration (s) of the move */\n"
         "  int nseg, shortest, valid;\n"
         f"}} {name}_plan_t;\n\n"
         f"/* sizeof({name}_plan_t). */\n"
         f"size_t {name}_plan_size(void);\n"
         "/* Plan the move: y0 and goal NY outputs (absolute, the units of y), via n_via x NY\n"
         " * (row-major, absolute, 0 <= n_via <= PLAN_MAX_VIA; NULL when 0), fractions n_via\n"
         " * increasing values in (0, 1) where each via point is passed (NULL: at equal\n"
         " * fractions i / (n_via + 1)), orientation PLAN_EULER or PLAN_SHORTEST, t0 the start\n"
         " * and duration (> 0) the length of the move (s).  Returns 0, or BAD_ARGUMENT (a null\n"
         " * pointer, n_via out of range, fractions not increasing in (0, 1), duration <= 0, an\n"
         " * unknown orientation), NONFINITE_INPUT (NaN or inf in the input) or\n"
         " * NONFINITE_INTERNAL; on a nonzero status p is invalid (ref refuses it). */\n"
         f"int {name}_plan({name}_plan_t *p, const {R} *y0, const {R} *via, int n_via, const {R} *goal,\n"
         f"               const {R} *fractions, int orientation, {R} t0, {R} duration);\n"
         "/* The smallest duration (s) within per-output limits of |y'|, |y''|, |y'''| (NY values\n"
         " * each, > 0, inf: none; a NULL array: no such limit), for the path of p (its duration\n"
         " * is not used): the straight leg's exact peaks, else the peaks over 20 001 samples of\n"
         " * the path (mac.planning.minimum_duration; not for a control tick).  0 when nothing\n"
         " * moves.  Then plan_retime(p, t0, duration) or plan again. */\n"
         f"int {name}_plan_duration(const {name}_plan_t *p, const {R} *velocity, const {R} *acceleration,\n"
         f"                         const {R} *jerk, {R} *duration);\n"
         "/* Set the start t0 and duration (> 0) of a planned move (its path unchanged). */\n"
         f"int {name}_plan_retime({name}_plan_t *p, {R} t0, {R} duration);\n"
         "/* The reference at time t (s): ref NREF values, row i = y_i, y_i', ..., y_i^(RMAX) (the\n"
         f" * layout {name}_step_x reads); before t0 and after t0 + duration the start or the goal\n"
         " * at rest.  Returns 0, BAD_ARGUMENT (null pointer, a plan that failed),\n"
         " * NONFINITE_INPUT (t) or NONFINITE_INTERNAL (a value that overflowed); ref is written\n"
         " * only on 0. */\n"
         f"int {name}_ref(const {name}_plan_t *p, {R} t, {R} *ref);\n\n"
         "#ifdef __cplusplus\n}\n#endif\n\n"
         f"#endif /* {NAME}_PLAN_H */\n")
    (outdir / f"{name}_plan.h").write_text(head + h)
    cfg = (f"#include \"{name}_plan.h\"\n" + (f"#include \"{name}_plan_jet.h\"\n" if nrot else "") + "\n"
           f"#define mac_real {R}\n#define MAC_PLAN_FN(x) {name}_##x\n#define MAC_PLAN_T {name}_plan_t\n"
           f"#define MAC_PLAN_REAL_IS_FLOAT {1 if real == 'float' else 0}\n"
           f"#define MAC_PLAN_NY {ny}\n#define MAC_PLAN_R {rmax}\n#define MAC_PLAN_RS {rs}\n"
           f"#define MAC_PLAN_K {K}  /* the path's derivatives: the reference's and the jerk's */\n"
           f"#define MAC_PLAN_D {D}\n#define MAC_PLAN_MAX_VIA {max_via}\n"
           f"#define MAC_PLAN_NROT {nrot}\n#define MAC_PLAN_NYAW {nyaw}\n"
           f"#define MAC_PLAN_PEAK_SAMPLES {PEAK_SAMPLES}\n"
           + "".join(f"#define MAC_PLAN_{k} {NAME}_{k}\n" for k in ("BAD_ARGUMENT", "NONFINITE_INPUT", "NONFINITE_INTERNAL"))
           + "".join(f"#define MAC_PLAN_{k} {NAME}_PLAN_{k}\n" for k in ("EULER", "SHORTEST"))
           + ((f"#define MAC_PLAN_ZYX {name}_plan_zyx\n"
               + "".join(f"#define MAC_PLAN_ZYX_{k.upper()} {v}\n" for k, v in jet_sz.items())
               + "/* the outputs (yaw, pitch, roll) of every ZYX frame */\n"
               + _c_array("mac_plan_rot", np.concatenate(rot), real, "int")) if nrot else "")
           + ("/* the planar yaws */\n" + _c_array("mac_plan_yaw", yaws, real, "int") if nyaw else "")
           + f"/* the Hermite map of degree {D}: c = herm [a; b] (mac.emit.planner_tables) */\n"
           + _c_array("mac_plan_herm", tab["herm"].ravel(), real)
           + f"/* the s-derivatives {rs + 1}..{2 * rs} at s = 0 and s = 1 of that polynomial */\n"
           + _c_array("mac_plan_e0", tab["e0"].ravel(), real) + _c_array("mac_plan_e1", tab["e1"].ravel(), real)
           + "/* j! / (j - k)!: the k-th derivative's factor of s^j */\n"
           + _c_array("mac_plan_falling", tab["falling"].ravel(), real)
           + f"/* max |s^(k)| of the rest-to-rest polynomial of degree {D}, k = 1, 2, 3 (001, eq. 36) */\n"
           + _c_array("mac_plan_peak", peak, real)
           + "\n#include \"mac_plan.inc\"\n")
    (outdir / f"{name}_plan.c").write_text(head + cfg)
    return srcs


def _sizes(fs: Sequence[ca.Function]) -> dict[str, int]:
    return {"sz_arg": max(int(f.sz_arg()) for f in fs), "sz_res": max(int(f.sz_res()) for f in fs),
            "sz_iw": max(1, max(int(f.sz_iw()) for f in fs)),
            "sz_w": max(1, max(int(f.sz_w()) for f in fs))}


def _casadi_work(sz: dict) -> list[tuple[str, str, int, str]]:
    """The work struct's fields for CasADi's work vectors, where the generated code has any."""
    return ([("mac_real", "cw", sz["sz_w"], "CasADi's work vector")] if sz["sz_w"] else []) \
        + ([("int", "ciw", sz["sz_iw"], "CasADi's integer work vector")] if sz["sz_iw"] else [])


#: work struct fields that are scalars, not arrays
_SCALAR_FIELDS = ("cond", "lcond", "u_valid")


def _work_struct(fields: Sequence[tuple[str, str, int, str]], real: str, R: str) -> tuple[str, int]:
    """The body of ``<name>_work`` (one line per field, `R` for mac_real) and its size in bytes."""
    text = "".join(f"  {R if t == 'mac_real' else t} {n}{f'[{k}]' if n not in _SCALAR_FIELDS else ''};"
                   + (f"  /* {c} */" if c else "") + "\n" for t, n, k, c in fields)
    return text, _struct_size(fields, 4 if real == "float" else 8)


def _model_functions(model: Model, name: str, q: ca.SX, qd: ca.SX) -> list[ca.Function]:
    """The model functions of ``<name>_model.c`` (checks from Python; firmware leaves them out);
    with runtime parameters each takes them as its last input p."""
    if model.params.n:
        return _param_model_functions(model, name, q, qd)
    out = []
    for k in ("mass_matrix", "bias", "gravity", "output", "output_jacobian", "output_drift"):
        f = model.functions[k]
        ins = [q] if f.n_in() == 1 else [q, qd]
        out.append(ca.Function(f"{name}_{k}", ins, [ca.densify(f(*ins))]))
    poses = [ca.densify(model.functions[f"tip_pose_{a.arm.name}"](q[model.arm_slice(a.arm.name)]))
             for a in model.arms]
    out.append(ca.Function(f"{name}_tip_pose", [q], poses))
    return out


def _param_model_functions(model: Model, name: str, q: ca.SX, qd: ca.SX) -> list[ca.Function]:
    """:func:`_model_functions` of a model with runtime parameters: the symbolic parts, p last."""
    s, p = model.sym, model.params.sym
    out = [ca.Function(f"{name}_{k}", ([q] if k in ("mass_matrix", "gravity", "output", "output_jacobian")
                                       else [q, qd]) + [p], [ca.densify(e)])
           for k, e in (("mass_matrix", s.M), ("bias", s.bias), ("gravity", s.G), ("output", s.y),
                        ("output_jacobian", s.Jy), ("output_drift", s.Jy_drift))]
    poses = [ca.densify(a.pose) for a in model.arms]
    return out + [ca.Function(f"{name}_tip_pose", [q, p], poses)]


def _params_source(model: Model, name: str, real: str, degrees: Sequence[int],
                   lq: Mapping | None = None) -> tuple[str, str]:
    """The header's and the config's text of the runtime parameters (codegen.runtime_parameters):
    ``<NAME>_NP``, the names table and the entry points; ``MAC_NP``, the defaults and the ranges
    the runtime part ``csrc/mac_params.inc`` checks, and with runtime poles the channel degrees
    `degrees` whose gains it recomputes, and with the steady LQ loop `lq` on (controller.lq,
    horizon null) its weights, whose gain it solves again (``MAC_LQ_RUNTIME``).  Empty strings
    without parameters."""
    rp = model.params
    if not rp.n:
        return "", ""
    NAME, R = name.upper(), f"{name}_real"
    listed = "".join(f" *   {i:2d} {n}\n" for i, n in enumerate(rp.names))
    header = (f"\n/* Runtime parameters (codegen.runtime_parameters): {NAME}_NP values, in this order; each\n"
              " * arm's payload is mass (kg), com[0..2] (m, tip frame), inertia[0..5] = xx, xy, xz, yy,\n"
              " * yz, zz about the com (kg m^2, tip-frame axes)"
              + ("; the held object's mass (kg) and inertia\n * [0..5] (the same order, about its com, "
                 "object-frame axes)" if any(n.startswith("object.") for n in rp.names) else "")
              + ".  init sets the file's values.\n" +
              f"{listed} */\n"
              f"#define {NAME}_NP {rp.n}\n"
              f"/* The name of parameter i (as listed above); NULL outside 0 .. {NAME}_NP - 1. */\n"
              f"const char *{name}_param_name(int i);\n"
              "/* Set all NP parameters at once, for the next tick: OK, or BAD_ARGUMENT (a null pointer),\n"
              " * NONFINITE_INPUT or IMPLAUSIBLE_INPUT (a mass < 0, an object's <= 0, an inertia not\n"
              " * positive semidefinite or breaking the triangle inequality, a value past the file's\n"
              " * ranges, such as zeta and omega_n's; docs/c-api.md), and then nothing changed. */\n"
              f"int {name}_set_params({name}_work *w, const {R} *p);\n"
              "/* The NP parameters in use into p: OK, or BAD_ARGUMENT. */\n"
              f"int {name}_get_params(const {name}_work *w, {R} *p);\n")
    npayload = 10 * sum(a.runtime_payload for a in model.system.arms)  # the payloads come first
    at = {n: i for i, n in enumerate(rp.names)}
    held = "".join(f"#define {d} {at[n]}\n" for d, n in (("MAC_OBJECT_MASS_AT", "object.mass"),
                                                          ("MAC_OBJECT_INERTIA_AT", "object.inertia[0]")) if n in at)
    poles = "" if rp.poles_at is None else (
        f"#define MAC_POLES_AT {rp.poles_at}\n#define MAC_ZETA_MAX {_c_number(MAX_ZETA, real)}\n"
        f"#define MAC_OMEGA_MIN {_c_number(OMEGA_N[0], real)}\n#define MAC_OMEGA_MAX {_c_number(OMEGA_N[1], real)}\n"
        f"#define MAC_NDEG {len(degrees)}\n/* the channels' relative degrees, in the gain columns' order */\n"
        + _c_array("mac_deg", list(degrees), real, "int"))
    if rp.poles_at is not None and lq is not None:
        if lq.get("horizon") is not None or list(degrees) != [2]:  # mac.describe refuses them
            raise ValueError("runtime poles with the LQ loop need its steady state (horizon null) on "
                             "channels of relative degree 2")
        poles += ("/* controller.lq's weights: set_params solves the steady LQ gain of the set poles */\n"
                  f"#define MAC_LQ_RUNTIME 1\n#define MAC_LQ_QW {_c_number(float(lq['q']), real)}\n"
                  f"#define MAC_LQ_QRATE {_c_number(float(lq.get('q_rate', lq['q'])), real)}\n"
                  f"#define MAC_LQ_RW {_c_number(float(lq['r']), real)}\n")
    config = (f"#define MAC_NP {rp.n}\n#define MAC_NPAYLOAD {npayload}\n" + held +
              f"#define MAC_PARAM_MAX_MASS {_c_number(MAX_MASS, real)}\n"
              f"#define MAC_PARAM_MAX_LENGTH {_c_number(MAX_LENGTH, real)}\n"
              f"#define MAC_PARAM_MAX_INERTIA {_c_number(MAX_INERTIA, real)}\n"
              "/* 0: a planar task's inertias skip the triangle inequality (the file's check) */\n"
              f"#define MAC_PARAM_PHYSICAL {int(model.system.task.orientation != 'planar')}\n"
              f"#define MAC_PARAM_RTOL {_c_number(1e-9 if real == 'double' else 1e-5, real)}\n"
              "/* the runtime parameters' values in the file (codegen.runtime_parameters) */\n"
              + _c_array("mac_param_default", rp.default, real)
              + "#define MAC_PARAM_NAME_CASES \\\n"
              + " \\\n".join(f"  case {i}: return \"{n}\";" for i, n in enumerate(rp.names)) + "\n"
              + poles)
    return header, config


def _lq_table_source(tables: "Sequence[tuple[LQTable, ChannelDesign | None]]", rsum: int,
                     real: str) -> tuple[str, str]:
    """The #defines and the arrays of a law's own LQ tables (:class:`mac.laws.base.LQTable`).

    Each table ``NAME`` has ``MAC_NAME_N`` rows of gains R^-1 b' P(t) (001, eq. 15-16) on the
    log-warped grid of its horizon ``MAC_NAME_T`` (warp ``MAC_NAME_TW``, ``MAC_NAME_INVL`` =
    1 / log1p(T / TW); 0 without a warp), read by ``mac_table_gain`` like ``mac_lq_k``; one
    row of zeros when off (``MAC_NAME_ON`` 0 with ``switch``).

    Returns
    -------
    defines, arrays : str
        C text for the config header.
    """
    defines, arrays = "", ""
    for t, d in tables:
        N = t.name.upper()
        rows = np.atleast_2d(d.lq_gain) if d is not None else np.zeros((1, t.r))
        if rows.shape[1] != rsum:
            raise ValueError(f"LQ table {t.name} has rows of {rows.shape[1]} gains; the runtime reads "
                             f"MAC_RSUM = {rsum}")
        n, warp = len(rows), float(d.lq_warp) if d is not None else 0.0
        T = float(d.lq_times[-1]) if n > 1 else 0.0
        defines += ((f"#define MAC_{N}_ON {1 if d is not None else 0}\n" if t.switch else "")
                    + f"#define MAC_{N}_N {n}\n#define MAC_{N}_T {_c_number(T, real)}\n"
                    f"#define MAC_{N}_TW {_c_number(warp, real)}\n"
                    f"#define MAC_{N}_INVL {_c_number(1 / np.log1p(T / warp) if warp > 0 else 0.0, real)}\n")
        arrays += ((f"/* {t.doc.replace(chr(10), chr(10) + ' * ')} */\n" if t.doc else "")
                   + _c_array(f"mac_{t.name.lower()}_k", rows.ravel(), real))
    return defines, arrays


def emit_c(system: System, model: Model, law, channels: "dict[int, ChannelDesign] | ChannelDesign",
           outdir: Path, *, singular_threshold: float = 1e-6, dls_damping: float = 1e-4,
           tables: "Sequence[tuple[LQTable, ChannelDesign | None]]" = (),
           runtime: Sequence[Path] | None = None) -> EmitResult:
    """Write the C sources of the controller into `outdir` (which must exist and be empty).

    Parameters
    ----------
    system, model, law, channels
        The results of the earlier stages (`law`: :class:`mac.laws.base.ControlLaw`; `channels`:
        the channel design of every relative degree the outputs have, by r, or one design).
    outdir : Path
        Folder for the ``.c``/``.h`` files.
    singular_threshold : float
        Conditioning estimate (about sigma_min / sigma_max of the decoupling system, from its LU
        factors) below which the runtime reports a singular A(x) and switches to damped least
        squares.
    dls_damping : float
        lambda^2 of the damped least squares, relative to the mean diagonal of A W^-1 A'.
    tables : sequence of (LQTable, ChannelDesign or None)
        The law's own LQ tables (``law.lq_tables``) with their designs (None: off, one row of
        zeros), in order: their #defines after ``MAC_LF``, their arrays after the channels'
        (:func:`_lq_table_source`).
    runtime : sequence of Path or None
        The parts of the C runtime (:func:`runtime_source`); None: those the system's law gives
        for `law` (:meth:`mac.laws.protocol.Law.runtime`).
    """
    name, real = system.name, system.codegen.real
    NAME = name.upper()
    head = banner(system)
    nq, ny, nw = model.nq, int(law.A.shape[0]), int(law.A.shape[1])
    # ny: the channels of A (the runtime's NY); nyp: the outputs the references drive (the
    # public NY: the leader's for leader_follower, else all)
    nyp = law.ny
    lf = law.follow is not None
    nu = int(law.U.numel())
    nz = int(law.z.numel())
    q, qd, xe, nxe = law.q, law.qd, law.xe, law.nxe
    xin, xnames = ([q, qd, xe], ["q", "qd", "xe"]) if nxe else ([q, qd], ["q", "qd"])
    nmeas, nforce = law.nmeas, 0 if law.contact is None else int(law.contact.numel())
    # lin also reads the sensors (after xe); u does not (what it needs of them comes as aux)
    lin_in, lin_names = (xin + [law.meas], xnames + ["meas"]) if nmeas else (xin, xnames)
    status = dict(STATUS, **({"NO_CONTACT": 64} if nforce else {}))
    status_text = dict(STATUS_DOC, **(STATUS_DOC_CONTACT if nmeas else {}))
    # each sensor's plausible range, per value: 3 forces (N), 3 moments (N m)
    meas_max = [v for sn in system.sensors for f, m in [plausible_wrench(system, sn)] for v in (f,) * 3 + (m,) * 3]
    meas_groups = getattr(law, "meas_groups", None)  # the law's own grouping and ranges, where it has one
    if meas_groups is not None:
        meas_max = list(law.meas_max)
        if sum(meas_groups) != nmeas or len(meas_max) != nmeas:
            raise ValueError(f"expected meas_groups and meas_max of {nmeas} values; got {meas_groups}, "
                             f"{len(meas_max)}")
    elif nmeas and len(meas_max) != nmeas:
        raise ValueError(f"expected 6 sensor values per sensor; got {nmeas} for {len(system.sensors)} sensors")
    has_null = law.H is not None
    naux = 0 if law.aux is None else int(law.aux.numel())
    blk = law.blocks
    nblk, kblk = (0, 0) if blk is None else (len(blk), blk.k)
    if blk is not None and kblk != ny:
        raise ValueError(f"block systems of size {kblk} need the LU kernel of size NY = {ny}")
    # lin(q, qd) -> (A, b, z[, H][, aux][, K, P, c][, Ainv, Acond]); u(q, qd, w[, aux][, x, K, P]) -> tau.
    # Dense outputs: the runtime indexes plain column-major arrays; ca.cse merges what the
    # stages built twice.
    inverse = law.A_inv is not None
    if inverse and has_null:
        raise ValueError("a closed-form A^-1 and a null-space term exclude each other")
    # decoupling blocks: independent arms in task space give a block-diagonal A, one block per
    # arm (each factored and damped alone); otherwise one block
    if not formulation(system).holds_object and len(system.arms) > 1 and not law.coupled:
        nyb = ny // len(system.arms)
        cols = list(np.cumsum([0] + [a.nq for a in system.arms]))
    else:
        nyb, cols = ny, [0, nw]
    for bi in range(len(cols) - 1):
        rows = range(bi * nyb, (bi + 1) * nyb)
        off = [c for c in range(nw) if not cols[bi] <= c < cols[bi + 1]]
        if off and ca.SX(law.A)[list(rows), off].nnz() != 0:
            raise ValueError(f"A is not block diagonal in the arms (block {bi})")
    A_blocks = ca.vertcat(*[ca.vec(ca.SX(law.A)[bi * nyb:(bi + 1) * nyb, int(cols[bi]):int(cols[bi + 1])])
                            for bi in range(len(cols) - 1)])
    ndb, na = len(cols) - 1, int(A_blocks.numel())
    # with a null-space term lin gives b + A H (000, eq. 12: w = A^+ (v - b - A H) + H), A H in
    # the law's closed form where it has one
    b_lin = law.b + (law.AH if law.AH is not None else ca.mtimes(law.A, law.H)) if has_null else law.b
    outs = [A_blocks, b_lin, law.z] + ([law.H] if has_null else []) + ([law.aux_val] if naux else [])
    names = ["A", "b", "z"] + (["H"] if has_null else []) + (["aux"] if naux else [])
    ins, in_names = xin + [law.w] + ([law.aux] if naux else []), xnames + ["w"] + (["aux"] if naux else [])
    if blk is not None:
        outs += [ca.vertcat(*[ca.vec(K) for K in blk.K]), ca.vertcat(*[ca.vec(P) for P in blk.P]),
                 ca.vertcat(*blk.c)]
        names += ["K", "P", "c"]
        ins, in_names = ins + [blk.x, blk.K_sym, blk.P_sym], in_names + ["x", "K", "P"]
    if inverse:
        # A^-1 in closed form (NW x NY) and the conditioning estimate of A
        outs += [law.A_inv, law.A_cond]
        names += ["Ainv", "Acond"]
    if nforce:
        outs, names = outs + [law.contact], names + ["contact"]
    law_cond = law.solve_cond is not None
    if law_cond:
        outs, names = outs + [law.solve_cond], names + ["lcond"]
    if model.params.n:  # runtime parameters: the last input of lin and u (csrc/mac_params.inc)
        lin_in, lin_names = lin_in + [model.params.sym], lin_names + ["p"]
        ins, in_names = ins + [model.params.sym], in_names + ["p"]
    f_lin = ca.Function(f"{name}_lin", lin_in, ca.cse([ca.densify(e) for e in outs]), lin_names, names)
    f_u = ca.Function(f"{name}_u", ins, ca.cse([ca.densify(law.U)]), in_names, ["tau"])
    control_fns = [f_lin, f_u]
    if nmeas:
        # the sensors' values under the controller's contact model (fallback, feedback_x)
        control_fns.append(ca.Function(f"{name}_wrench", xin, ca.cse([ca.densify(law.wrench)]), xnames, ["meas"]))
    model_fns = _model_functions(model, name, q, qd)

    _casadi_source(control_fns, f"{name}_control", real, outdir, head, every_io=True)
    _casadi_source(model_fns, f"{name}_model", real, outdir, head)
    sz = {**_sizes(control_fns), **_declared_work((outdir / f"{name}_control.c").read_text(),
                                                  [f.name() for f in control_fns])}

    angle = (output_layout(system)[0] if law.angles is None else np.asarray(law.angles)).astype(int)
    if len(angle) != ny:
        raise ValueError(f"{len(angle)} output angle flags for ny = {ny}")
    tau_max = system.controller.options.torque_limits
    limits = tau_max is not None
    # every output i is a chain of r_i integrators: z_i = z[zoff[i] .. + r_i - 1]; its gains
    # are its relative degree's channel, columns kcol[i] .. + r_i - 1 of the gain tables
    if isinstance(channels, ChannelDesign):
        channels = {channels.r: channels}
    rel = [int(r) for r in law.linearization.r]
    if sum(rel) != nz:
        raise ValueError(f"z has {nz} entries, the relative degrees {rel} sum to {sum(rel)}")
    # an output with integral action takes the gains of the channel one degree up, on
    # [int(e), e, ..., e^(r - 1)]
    # (controller.force_integral: the force outputs; controller.lq.integral: every output)
    integral = list(law.integral_rows)
    if integral != sorted(set(integral)) or any(not 0 <= i < ny for i in integral):
        raise ValueError(f"integral action on outputs {integral}: expected distinct rows of 0 .. {ny - 1}, in order")
    gain_r = [r + 1 if i in integral else r for i, r in enumerate(rel)]
    degrees = sorted(set(gain_r))
    col0 = dict(zip(degrees, np.cumsum([0] + degrees[:-1]).tolist()))
    rmax, rsum = max(rel), sum(degrees)
    zoff, kcol = np.cumsum([0] + rel[:-1]).tolist(), [col0[g] for g in gain_r]
    fi_index = [integral.index(i) if i in integral else -1 for i in range(ny)]
    period = float(getattr(system.controller.options, "period", 0.001))
    grid = channels[degrees[0]]
    lq_n, warp = len(grid.lq_times), float(grid.lq_warp)
    if any(not np.array_equal(channels[r].lq_times, grid.lq_times) or channels[r].lq_warp != warp
           for r in degrees):
        raise ValueError("the channels' LQ tables must share their time grid")
    gains = np.concatenate([channels[r].k for r in degrees])
    lq_rows = np.concatenate([np.atleast_2d(channels[r].lq_gain) for r in degrees], axis=1)
    lq_t = channels[degrees[0]].lq_times[-1] if lq_n > 1 else 0.0
    if lf:
        if degrees != [2]:
            raise ValueError("leader_follower needs relative degree 2 on every channel")
        ref_row = np.where(law.follow == -1, np.cumsum(law.follow == -1) - 1, -1)
    table_defines, table_arrays = _lq_table_source(tables, rsum, real)
    nx = 2 * nq + nxe  # the measured state x = [q, qd[, xe]]
    state_names = law.state_names or [f"q[{i}]" for i in range(nq)] + [f"qd[{i}]" for i in range(nq)]
    if len(state_names) != nx:
        raise ValueError(f"{len(state_names)} state names for nx = {nx}")
    state_doc = law.state_doc or "x = [q, qd] (rad, m; rad/s, m/s)"
    input_doc = law.input_doc or "joint torques tau (N m, N for prismatic joints)"
    # the work struct, field by field: (C type, name, length, comment)
    fields = _casadi_work(sz) + [
              ("mac_real", "A", na, f"A: its {ndb} diagonal block(s), stacked"), ("mac_real", "b", ny, ""),
              ("mac_real", "z", nz, "")]
    if inverse:
        fields.append(("mac_real", "Ainv", ny * nw, "A^-1 in closed form"))
    if naux:
        fields.append(("mac_real", "aux", naux, "computed by lin for u: cos, sin of q, ..."))
    if nblk:
        fields += [("mac_real", "K", nblk * ny * ny, f"closed chain: K_j x_j = P_j w + c_j, j < {nblk}"),
                   ("mac_real", "P", nblk * ny * ny, ""), ("mac_real", "c", nblk * ny, ""),
                   ("mac_real", "x", nblk * ny, ""), ("mac_real", "KF", nblk * ny * ny, "the LU of each K_j"),
                   ("int", "kpiv", nblk * ny, ""), ("int", "ksingular", nblk, "")]
    fields += [("mac_real", "G", ndb * nyb * nyb, "LU of each decoupling block (A, or A A' when redundant)"),
               ("int", "piv", ndb * nyb, ""),
               ("int", "dsingular", ndb, "1 where a decoupling block was damped (least squares)")]
    if has_null:
        fields.append(("mac_real", "H", nw, "null-space term (I - A^+ A) H"))
    if nmeas:
        fields.append(("mac_real", "meas", nmeas, "the sensor values this tick used"))
    if nforce:
        fields.append(("mac_real", "contact", nforce, "1 where a force output's sensor reads contact"))
    predict = bool(getattr(system.controller.options, "hold_compensation", False))
    if predict:
        fields += [("mac_real", "u_raw", nu, "hold compensation: the law's last output"),
                   ("int", "u_valid", 1, "u_raw holds a fresh tick's output")]
    if integral:
        fields.append(("mac_real", "xi", len(integral), "persistent: the outputs' error integrals (N s; m s, rad s)"
                       if len(integral) != nforce else "persistent: the force outputs' error integrals (N s)"))
    if law_cond:
        fields.append(("mac_real", "lcond", 1, "conditioning of the systems lin and u solve in closed form"))
    fields += [("mac_real", "tau_last", nu, "the last good torque (held on a failed tick)"),
               ("mac_real", "cond", 1, "conditioning estimate of the last decoupling solve")]
    if model.params.n:
        fields.append(("mac_real", "prm", model.params.n, "the runtime parameters (set_params)"))
        if model.params.poles_at is not None:
            fields.append(("mac_real", "kg", rsum, "the pole gains of the runtime controller.poles"))
            if system.controller.lq is not None:
                fields.append(("mac_real", "lqk", rsum, "the steady LQ gains of the runtime poles"))
        status_text.update(STATUS_DOC_PARAMS)
    params_h, params_cfg = _params_source(model, name, real, degrees, system.controller.lq)
    R = f"{name}_real"
    struct, work_bytes = _work_struct(fields, real, R)
    abi = (f"mac {__version__}; name {name}; digest {system.digest}; real {real}; nq {nq}; ny {nyp}; "
           f"nu {nu}; nw {nw}; nz {nz}; nx {nx}; nref {nyp * (rmax + 1)}; nmeas {nmeas}; work {work_bytes}"
           + (f"; nv {ny}" if lf else "") + (f"; np {model.params.n}" if model.params.n else ""))
    status_doc = "".join(f"#define {NAME}_{k} {v}  /* {status_text[k]} */\n" for k, v in status.items())
    guard = f"MAC_{name}_{hashlib.sha256(name.encode()).hexdigest()[:8]}_H"  # case-exact: pumA vs PUMA
    upper = (f"#ifndef {guard}\n#define {guard}\n\n#include <stddef.h>\n\n"
             "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n"
             f"/* codegen.real: this controller's own real type, so that controllers of different\n"
             f" * precision can share one image */\ntypedef {real} {R};\n\n"
             f"#define {NAME}_NQ {nq}  /* joint coordinates q (rad, m): the arms' joints in file order */\n"
             + (f"#define {NAME}_NY {nyp}  /* task outputs y: the leader's ({law.output_doc or _output_units(system)}) */\n"
                if lf else
                f"#define {NAME}_NY {ny}  /* task outputs y ({law.output_doc or _output_units(system)}) */\n")
             + (f"#define {NAME}_NV {ny}  /* channels v of the linear system, the columns of beta: the\n"
                "                      leader's NY outputs and the follower's, per arm in file order */\n"
                if lf else f"#define {NAME}_NV {ny}  /* channels v of the linear system (= NY), the columns of beta */\n")
             + 
             f"#define {NAME}_NU {nu}  /* {input_doc} */\n"
             f"#define {NAME}_NW {nw}  /* generalized inputs w (y^(r) = A w + b: joint or object\n"
             "                      accelerations; jerks, snaps for relative degree 3, 4) */\n"
             f"#define {NAME}_NZ {nz}  /* linearizing coordinates z = T(x): per output i its r_i\n"
             f"                      entries y_i, y_i', ..., y_i^(r_i - 1); relative degrees {tuple(rel)} */\n"
             f"#define {NAME}_NX {nx}  /* measured state {state_doc} */\n"
             f"#define {NAME}_RMAX {rmax}  /* the largest relative degree */\n"
             f"#define {NAME}_NREF {nyp * (rmax + 1)}  /* references: NY rows of RMAX + 1 values, row i =\n"
             f"                      y_i, y_i', ..., y_i^(RMAX) */\n"
             + (f"#define {NAME}_NMEAS {nmeas}  /* sensor values: {law.meas_doc} */\n" if nmeas else
                f"#define {NAME}_NMEAS {nmeas}  /* sensor values (none: meas may be NULL) */\n")
             + 
             f"#define {NAME}_WORK_BYTES {work_bytes}  /* sizeof({name}_work) on x86-64, AArch64 and ARM\n"
             "                      EABI (checked at compile time there) */\n\n"
             "/* Status bits returned by every entry point; 0 = ok: a fresh, exactly linearizing\n"
             " * torque.  Each bit means one thing; several may be set together. */\n"
             + status_doc
             + "\n/* Caller-owned scratch memory of one controller instance: no malloc, no globals.\n"
             " * Call <name>_init once before the first step; keep one work struct per control loop\n"
             " * (it holds the last good torque).  Calls on distinct work structs may run\n"
             " * concurrently (threads, interrupts); calls on one work struct must not. */\n"
             "typedef struct {\n" + struct + f"}} {name}_work;\n\n"
             "/* Initialize (or reset) w: the held torque becomes zero.  Null w: nothing. */\n"
             f"void {name}_init({name}_work *w);\n"
             f"/* sizeof({name}_work), for loaders that allocate it at run time. */\n"
             f"size_t {name}_work_size(void);\n"
             "/* This build's identity and sizes, for loaders that must not trust a side file:\n"
             " * \"mac VERSION; name NAME; digest SHA256; real double|float; nq N; ny N; nu N;\n"
             " * nw N; nz N; nx N; nref N; nmeas N; work BYTES"
             + ("; nv N" if lf else "") + "\" (a constant string). */\n"
             f"const char *{name}_abi(void);\n"
             "/* The conditioning estimate c of the last tick (step or feedback): the smallest of the\n"
             " * systems it solved (A(x); a closed chain's per-arm blocks too), about sigma_min /\n"
             " * sigma_max within a small factor either way (docs/c-api.md); the SINGULAR bit is set where\n"
             " * c < the singular threshold.  Null w: 0. */\n"
             f"{R} {name}_conditioning(const {name}_work *w);\n"
             + (("/* One control tick of a relative-degree-2, torque-driven law (the same as step_x with\n"
                 " * x = [q, qd] and the references as columns): tau = alpha(x) + beta(x) v,\n"
                 " * v = y_d'' - k1 e - k2 e' - K_lq(t) [e, e'] (the paper's eq. 9-16).  t: time (s)\n"
                 " * since the start of the move (indexes a finite-horizon LQ table); q, qd: NQ joint\n"
                 " * positions and rates (rad, m; rad/s, m/s); yd, yd_dot, yd_ddot: NY references y_d\n"
                 " * and its first two derivatives (units of y per s^k); tau: NU torques out (N m, N).\n"
                 " * tau must not overlap the inputs.  Returns the status bits; tau is always finite\n"
                 " * (a held torque where it cannot be computed). */\n"
                 f"int {name}_step({name}_work *w, {R} t, const {R} *q, const {R} *qd,\n"
                 f"                 const {R} *yd, const {R} *yd_dot, const {R} *yd_ddot,\n"
                 f"                 {R} *tau);\n") if rmax == 2 and not nxe and not nmeas else "")
             +
             "/* The general entry point of every law: u (NU inputs) for the measured state x (NX),\n"
             " * the references ref (NREF: row i = y_i, y_i', ..., y_i^(RMAX), row-major; output i\n"
             " * uses its first r_i + 1; every value must be finite) and meas (NMEAS sensor values;\n"
             " * NULL when NMEAS = 0) at time t (s).  Returns the status bits; u is always finite (a\n"
             " * held input where it cannot be computed).  u must not overlap the inputs."
             + (("  With controller.hold_compensation the\n * step returns u + (u - u_last) / 2 "
                 "(the law extrapolated by half a tick; call it once per\n * tick, at a uniform rate). */\n")
                if predict else
                (f"\n * With controller.sampled the law is designed for the zero-order hold of\n"
                 f" * controller.period = {float(system.controller.options.period):g} s: call it once per "
                 "period, u held until the next call. */\n")
                if getattr(system.controller.options, "sampled", False) else " */\n")
             + f"int {name}_step_x({name}_work *w, {R} t, const {R} *x, const {R} *ref,\n"
             f"                   const {R} *meas, {R} *u);\n"
             "/* alpha (NU), beta (NU x NV, column-major) and z = T(x) (NZ) at the state x (NX), as\n"
             " * the step would use them: u = alpha + beta v (before a hold compensation and the\n"
             " * limits); zeros with NONFINITE_INPUT or\n"
             " * NONFINITE_INTERNAL where they cannot be computed.  Outputs must not overlap the\n"
             " * inputs or each other. */\n"
             f"int {name}_feedback_x({name}_work *w, const {R} *x, {R} *alpha, {R} *beta, {R} *z);\n"
             + ("/* The same at x = [q, qd] (the laws whose state is (q, qd)). */\n"
                f"int {name}_feedback({name}_work *w, const {R} *q, const {R} *qd,\n"
                f"                     {R} *alpha, {R} *beta, {R} *z);\n" if not nxe else "")
             + params_h + "\n"
             "#ifdef __cplusplus\n}\n#endif\n\n"
             f"#endif /* {guard} */\n")
    (outdir / f"{name}.h").write_text(head + upper)
    cfg = (f"#ifndef {guard}_CONFIG\n#define {guard}_CONFIG\n"
           f"#include \"{name}.h\"\n#include \"{name}_control.h\"\n\n"
           f"#define mac_real {R}  /* the runtime's name for this controller's real type */\n"
           f"#define MAC_HAS_CW {1 if sz['sz_w'] else 0}\n#define MAC_HAS_CIW {1 if sz['sz_iw'] else 0}\n"
           f"#define MAC_FN(x) {name}_##x\n#define MAC_WORK {name}_work\n#define MAC_LIN {name}_lin\n"
           f"#define MAC_LIN_SZ_ARG {sz['sz_arg']}\n#define MAC_LIN_SZ_RES {sz['sz_res']}\n"
           f"#define MAC_NQ {nq}\n#define MAC_NY {ny}\n#define MAC_NU {nu}\n#define MAC_NW {nw}\n"
           f"#define MAC_NZ {nz}\n#define MAC_REAL_IS_FLOAT {1 if real == 'float' else 0}\n"
           + "".join(f"#define MAC_STATUS_{k} {v}\n" for k, v in status.items())
           + f"#define MAC_SINGULAR_THRESHOLD {_c_number(singular_threshold, real)}\n"
           f"#define MAC_DLS_DAMPING {_c_number(dls_damping, real)}\n"
           f"#define MAC_LQ_N {lq_n}\n#define MAC_LQ_T {_c_number(lq_t, real)}\n"
           f"#define MAC_LQ_LOG {1 if warp > 0 and lq_n > 1 else 0}\n"
           + (f"#define MAC_LQ_TW {_c_number(warp, real)}\n"
              f"#define MAC_LQ_INVL {_c_number(1 / np.log1p(lq_t / warp), real)}\n" if warp > 0 and lq_n > 1 else "")
           + f"#define MAC_RMAX {rmax}\n#define MAC_RSUM {rsum}\n#define MAC_NX {nx}\n#define MAC_NXE {nxe}\n"
           f"#define MAC_NMEAS {nmeas}\n#define MAC_NFORCE {nforce}\n#define MAC_NYR {nyp}\n"
           + (f"#define MAC_NMEAS_GROUPS {len(meas_groups)}\n" if meas_groups is not None else "") +
           f"#define MAC_LF {1 if lf else 0}\n"
           + table_defines
           + (f"#define MAC_WRENCH {name}_wrench\n" if nmeas else "")
           + 
           f"#define MAC_RUNIFORM {degrees[0] if len(degrees) == 1 and not integral else 0}\n"
           f"#define MAC_NFI {len(integral)}\n"
           + (f"#define MAC_PERIOD {_c_number(period, real)}\n" if integral else "")
           + 
           f"#define MAC_HAS_TORQUE_LIMITS {1 if limits else 0}\n"
           f"#define MAC_HAS_NULL {1 if has_null else 0}\n"
           f"#define MAC_HOLD_PREDICT {1 if predict else 0}\n"
           f"#define MAC_NAUX {naux}\n#define MAC_NBLK {nblk}\n#define MAC_A_INVERSE {1 if inverse else 0}\n"
           f"#define MAC_LAW_COND {1 if law_cond else 0}\n"
           f"#define MAC_NDB {ndb}\n#define MAC_NYB {nyb}\n#define MAC_NA {na}\n"
           f"#define MAC_ROW_SCALE {0 if law.row_scale is None else 1}\n"
           f"#define MAC_U {name}_u\n"
           + params_cfg +
           f"#define MAC_LU_KERNELS \"{name}_lu.h\"\n\n"
           f"/* pole placement of every relative degree's channel ({', '.join(map(str, degrees))}): the\n"
           " * coefficients of (s^2 + 2 zeta omega_n s + omega_n^2)(s + omega_n)^(r - 2) on\n"
           " * [e, e', ..., e^(r - 1)] (001, eq. 9-10) */\n"
           + (_c_array("mac_k", gains, real) if model.params.poles_at is None else
              _c_array("mac_k_file", gains, real)
              + "/* controller.poles at run time: the tick's pole gains are the work struct's, the file's\n"
                " * until set (csrc/mac_params.inc) */\n#define mac_k (w->kg)\n")
           + "/* LQ correction gain R^-1 b' P(t) on the same columns (001, eq. 15-16), rows in time */\n"
           + _c_array("mac_lq_k", lq_rows.ravel(), real)
           + "/* per output: its relative degree, its first entry in z, its first gain column (read\n"
           " * where the degrees differ: MAC_RUNIFORM 0) */\n"
           + _c_array("mac_r", rel, real, "unsigned char") + _c_array("mac_zoff", zoff, real, "int")
           + _c_array("mac_kcol", kcol, real, "int")
           + (("/* per output: its force integral's index in xi, or -1 (controller.force_integral) */\n"
               if len(integral) == nforce and nforce else
               "/* per output: its error integral's index in xi, or -1 (controller.lq.integral,\n"
               " * controller.force_integral) */\n")
              + _c_array("mac_fi", fi_index, real, "int") if integral else "")
           + ("/* leader/follower (001, eq. 28-31): per channel, -1 on the leader's (its reference is\n"
              " * row mac_ref_row of ref), -2 on a follower's force output (target: the offset, N),\n"
              " * else the leader channel it follows, with the offset d; the\n"
              " * optimal coordinator's gains R^-1 b' P(t) on [e_rel, e_rel'], rows in time */\n"
              + _c_array("mac_follow", law.follow, real, "int") + _c_array("mac_ref_row", ref_row, real, "int")
              + _c_array("mac_offset", law.offset, real)
              if lf else "")
           + table_arrays
           + "/* outputs that are angles (errors wrapped to (-pi, pi]) */\n"
           + _c_array("mac_angle", angle, real, "unsigned char")
           + "/* first column of every decoupling block of A, and NW */\n"
           + _c_array("mac_db_col", cols, real, "int")
           + ("/* per block system K_j: 1 where it is symmetric positive definite by construction (a\n"
              " * redundant arm's J J'), factored by LDL' instead of LU */\n"
              + _c_array("mac_kspd", [int(bool(v)) for v in blk.spd], real, "int")
              + "#define MAC_KSPD(j) (mac_kspd[j])\n"
              if nblk and any(blk.spd) else "#define MAC_KSPD(j) 0 /* every block system by LU */\n" if nblk else "")
           + ("/* torque limits (N m / N) */\n" + _c_array("mac_tau_max", tau_max, real) if limits else "")
           + ("/* per sensor value: its plausible range |meas| <= mac_meas_max (sensors[].max_force N,\n"
              " * max_moment N m) */\n" + _c_array("mac_meas_max", meas_max, real) if nmeas else "")
           + ("/* the sensor values' groups (each replaced as a whole where one value is bad): the\n"
              " * first value of each, and MAC_NMEAS */\n"
              + _c_array("mac_meas_start", np.cumsum([0, *meas_groups]), real, "int")
              if meas_groups is not None else "")
           + ("/* the scale of every row of A and b as lin gives them (1 / (n_c k) for a force\n"
              " * output: its row in m, like the positions'; the runtime scales v alike) */\n"
              + _c_array("mac_row_scale", law.row_scale, real) if law.row_scale is not None else "")
           + f"\n#endif /* {guard}_CONFIG */\n")
    (outdir / f"{name}_config.h").write_text(head + cfg)
    kernels = lu_kernels_rolled if system.codegen.optimize == "size" else lu_kernels
    # the redundant blocks' A A', formed every tick, unrolled for their widths
    wide = [] if system.codegen.optimize == "size" else [int(b - a) for a, b in zip(cols, cols[1:]) if b - a > nyb]
    if nblk and system.codegen.optimize != "size":
        wide.append(nyb)  # a damped block system's K K' (its arm near a singularity)
    (outdir / f"{name}_lu.h").write_text(head + kernels(nyb, growth=not inverse or bool(nblk))
                                         + "\n" + ldl_kernel(nyb, rolled=system.codegen.optimize == "size")
                                         + ("\n" + gram_kernel(nyb, wide) if wide else ""))
    parts = tuple(formulation(system).runtime(law) if runtime is None else runtime)
    _write_runtime(outdir, head, parts + ((CSRC / "mac_params.inc",) if model.params.n else ()), fields)
    _build_files(outdir, name, head, emit_planner(system, outdir, nyp, rmax, head))

    meta = {
        "mac_version": __version__, "name": name, "digest": system.digest, "real": real,
        **({"optimize": "size"} if system.codegen.optimize == "size" else {}),
        "source": system.path.name if system.path else None,
        **({"np": model.params.n, "param_names": model.params.names,
            "param_default": [float(v) for v in model.params.default]} if model.params.n else {}),
        "nq": nq, "ny": nyp, "nu": nu, "nw": nw, "nz": nz, "relative_degree": rel[:nyp] if lf else rel,
        "nx": nx, "nref": nyp * (rmax + 1), **({"nv": ny, "leader": system.controller.options.leader} if lf else {}), "nmeas": nmeas, "state_names": state_names, "hold_compensation": predict,
        "arms": [a.name for a in system.arms], "status": status,
        "model_functions": {f.name(): {"n_in": int(f.n_in()), "n_out": int(f.n_out()),
                                       "out_shapes": [list(f.size_out(i)) for i in range(f.n_out())],
                                       **_sizes([f])} for f in model_fns},
        "instructions": {**{f.name()[len(name) + 1:]: int(f.n_instructions()) for f in control_fns},
                         **{f.name(): int(f.n_instructions()) for f in model_fns}},
    }
    (outdir / f"{name}_runtime.c").write_text(
        head + f"#include \"{name}_config.h\"\n#include \"mac_runtime.inc\"\n\n"
        f"/* the struct layout {name}_abi and {NAME}_WORK_BYTES report, on the ABIs it is computed\n"
        f" * for (elsewhere use sizeof, which {name}_work_size returns) */\n"
        "#if defined(__x86_64__) || defined(__aarch64__) || defined(__ARM_EABI__)\n"
        f"typedef char {name}_work_bytes_check[sizeof({name}_work) == {NAME}_WORK_BYTES ? 1 : -1];\n"
        "#endif\n\n"
        f"const char *{name}_abi(void) {{ return \"{abi}\"; }}\n" + meta_function(name, meta))
    files = sorted(p.name for p in outdir.iterdir())
    return EmitResult(files=files, meta=meta)


STATUS_DIRECT = {**STATUS, "NOT_AFFINE": 128}
STATUS_DOC_DIRECT = {
    **STATUS_DOC,
    "OK": "a fresh input from the law",
    "SINGULAR": "the law's coordinates are ill-conditioned (a fresh input all the same)",
    "NONFINITE_INPUT": "an input was NaN or inf: x or ref (the input is held: HELD), or a sensor "
                       "value (it reads its reference this tick; a fresh input)",
    "SATURATED": "an input was clipped to its limit (the persistent state is not advanced)",
    "HELD": "the input is the last good tick's, and the persistent state is kept",
    "NONFINITE_INTERNAL": "finite inputs gave a non-finite input or state inside; both are held: HELD",
    "IMPLAUSIBLE_INPUT": "a sensor value was finite but outside its plausible range (object.constraint."
                         "max_force): it reads its reference this tick, as a non-finite one",
    "NOT_AFFINE": "feedback: the law is not alpha + beta v (a sliding-mode law); alpha = beta = 0",
}


def emit_direct(system: System, model: Model, law, outdir: Path, *, singular_threshold: float = 1e-6,
                runtime: Sequence[Path] | None = None) -> EmitResult:
    """Write the C sources of a direct law (:class:`mac.laws.base.DirectLaw`: 002, 003) into
    `outdir`, with the public API of every law (``<name>_init``, ``_step_x``,
    ``_feedback_x``, ...) and ``<name>_reset``; ``<name>_work.state`` is the persistent state."""
    name, real = system.name, system.codegen.real
    NAME = name.upper()
    head = banner(system)
    nq, ny, nu, ns, nmeas = model.nq, law.ny, law.nu, law.ns, law.nmeas
    nx, rmax, nz = int(law.x.numel()), law.rmax, int(law.z.numel())
    nref = ny * (rmax + 1)
    cse = lambda es: ca.cse([ca.densify(e) for e in es])
    # the size-first build solves 6 x 6 systems numerically (issue 28: two PUMA 560 89 kB of
    # flash at -Os instead of 120 kB, but 59,026 callgrind instructions a tick instead of 30,180)
    f_law = law.law_function(f"{name}_law", numeric=None if system.codegen.optimize == "size" else False)
    f_z = ca.Function(f"{name}_z", [law.x], cse([law.z]), ["x"], ["z"])
    control_fns = [f_law, f_z]
    q, qd = law.x[:nq], law.x[nq:2 * nq]  # x = [q, qd, ...] (a flexible arm's [q, qd, theta, theta_d])
    model_fns = _model_functions(model, name, q, qd)
    _casadi_source(control_fns, f"{name}_control", real, outdir, head, every_io=True)
    _casadi_source(model_fns, f"{name}_model", real, outdir, head)
    sz = {**_sizes(control_fns), **_declared_work((outdir / f"{name}_control.c").read_text(),
                                                  [f.name() for f in control_fns])}
    tau_max = system.controller.options.torque_limits
    limits = tau_max is not None
    state_names = law.state_names or [f"q[{i}]" for i in range(nq)] + [f"qd[{i}]" for i in range(nq)]
    # the persistent state first: at offset 0 on every ABI (Controller.state reads it there)
    fields = [("mac_real", "state", ns, f"persistent: {law.state_doc}")] + _casadi_work(sz) + [
              ("mac_real", "tau_last", nu, "the last good input (held on a failed tick)"),
              ("mac_real", "cond", 1, "conditioning estimate of the last tick")]
    R = f"{name}_real"
    struct, work_bytes = _work_struct(fields, real, R)
    abi = (f"mac {__version__}; name {name}; digest {system.digest}; real {real}; nq {nq}; ny {ny}; "
           f"nu {nu}; nw {ny}; nz {nz}; nx {nx}; nref {nref}; nmeas {nmeas}; work {work_bytes}; ns {ns}")
    status_doc = "".join(f"#define {NAME}_{k} {v}  /* {STATUS_DOC_DIRECT[k]} */\n" for k, v in STATUS_DIRECT.items())
    guard = f"MAC_{name}_{hashlib.sha256(name.encode()).hexdigest()[:8]}_H"
    rel = tuple(int(r) for r in law.relative_degree)
    upper = (f"#ifndef {guard}\n#define {guard}\n\n#include <stddef.h>\n\n"
             "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n"
             f"/* codegen.real: this controller's own real type */\ntypedef {real} {R};\n\n"
             f"#define {NAME}_NQ {nq}  /* joint coordinates q (rad, m): the arms' joints in file order */\n"
             f"#define {NAME}_NY {ny}  /* task outputs y: {law.output_doc} */\n"
             f"#define {NAME}_NV {ny}  /* the columns of beta (= NY; zero for this law) */\n"
             f"#define {NAME}_NU {nu}  /* joint torques tau (N m, N for prismatic joints) */\n"
             f"#define {NAME}_NW {ny}  /* (= NY) */\n"
             f"#define {NAME}_NZ {nz}  /* measured coordinates z: each motion coordinate and its rate;\n"
             f"                      relative degrees {rel} */\n"
             f"#define {NAME}_NX {nx}  /* measured state {law.x_doc or 'x = [q, qd] (rad, m; rad/s, m/s)'} */\n"
             f"#define {NAME}_RMAX {rmax}  /* the largest relative degree */\n"
             f"#define {NAME}_NREF {nref}  /* references: NY rows of RMAX + 1 values, row i = y_i, y_i',\n"
             "                      ..., y_i^(RMAX); the force row's first value is f_nd (N) */\n"
             f"#define {NAME}_NMEAS {nmeas}  /* sensor values: {law.meas_doc} */\n"
             f"#define {NAME}_NS {ns}  /* persistent state: {law.state_doc} */\n"
             f"#define {NAME}_WORK_BYTES {work_bytes}  /* sizeof({name}_work) on x86-64, AArch64 and ARM\n"
             "                      EABI (checked at compile time there) */\n\n"
             "/* Status bits returned by every entry point; 0 = ok.  Several may be set together. */\n"
             + status_doc
             + "\n/* Caller-owned memory of one controller instance: no malloc, no globals.  state is\n"
             " * the law's persistent state (read it, or write it between ticks to restart from a\n"
             " * known value); the rest is scratch.  One work struct per control loop. */\n"
             "typedef struct {\n" + struct + f"}} {name}_work;\n\n"
             "/* Initialize w: the held input zero, the persistent state its initial value.  Null w:\n"
             " * nothing. */\n"
             f"void {name}_init({name}_work *w);\n"
             f"/* Restore the initial persistent state (the same as {name}_init). */\n"
             f"void {name}_reset({name}_work *w);\n"
             f"size_t {name}_work_size(void);\n"
             "/* \"mac VERSION; name NAME; digest SHA256; real double|float; nq N; ny N; nu N; nw N;\n"
             " * nz N; nx N; nref N; nmeas N; work BYTES; ns N\" (a constant string). */\n"
             f"const char *{name}_abi(void);\n"
             "/* The conditioning estimate of the last tick: the least 1 / (|A|_F |A^-1|_F) over every\n"
             " * system the law solves (each arm's Jacobian, J_r, the load distribution; SINGULAR\n"
             " * below the threshold).  Null w: 0. */\n"
             f"{R} {name}_conditioning(const {name}_work *w);\n"
             "/* One control tick: u (NU) for the measured state x (NX), the references ref (NREF,\n"
             " * row-major) and meas (NMEAS) at time t (s); advances the persistent state by one\n"
             " * controller.period.  Returns the status bits; u is always finite (held where it\n"
             " * cannot be computed).  u must not overlap the inputs. */\n"
             + ("/* This law depends on t: its surface moves, Phi(p, t) = 0 (object.constraint), and t\n"
                " * is the surface's time, the clock of ref (t = 0 where the surface is at its start). */\n"
                if law.t is not None else "")
             + f"int {name}_step_x({name}_work *w, {R} t, const {R} *x, const {R} *ref,\n"
             f"                   const {R} *meas, {R} *u);\n"
             "/* z (NZ) at x; alpha (NU) and beta (NU x NV) are zero: status NOT_AFFINE. */\n"
             f"int {name}_feedback_x({name}_work *w, const {R} *x, {R} *alpha, {R} *beta, {R} *z);\n"
             f"int {name}_feedback({name}_work *w, const {R} *q, const {R} *qd,\n"
             f"                     {R} *alpha, {R} *beta, {R} *z);\n\n"
             "#ifdef __cplusplus\n}\n#endif\n\n"
             f"#endif /* {guard} */\n")
    (outdir / f"{name}.h").write_text(head + upper)
    # a non-finite sensor value reads its reference: the force row's first column
    meas_ref = [(ny - nmeas + i) * (rmax + 1) for i in range(nmeas)]
    cfg = (f"#ifndef {guard}_CONFIG\n#define {guard}_CONFIG\n"
           f"#include \"{name}.h\"\n#include \"{name}_control.h\"\n\n"
           f"#define mac_real {R}\n#define MAC_DIRECT 1\n"
           f"#define MAC_HAS_CW {1 if sz['sz_w'] else 0}\n#define MAC_HAS_CIW {1 if sz['sz_iw'] else 0}\n"
           f"#define MAC_FN(x) {name}_##x\n#define MAC_WORK {name}_work\n"
           f"#define MAC_LAW {name}_law\n#define MAC_LAW_SZ_ARG {int(f_law.sz_arg())}\n"
           f"#define MAC_LAW_SZ_RES {int(f_law.sz_res())}\n"
           f"#define MAC_ZF {name}_z\n#define MAC_Z_SZ_ARG {int(f_z.sz_arg())}\n#define MAC_Z_SZ_RES {int(f_z.sz_res())}\n"
           f"#define MAC_NQ {nq}\n#define MAC_NY {ny}\n#define MAC_NU {nu}\n#define MAC_NZ {nz}\n"
           f"#define MAC_NX {nx}\n#define MAC_NREF {nref}\n#define MAC_NMEAS {nmeas}\n#define MAC_NS {ns}\n"
           f"#define MAC_REAL_IS_FLOAT {1 if real == 'float' else 0}\n"
           + "".join(f"#define MAC_STATUS_{k} {v}\n" for k, v in STATUS_DIRECT.items())
           + f"#define MAC_SINGULAR_THRESHOLD {_c_number(singular_threshold, real)}\n"
           f"#define MAC_HAS_TORQUE_LIMITS {1 if limits else 0}\n\n"
           "/* the persistent state init and reset start from */\n"
           + _c_array("mac_state0", law.state0, real)
           + ("/* per sensor value: the entry of ref it reads when non-finite or implausible */\n"
              + _c_array("mac_meas_ref", meas_ref, real, "int")
              + "/* per sensor value: its plausible range |meas| <= mac_meas_max (object.constraint.max_force, N) */\n"
              + _c_array("mac_meas_max", [plausible_normal_force(system)] * nmeas, real) if nmeas else "")
           + ("/* torque limits (N m / N) */\n" + _c_array("mac_tau_max", tau_max, real) if limits else "")
           + f"\n#endif /* {guard}_CONFIG */\n")
    (outdir / f"{name}_config.h").write_text(head + cfg)
    _write_runtime(outdir, head, formulation(system).runtime(law) if runtime is None else runtime, fields)
    _build_files(outdir, name, head, emit_planner(system, outdir, ny, rmax, head))
    meta = {
        "mac_version": __version__, "name": name, "digest": system.digest, "real": real,
        **({"optimize": "size"} if system.codegen.optimize == "size" else {}),
        "source": system.path.name if system.path else None, "law": "direct",
        "nq": nq, "ny": ny, "nu": nu, "nw": ny, "nz": nz, "relative_degree": list(rel), "nx": nx,
        "nref": nref, "nmeas": nmeas, "ns": ns, "state0": [float(v) for v in law.state0],
        "state_names": state_names, "hold_compensation": False,
        "arms": [a.name for a in system.arms], "status": STATUS_DIRECT,
        "model_functions": {f.name(): {"n_in": int(f.n_in()), "n_out": int(f.n_out()),
                                       "out_shapes": [list(f.size_out(i)) for i in range(f.n_out())],
                                       **_sizes([f])} for f in model_fns},
        "instructions": {**{f.name()[len(name) + 1:]: int(f.n_instructions()) for f in control_fns},
                         **{f.name(): int(f.n_instructions()) for f in model_fns}},
    }
    (outdir / f"{name}_runtime.c").write_text(
        head + f"#include \"{name}_config.h\"\n#include \"mac_runtime.inc\"\n\n"
        "#if defined(__x86_64__) || defined(__aarch64__) || defined(__ARM_EABI__)\n"
        f"typedef char {name}_work_bytes_check[sizeof({name}_work) == {NAME}_WORK_BYTES ? 1 : -1];\n"
        "#endif\n\n"
        f"const char *{name}_abi(void) {{ return \"{abi}\"; }}\n" + meta_function(name, meta))
    return EmitResult(files=sorted(p.name for p in outdir.iterdir()), meta=meta)
