"""The held object (``object:``): its grasps, hinge grasps and their passive joints, the chain's
mobility, and a constraint surface with its checks around the start pose."""
from __future__ import annotations

import contextlib
import dataclasses
from typing import Any, Mapping, Sequence

import numpy as np
import sympy as sp

from .. import schema as _schema
from .text import _clip, _show
from .expressions import parse_expression
from .data import _rot, Arm, GraspedObject, Joint, Simulation, SurfaceConstraint, Task
from .reader import _Reader


def mobility(arms: Sequence[Arm], planar: bool) -> int:
    """Kutzbach-Grubler count of m arms rigidly holding one object (000, eq. 1-2).

    Links: the ground, every arm link and the object, n = 2 + sum n_i; joints: every arm
    joint (one degree of freedom each) and m rigid grasps (none), j = sum n_i + m; so
    ``M = lambda (n - 1 - j) + sum f_i = lambda (1 - m) + sum n_i`` with lambda = 6 in space
    and 3 in the plane.  Two 6-joint arms and an object give 6 (001, "Coordinated control of
    indistinguished arms"); two 7-joint arms give 8, the object pose and two freedoms of
    self-motion (a redundant chain).
    """
    lam = 3 if planar else 6
    return lam * (1 - len(arms)) + sum(a.nq for a in arms)


def hinge_wrench_basis(obj: GraspedObject, arm: str) -> np.ndarray:
    """The wrenches a grasp transmits, object-frame axes at the grasp point, as the columns of
    a (6, 6) or (6, 5) matrix: every wrench for a rigid grasp, all but the moment about the
    axis for a hinge."""
    if arm not in obj.hinges:
        return np.eye(6)
    u = obj.grasps[arm][:3, :3] @ obj.hinges[arm]
    E = np.linalg.svd(np.eye(3) - np.outer(u, u))[0][:, :2]  # an orthonormal basis of u's complement
    out = np.zeros((6, 5))
    out[:3, :3], out[3:, 3:] = np.eye(3), E
    return out


def _object(rd: _Reader, node: Any, arm_names: list[str]) -> GraspedObject:
    S = _schema.key
    node = rd.block(node, "object", S("object"))
    mass = rd.value(node["mass"], "object.mass", S("object.mass"))
    com = rd.values(S("object.com").get(node), "object.com", S("object.com"))
    inertia = rd.inertia(node["inertia"], "object.inertia")
    g = node["grasps"]
    if not isinstance(g, Mapping):
        raise rd.fail("object.grasps", f"expected a mapping arm name -> placement; got {_show(g)}")
    grasps, hinges = {}, {}
    gspec = S("object.grasps").values
    for k in g:
        if k not in arm_names:
            raise rd.fail(f"object.grasps.{k}", f"expected the name of an arm ({', '.join(arm_names)})")
        node_k = g[k]
        if isinstance(node_k, Mapping) and "joint" in node_k:
            node_k = dict(rd.block(node_k, f"object.grasps.{k}", gspec))
            joint = node_k.pop("joint")
            if joint is not None:
                js = gspec.child("joint")
                joint = rd.block(joint, f"object.grasps.{k}.joint", js)
                axis = rd.values(joint["axis"], f"object.grasps.{k}.joint.axis", js.child("axis"))
                n = float(np.linalg.norm(axis))
                if not n > 1e-9:
                    raise rd.fail(f"object.grasps.{k}.joint.axis", "expected a non-zero axis (the hinge's "
                                  f"direction in the tip frame); got {axis.tolist()}")
                hinges[k] = axis / n
        grasps[k] = rd.placement(node_k, f"object.grasps.{k}")
    for a in arm_names:
        if a not in grasps:
            raise rd.fail(f"object.grasps.{a}", f"missing: every arm needs a grasp (arm '{a}')")
    return GraspedObject(mass=mass, com=com, inertia=inertia, grasps=grasps, hinges=hinges)


def _constraint(rd: _Reader, node: Any, task: Task, ny: int) -> SurfaceConstraint:
    """``object.constraint``: Phi and the motion coordinates, parsed and checked as expressions
    in the pose names (their independence is checked where a pose is known: mac.model)."""
    S = _schema.key
    k = "object.constraint"
    node = rd.block(node, k, S(k))
    names = ("x", "y", "yaw") if task.orientation == "planar" else ("x", "y", "z", "yaw", "pitch", "roll")
    allowed = ", ".join(names)

    def expr(v: Any, key: str, timed: bool = False) -> str:
        # a constraint may move with time (Phi(p, t), 002 eq. 10): t is allowed in Phi, not in r_p
        ok = (*names, "t") if timed else names
        words = f"{allowed} (and the time t, s)" if timed else allowed
        if not isinstance(v, str):
            raise rd.fail(key, f"expected an expression in {words} (a string); got {_show(v)}")
        try:
            e = parse_expression(v, ok)
        except ValueError as exc:
            raise rd.fail(key, f"expected an expression in {words}: {exc}") from None
        if not e.free_symbols - {sp.Symbol("t", real=True)}:
            raise rd.fail(key, f"expected an expression of the pose ({allowed}); '{_clip(v, 40)}' is "
                          + ("a function of time alone" if e.free_symbols else "a constant"))
        return v

    # one constraint (surface) or k of them (surfaces, 002 eq. 10 with Phi in R^k): one key or the other
    if ("surface" in node) == ("surfaces" in node):
        raise rd.fail(k, "expected one of surface (one constraint Phi) or surfaces (a list of k "
                      f"constraints Phi_1 ... Phi_k); got {'both' if 'surface' in node else 'neither'}")
    if "surface" in node:
        surfaces = (expr(node["surface"], f"{k}.surface", True),)
    else:
        given = node["surfaces"]
        # at least one motion coordinate is left: k <= ny - 1
        if not isinstance(given, list) or not 1 <= len(given) <= ny - 1:
            raise rd.fail(f"{k}.surfaces", f"expected a list of 1 to {ny - 1} expressions (k constraints "
                          f"leave ny - k of the object's {ny} pose coordinates to move in, at least one); "
                          f"got {_show(given)}")
        surfaces = tuple(expr(e, f"{k}.surfaces[{i}]", True) for i, e in enumerate(given))
    nk = len(surfaces)
    point = rd.values(S(f"{k}.point").get(node), f"{k}.point", S(f"{k}.point"))
    coords = node["coordinates"]
    if not isinstance(coords, list) or len(coords) != ny - nk:
        took = "the one Phi = 0 takes" if nk == 1 else f"the {nk} its constraints take"
        raise rd.fail(f"{k}.coordinates", f"expected a list of {ny - nk} expressions (the object's "
                      f"{ny} pose coordinates less {took}); got {_show(coords)}")
    coordinates = tuple(expr(c, f"{k}.coordinates[{i}]") for i, c in enumerate(coords))
    max_force = None if "max_force" not in node else rd.value(node["max_force"], f"{k}.max_force",
                                                              S(f"{k}.max_force"))
    return SurfaceConstraint(surface=surfaces[0], point=point, coordinates=coordinates, names=names,
                             max_force=max_force, more_surfaces=surfaces[1:])


#: The neighbourhood of the start where ``object.constraint``'s expressions are checked: the
#: contact point within this many metres, the object's angles within this many radians (3 deg).
SURFACE_REACH = (0.05, 0.05)
#: The largest magnitude Phi, its first and second derivatives, a coordinate and its first and
#: second derivatives may take in that neighbourhood (SI units): a surface past it is one that
#: overflows a few cm from the start (cosh(900 x) is 1.7e19 5 cm away), not one to slide on.
SURFACE_MAX_VALUE = 1e6


def _surface_points(names: Sequence[str], start: Sequence[float]) -> np.ndarray:
    """The start, steps of 1 mm, 1 cm and SURFACE_REACH along each pose name both ways, and 64
    seeded points in the box of SURFACE_REACH around it: (n, len(names))."""
    reach = np.array([SURFACE_REACH[0] if n in ("x", "y", "z") else SURFACE_REACH[1] for n in names])
    k = len(names)
    pts = [np.zeros(k)]
    for frac in (0.02, 0.2, 1.0):
        for i in range(k):
            for sign in (1.0, -1.0):
                d = np.zeros(k)
                d[i] = sign * frac * reach[i]
                pts.append(d)
    box = np.random.default_rng(24).uniform(-1.0, 1.0, (64, k)) * reach
    return np.asarray(start, dtype=float) + np.vstack([np.array(pts), box])


def _surface_functions(exprs: Sequence[sp.Expr], syms: Sequence[sp.Symbol]) -> list:
    """NumPy functions of the expressions (None where one holds a constant zoo, NaN or oo,
    or cannot be made)."""
    bad = (sp.zoo, sp.nan, sp.oo, -sp.oo)
    out = []
    for e in exprs:
        f = None
        if not any(e.has(b) for b in bad):
            with contextlib.suppress(Exception):
                f = sp.lambdify(list(syms), e, modules="numpy")
        out.append(f)
    return out


def _surface_values(funcs: Sequence, pts: np.ndarray) -> np.ndarray:
    """Every function at every point, (len(funcs), n) complex; NaN where one cannot be
    evaluated (no function, a numerical error)."""
    out = np.full((len(funcs), len(pts)), np.nan, dtype=complex)
    for i, f in enumerate(funcs):
        if f is None:
            continue
        try:
            with np.errstate(all="ignore"), _warnings_off():
                v = np.asarray(f(*pts.T), dtype=complex)
            out[i] = np.broadcast_to(v, (len(pts),))
        except Exception:  # noqa: BLE001 - anything that cannot be evaluated is refused below
            pass
    return out


@contextlib.contextmanager
def _warnings_off():
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def _check_surface_pose(rd: _Reader, obj: GraspedObject, pose: np.ndarray, sim: "Simulation | None" = None) -> None:
    """simulate.object_pose on the surface (|Phi| < 1e-9: 002 eq. 10, the object starts in
    contact), and there the coordinates independent of Phi and of each other (002 eq. 12: the
    Jacobian of [Phi; r_p] in the pose non-singular); the normal of Phi with a position part
    (the contact force is a force, not a moment).  Around the start (SURFACE_REACH) Phi, the
    coordinates and their first and second derivatives are real, finite and at most
    SURFACE_MAX_VALUE: a domain error (sqrt of a negative, log of 0), a pole (tan at pi/2, x/0)
    or an overflow a few cm away is refused at its key, not met by the controller.  With
    `sim`, the same holds at 20 poses along ``simulate.offset`` + ``simulate.move`` (the
    reference's motion coordinates, solved on the surface by Newton from the start), and with
    ``simulate.plan.via`` at 20 poses per leg of the planned path through the via points
    (:func:`_planned_displacements`): a surface that overflows where the reference takes the
    object ((x**64)**64 past |x| = 1.2) is refused."""
    c = obj.constraint
    phis, coords, syms = c.all_expressions()
    # a surface that moves (Phi(p, t)) is checked where it is at the start, t = 0, and must be
    # at rest there: a run starts at rest, on a surface that does not move away from it
    tsym = sp.Symbol("t", real=True)
    p0 = np.asarray(pose, dtype=float)
    for j, e in enumerate(phis):
        if tsym in e.free_symbols:
            key = "object.constraint.surface" if not c.more_surfaces else f"object.constraint.surfaces[{j}]"
            rate = _start_rate(e, tsym, syms, c, p0)
            if not abs(rate) < 1e-9:
                raise rd.fail(key, f"expected a surface at rest at t = 0 (the run starts at rest on it); "
                              f"'{_clip(c.surfaces[j], 40)}' moves at dPhi/dt = {rate:.3g} there (write it with "
                              "a zero rate at t = 0, e.g. 1 - cos(t) for sin(t))")
            # the start and tick checks take the chain's inertia in r at theta alone (J_r of
            # the pose): a surface that turns with time (grad Phi depending on t) has none
            turning = [s.name for s in syms if tsym in sp.diff(e, s).free_symbols]
            if turning:
                raise rd.fail(key, f"expected a surface that translates with time, Phi = f(pose) + g(t); "
                              f"grad Phi of '{_clip(c.surfaces[j], 40)}' depends on t (along "
                              f"{', '.join(turning)}): a turning surface is not modelled")
    phis = [e.subs(tsym, 0) for e in phis]
    nc = len(phis)  # the constraints, k of 002 eq. 10
    p = np.asarray(pose, dtype=float)
    ang = [p[2], 0.0, 0.0] if len(p) == 3 else list(p[3:])
    R = _rot("z", ang[0]) @ _rot("y", ang[1]) @ _rot("x", ang[2])
    pos = np.r_[p[:2], 0.0] if len(p) == 3 else p[:3]
    pc = pos + R @ c.point
    vals = dict(zip(c.names, [pc[0], pc[1], ang[0]] if len(p) == 3 else [*pc, *ang]))
    start = np.array([vals[sym.name] for sym in syms])
    k = len(syms)
    skeys = (["object.constraint.surface"] if not c.more_surfaces
             else [f"object.constraint.surfaces[{i}]" for i in range(nc)])
    rows = [(e, key, t) for e, key, t in zip(phis, skeys, c.surfaces)] + [
        (e, f"object.constraint.coordinates[{i}]", t) for i, (e, t) in enumerate(zip(coords, c.coordinates))]
    funcs = []
    for e, _, _ in rows:
        grad = [sp.diff(e, s) for s in syms]
        hess = [sp.diff(g, s) for i, g in enumerate(grad) for s in syms[i:]]
        funcs.append(_surface_functions([e, *grad, *hess], syms))
    reach = f"within {SURFACE_REACH[0]:g} m and {SURFACE_REACH[1]:g} rad of simulate.object_pose"

    def check(pts: np.ndarray, where: str) -> np.ndarray:
        """Refuse a non-finite, complex or too large value at `pts`; the values, (rows, 1 + k + ..., n)."""
        at = lambda j: ", ".join(f"{sym.name} = {pts[j][i]:.4g}" for i, sym in enumerate(syms))
        out = []
        for (e, key, text), fs in zip(rows, funcs):
            v = _surface_values(fs, pts)
            for part, block in (("its value", v[:1]), ("its gradient", v[1:1 + k]),
                                ("its second derivatives", v[1 + k:])):
                ok = np.isfinite(block.real) & np.isfinite(block.imag) & (
                    np.abs(block.imag) <= 1e-12 * np.maximum(1.0, np.abs(block.real)))
                if not ok.all():
                    j = int(np.argmin(ok.all(axis=0)))
                    w = block[:, j][~ok[:, j]][0]
                    got = "not finite" if not (np.isfinite(w.real) and np.isfinite(w.imag)) else f"complex ({w:.3g})"
                    raise rd.fail(key, f"expected an expression real and finite with its derivatives {where} "
                                  f"(the controller evaluates them there); '{_clip(text, 40)}': {part} is {got} "
                                  f"at {at(j)}")
                big = np.abs(block.real).max(axis=0)
                if big.max() > SURFACE_MAX_VALUE:
                    j = int(np.argmax(big))
                    raise rd.fail(key, f"expected an expression whose value and derivatives are at most "
                                  f"{SURFACE_MAX_VALUE:g} in magnitude {where}; '{_clip(text, 40)}': {part} "
                                  f"reaches {big[j]:.3g} at {at(j)}")
            out.append(v.real)
        return np.array(out)

    v = check(_surface_points([sym.name for sym in syms], start), reach)
    J0 = v[:, 1:1 + k, 0]
    for j in range(nc):
        v0 = v[j, 0, 0]
        if not abs(v0) < 1e-9:
            phi = "Phi" if nc == 1 else f"Phi_{j + 1}"
            raise rd.fail("simulate.object_pose", f"expected a pose on the surface {c.surfaces[j]} = 0 "
                          f"(|{phi}| < 1e-9: the object starts in contact); got {phi} = {v0:.3g}")
        npos = np.linalg.norm([J0[j, i] for i, sym in enumerate(syms) if sym.name in ("x", "y", "z")])
        if not npos > 1e-9 * max(1.0, np.linalg.norm(J0[j])):
            raise rd.fail(skeys[j], "expected a surface of the contact point's position: at "
                          f"simulate.object_pose grad Phi has no x, y{', z' if k == 6 else ''} part "
                          f"('{_clip(c.surfaces[j], 40)}' there depends on the angles alone), so its normal "
                          "force would be a moment")
    if nc > 1:
        # (002 eq. 10-11) k independent constraints: grad Phi_1 ... grad Phi_k of rank k, else
        # the normal forces are not determined (two equal walls) and J_r is singular
        svc = np.linalg.svd(J0[:nc], compute_uv=False)
        if not svc[-1] > 1e-9 * max(svc[0], 1.0):
            raise rd.fail("object.constraint.surfaces", "expected independent constraints: at "
                          f"simulate.object_pose the gradients of {', '.join(c.surfaces)} are dependent "
                          f"(rank {int(np.sum(svc > 1e-9 * max(svc[0], 1.0)))} of {nc}), so their normal "
                          "forces are not determined")
    # the Jacobian in the pose names (the contact point moves with the pose's position)
    sv = np.linalg.svd(J0, compute_uv=False)
    if not sv[-1] > 1e-9 * max(sv[0], 1.0):
        raise rd.fail("object.constraint.coordinates", "expected coordinates independent of Phi and of "
                      "each other on the surface (002 eq. 12); at simulate.object_pose the Jacobian of "
                      f"[Phi, {', '.join(c.coordinates)}] is singular")
    if sim is None or (sim.move is None and sim.offset is None):
        return
    # along the reference: [Phi; r_p] = [0; r_p0 + offset + s move], s in (0, 1], by Newton
    # (with via points: r_p0 + offset + the planned path's displacement)
    nm = k - nc  # the motion coordinates (then the k normal forces in offset, move, via)
    delta0 = np.zeros(nm) if sim.offset is None else np.asarray(sim.offset, float)[:nm]
    delta1 = np.zeros(nm) if sim.move is None else np.asarray(sim.move, float)[:nm]
    via = None if sim.plan is None or not sim.plan.via.size else np.asarray(sim.plan.via, float)[:, :nm]
    if via is None:  # the straight move: the quintic's path lies on the line offset + s move
        samples = [(f"along simulate.offset and simulate.move (at {frac:.0%} of the move, where the "
                    "reference takes the object)", frac * delta1) for frac in np.linspace(0.0, 1.0, 21)]
    else:
        samples = [(f"along simulate.offset, simulate.plan.via and simulate.move (at {u:.0%} of the "
                    "planned move, where the reference takes the object)", d)
                   for u, d in _planned_displacements(via, delta1, sim.plan.fractions)]
    r0 = v[:, 0, 0]
    y = start.copy()
    value_and_grad = [fs[:1 + k] for fs in funcs]
    for where, disp in samples:
        target = r0 + np.r_[np.zeros(nc), delta0 + disp]
        for _ in range(30):
            vg = np.array([_surface_values(fs, y[None, :])[:, 0].real for fs in value_and_grad])
            if not np.all(np.isfinite(vg)):
                break
            try:
                step = np.linalg.solve(vg[:, 1:], target - vg[:, 0])
            except np.linalg.LinAlgError:
                break
            y = y + step
            if np.abs(step).max() < 1e-12 * max(1.0, np.abs(y).max()):
                break
        check(y[None, :], where)  # a point Newton could not reach is checked where it stopped
        if not np.all(np.isfinite(y)):
            return


def _start_rate(e: sp.Expr, t: sp.Symbol, syms, c: SurfaceConstraint, pose: np.ndarray) -> float:
    """dPhi/dt of a moving surface at t = 0 and the start pose (its pose names' values there)."""
    ang = [pose[2], 0.0, 0.0] if len(pose) == 3 else list(pose[3:])
    R = _rot("z", ang[0]) @ _rot("y", ang[1]) @ _rot("x", ang[2])
    pos = np.r_[pose[:2], 0.0] if len(pose) == 3 else pose[:3]
    pc = pos + R @ c.point
    vals = dict(zip(c.names, [pc[0], pc[1], ang[0]] if len(pose) == 3 else [*pc, *ang]))
    sub = {s: vals[s.name] for s in syms}
    sub[t] = 0.0
    return float(sp.diff(e, t).subs(sub))


def _planned_displacements(via: np.ndarray, move: np.ndarray, fractions: Sequence[float],
                           per_leg: int = 20) -> list[tuple[float, np.ndarray]]:
    """Where the planned move of ``simulate.plan.via`` takes the motion coordinates: (u, the
    displacement from the start (n,)) at `per_leg` steps of every leg and at every via point.

    The path is :class:`mac.planning.PlannedMove`'s for the sliding laws' outputs (relative
    degree 2: the quintic B-spline through the start, the via points at `fractions` (empty:
    equal ones) and the goal, at rest at both ends), built here with the same scipy call
    rather than through mac.planning, whose import loads CasADi and python-control at
    describe time; tests/test_planning.py checks the two agree.

    Parameters
    ----------
    via : ndarray (m, n)
        Via points' displacements from the start (m >= 1).
    move : ndarray (n,)
        The goal's displacement.
    fractions : sequence of float
        Where each via point is passed, u in (0, 1), or empty.
    """
    from scipy.interpolate import make_interp_spline  # (only for a plan with via points)

    m = via.shape[0]
    knots = np.r_[0.0, np.asarray(fractions, float), 1.0] if len(fractions) else np.linspace(0.0, 1.0, m + 2)
    pts = np.vstack([np.zeros(via.shape[1]), via, move])
    rest = [(j, np.zeros(via.shape[1])) for j in (1, 2)]
    spline = make_interp_spline(knots, pts, k=5, bc_type=(rest, rest))
    u = np.unique(np.r_[knots, np.concatenate([np.linspace(a, b, per_leg + 1) for a, b in zip(knots, knots[1:])])])
    return [(float(ui), np.asarray(spline(ui), float)) for ui in u]


def _hinge_arms(rd: _Reader, arms: list[Arm], obj: GraspedObject, task_node: Mapping) -> list[Arm]:
    """The arms with their hinge grasps' passive joints appended (:func:`hinged_arm`)."""
    orientation = _schema.key("task.orientation").get(task_node)
    for i, a in enumerate(arms):
        if a.name not in obj.hinges:
            continue
        where = f"object.grasps.{a.name}.joint"
        if orientation != "zyx":
            raise rd.fail(where, f"a hinge grasp needs task.orientation zyx (the object's full pose); "
                                 f"this file uses {orientation}")
        if a.motors is not None or a.joint_stiffness is not None:
            raise rd.fail(where, f"a hinge grasp needs a rigid, torque-driven arm; arm '{a.name}' has "
                                 "motors or joint_stiffness")
    return [hinged_arm(a, obj.hinges[a.name]) if a.name in obj.hinges else a for a in arms]


def hinged_arm(arm: Arm, axis: np.ndarray) -> Arm:
    """`arm` with a hinge grasp's passive revolute joint appended at its tip frame (about
    `axis`, tip-frame axes, through the tip's origin), massless; the new tip frame is the
    joint's frame, which the object's grasp frame follows (001, eq. 32: theta_7 between
    the end effector and the object)."""
    j = Joint(name=f"{arm.name}_hinge", kind="revolute", axis=np.asarray(axis, dtype=float),
              placement=np.asarray(arm.tip, dtype=float), mass=0.0, com=np.zeros(3),
              inertia=np.zeros((3, 3)), passive=True)
    return dataclasses.replace(arm, joints=tuple(arm.joints) + (j,), tip=np.eye(4))
