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
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ...keys import Key, Range
from ..options import LawOptions
from ..protocol import Law

if TYPE_CHECKING:
    import numpy as np  # annotations only

__all__ = ["FlexiblePassivity", "LAW", "PassivityOptions", "DEFAULTS"]

#: the gains' defaults (docs/laws/flexible_passivity.md, "Gains"): Lambda (1/s); K_o on the
#: position rows (N s/m) and on the angle rows (N m s/rad); K_m per joint is 2 zeta sqrt(K Jr)
#: with this zeta, the motor loop Jr s_m' = -K_m s_m + K z damped at 0.7
DEFAULTS = {"lambda": 10.0, "k_o": (100.0, 1.0), "zeta_m": 0.7}


@dataclass(frozen=True)
class PassivityOptions(LawOptions):
    """``formulation: flexible_passivity``: the gains of 004 Proposition 1.

    Attributes
    ----------
    passivity : dict of str to ndarray
        ``lambda`` (ny,) Lambda, 1/s; ``k_o`` (ny,) the diagonal of K_o (N s/m on position
        rows, N m s/rad on angle rows); ``k_m`` (nq,) the diagonal of K_m, N m s/rad (link
        side).
    """
    passivity: dict = field(default_factory=dict)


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
                      "joint, zeta = 0.7 (Jr = G^2 Jm)"))),
    )

    def read_options(self, rd, extra, context):
        from .keys import read_passivity  # describe's reader: when a file is read

        read_passivity(self, rd, extra, context)
        return super().read_options(rd, extra, context)


LAW = FlexiblePassivity()
