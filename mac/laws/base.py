"""What every control law produces: the feedback in the measured state, ready to emit."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import casadi as ca
import numpy as np

from ..describe import System
from ..linearize import Linearization
from ..model import Solve, joint_bounds

__all__ = ["Blocks", "ControlLaw", "DirectLaw", "LQTable", "cut_at", "sample_states"]


def sample_states(system: System, n: int = 24, seed: int = 0) -> list[np.ndarray]:
    """Random states x = [q, qd] within the joint limits (where finite) for compile-time checks."""
    rng = np.random.default_rng(seed)
    lo, hi = joint_bounds(system)
    return [np.concatenate([rng.uniform(lo, hi), rng.uniform(-1, 1, len(lo))]) for _ in range(n)]


@dataclass(frozen=True)
class LQTable:
    """An LQ gain table a law adds beside its channels' (a loop of its own on the PD-closed
    chain of `r` integrators, e.g. 001's optimal coordinator, eq. 30-31): the compiler designs
    it like the channels (:func:`mac.design.design_channel` with the system's poles and ``lq``
    as the problem: A, B of the PD-closed chain, Q = diag(q, q_rate, ..), R = r, the horizon),
    the emitter writes its C table, which the law's runtime part reads.

    Attributes
    ----------
    name : str
        Its C prefix: ``MAC_<NAME>_N``, ``_T``, ``_TW``, ``_INVL`` (rows, horizon in s, log-grid
        warp in s, 1 / log1p(T / TW)) and the array ``mac_<name>_k`` (N x r gains, rows in time).
    lq : mapping or None
        ``{q, r, horizon[, q_rate]}`` as ``controller.lq``; None: off (one row of zeros).
    r : int
        The relative degree of the channels it acts on (the gain row's width).
    switch : bool
        Also ``MAC_<NAME>_ON`` (1 with a design, 0 off), for a runtime that skips it when off.
    doc : str
        The C comment before its array (lines joined by newlines; empty: none, the comment
        before it describes it).
    """
    name: str
    lq: Mapping[str, Any] | None
    r: int = 2
    switch: bool = False
    doc: str = ""


@dataclass
class ControlLaw:
    """The feedback in the measured joint state (q, qd) of every arm, ready to emit.

    ``A(x) w = v - b(x)`` decides the generalized acceleration w (NW), the input map
    ``tau = U(x, w)`` (affine in w) the torques (NU), ``z = T(x)`` the linearizing coordinates,
    so that ``tau = alpha(x) + beta(x) v`` (001, eq. 5-6; 000, eq. 11-12).

    Attributes
    ----------
    q, qd : SX (nq,)
    A, b, z : SX
    linearization : Linearization
        The engine's result (in its own state variables).
    U : SX (NU,)
        The input map in (q, qd, w[, aux][, blocks.x, blocks.K_sym, blocks.P_sym]): for an arm
        one Newton-Euler pass with qdd = w (the engine's preliminary feedback M w + C qd + G
        without forming M), for a closed chain the load distribution of seed 000 eq. 12.
    w : SX (NW,)
        The symbol of the generalized acceleration in U.
    H : SX (NW,) or None
        Null-space term of a redundant A: w = A^+ (v - b) + (I - A^+ A) H (000, eq. 12).
    AH : SX (NY,) or None
        A H in a cheaper closed form where the law has one (a redundant arm's damping
        H = -c qd: A H = -c ydot, which lin computes for z anyway); None: A H as a product.
        lin gives b + A H in place of b, so that the runtime's w = A^+ (v - b - A H) + H
        needs no product of its own.
    aux, aux_val : SX or None
        Symbols in U for values the linearization computes once (cos and sin of q; for a
        closed chain also each arm's commanded internal contact wrench), and those values.
    blocks : Blocks or None
        Square systems the runtime solves numerically between lin and u (closed chain).
    A_inv, A_cond : SX (NW, NY), (1,) or None
        A^-1 in closed form (closed chain: blockdiag(I, E(e))) and a conditioning estimate of
        A; the runtime multiplies by A^-1 instead of factoring A, unless the estimate is
        below the singular threshold, where it damps A as after an LU.
    solve_cond : SX (1,) or None
        The least reciprocal condition number of the systems lin and U solve in closed form
        (a flexible chain's arm Jacobians and grasp maps; :func:`mac.laws.constrained.rcond`
        each): the runtime's conditioning is the least of it and A's, and a tick below the
        singular threshold is flagged SINGULAR (the torque is the law's all the same).
    xe : SX (NXE,) or None
        The measured state beyond (q, qd): x = [q, qd, xe] (motor currents; motor angles and
        rates); lin and U take it after qd.
    state_names : list of str or None
        Names of x's entries (default ``q[i]``, ``qd[i]``).
    state_doc, input_doc, output_doc : str or None
        What x, u and y are, with units, for the generated header (defaults: the rigid
        torque-driven law's).
    angles : ndarray (NY,) of int or None
        1 where an output is an angle (errors wrapped); None: the task's layout.
    meas : SX (NMEAS,) or None
        The sensor values the step reads (``meas``); lin takes them after xe.
    wrench : SX (NMEAS,) or None
        The sensors' values under the controller's own contact model, in (q, qd): replaces a
        non-finite measurement, and is the meas of ``feedback_x``.
    contact : SX (NF,) or None
        Per force output, 1 while its sensor reads contact (lin's last result; status
        NO_CONTACT where one is 0).
    meas_doc : str or None
        What meas holds, for the generated header.
    meas_groups, meas_max : tuple or None
        The sizes of meas's groups, each replaced as a whole by ``wrench``'s where a value is
        non-finite or implausible, and each value's plausible range |v| <= meas_max; None: 6
        per wrist sensor, the ranges of ``sensors[]`` (``csrc/mac_meas.inc``), else
        ``csrc/mac_meas_groups.inc`` reads them.
    integral_rows : list of int
        Outputs with integral action, in order (``controller.force_integral``: the force
        outputs; ``controller.lq.integral``: every output, :meth:`mac.laws.protocol.Law.build`):
        their gains are the channel of one degree more, on [int(e), e, ..., e^(r-1)]; the
        runtime (csrc/mac_force_integral.inc) sums each error over ``controller.period``.
    coupled : bool
        The arms' outputs depend on each other's joints (a surface one arm holds and another
        touches): A is one block, not one per arm.
    row_scale : ndarray (NY,) or None
        A and b are the linearization's with row i times row_scale[i] (the runtime multiplies
        v alike): force outputs in N with a stiffness of 1e4 N/m would otherwise make A's
        rows differ by 1e4 and its conditioning estimate useless in float.
    follow : ndarray (NV,) of int or None
        Leader/follower (001, eq. 24-31): per channel of A, -1 for a leader's output (its
        reference is a row of ``ref``, in order), -2 for a follower's force output (its
        target the constant offset, in N: Fig. 3 loop 2), else the channel of the leader's
        output it follows: target y_leader + offset, rate y_leader', acceleration the leader's v.
    offset : ndarray (NV,) or None
        The constant d of each follower channel (0 on the leader's).
    follow_plan : bool
        Leader/follower with ``follower: plan`` (001 Fig. 3): a follower channel's target is
        the leader channel's reference row plus the offset (its rate and acceleration the
        reference's), with the coordinator on the measured relative error and the corrector
        (loop 3) on the follower's own error.
    lq_tables : list of LQTable
        The law's LQ tables beside the channels' (designed by the compiler, emitted in order
        after the channels' arrays; the leader/follower's coordinator and corrector).
    """
    q: ca.SX
    qd: ca.SX
    A: ca.SX
    b: ca.SX
    z: ca.SX
    linearization: Linearization
    U: ca.SX
    w: ca.SX
    H: ca.SX | None = None
    aux: ca.SX | None = None
    aux_val: ca.SX | None = None
    blocks: "Blocks | None" = None
    A_inv: ca.SX | None = None
    A_cond: ca.SX | None = None
    solve_cond: ca.SX | None = None
    xe: ca.SX | None = None
    state_names: list[str] | None = None
    state_doc: str | None = None
    input_doc: str | None = None
    output_doc: str | None = None
    angles: np.ndarray | None = None
    meas: ca.SX | None = None
    wrench: ca.SX | None = None
    contact: ca.SX | None = None
    meas_doc: str | None = None
    meas_groups: tuple[int, ...] | None = None
    meas_max: tuple[float, ...] | None = None
    row_scale: np.ndarray | None = None
    coupled: bool = False
    integral_rows: list = field(default_factory=list)
    AH: ca.SX | None = None
    follow: np.ndarray | None = None
    offset: np.ndarray | None = None
    follow_plan: bool = False
    lq_tables: list[LQTable] = field(default_factory=list)

    @property
    def nv(self) -> int:
        """Channels of the linear system (rows of A): NY, or both arms' for leader_follower."""
        return int(self.A.shape[0])

    @property
    def ny(self) -> int:
        """The outputs the references drive: every channel, or the leader's (``follow``)."""
        return self.nv if self.follow is None else int(np.sum(self.follow == -1))

    @property
    def nmeas(self) -> int:
        return 0 if self.meas is None else int(self.meas.numel())

    @property
    def nxe(self) -> int:
        return 0 if self.xe is None else int(self.xe.numel())

    #: the tick of an exact linearization (a file of csrc/; :meth:`mac.laws.protocol.Law.runtime`)
    runtime_base = "mac_linearizing.inc"

    @property
    def runtime_parts(self) -> tuple[str, ...]:
        """The shared parts of the C runtime (files of csrc/) that fill the tick's slots for
        what this law has: a state beyond (q, qd), sensor values, contact flags, force integrals."""
        meas = "mac_meas.inc" if self.meas_groups is None else "mac_meas_groups.inc"
        return ((("mac_xe.inc",) if self.nxe else ()) + ((meas,) if self.nmeas else ())
                + (("mac_contact.inc",) if self.contact is not None and int(self.contact.numel()) else ())
                + (("mac_force_integral.inc",) if self.integral_rows else ()))


@dataclass
class Blocks:
    """``K_j x_j = P_j w + c_j`` for j < NBLK, each k x k, solved by the runtime's LU after w
    and before u (for a closed chain each arm's ``(P J_i) theta_i'' = PX_i w + acc0_i``).

    Attributes
    ----------
    K, P, c : lists of SX (k, k), (k, k), (k, 1)
        Their values in (q, qd), computed by lin.
    x, K_sym, P_sym : SX (NBLK k,), (NBLK k k,), (NBLK k k,)
        The symbols of the solutions and of the (column-major, stacked) matrices in U.
    spd : tuple of bool
        Per block, True where K_j is symmetric positive (semi)definite by construction (a
        redundant arm's J J'): the runtime factors it by LDL' without pivoting, about half
        the LU's operations; empty: every block by LU.
    """
    K: list
    P: list
    c: list
    x: ca.SX
    K_sym: ca.SX
    P_sym: ca.SX
    spd: tuple = ()

    @property
    def k(self) -> int:
        return int(self.K[0].shape[0])

    def __len__(self) -> int:
        return len(self.K)


@dataclass
class DirectLaw:
    """A law that is not an exact linearization (002's variable structure, 003's adaptive
    sliding mode): the input straight from the measured state, the references, the sensors
    and the controller's persistent state, ``(u, state') = law(x, ref, meas, state)``.

    The runtime keeps what every law has: finite checks, the held input and status bits, the
    torque limits, and the persistent state, committed only after a fresh, finite tick (a
    fault keeps the last good state and sets HELD).

    Attributes
    ----------
    x, ref, meas, state : SX (NX,), (NY (RMAX + 1),), (NMEAS,), (NS,)
        The inputs: ref row-major as the C API takes it (row i = y_i, y_i', .., y_i^(RMAX)).
    u, state_next : SX (NU,), (NS,)
        The input and the state after this tick.
    z : SX (NZ,)
        The measured coordinates per output, r_i entries each (``transform``), in x.
    relative_degree : tuple of int (NY,)
    state0 : ndarray (NS,)
        The state ``init`` / ``reset`` starts from.
    state_doc : str
        What the persistent state holds, with units, for the header.
    diagnostics : dict of str to SX
        Values the Python reference reports per tick (switching functions, errors), in the
        same inputs.
    meas_doc, output_doc : str
    cond : SX (1,)
        A conditioning estimate of the systems the law solves (status SINGULAR below the
        singular threshold).
    state_names : list of str or None
        Names of x's entries (default ``q[i]``, ``qd[i]``: x = [q, qd]).
    x_doc : str or None
        What x is, with units, for the generated header (default: x = [q, qd]).
    t : SX (1,) or None
        The time (s) the law depends on (002 with a moving surface Phi(p, t)): the generated
        law takes it as a fifth input, the tick's t of ``step_x``; None: the law has no t.
    solves : list of mac.model.Solve and mac.model.Product
        The systems the law solves, each through one symbolic inverse, and the matrix
        products it forms (:func:`mac.model.numeric_solves`): :meth:`law_function` can do
        them at run time instead (issue 28).
    """
    x: ca.SX
    ref: ca.SX
    meas: ca.SX
    state: ca.SX
    u: ca.SX
    state_next: ca.SX
    z: ca.SX
    relative_degree: tuple
    state0: np.ndarray
    state_doc: str
    meas_doc: str
    output_doc: str
    cond: ca.SX = field(default_factory=lambda: ca.SX(1.0))
    diagnostics: dict = field(default_factory=dict)
    state_names: list[str] | None = None
    x_doc: str | None = None
    t: ca.SX | None = None
    solves: list = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.t is not None:  # the tick hands the law its time (csrc/mac_direct_time.inc)
            self.runtime_parts = ("mac_direct_time.inc",)

    def inputs(self) -> list:
        """The law's inputs: x, ref, meas, state, and t where the law depends on the time."""
        return [self.x, self.ref, self.meas, self.state] + ([] if self.t is None else [self.t])

    def input_names(self) -> list[str]:
        return ["x", "ref", "meas", "state"] + ([] if self.t is None else ["t"])

    def start_time(self) -> list:
        """t = 0 as the law's last input, or nothing for a law without time."""
        return [] if self.t is None else [0.0]

    @property
    def ny(self) -> int:
        return len(self.relative_degree)

    @property
    def nu(self) -> int:
        return int(self.u.numel())

    @property
    def ns(self) -> int:
        return int(self.state.numel())

    @property
    def nmeas(self) -> int:
        return int(self.meas.numel())

    @property
    def rmax(self) -> int:
        return max(self.relative_degree)

    #: the direct law's tick (a file of csrc/; :meth:`mac.laws.protocol.Law.runtime`); no slots
    runtime_base = "mac_direct.inc"
    runtime_parts = ()  # (a class attribute, not a field)

    #: the smallest system solved numerically (:meth:`law_function`): a 3 x 3 system's symbolic
    #: inverse is smaller than the QR code and the stages (two planar arms, float, Cortex-M4F,
    #: -Os: 13,313 B symbolic, 17,135 B numeric), a 6 x 6 one's is not (two PUMA 560: 86,688 B
    #: symbolic, 70,724 B numeric; docs/firmware.md)
    NUMERIC_MIN = 6

    def law_function(self, name: str, numeric: bool | None = None) -> ca.Function:
        """``name(x, ref, meas, state[, t]) -> (u, state_next, cond)``, the function emitted.

        With `numeric` (None: where the largest system has :attr:`NUMERIC_MIN` rows or more)
        and :attr:`solves`, the expression graph is cut at each recorded inverse and product
        (:class:`mac.model.Solve`, :class:`mac.model.Product`): the inverses are formed
        numerically in the generated code (CasADi's Householder QR, ``casadi_qr``: loops of
        a fixed size, work in the caller's struct; a singular system gives huge or non-finite
        values: the law's cond, the rcond of the same inverses, reads below the singular
        threshold (status SINGULAR), a non-finite value is held with NONFINITE_INTERNAL, as
        with the symbolic elimination) and the products by loops (``casadi_mtimes``); the
        rest is SX in stages, each computed once (:func:`staged`).  Checked against the
        symbolic function at sample inputs."""
        ins, names = self.inputs(), self.input_names()
        outs = [ca.densify(e) for e in (self.u, self.state_next, self.cond)]
        symbolic = ca.Function(name, ins, ca.cse(outs), names, ["u", "state_next", "cond"])
        if numeric is None:
            numeric = max((int(r.A.shape[0]) for r in self.solves if isinstance(r, Solve)),
                          default=0) >= self.NUMERIC_MIN
        if not numeric or not self.solves:
            return symbolic
        # the law's own operations: those in its inputs (the build's checks at the start pose
        # solve in other symbols too)
        known = {e.element_hash() for v in ins for e in ca.symvar(v)}
        ops = [r for r in self.solves
               if all(e.element_hash() in known for a in _operands(r) for e in ca.symvar(a))]
        law = staged(name, ins, names, outs, ops, ["u", "state_next", "cond"])
        _check_cut(symbolic, law)
        return law

    def function(self) -> ca.Function:
        """``law(x, ref, meas, state) -> (u, state_next, *diagnostics)`` as a CasADi Function."""
        names = list(self.diagnostics)
        return ca.Function("law", self.inputs(),
                           [self.u, self.state_next, *[self.diagnostics[k] for k in names]],
                           self.input_names(), ["u", "state_next", *names])


def _operands(op) -> list[ca.SX]:
    """The SX operands of a recorded :class:`mac.model.Solve` (A) or :class:`mac.model.Product` (L, R)."""
    return [op.A] if hasattr(op, "A") else [op.L, op.R]


def _worth_a_loop(L: ca.SX, R: ca.SX) -> bool:
    """Whether L R costs more SX instructions unrolled (its constant entries kept: a product
    with identity or zero blocks is cheap) than twice the entries its operands and result
    take to hand to a loop and back, and is not a matrix-vector product.  The factor and the
    vector rule are measured: two PUMA 560 sliding, float, -Os, 73,318 B with every recorded
    product in a loop, 71,050 B with the factor 2 (the J_theta products stay unrolled), 70,724 B
    with the vectors too (issue 28)."""
    def held(M: ca.SX) -> ca.SX:
        M = ca.densify(M)
        out = ca.SX.sym("m", *M.shape)
        return ca.SX(ca.reshape(ca.vertcat(*[M.nz[i] if M.nz[i].is_constant() else out.nz[i]
                                           for i in range(M.nnz())]), *M.shape))
    if R.shape[1] == 1:  # a matrix times a vector: its loop's call and copies cost as much
        return False
    Lh, Rh = held(L), held(R)
    n = ca.Function("p", ca.symvar(Lh) + ca.symvar(Rh), [ca.densify(ca.mtimes(Lh, Rh))]).n_instructions()
    return n > 2 * int(L.numel() + R.numel() + L.shape[0] * R.shape[1])


def staged(name: str, ins: list[ca.SX], names: list[str], outs: list[ca.SX], ops: list,
           out_names: list[str]) -> ca.Function:
    """``name(ins) -> outs`` (MX; inputs `names`, outputs `out_names`; `outs` dense SX) with
    each of `ops` (:class:`mac.model.Solve`, :class:`mac.model.Product`, in the order made)
    done at run time: the inverse by
    ``casadi_qr``, the product by ``casadi_mtimes``.  The SX between them is split in stages
    (stage s: what needs the operations of stage s - 1 and before), every instruction in the
    first stage whose inputs it has; a stage hands the values later ones use forward (one
    vector), so nothing is computed twice."""
    ops = [op for op in ops if hasattr(op, "inv") or _worth_a_loop(op.L, op.R)]
    res = [op.inv if hasattr(op, "inv") else op.X for op in ops]
    while True:  # an operation whose operands come out of itself or a later one stays SX
        Z = [ca.SX.sym(f"r{j}", *r.shape) for j, r in enumerate(res)]
        args = [ca.densify(a) for op in ops for a in _operands(op)]
        es = ca.cse(outs + args + [ca.densify(r) for r in res])
        cut = cut_at(ins, es[:len(outs) + len(args)], es[len(outs) + len(args):], Z)
        outs_c, k, args_c = cut[:len(outs)], 0, []
        for op in ops:
            n = len(_operands(op))
            args_c.append(cut[len(outs) + k:len(outs) + k + n])
            k += n
        bad = [j for j, a in enumerate(args_c) if any(ca.depends_on(e, z) for e in a for z in Z[j:])]
        if not bad:
            break
        ops, res = [o for j, o in enumerate(ops) if j != bad[0]], [r for j, r in enumerate(res) if j != bad[0]]
    # the operations the outputs need, and the stage each one's result is there (its level + 1)
    used = [False] * len(ops)
    for j in reversed(range(len(ops))):
        used[j] = any(ca.depends_on(e, Z[j]) for e in outs_c) or any(
            used[i] and ca.depends_on(e, Z[j]) for i in range(j + 1, len(ops)) for e in args_c[i])
    level: dict[int, int] = {}
    for j in range(len(ops)):
        if used[j]:
            level[j] = max((level[i] + 1 for i in level if any(ca.depends_on(e, Z[i]) for e in args_c[j])),
                           default=0)
    js = sorted(level)
    last = max((level[j] + 1 for j in js), default=0)
    Zu = [Z[j] for j in js]
    flat = outs_c + [a for j in js for a in args_c[j]]
    at_stage = [last] * len(outs_c) + [level[j] for j in js for _ in args_c[j]]
    G = ca.Function("g", ins + Zu, flat, {"live_variables": False})
    n_in = len(ins)
    stage: dict[int, int] = {}   # work slot -> the stage that computes it (ins and constants: any)
    value: dict[int, ca.SX] = {}  # work slot -> its SX within its stage
    carry: dict[int, ca.SX] = {}  # work slot -> the symbol a later stage reads it by
    carried: list[list[int]] = [[] for _ in range(last + 1)]
    computed: set[int] = set()  # slots an operation computes (not an input, not a constant)
    out_entries: list[list[ca.SX]] = [[ca.SX(0)] * int(e.numel()) for e in flat]

    def read(a: int, s: int) -> ca.SX:
        if a not in computed or stage[a] == s:
            return value[a]
        if a not in carry:
            carry[a] = ca.SX.sym(f"c{a}")
            carried[stage[a]].append(a)
        return carry[a]

    for k in range(G.n_instructions()):
        op, a, o = G.instruction_id(k), G.instruction_input(k), G.instruction_output(k)
        if op == ca.OP_INPUT:
            value[o[0]] = (ins[a[0]] if a[0] < n_in else Zu[a[0] - n_in]).nz[a[1]]
            if a[0] >= n_in:
                stage[o[0]] = level[js[a[0] - n_in]] + 1
        elif op == ca.OP_CONST:
            value[o[0]] = ca.SX(G.instruction_constant(k))
        elif op == ca.OP_OUTPUT:
            out_entries[o[0]][o[1]] = read(a[0], at_stage[o[0]])
        else:
            s = max((stage[i] for i in a if i in stage), default=0)
            stage[o[0]] = s
            computed.add(o[0])
            x = [read(i, s) for i in a]
            value[o[0]] = ca.SX.unary(op, x[0]) if len(a) == 1 else ca.SX.binary(op, x[0], x[1])
    entries = [ca.reshape(ca.vertcat(*r), *e.shape) for r, e in zip(out_entries, flat)]
    X = [ca.MX.sym(n, e.sparsity()) for n, e in zip(names, ins)]
    Zmx: dict[int, ca.MX] = {}
    carries: list[ca.MX] = []
    k = len(outs_c)
    sl = {}
    for j in js:
        sl[j] = (k, k + len(args_c[j]))
        k += len(args_c[j])
    for s in range(last + 1):
        avail = [j for j in js if level[j] + 1 <= s]
        mine = [j for j in js if level[j] == s]
        # an operand that is a result itself is passed on in MX, not copied through the stage
        direct = {(j, m): i for j in mine for m, e in enumerate(args_c[j]) for i in avail
                  if e.shape == Z[i].shape and ca.is_equal(e, Z[i])}
        fo = [ca.vertcat(*[value[a] for a in carried[s]]) if carried[s] else ca.SX(0, 1)]
        fo += [entries[sl[j][0] + m] for j in mine for m in range(len(args_c[j])) if (j, m) not in direct]
        if s == last:
            fo += entries[:len(outs_c)]
        handed = [ca.vertcat(*[carry[a] for a in carried[t]]) if carried[t] else ca.SX(0, 1) for t in range(s)]
        F = ca.Function(f"{name}_s{s}", ins + [Z[i] for i in avail] + handed, fo)
        r = F.call(X + [Zmx[i] for i in avail] + carries)
        carries.append(r[0])
        r = iter(r[1:])
        for j in mine:
            a = [Zmx[direct[(j, m)]] if (j, m) in direct else next(r) for m in range(len(args_c[j]))]
            Zmx[j] = (ca.solve(a[0], ca.MX.eye(int(a[0].shape[0])), "qr") if len(a) == 1
                      else ca.mtimes(a[0], a[1]))
        if s == last:
            final = list(r)
    return ca.Function(name, X, final, names, out_names)


def cut_at(inputs: list[ca.SX], outputs: list[ca.SX], nodes: list[ca.SX], syms: list[ca.SX]) -> list[ca.SX]:
    """`outputs` (dense SX in `inputs`) with the expression nodes of each ``nodes[j]`` (dense)
    replaced by the entries of ``syms[j]`` (symbols of its shape): the graph is replayed
    instruction by instruction (CasADi's SX algorithm, one work slot per instruction), and an
    instruction that computes an entry of a node yields the symbol instead.  SX has no
    substitution of non-symbolic expressions (MX's ``graph_substitute``)."""
    n_out = len(outputs)
    F = ca.Function("cut", inputs, list(outputs) + [ca.densify(n) for n in nodes], {"live_variables": False})
    at: dict[int, ca.SX] = {}  # work slot -> the symbol that replaces it
    made = {F.instruction_output(k)[0] for k in range(F.n_instructions())
            if F.instruction_id(k) not in (ca.OP_INPUT, ca.OP_CONST, ca.OP_OUTPUT)}
    for k in range(F.n_instructions()):
        if F.instruction_id(k) == ca.OP_OUTPUT and F.instruction_output(k)[0] >= n_out:
            o, nz = F.instruction_output(k)
            # an entry that is an input, a constant or an earlier node's entry (a product with
            # an identity column is the inverse's) keeps what it was
            if F.instruction_input(k)[0] in made:
                at.setdefault(F.instruction_input(k)[0], ca.vec(syms[o - n_out])[nz])
    work: list = [None] * F.sz_w()
    res = [[ca.SX(0)] * int(e.numel()) for e in outputs]
    for k in range(F.n_instructions()):
        op, a, o = F.instruction_id(k), F.instruction_input(k), F.instruction_output(k)
        if op == ca.OP_INPUT:
            work[o[0]] = inputs[a[0]].nz[a[1]]
        elif op == ca.OP_CONST:
            work[o[0]] = ca.SX(F.instruction_constant(k))
        elif op == ca.OP_OUTPUT:
            if o[0] < n_out:
                res[o[0]][o[1]] = work[a[0]]
        elif o[0] in at:
            work[o[0]] = at[o[0]]
        elif len(a) == 1:
            work[o[0]] = ca.SX.unary(op, work[a[0]])
        else:
            work[o[0]] = ca.SX.binary(op, work[a[0]], work[a[1]])
    return [ca.reshape(ca.vertcat(*r), *e.shape) for r, e in zip(res, outputs)]


def _check_cut(symbolic: ca.Function, numeric: ca.Function, n: int = 4, seed: int = 5) -> None:
    """The numeric-solve law against the symbolic one at random inputs (relative 1e-7 where
    both are finite and the symbolic one is well scaled): a cut that lost a term fails here."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        args = [rng.uniform(-1, 1, symbolic.size_in(i)) for i in range(symbolic.n_in())]
        for a, b in zip(symbolic.call(args), numeric.call(args)):
            a, b = np.array(a, float).ravel(), np.array(b, float).ravel()
            ok = np.isfinite(a) & np.isfinite(b)
            tol = 1e-7 * max(1.0, np.abs(a[ok]).max()) if ok.any() else 0.0
            if ok.any() and not np.allclose(a[ok], b[ok], rtol=1e-7, atol=tol):
                raise AssertionError(f"{numeric.name()}: the numeric solves differ from the symbolic "
                                     f"law by {np.abs(a[ok] - b[ok]).max():.3g}")
