"""``formulation: flexible_passivity``: arms with elastic joints tracking their tips' poses
by 004's own passivity-based law (Proposition 1, eq. 27-33), not an exact linearization;
the feedback is in :mod:`.law`, its gains (``controller.passivity``) in :mod:`.keys`.

    e = x - x_d,  xdot_r = xdot_d - Lambda e,  s_o = e' + Lambda e             (004 eq. 27-28)
    qdot_r = J^-1 xdot_r,  qdd_r = J^-1 (xdd_r - Jdot qdot_r),  s_q = J^-1 s_o
    tau_d = M qdd_r + C(q, qd) qdot_r + g - J' K_o s_o
    theta_r = q_r + K^-1 tau_d,  s_m = theta_d - thetadot_r,  z = q - theta + K^-1 tau_d
    u = Jr thetadd_r + K (theta - q) - K_m s_m + K z

V = 1/2 s_q' M s_q + 1/2 s_m' Jr s_m + 1/2 z' K z decreases as -s_o' K_o s_o - s_m' K_m s_m
(docs/laws/flexible_passivity.md has the derivation).

With an ``object`` the arms hold it (the closed chain, :class:`FlexiblePassivityChain`, its
feedback :func:`.law.build_chain`): e is the load's pose error, tau_d the joint torques of 004 eq. 39-40
(the load's rigid passivity force distributed by G^+, plus J' tau_f in the grasp's null space)
and tau_f = f_d + K_f int e_f dt (eq. 44), e_f computed from the spring torques by the model.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ...keys import Key, Range
from ..options import LawOptions
from ..protocol import Law

if TYPE_CHECKING:
    import numpy as np  # annotations only

__all__ = ["FlexiblePassivity", "FlexiblePassivityChain", "LAW", "LAWS", "LAW_CHAIN", "PassivityOptions", "DEFAULTS"]

#: the gains' defaults (docs/laws/flexible_passivity.md, "Gains"): Lambda (1/s); K_o on the
#: position rows (N s/m) and on the angle rows (N m s/rad); K_m per joint is 2 zeta sqrt(K Jr)
#: with this zeta, the motor loop Jr s_m' = -K_m s_m + K z damped at 0.7
DEFAULTS = {"lambda": 10.0, "k_o": (100.0, 1.0), "zeta_m": 0.7, "k_f": 10.0}
#: (k_f, 1/s: the held-object variant's integral gain on the internal force error, 004 eq. 44)


@dataclass(frozen=True)
class PassivityOptions(LawOptions):
    """``formulation: flexible_passivity``: the gains of 004 Proposition 1.

    Attributes
    ----------
    passivity : dict of str to ndarray
        ``lambda`` (ny,) Lambda, 1/s; ``k_o`` (ny,) the diagonal of K_o (N s/m on position
        rows, N m s/rad on angle rows); ``k_m`` (nq,) the diagonal of K_m, N m s/rad (link
        side); with a held object ``k_f`` (k,) the diagonal of K_f, 1/s.
    internal_wrench : dict of str to ndarray (6,)
        With a held object: each arm's desired internal wrench on the object (object frame,
        ``controller.internal_wrench``); arm 0's kept rows are f_d.
    period : float
        With a held object: the tick period the internal force error's integral accumulates
        over, s.
    """
    passivity: dict = field(default_factory=dict)
    internal_wrench: dict = field(default_factory=dict, metadata={"digest": "omit default"})
    period: float = field(default=0.001, metadata={"digest": "omit default"})


def _gain(name: str, meaning: str, unit: str, size: str, example, **kw) -> Key:
    return Key(name, "numbers", meaning, unit=unit, sizes=(size,), scalar=True,
               range=Range(0, 1e6, lo_open=True), example=example, **kw)


class FlexiblePassivity(Law):
    """Elastic-joint arms, each tip pose an output, by 004's passivity-based law (a direct
    law: ``(u, state') = law(x, ref, meas, state)``)."""
    name = "flexible_passivity"
    formulation = "flexible_passivity"
    actuation = "flexible"
    options = PassivityOptions
    status_words = "004's passivity-based law"
    summary = ("elastic-joint arms, each tip pose an output, by 004's passivity-based law "
               "(Proposition 1: no exact linearization, V' = -s_o' K_o s_o - s_m' K_m s_m)")
    runtime_parts = ("runtime.inc",)  # the direct tick without sensor values (csrc/mac_direct.inc's slots)
    unused = {"poles": "its gains are controller.passivity", "lq": "its gains are controller.passivity",
              "period": "its tick integrates nothing", "null_damping": "its arms are not redundant: "
              "as many joints as outputs", "hold_compensation": "the direct law's tick does not "
              "extrapolate its input"}
    # the formulation of free elastic-joint arms whose file names none: the exact linearization
    # (task_space) diverges at 1 % model error, this law holds +-10 % (docs/laws/flexible_joint.md)
    default = True
    keys = (
        Key("passivity", "mapping", "The gains of 004's passivity-based law (Proposition 1): "
            "s_o = e' + lambda e, tau_d = M qdd_r + C qdot_r + g - J' K_o s_o, u = Jr thetadd_r "
            "+ K (theta - q) - K_m s_m + K z; one number for every output (joint) or one per "
            "output (joint).", applies_to="flexible_passivity", nullable=True,
            default_text="the defaults below", children=(
                _gain("lambda", "Lambda of s_o = e' + Lambda e (004 eq. 28), per output.", "1/s", "ny",
                      8.0, default=DEFAULTS["lambda"]),
                _gain("k_o", "The diagonal of K_o, the load's damping on s_o (004 eq. 30), per output.",
                      "N s/m, N m s/rad", "ny", 200.0, default_text="100 on position rows (N s/m), 1 on "
                      "angle rows (N m s/rad)"),
                _gain("k_m", "The diagonal of K_m, the motors' damping on s_m (004 eq. 29), per "
                      "joint, link side.", "N m s/rad", "nq", 20.0, default_text="2 zeta sqrt(K Jr) per "
                      "joint, zeta = 0.7 (Jr = G^2 Jm)"),
                Key("k_f", "numbers", "The diagonal of K_f, the integral gain on the internal force "
                    "error e_f of 004 eq. 44 (tau_f = f_d + K_f int e_f dt; positive semi-definite: 0 "
                    "leaves tau_f = f_d), per internal force row (fx, fy, mz); arms holding an object "
                    "only.", unit="1/s", sizes=(3,), scalar=True, range=Range(0, 1e6), example=5.0,
                    default=DEFAULTS["k_f"]))),
    )

    def read_options(self, rd, extra, context):
        from .keys import read_passivity  # describe's reader: when a file is read

        read_passivity(self, rd, extra, context)
        return super().read_options(rd, extra, context)


class FlexiblePassivityChain(FlexiblePassivity):
    """Two elastic-joint arms rigidly holding one object (planar), the object's pose and arm
    0's internal wrench the outputs, by 004's load-position law (eq. 27-33) and its internal
    force law (eq. 39-44), the internal force computed from the spring torques by the model
    (no wrist sensor)."""
    holds_object = True
    summary = ("elastic-joint arms holding one object by 004's passivity-based law (eq. 27-33 "
               "on the load's pose, the internal force law of eq. 39-44 without force sensors)")
    unused = {k: v for k, v in FlexiblePassivity.unused.items() if k != "period"}

    def build(self, system, model, warn=None):
        import importlib  # (the spec stays light: CasADi when a controller is built)

        return importlib.import_module(f"mac.laws.{self.name}.law").build_chain(system, model, warn)

    def internal_outputs(self, system) -> int:
        return 3

    def internal_command(self, system):
        import numpy as np  # not at import (mac.laws.protocol)

        iw = system.controller.options.internal_wrench
        full = np.asarray(iw[system.arms[0].name], dtype=float) if system.arms[0].name in iw else np.zeros(6)
        return full[[0, 1, 5]]

    def output_names(self, system) -> list[str]:
        return ["object x", "object y", "object yaw"] + [f"{system.arms[0].name} internal {n}"
                                                          for n in ("fx", "fy", "mz")]

    def conditioning(self, system, model, q) -> float:
        from ..closed_chain import LAW as chain  # the same blocks: arm 0's columns, each arm's Jacobian

        return chain.conditioning(system, model, q)


LAW = FlexiblePassivity()
LAW_CHAIN = FlexiblePassivityChain()
LAWS = (LAW, LAW_CHAIN)
