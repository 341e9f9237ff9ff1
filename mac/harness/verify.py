"""`mac verify`: compare every model quantity with Pinocchio at random states."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..describe import System
from ..model import Model, joint_bounds, output_layout
from .reference import PinocchioSystem

__all__ = ["VerifyReport", "verify_model", "random_states"]

TOLERANCE = 1e-9  # relative, per the verification standard (DESIGN.md)


def random_states(system: System, n: int, seed: int = 0, speed: float = 2.0):
    """Yield `n` random (q, qd): q uniform within the joint limits where they are finite
    (else +-pi rad, +-0.5 m), qd uniform in +-`speed`.  Avoids the ZYX gimbal lock
    (|cos pitch| < 0.02), where Euler-angle rates are ill-conditioned in any implementation."""
    rng = np.random.default_rng(seed)
    lo, hi = joint_bounds(system)
    ref = PinocchioSystem(system) if system.task.orientation != "none" else None
    made = rejected = 0
    while made < n:
        q = rng.uniform(lo, hi)
        frames = ([ref._object(q)[1][:3, :3]] if system.controller.formulation == "closed_chain"
                  else [a.tip_pose(q[s])[:3, :3] for a, s in zip(ref.arms, ref.slices)]) if ref else []
        if any(abs(np.cos(np.arcsin(np.clip(-R[2, 0], -1, 1)))) < 0.02 for R in frames):
            rejected += 1
            if rejected > 100 * n + 1000:
                raise ValueError("the tip's ZYX pitch is at +-90 deg at almost every joint state "
                                 "(gimbal lock): rotate the tool frame or use "
                                 "task.orientation none/planar")
            continue
        made += 1
        yield q, rng.uniform(-speed, speed, q.size)


@dataclass
class VerifyReport:
    """Largest absolute and relative error per quantity over the sampled states."""
    states: int
    abs_err: dict[str, float] = field(default_factory=dict)
    rel_err: dict[str, float] = field(default_factory=dict)
    tolerance: float = TOLERANCE

    def add(self, name: str, mine: np.ndarray, ref: np.ndarray, angles: slice | None = None) -> None:
        d = np.asarray(mine, dtype=float) - np.asarray(ref, dtype=float)
        if angles is not None:  # angles compare modulo 2 pi
            d = np.array(d)
            d[angles] = (d[angles] + np.pi) % (2 * np.pi) - np.pi
        a = float(np.max(np.abs(d)))
        r = a / max(float(np.max(np.abs(ref))), 1e-12)
        self.abs_err[name] = max(self.abs_err.get(name, 0.0), a)
        self.rel_err[name] = max(self.rel_err.get(name, 0.0), r)

    @property
    def ok(self) -> bool:
        return all(r <= self.tolerance for r in self.rel_err.values())

    def table(self) -> str:
        lines = [f"{'quantity':<18}{'max abs error':>16}{'max rel error':>16}",
                 "-" * 50]
        for k in self.abs_err:
            flag = "" if self.rel_err[k] <= self.tolerance else "   FAIL"
            lines.append(f"{k:<18}{self.abs_err[k]:>16.3e}{self.rel_err[k]:>16.3e}{flag}")
        lines.append(f"{self.states} random states; tolerance {self.tolerance:g} relative: "
                     + ("ok" if self.ok else "FAILED"))
        return "\n".join(lines)


def verify_model(model: Model, n: int = 200, seed: int = 0) -> VerifyReport:
    """Compare M, bias, G, tip poses, y, dy/dq, dJy/dt qd and the geometric Jacobians of
    `model` with Pinocchio at `n` random states."""
    system = model.system
    ref = PinocchioSystem(system)
    rep = VerifyReport(states=n)
    ang = output_layout(system)[0]
    for q, qd in random_states(system, n, seed):
        rep.add("mass_matrix", model.mass_matrix(q), ref.mass_matrix(q))
        rep.add("bias", model.bias(q, qd), ref.bias(q, qd))
        rep.add("gravity", model.gravity(q), ref.gravity(q))
        rep.add("output", model.output(q), ref.output(q), angles=ang)
        Jy, dJy = ref.output_jacobian_and_drift(q, qd)
        rep.add("output_jacobian", model.output_jacobian(q), Jy)
        rep.add("output_drift", model.output_drift(q, qd), dJy)
        for arm, pa, s in zip(system.arms, ref.arms, ref.slices):
            rep.add("tip_pose", model.tip_pose(q, arm.name), pa.tip_pose(q[s]))
            J, dJ = model.jacobian(q, qd, arm.name)
            Jr, dJr = pa.jacobian(q[s], qd[s])
            rep.add("jacobian", J, Jr)
            rep.add("jacobian_drift", dJ, dJr)
    return rep


def float_torque_error(system: System, states: int = 100, seed: int = 0) -> tuple[float, int]:
    """Largest relative torque difference of the float build against the double build.

    Both are compiled into temporary folders and stepped at the same random states with
    the reference 1 cm / 10 mrad off the current output.  Returns (error, states used): states
    where either build reports a singular A(x) are skipped (the float build's threshold is
    higher on purpose, so near a singularity it damps where the double build does not).
    """
    import dataclasses
    import tempfile
    from pathlib import Path

    from ..compiler import compile

    with tempfile.TemporaryDirectory() as tmp:
        mk = lambda real: dataclasses.replace(system, codegen=dataclasses.replace(system.codegen, real=real))
        cf = compile(mk("float"), Path(tmp) / "f", log=lambda m: None)
        cd = compile(mk("double"), Path(tmp) / "d", log=lambda m: None)
        worst, used = 0.0, 0
        for q, qd in random_states(system, states, seed, speed=1.0):
            yd = cd.output(q) + 0.01
            zero = np.zeros(cd.ny)
            td = cd.step(0.0, q, qd, yd, zero, zero)
            tf = cf.step(0.0, q, qd, yd, zero, zero)
            if (cd.last_status | cf.last_status) & cd.status_codes["SINGULAR"]:
                continue
            worst = max(worst, float(np.abs(tf - td).max() / max(np.abs(td).max(), 1e-12)))
            used += 1
    if used == 0:
        raise RuntimeError(f"the float build was compared at no state: one of the builds is singular "
                           f"at all {states} sample states")
    return worst, used
