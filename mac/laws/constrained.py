"""What the two laws of an object on a surface share (002, 003): the generalized coordinates
r = [Phi; r_p] along the closed chain, the errors against the references, and the torques of
a generalized force.

Outputs are ``y = [r_p..., f_n]`` (the motion coordinates on the surface, then the normal
force, relative degrees 2, ..., 2, 0); with k > 1 constraints (``object.constraint.surfaces``,
002 eq. 10 with Phi in R^k) ``y = [r_p..., f_n1, ..., f_nk]``, relative degrees 0 for each
force.  The papers order r as ``[r_f; r_p]`` (002 eq. 12), so the gains given per output are
permuted into that order here (:func:`paper_order`).
"""
from __future__ import annotations

import copy
import functools
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from ..describe import System
from ..errors import DescribeError
from ..model import (ConstrainedModel, Model, closed_chain_model, closure, constrained_model, inverse,
                     numeric_solves, solve)
from .closed_chain.law import closed_chain_torque, grasp_gram, load_distribution, minimum_energy_torque

__all__ = ["Surface", "numeric_chain", "check_tick", "conditioning", "rcond", "generalized_torque", "output_doc", "output_z", "paper_order",
           "sat", "start_inertia", "surface_errors"]


def numeric_chain(build: Callable) -> Callable:
    """A direct law's ``build(system, model, warn)`` whose solves the runtime does (issue 28):
    the closed chain's model is made again within :func:`mac.model.numeric_solves`, so that
    each arm's J_theta, J_r's, the load distribution's and the law's own solves go through one
    recorded inverse each, and the law returned lists them (``DirectLaw.solves``; the SX is the
    same law, each solve an inverse times its right-hand side)."""
    @functools.wraps(build)
    def wrapped(system: System, model: Model, warn=None):
        with numeric_solves() as solves:
            m = copy.copy(model)
            m.closed_chain = closed_chain_model(system, model)
            law = build(system, m, warn)
        law.solves = list(solves)
        return law
    return wrapped


def paper_order(values: np.ndarray, nc: int = 1) -> np.ndarray:
    """Per-output values (r_p..., f_n1 ... f_nc) in the papers' order (the `nc` forces first,
    then r_p)."""
    v = np.asarray(values, dtype=float)
    return np.concatenate([v[-nc:], v[:-nc]])


def sat(x):
    """The boundary layer's saturation, componentwise: x clipped to [-1, 1] (002 sec. 4)."""
    return ca.fmin(1, ca.fmax(-1, x))


@dataclass
class Surface:
    """The measured state of the constrained chain and its errors, SX in (x, ref, meas).

    Attributes
    ----------
    x, ref, meas : SX (2 nq,), (k (RMAX + 1),), (nc,)
    nu : SX (k,)               the object twist
    r, rd : SX (k,)            r = [Phi_1..Phi_nc; r_p] and r' = J_r nu
    e_p, ed_p : SX (k - nc,)   r_p - r_pd and its rate
    rd_pd, rdd_pd : SX (k - nc,)  the reference's rate and acceleration
    f_n, f_nd, e_f : SX (nc,)  the measured normal forces, their references, f_n - f_nd (N)
    cm : ConstrainedModel
    """
    x: ca.SX
    ref: ca.SX
    meas: ca.SX
    nu: ca.SX
    r: ca.SX
    rd: ca.SX
    e_p: ca.SX
    ed_p: ca.SX
    rd_pd: ca.SX
    rdd_pd: ca.SX
    f_n: ca.SX
    f_nd: ca.SX
    e_f: ca.SX
    cm: ConstrainedModel

    @property
    def k(self) -> int:
        return int(self.r.numel())

    @property
    def nc(self) -> int:
        """The constraints (and normal forces): 1 with ``object.constraint.surface``."""
        return int(self.f_n.numel())


def surface_errors(system: System, model: Model, rmax: int = 2) -> Surface:
    """The symbols of one tick and the errors of 002 eq. 22 / 003 eq. 35."""
    cc = model.closed_chain
    cm = constrained_model(system, model)
    k = int(cm.rho.numel())
    nc = int(cm.J_phi.shape[0])  # the constraints: r = [Phi_1..Phi_nc; r_p] (002 eq. 12)
    m = k - nc
    x = ca.vertcat(cc.theta, cc.theta_d)
    ref = ca.SX.sym("ref", k * (rmax + 1))
    R = ca.reshape(ref, rmax + 1, k).T  # row-major rows -> (k, rmax + 1)
    meas = ca.SX.sym("meas", nc)
    nu = cc.nu_
    r, rd = cm.rho, ca.mtimes(cm.J_r, cc.nu_)
    if cm.r_t is not None:  # a moving surface: r' = J_r nu + dr/dt
        rd = rd + cm.r_t
    e_p, ed_p = r[nc:] - R[:m, 0], rd[nc:] - R[:m, 1]
    f_nd = R[m:, 0]
    return Surface(x=x, ref=ref, meas=meas, nu=nu, r=r, rd=rd, e_p=e_p, ed_p=ed_p, rd_pd=R[:m, 1],
                   rdd_pd=R[:m, 2], f_n=meas, f_nd=f_nd, e_f=meas - f_nd, cm=cm)


def generalized_torque(system: System, model: Model, surf: Surface, T: ca.SX) -> ca.SX:
    """The joint torques (nu,) whose generalized force on the object is T (k,).

    ``internal_wrench: free``: the minimum weighted-energy distribution of 002 eq. 36-37.
    Otherwise the internal-wrench law of the closed chain (003 eq. 54-55: the commanded
    internal force in the null space of the grasp matrix): T is the object acceleration
    ``w = D^-1 (T - E - J_phi' f_n)`` of the controller's model, which that law turns into
    torques with B tau = T and the commanded internal wrenches.
    """
    cc = model.closed_chain
    if system.controller.options.internal_wrench == "free":
        return minimum_energy_torque(cc, system, T)
    Fc = ca.mtimes(surf.cm.J_phi.T, surf.f_n)
    w = solve(cc.D, T - cc.E - Fc)
    return closed_chain_torque(cc, system, w, object_wrench=Fc)


def output_z(surf: Surface) -> ca.SX:
    """z = [r_p1, r_p1', r_p2, r_p2', ...]: each motion coordinate and its rate (f_n has
    relative degree 0 and no entry)."""
    nc = surf.nc
    return ca.vertcat(*[ca.vertcat(surf.r[nc + i], surf.rd[nc + i]) for i in range(surf.k - nc)])


def output_doc(system: System) -> str:
    c = system.object.constraint
    if c.k == 1:
        return "r_p = " + ", ".join(c.coordinates) + " (m, rad), then f_n (N, along +grad Phi)"
    return ("r_p = " + ", ".join(c.coordinates) + " (m, rad), then f_n1 ... f_n" + str(c.k)
            + " (N, each along +grad Phi_i of " + ", ".join(c.surfaces) + ")")


def rcond(A: ca.SX) -> ca.SX:
    """The reciprocal condition number of a square A in the Frobenius norm,
    1 / (|A|_F |A^-1|_F): between sigma_min / (n sigma_max) and sigma_min / sigma_max
    (kappa_2 <= kappa_F <= n kappa_2), 0 where A is singular.  The exact laws' runtime
    estimate (mac_runtime.inc) is the same idea, s / |A|_F with s <= sigma_min; here
    s = 1 / |A^-1|_F, from the inverse the law's solve forms anyway (the same one within
    :func:`mac.model.numeric_solves`)."""
    return 1 / (ca.norm_fro(A) * ca.norm_fro(inverse(A)))


def conditioning(system: System, model: Model, surf: "Surface", extra=()) -> ca.SX:
    """The direct laws' conditioning estimate (status SINGULAR below controller.
    singular_threshold): the least :func:`rcond` over every system the law solves, so that a
    tick whose torque comes from an ill-conditioned solve anywhere is flagged: each arm's
    Jacobian P J_i (the closed chain's J_theta = (P J_i)^-1 P X_i, 002 eq. 6), the constraint's
    J_r (002 eq. 20's c_2 > 0), the load distribution's B W^-1 B' (free internal wrench: near
    an arm's singularity B = J_theta' grows as 1 / sigma_min(P J_i), this matrix's
    conditioning falls as sigma_min^2, as the torque grows) or the grasp's G G' (a commanded
    one), and `extra` (the law's own solves: 003's D)."""
    cc = model.closed_chain
    mats = [*cc.P_J, surf.cm.J_r]
    o = system.controller.options
    if o.internal_wrench == "free":
        mats.append(load_distribution(cc, system)[1])
    else:
        mats += [cc.D, grasp_gram(cc)]
    mats += list(extra)
    c = rcond(mats[0])
    for A in mats[1:]:
        c = ca.fmin(c, rcond(A))
    return c


def start_inertia(system: System, model: Model, cm: ConstrainedModel):
    """H_r = J_r^-T D J_r^-1 (k, k), the chain's inertia in r = [Phi; r_p] (002 eq. 18), at the
    closed start of ``simulate.object_pose``; None without one."""
    sim = system.simulation
    if sim is None or sim.object_pose is None:
        return None
    cc = model.closed_chain
    q = closure(system, sim.object_pose, sim.q0, model=model)
    D, J = (np.array(v) for v in ca.Function("h", [cc.theta], [cc.D, cm.J_r])(q))
    Ji = np.linalg.inv(J)
    return Ji.T @ D @ Ji


def check_tick(system: System, H: np.ndarray, motion_gain: np.ndarray, force_factor: float | None,
               motion_key: str, force_key: str, warn=None) -> None:
    """The sampled loop's stability at the start pose, for gains continuous-time design cannot
    see: the sliding motion s' = -H_pp^-1 G s (G the reaching law's gain in its linear zone,
    per motion coordinate) advances by dt H_pp^-1 G per tick of ``controller.period`` and is
    closed only while its eigenvalues stay below 2 (oscillating above 1); the force loop's
    error is multiplied by `force_factor` per tick (the measured force lags one tick), closed
    while |factor| < 1.  DescribeError at the key otherwise; `warn` where a loop oscillates."""
    dt = float(system.controller.options.period)
    nc = len(H) - len(motion_gain)  # the constraints' rows of H come first (r = [Phi; r_p])
    lam = np.linalg.eigvals(dt * np.linalg.solve(H[nc:, nc:], np.diag(motion_gain))).real
    where = system.path or "<memory>"
    if lam.max() >= 2:
        raise DescribeError(where, motion_key, f"expected gains the {1e3 * dt:g} ms tick can close, about "
                            f"{1 / lam.max():.2g} x these at most: at simulate.object_pose the sliding motion "
                            f"s' = -H^-1 G s moves {lam.max():.3g} of s per tick, unstable from 2 (G = R + "
                            "(epsilon + bounds) / boundary; H the chain's inertia in r_p, diagonal "
                            f"{', '.join(f'{v:.3g}' for v in np.diag(H)[nc:])})")
    if force_factor is not None and not abs(force_factor) < 1:
        raise DescribeError(where, force_key, "expected a force gain the tick can close: at "
                            f"simulate.object_pose the force error is multiplied by {force_factor:.3g} per "
                            "tick (the measured force lags one tick), unstable from |1|")
    if warn is not None and lam.max() > 1:
        warn(f"{motion_key}: the sliding motion oscillates at the tick ({lam.max():.3g} of s per tick at "
             "simulate.object_pose, above 1)")
