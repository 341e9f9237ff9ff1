"""Closed forms for the laws of relative degree above 2: time derivatives along the joint jet.

A law whose input acts through more integrators than the rigid arm's (a motor's current, an
elastic joint's spring) needs the outputs' and the inverse dynamics' higher time derivatives.
Differentiating Lie derivatives through M(q)^-1 grows the expressions without bound; instead
every quantity here is a function of the *joint jet* (q, q', q'', ..., q^(k)), and

    d/dt f(q, q', ..., q^(k)) = sum_j (df/dq^(j)) q^(j+1)

is one forward directional derivative (``ca.jtimes``) of the recursive kinematics or of the
Newton-Euler recursion: the "derivatives of the Newton-Euler recursion" of issue 11.  The jet
itself comes from the measured state by the model's own equations (one LDL' factorization of
M per arm).  The engine (:mod:`mac.linearize`, on the raw system with M^-1 in its drift)
checks the result at sample states at every compile.
"""
from __future__ import annotations

from typing import Sequence

import casadi as ca
import numpy as np

from ..describe import System
from ..errors import DescribeError
from ..linearize import AffineSystem, Linearization, linearize
from ..model import Model, rnea

__all__ = ["block_solve", "flexible_constants", "flexible_jet", "engine_checked", "state_names", "inverse_dynamics", "jet_derivative", "motor_arrays",
           "output_jet", "spd_solve", "trig_rates"]


def jet_derivative(expr: ca.SX, jet: Sequence[ca.SX], rates: Sequence[ca.SX]) -> ca.SX:
    """d/dt of `expr`, a function of the symbols `jet`, where d/dt jet[k] = rates[k]."""
    return ca.jtimes(expr, ca.vertcat(*jet), ca.vertcat(*rates))


def spd_solve(M: ca.SX, B: ca.SX) -> ca.SX:
    """M^-1 B for a symmetric positive definite M (SX), by an unrolled LDL' factorization.

    No pivoting: a mass matrix is positive definite, so LDL' is stable (Golub & Van Loan,
    sec. 4.1-4.2).  About n^3 / 6 multiplications and n divisions."""
    n = int(M.shape[0])
    L = [[None] * n for _ in range(n)]
    Di = [None] * n  # 1 / d_j
    D = [None] * n
    for j in range(n):
        dj = M[j, j] - sum((L[j][k] * L[j][k] * D[k] for k in range(j)), ca.SX(0))
        D[j], Di[j] = dj, 1 / dj
        for i in range(j + 1, n):
            L[i][j] = (M[i, j] - sum((L[i][k] * L[j][k] * D[k] for k in range(j)), ca.SX(0))) * Di[j]
    cols = []
    for c in range(int(B.shape[1])):
        y = [None] * n
        for i in range(n):
            y[i] = B[i, c] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))
        x = [None] * n
        for i in reversed(range(n)):
            x[i] = y[i] * Di[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
        cols.append(ca.vertcat(*x))
    return ca.horzcat(*cols)


def trig_rates(cs: ca.SX, qd: ca.SX) -> ca.SX:
    """d/dt [cos q; sin q] = [-sin q * qd; cos q * qd] in the symbols cs = [cos q; sin q]."""
    n = int(qd.numel())
    return ca.vertcat(-cs[n:] * qd, cs[:n] * qd)


def inverse_dynamics(system: System, model: Model, q, qd, qdd, cs=None) -> ca.SX:
    """The links' Newton-Euler torques of every arm, stacked (SX (nq,)); `cs` = [cos q; sin q]
    of the stacked q if given (as :func:`mac.model.rnea`)."""
    n = model.nq
    out = []
    for a in system.arms:
        sl = model.arm_slice(a.name)
        idx = list(range(sl.start, sl.stop))
        c = None if cs is None else ca.vertcat(cs[idx], cs[[n + i for i in idx]])
        out.append(rnea(a, q[sl], qd[sl], qdd[sl], system.gravity, cs=c))
    return ca.vertcat(*out)


def block_solve(model: Model, system: System, M: ca.SX, rhs: ca.SX) -> ca.SX:
    """M^-1 rhs for the stacked, block-diagonal M of the arms (one LDL' per arm)."""
    out = []
    for a in system.arms:
        sl = model.arm_slice(a.name)
        out.append(spd_solve(M[sl, sl], rhs[sl]))
    return ca.vertcat(*out)


def output_jet(model: Model, order: int, jet: Sequence[ca.SX]) -> list[ca.SX]:
    """[y, y', ..., y^(order - 1)] and y^(order) at q^(order) = 0, as functions of
    ``jet = [q, qd, q'', ..., q^(order - 1)]`` (symbols; q, qd the model's; the last
    entry's own rate, q^(order), is taken as 0).

    y' = Jy qd and y'' = Jy q'' + dJy/dt qd come from the recursive kinematics; every higher
    derivative is one directional derivative along the jet."""
    s = model.sym
    out = [s.y, s.ydot]
    y2 = ca.mtimes(s.Jy, jet[2]) + s.Jy_drift
    out.append(y2)
    for k in range(3, order + 1):
        # y^(k) = d/dt y^(k-1)(q, .., q^(k-1)); q^(k) is the next jet entry, 0 for the last
        top = jet[k] if k < order else ca.SX.zeros(model.nq)
        out.append(jet_derivative(out[-1], jet[:k], list(jet[1:k]) + [top]))
    return out


def state_names(n: int, parts: Sequence[str]) -> list[str]:
    """``part[i]`` for every part of x in order, i < n: ``state_names(2, ("q", "qd"))`` is
    ``["q[0]", "q[1]", "qd[0]", "qd[1]"]``."""
    return [f"{p}[{i}]" for p in parts for i in range(n)]


def motor_arrays(system: System) -> dict[str, np.ndarray]:
    """The arms' motor constants stacked per joint (file order); absent ones are None."""
    keys = ("gear", "rotor_inertia", "viscous", "torque_constant", "back_emf", "resistance", "inductance")
    out: dict[str, np.ndarray] = {}
    for k in keys:
        vals = [getattr(a.motors, k) if a.motors is not None else None for a in system.arms]
        if k == "viscous":
            vals = [np.zeros(a.nq) if v is None else v for v, a in zip(vals, system.arms)]
        out[k] = None if any(v is None for v in vals) else np.concatenate([np.asarray(v, float) for v in vals])
    return out


def engine_checked(model: Model, x: ca.SX, T: ca.SX, A: ca.SX, b: ca.SX, U: ca.SX, w: ca.SX,
                   aux: ca.SX | None, aux_val: ca.SX | None, xs: ca.MX, f: ca.MX, g: ca.MX,
                   samples: Sequence[np.ndarray], warn=None, h: ca.MX | None = None) -> Linearization:
    """Linearize the raw system ``xs' = f + g u``, y = y(q) (MX: M^-1 in f is evaluated, never
    emitted) and check the closed form (T, A, b in x; u = U(x, w), affine in w) against it at
    `samples`: the engine's A_u N = A and b_u + A_u d = b with N = dU/dw, d = U(x, 0).  The
    outputs are `h` (MX in xs), by default the model's y(q)."""
    Ux = ca.substitute(U, aux, aux_val) if aux is not None else U
    N = ca.jacobian(Ux, w)
    d = ca.substitute(Ux, w, ca.SX.zeros(w.numel()))
    if h is None:
        h = model.functions["output"](xs[:model.nq])
    aff = AffineSystem(x=xs, f=f, g=g, h=h, N=N, d=d, closed_form=(T, A, b), closed_x=x, raw=True)
    return linearize(aff, samples, warn=warn)


# -- what every law of flexible joints (004) shares

def flexible_constants(system: System) -> tuple[np.ndarray, np.ndarray]:
    """K (spring stiffness) and Jr = G^2 Jm (reflected rotor inertia), stacked per joint."""
    where = system.path or "<memory>"
    m = motor_arrays(system)
    if any(a.joint_stiffness is None for a in system.arms):
        raise DescribeError(where, "arms[].joint_stiffness", "expected every arm's joints flexible or none")
    if m["gear"] is None or m["rotor_inertia"] is None:
        raise DescribeError(where, "arms[].motors", "flexible joints need every arm's motors with gear and "
                                                    "rotor_inertia")
    for a in system.arms:
        if any(j.armature for j in a.joints):
            raise DescribeError(where, "arms[].armature", f"arm '{a.name}' has an armature: with flexible joints "
                                "the rotor is the motors' separate inertia G^2 Jm")
    K = np.concatenate([np.asarray(a.joint_stiffness, float) for a in system.arms])
    return K, m["gear"] ** 2 * m["rotor_inertia"]


def flexible_jet(system: System, model: Model, K: np.ndarray, theta: ca.SX, theta_d: ca.SX,
                 tau: ca.SX, a: ca.SX) -> tuple[ca.SX, ca.SX]:
    """qdd and q''' of the links from the state (004, eq. 1 and its derivative); `tau` is the
    links' inverse dynamics in (q, qd, a)."""
    s = model.sym
    qdd = block_solve(model, system, s.M, K * (theta - s.q) - s.bias)
    D1 = ca.substitute(jet_derivative(tau, [s.q, s.qd, a], [s.qd, a, ca.SX.zeros(model.nq)]), a, qdd)
    q3 = block_solve(model, system, s.M, K * (theta_d - s.qd) - D1)
    return qdd, q3
