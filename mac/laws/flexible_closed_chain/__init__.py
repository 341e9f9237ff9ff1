"""``formulation: closed_chain`` with ``joint_stiffness``: flexible-joint arms rigidly holding
one object (004), no force sensors; the feedback is in :mod:`.law`."""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..closed_chain import ClosedChain

if TYPE_CHECKING:
    import numpy as np  # annotations only: NumPy is loaded where it is used


class FlexibleClosedChain(ClosedChain):
    """The closed chain of flexible-joint arms; arm 0's internal contact wrench follows the
    object pose as outputs (k rows)."""
    name = "flexible_closed_chain"
    joint_friction = False  # its model has no link-side friction: arms[].friction is refused
    actuation = "flexible"
    runtime_parts = ("runtime.inc",)  # the conditioning of the systems lin and u solve in closed form
    summary = "closed_chain with joint_stiffness: the object pose and an internal wrench"

    def internal_outputs(self, system) -> int:
        return 3 if system.task.orientation == "planar" else 6

    def internal_command(self, system) -> np.ndarray:
        # arm 0's controller.internal_wrench (object axes, kept rows; 0 where absent or 'free')
        iw = getattr(system.controller.options, "internal_wrench", None)
        import numpy as np  # not at import (mac.laws.protocol)

        full = np.zeros(6)
        if isinstance(iw, dict) and system.arms[0].name in iw:
            full = np.asarray(iw[system.arms[0].name], dtype=float)
        return full[[0, 1, 5]] if self.internal_outputs(system) == 3 else full[:6]


LAW = FlexibleClosedChain()
