"""Stage 3, linearize: input-output linearization of a control-affine system.

For ``x' = f(x) + g(x) u``, ``y = h(x)`` (CasADi SX), this module computes the Lie
derivatives ``L_f^k h_i`` (``ca.jtimes``, no Jacobian formed), the vector relative degree
``r`` (checked numerically at sample states, never assumed), the decoupling matrix

    A(x)[i, :] = L_g L_f^(r_i - 1) h_i(x),

``b(x)[i] = L_f^(r_i) h_i(x)``, and the linearizing feedback of seed 000 (eq. 11-12) /
seed 001 (eq. 5-6):

    u = alpha(x) + beta(x) v,  alpha = -A^+ b,  beta = A^+ (+ (I - A^+ A) H),
    z = T(x) = [h_1, L_f h_1, ..., L_f^(r_1 - 1) h_1, h_2, ...].

With more inputs than outputs ``A^+ = W^-1 A' (A W^-1 A')^-1`` is the W-weighted minimum-norm
inverse (seed 002, eq. 36-37) and ``H`` a null-space term.

A *preliminary feedback* ``u = N(x) w + d(x)`` may be given with the system (Isidori,
*Nonlinear Control Systems*, 1995, sec. 5.1: feedback equivalence).  For a mechanical system
``M(q) qdd + b(q, qd) = tau`` it takes ``N = M, d = b`` and leaves the double integrator
``x' = [qd; 0] + [0; I] w``: the same outputs, the same T(x), but Lie derivatives and A(x) free
of M^-1, which keeps the generated code small and well conditioned.  The engine itself knows
nothing about robots; :func:`mechanical_system` builds both forms.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Sequence

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from .model import RuntimeParameters

__all__ = ["AffineSystem", "Linearization", "LinearizationError", "lie_derivative",
           "linearize", "mechanical_system"]


class LinearizationError(ValueError):
    """The system has no well-defined vector relative degree, or A(x) is singular."""


def lie_derivative(h: ca.SX, f: ca.SX, x: ca.SX) -> ca.SX:
    """L_f h = (dh/dx) f, as a forward directional derivative."""
    return ca.jtimes(h, x, f)


@dataclass
class AffineSystem:
    """``x' = f(x) + g(x) w``, ``y = h(x)``, physical input ``u = N(x) w + d(x)``.

    Attributes
    ----------
    x : SX (n, 1)
        State.
    f : SX (n, 1)
        Drift vector field.
    g : SX (n, m)
        Input vector fields.
    h : SX (p, 1)
        Outputs.
    N : SX (m, m) or None
        Preliminary feedback gain; None = identity.
    d : SX (m, 1) or None
        Preliminary feedback offset; None = zero.
    weights : ndarray (m, m) or None
        W of the weighted inverse when m > p; None = identity.
    null : SX (m, 1) or None
        H of the null-space term (I - A^+ A) H; None = zero.
    closed_form : (T, A, b) of SX or None
        The same T(x), A(x), b(x) in a cheaper closed form that a model knows (for an arm:
        the recursive kinematics).  The engine still derives them by Lie derivatives,
        checks the closed form against them at every sample state, and then uses it.
    names : list of str
        State names, for messages.
    closed_x : SX or None
        The state symbol of `closed_form`, N, d and null when it is not `x` (the engine may
        then work in MX: a model with M(q)^-1 in its drift, whose Lie derivatives are only
        evaluated, never emitted).
    raw : bool
        The engine's f, g are the physical system (input u) and N, d only the closed form's
        preliminary feedback ``u = N w + d``: its A, b are checked as ``A_u N`` and
        ``b_u + A_u d`` of the engine's (Isidori 1995, sec. 5.1).
    params : mac.model.RuntimeParameters or None
        Runtime parameters that N and d hold (an arm's payload in M and the bias): the checks
        take them at the file's values; f, g, h and the closed form must not depend on them.
    """
    x: ca.SX
    f: ca.SX
    g: ca.SX
    h: ca.SX
    N: ca.SX | None = None
    d: ca.SX | None = None
    weights: np.ndarray | None = None
    null: ca.SX | None = None
    closed_form: tuple[ca.SX, ca.SX, ca.SX] | None = None
    names: Sequence[str] = field(default_factory=list)
    closed_x: ca.SX | None = None
    raw: bool = False
    params: "RuntimeParameters | None" = None

    @property
    def n(self) -> int:
        return int(self.x.numel())

    @property
    def m(self) -> int:
        return int(self.g.shape[1])

    @property
    def p(self) -> int:
        return int(self.h.numel())


@dataclass
class Linearization:
    """Result of :func:`linearize`.

    Attributes
    ----------
    system : AffineSystem
    r : list of int
        Relative degree of every output.
    A : SX (p, m)
        Decoupling matrix (in the w input of the system).
    b : SX (p, 1)
        L_f^r h.
    T : SX (sum(r), 1)
        Linearizing coordinates.
    alpha, beta : SX (m, 1), (m, p)
        The feedback in the physical input u (after N, d).
    condition : list of (ndarray, float)
        (sample state, condition number of A A') at every sample state.
    """
    system: AffineSystem
    r: list[int]
    A: ca.SX
    b: ca.SX
    T: ca.SX
    alpha: ca.SX
    beta: ca.SX
    condition: list[tuple[np.ndarray, float]]

    def function(self, name: str) -> ca.Function:
        """CasADi function of the state for 'A', 'b', 'T', 'alpha' or 'beta' (in the closed
        form's state where it has its own)."""
        x = self.system.closed_x if self.system.closed_x is not None else self.system.x
        return ca.Function(name, [x], [getattr(self, name)])

    def __call__(self, name: str, x: Sequence[float]) -> np.ndarray:
        return np.array(self.function(name)(np.asarray(x, dtype=float)).full())


def _weighted_inverse(A: ca.SX, W: np.ndarray | None) -> ca.SX:
    """A^+ = W^-1 A' (A W^-1 A')^-1; A^-1 when A is square (seed 002, eq. 36-37)."""
    p, m = A.shape
    if p == m:
        return ca.solve(A, type(A).eye(p))
    Wi = ca.DM(np.linalg.inv(W)) if W is not None else ca.DM.eye(m)
    WiAt = ca.mtimes(Wi, A.T)
    return ca.mtimes(WiAt, ca.solve(ca.mtimes(A, WiAt), type(A).eye(p)))


def _checked_closed_form(sys: AffineSystem, derived: tuple[ca.SX, ca.SX, ca.SX],
                         samples: Sequence[np.ndarray], rtol: float = 1e-9) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The model's closed form of (T, A, b), after checking it equals the Lie derivatives."""
    closed = tuple(ca.SX(e) for e in sys.closed_form)
    fe = ca.Function("engine", [sys.x], list(derived))
    xc = sys.closed_x if sys.closed_x is not None else sys.x
    m = sys.m
    N = ca.SX(sys.N) if sys.N is not None else ca.SX.eye(m)
    d = ca.SX(sys.d) if sys.d is not None else ca.SX.zeros(m)
    if sys.params is not None:  # the check at the file's values of the runtime parameters
        N, d = sys.params.fixed(N), sys.params.fixed(d)
    fc = ca.Function("closed_form", [xc], [*closed, N, d])
    compared, n = dict.fromkeys("TAb", 0), 0
    for s in samples:
        n += 1
        eng = [np.array(v.full()) for v in fe(s)]
        cl = [np.array(v.full()) for v in fc(s)]
        scales = [np.max(np.abs(e), initial=1.0) for e in eng]
        if sys.raw:  # the engine's A, b are in u = N w + d: y^(r) = b_u + A_u (N w + d)
            Ad = eng[1] @ cl[4]
            # the terms that cancel set the rounding level (large input maps, small outputs)
            scales = [scales[0], np.max(np.abs(eng[1]) @ np.abs(cl[3]), initial=1.0),
                      max(scales[2], np.max(np.abs(Ad), initial=1.0))]
            eng = [eng[0], eng[1] @ cl[3], eng[2] + Ad]
        for name, d, c, sc in zip("TAb", eng, cl[:3], scales):
            if d.shape == c.shape and not np.all(np.isfinite(d)):
                continue  # a sample on a singularity of the output map: nothing to compare
            if d.shape != c.shape or not np.allclose(c, d, rtol=rtol, atol=rtol * sc):
                raise LinearizationError(
                    f"the closed form of {name} differs from its Lie derivatives at state "
                    f"{np.array2string(s, precision=4)} (a model defect)")
            compared[name] += 1
    skipped = [name for name, k in compared.items() if not k]
    if n and skipped:
        # every sample skipped: the check checked nothing (an inductance of 5e-324 is 1 / 0)
        raise LinearizationError(
            f"no finite sample: the engine's {' and '.join(skipped)} were non-finite at all "
            f"{n} states of the closed-form check, which so checked nothing (a "
            "parameter that overflows or underflows: check the motors' and joints' numbers)")
    return closed  # type: ignore[return-value]


def linearize(sys: AffineSystem, samples: Sequence[Sequence[float]], *,
              rtol: float = 1e-9, max_condition: float = 1e10,
              warn: Callable[[str], None] | None = None) -> Linearization:
    """Input-output linearize `sys`, checking the relative degree at `samples`.

    Parameters
    ----------
    sys : AffineSystem
    samples : sequence of states, each shape (n,)
        Where the relative degree and the rank of A(x) are checked.
    rtol : float
        ``L_g L_f^k h_i`` counts as zero below ``rtol`` times the output's scale.
    max_condition : float
        Condition number of A(x) A(x)' above which a sample state is reported singular.
    warn : callable or None
        Receives one message per singular sample state (compile-time report).

    Returns
    -------
    Linearization

    Raises
    ------
    LinearizationError
        When an output has no relative degree <= n, when the relative degree differs between
        sample states, or when A(x) is singular at every sample state.
    """
    x, f, g, h = sys.x, sys.f, sys.g, sys.h
    samples = [np.asarray(s, dtype=float).reshape(-1) for s in samples]
    if not samples:
        raise ValueError("linearize needs at least one sample state")
    r: list[int] = []
    rows, bs, zs = [], [], []
    for i in range(sys.p):
        Lk = h[i]
        chain = []
        for k in range(1, sys.n + 1):
            chain.append(Lk)
            LgLk = ca.mtimes(ca.jacobian(Lk, x), g)  # L_g L_f^(k-1) h_i, shape (1, m)
            fn = ca.Function("LgLf", [x], [LgLk, Lk])
            vals = [fn(s) for s in samples]
            scale = max(1.0, max(float(np.max(np.abs(v[1].full()))) for v in vals))
            nz = [float(np.max(np.abs(v[0].full()))) > rtol * scale for v in vals]
            if any(nz):
                if not all(nz):
                    bad = samples[nz.index(False)]
                    raise LinearizationError(
                        f"output {i}: L_g L_f^{k - 1} h vanishes at state {np.array2string(bad, precision=4)} "
                        f"but not elsewhere: the relative degree is not defined there")
                r.append(k)
                rows.append(LgLk)
                bs.append(lie_derivative(Lk, f, x))
                zs.extend(chain)
                break
            Lk = lie_derivative(Lk, f, x)
        else:
            raise LinearizationError(f"output {i} has no relative degree: L_g L_f^k h_{i} = 0 "
                                     f"for k < {sys.n} at every sample state")
    A = ca.vertcat(*rows)
    b = ca.vertcat(*bs)
    T = ca.vertcat(*zs)
    if sys.closed_form is not None:
        T, A, b = _checked_closed_form(sys, (T, A, b), samples)
        x = sys.closed_x if sys.closed_x is not None else x
    elif sys.raw or sys.closed_x is not None:
        raise ValueError("raw and closed_x describe a closed form: give closed_form too")
    if sys.p > sys.m:
        raise LinearizationError(f"{sys.p} outputs but only {sys.m} inputs: A(x) cannot have full row rank")
    fA = ca.Function("A", [x], [A])
    condition = []
    for s in samples:
        As = np.array(fA(s).full())
        sv = np.linalg.svd(As, compute_uv=False)
        cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf
        condition.append((s, cond))
        if cond > max_condition and warn is not None:
            warn(f"A(x) is singular (condition number {cond:.3g}) at state "
                 f"{np.array2string(s, precision=4, max_line_width=200)}")
    if all(c > max_condition for _, c in condition):
        raise LinearizationError("A(x) is singular at every sample state: the outputs cannot be decoupled")
    Ap = _weighted_inverse(A, sys.weights)
    alpha_w = -ca.mtimes(Ap, b)  # (000, eq. 11)
    beta_w = Ap                  # (000, eq. 12)
    eye, zeros = type(A).eye, type(A).zeros
    if sys.null is not None:
        alpha_w = alpha_w + ca.mtimes(eye(sys.m) - ca.mtimes(Ap, A), sys.null)
    N = sys.N if sys.N is not None else eye(sys.m)
    d = sys.d if sys.d is not None else zeros(sys.m)
    alpha = ca.mtimes(N, alpha_w) + d
    beta = ca.mtimes(N, beta_w)
    return Linearization(system=sys, r=r, A=A, b=b, T=T, alpha=alpha,
                         beta=beta, condition=condition)


def mechanical_system(q: ca.SX, qd: ca.SX, M: ca.SX, bias: ca.SX, y: ca.SX, *,
                      preliminary: bool = True, Jy: ca.SX | None = None,
                      Jy_drift: ca.SX | None = None, ydot: ca.SX | None = None, **kw) -> AffineSystem:
    """The state equations of ``M(q) qdd + bias(q, qd) = tau`` with output y(q) (seed 001, eq. 3-4).

    Parameters
    ----------
    q, qd : SX (n, 1)
    M : SX (n, n)
    bias : SX (n, 1)
        C(q, qd) qd + G(q).
    y : SX (p, 1)
    preliminary : bool
        True: ``x' = [qd; 0] + [0; I] w`` with ``tau = M w + bias`` (the form the compiler
        emits).  False: the textbook form ``f = [qd; -M^-1 bias]``, ``g = [0; M^-1]`` with
        symbolic inverses (for cross-checks only: large and less accurate).
    Jy, Jy_drift : SX (p, n), (p, 1) or None
        dy/dq and dJy/dt qd in a closed form (preliminary form only): then
        T = [y_i, (Jy qd)_i, ...], A = Jy, b = Jy_drift, checked by the engine.
    ydot : SX (p, 1) or None
        Jy qd in a cheaper closed form, for T.
    **kw
        Passed to :class:`AffineSystem` (weights, null, names).
    """
    n = int(q.numel())
    x = ca.vertcat(q, qd)
    if preliminary:
        if Jy is not None and Jy_drift is not None:
            # r = 2 for every output: z = [y_1, y_1', y_2, y_2', ...] (001, eq. 7)
            T = ca.vec(ca.horzcat(y, ca.mtimes(Jy, qd) if ydot is None else ydot).T)
            kw["closed_form"] = (T, Jy, Jy_drift)
        return AffineSystem(x=x, f=ca.vertcat(qd, ca.SX.zeros(n)),
                            g=ca.vertcat(ca.SX.zeros(n, n), ca.SX.eye(n)), h=y, N=M, d=bias, **kw)
    Minv = ca.solve(M, ca.SX.eye(n))
    return AffineSystem(x=x, f=ca.vertcat(qd, -ca.mtimes(Minv, bias)),
                        g=ca.vertcat(ca.SX.zeros(n, n), Minv), h=y, **kw)
