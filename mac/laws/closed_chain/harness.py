"""The closed chain's part of the harness: its lines of ``mac simulate``'s report (the
constraint drift, each arm's internal wrench at the end beside its command, a redundant
chain's self-motion) and its campaign's metrics (the internal force's excursion from the
start, the grasps' drift)."""
from __future__ import annotations

import numpy as np

from ...harness.lawharness import BASE_METRICS, LawHarness, Metric
from ...model import build_model, self_motion

__all__ = ["CHAIN_METRICS", "HARNESS", "internal_excursion", "report_lines"]


def _vec(v) -> str:
    return "[" + ", ".join(f"{x:.3g}" for x in np.asarray(v, dtype=float)) + "]"


def report_lines(system, r) -> list[str]:
    """The lines of one run `r` (a :class:`mac.harness.simulate.SimResult`) of `system`."""
    lines = []
    planar = system.task.orientation == "planar"
    per = 3 if planar else 6
    lines.append(f"  closed chain: max constraint drift {r.drift.max():.3g} m; internal wrench "
                 "at the end (the contact wrenches' part in the grasp matrix's null space, "
                 "world axes, at each tip):")
    command = system.controller.options.internal_wrench
    width = max(len(a.name) for a in system.arms)
    for n, a in enumerate(system.arms):
        w = r.internal[-1][per * n:per * (n + 1)]
        text = (f"f = {_vec(w[:2])} N, m_z = {w[2]:.3g} N m" if planar
                else f"f = {_vec(w[:3])} N, m = {_vec(w[3:])} N m")
        if isinstance(command, dict):
            c = np.asarray(command[a.name], dtype=float)
            text += f"  (commanded, object frame: f = {_vec(c[:3])} N, m = {_vec(c[3:])} N m)"
        lines.append(f"    {a.name + ':':<{width + 1}} {text}")
    if not isinstance(command, dict):
        lines.append("    (internal_wrench: free, the minimum weighted-energy distribution)")
    if any(a.nq > per for a in system.arms):
        model = build_model(system)
        sm = np.array([self_motion(model, q, qd) for q, qd in zip(r.q, r.qd)])
        lines.append("  self-motion |N_i qd_i| (joint rates that leave the tip at rest, damped by "
                     f"null_damping {system.controller.options.null_damping:.3g} /s): "
                     + ", ".join(f"{a.name} max {sm[:, n].max():.3g}, end {sm[-1, n]:.3g}"
                                 for n, a in enumerate(system.arms)) + " rad/s")
    return lines


def internal_excursion(r) -> float | None:
    """The largest change of any arm's internal force magnitude |f_i| from the start, N (a
    magnitude: the same in world and object axes, so the command's frame does not enter; the
    run starts at the commanded internal wrench)."""
    w = np.asarray(getattr(r, "internal", None), dtype=float)
    if w.ndim != 2 or not w.size:
        return None
    planar = np.shape(r.position_rows)[-1] == 2  # [fx, fy, mz] per arm, else [f, m]
    per, nf = (3, 2) if planar else (6, 3)
    f = np.stack([np.linalg.norm(w[:, k:k + nf], axis=1) for k in range(0, w.shape[1], per)], 1)
    return float(np.abs(f - f[0]).max())


#: a held object's campaign metrics beside every law's
CHAIN_METRICS = (Metric("internal", "internal force change", "N", 1.0, "N", internal_excursion),
                 Metric("drift", "max grasp drift", "mm", 1e3, "m", lambda r: float(np.max(r.drift))))


class ClosedChainHarness(LawHarness):
    def report_lines(self, system, result) -> list[str]:
        return report_lines(system, result)

    def metrics(self) -> tuple[Metric, ...]:
        return BASE_METRICS + CHAIN_METRICS


HARNESS = ClosedChainHarness
