"""``formulation: closed_chain``: m arms rigidly holding one object, the object pose the
output (000, eq. 3-12; 001, eq. 32-34; 002, eq. 7-8 and 36-37); the feedback is in :mod:`.law`."""
from __future__ import annotations

from ..options import ClosedChainOptions
from ..protocol import POSE_NAMES, Law, jacobian_ratio


class ClosedChain(Law):
    """Rigid arms holding one object, its pose the output."""
    name = "closed_chain"
    formulation = "closed_chain"
    options = ClosedChainOptions
    joint_friction = True  # its torques are mac.model.rnea's, which carries arms[].friction
    holds_object = True
    summary = "m arms holding one object, the object pose the output"
    runtime_parts = ("runtime.inc",)  # A^-1 in closed form, the per-arm block systems
    runtime_parameters = True  # payloads, object.mass and object.inertia enter rnea and Mo, bo as symbols

    def output_names(self, system) -> list[str]:
        k = self.internal_outputs(system)
        force = (["fx", "fy", "mz"] if k == 3 else ["fx", "fy", "fz", "mx", "my", "mz"])[:k]
        return ([f"object {n}" for n in POSE_NAMES[system.task.orientation]]
                + [f"{system.arms[0].name} internal {n}" for n in force])

    def conditioning(self, system, model, q) -> float:
        # the output map reads the object through arm 0: the least of that ratio over arm 0's
        # columns and of every other arm's tip Jacobian (the blocks the controller factors)
        import numpy as np  # not at import (mac.laws.protocol)

        q = np.asarray(q, dtype=float)
        rows = [0, 1, 5] if system.task.orientation == "planar" else list(range(6))
        out = jacobian_ratio(model.output_jacobian(q)[:, model.arm_slice(system.arms[0].name)])
        for a in system.arms[1:]:
            out = min(out, jacobian_ratio(model.jacobian(q, np.zeros_like(q), a.name)[0][rows]))
        return out

    def read_options(self, rd, extra, context):
        read_chain(self, rd, extra, context)
        return super().read_options(rd, extra, context)


def read_chain(law: Law, rd, extra, context) -> None:
    """The held object's chain as `law` reads it: its mobility, ``controller.load_weights``
    and ``internal_wrench``, hinge grasps (:func:`.keys.read_chain`; every law that holds an
    object reads them so)."""
    from .keys import read_chain as read  # describe's reader: loaded when a file is read

    read(law, rd, extra, context)


LAW = ClosedChain()
