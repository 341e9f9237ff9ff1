"""Running error bounds of a CasADi SX function's own evaluation (Higham, *Accuracy and
Stability of Numerical Algorithms*, 2nd ed., sec. 3.3): the function's instructions are
replayed in double precision, each carrying a first-order bound on its value's distance from
the exact value of the same expression, so that a test's tolerance follows from the
computation's intermediates and not from its result.

A bound set from the result alone (``k eps |y|``) misses the round-off of an entry that is the
small difference of large intermediates, such as a regressor entry of the last link, where
gravity and the joint accelerations cancel; this one does not.

Rules, with u = eps / 2 the unit round-off of a correctly rounded operation (IEEE 754):

- z = x +- y: e_z = e_x + e_y + u |z|
- z = x * y:  e_z = |y| e_x + |x| e_y + u |z|  (x^2, 2 x and -x the special cases)
- z = x / y:  e_z = (e_x + |z| e_y) / |y| + u |z|
- z = sin x, cos x: e_z = e_x + 2 u |z| + u (glibc's sin and cos are within 1 ulp <= 2 u |z|;
  the u absolute covers a value next to zero)

Inputs and constants are exact (e = 0): a constant of the graph is the double it stores.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

U = np.finfo(float).eps / 2


def running_error(f: ca.Function, *args) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Replay `f` (an SX function) at `args`; return its outputs and their error bounds.

    Parameters
    ----------
    f : casadi.Function
        An SX function of dense inputs.
    *args : array_like
        One array per input, its nonzeros in CasADi's (column-major) order.

    Returns
    -------
    values, bounds : list of ndarray
        Per output, dense in its shape: its entries as replayed (equal to ``f(*args)``;
        checked) and the first-order bound on each one's round-off (structural zeros: 0, 0).
    """
    inputs = [np.asarray(a, dtype=float).ravel(order="F") for a in args]
    n_w = f.sz_w()
    val, err = np.zeros(n_w), np.zeros(n_w)
    outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
    bounds = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
    for k in range(f.n_instructions()):
        op, o, i = f.instruction_id(k), f.instruction_output(k), f.instruction_input(k)
        if op == ca.OP_INPUT:
            val[o[0]], err[o[0]] = inputs[i[0]][i[1]], 0.0
            continue
        if op == ca.OP_OUTPUT:
            outs[o[0]][o[1]], bounds[o[0]][o[1]] = val[i[0]], err[i[0]]
            continue
        if op == ca.OP_CONST:
            val[o[0]], err[o[0]] = f.instruction_constant(k), 0.0
            continue
        x, ex = val[i[0]], err[i[0]]
        if op in (ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV):
            y, ey = val[i[1]], err[i[1]]
            if op == ca.OP_ADD:
                z = x + y
                e = ex + ey + U * abs(z)
            elif op == ca.OP_SUB:
                z = x - y
                e = ex + ey + U * abs(z)
            elif op == ca.OP_MUL:
                z = x * y
                e = abs(y) * ex + abs(x) * ey + U * abs(z)
            else:
                z = x / y
                e = (ex + abs(z) * ey) / abs(y) + U * abs(z)
        elif op == ca.OP_NEG:
            z, e = -x, ex
        elif op == ca.OP_TWICE:
            z, e = 2 * x, 2 * ex  # exact scaling
        elif op == ca.OP_SQ:
            z = x * x
            e = 2 * abs(x) * ex + U * abs(z)
        elif op == ca.OP_SIN:
            z = np.sin(x)
            e = ex + 2 * U * abs(z) + U
        elif op == ca.OP_COS:
            z = np.cos(x)
            e = ex + 2 * U * abs(z) + U
        elif op == ca.OP_ASSIGN:
            z, e = x, ex
        else:  # an operation these rules do not cover: no bound rather than a wrong one
            raise NotImplementedError(f"running_error: CasADi operation {op} in {f.name()}")
        val[o[0]], err[o[0]] = z, e
    # the replay is the function: the same operations in the same order, so the same doubles
    # (sin and cos aside, numpy's and CasADi's libm may differ in the last bit)
    for j, ref in enumerate(f.call([ca.DM(a) for a in inputs])):
        ref = np.asarray(ca.DM(ref).nonzeros())
        assert np.all(np.abs(ref - outs[j]) <= bounds[j] + 1e-300), (f.name(), j)
    dense = lambda j, nz: np.array(ca.DM(f.sparsity_out(j), nz).full())
    return [dense(j, v) for j, v in enumerate(outs)], [dense(j, b) for j, b in enumerate(bounds)]


def dot_bound(Y: np.ndarray, eY: np.ndarray, p: np.ndarray) -> np.ndarray:
    """A bound on the round-off of numpy's Y @ p (exact p, Y with entry bounds eY), per row:
    the entries' own, |eY| @ |p|, and the m-term sum's, gamma_m (|Y| @ |p|) (Higham, eq. 3.5)."""
    m = Y.shape[1]
    gamma = m * U / (1 - m * U)
    return eY @ np.abs(p) + gamma * (np.abs(Y) @ np.abs(p))
