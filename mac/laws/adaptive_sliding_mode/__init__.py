"""``formulation: adaptive_sliding_mode``: m arms holding one object that slides on a rigid
surface, by adaptive sliding mode (003, eq. 35-43); the law is in :mod:`.law`."""
from __future__ import annotations

from ..variable_structure import VariableStructure, read_sliding


class AdaptiveSlidingMode(VariableStructure):
    """The surface law of 003: adaptive sliding mode with the inertial-parameter regressor."""
    name = "adaptive_sliding_mode"
    formulation = "adaptive_sliding_mode"
    summary = "the same by adaptive sliding mode with the regressor (003, eq. 35-43)"

    def read_surface(self, rd, extra, context) -> None:
        """``controller.sliding`` without the reaching law's boundary layer, then
        ``controller.adaptation`` (003 eq. 40-41)."""
        from .keys import read_adaptation, refuse_boundary_layer  # describe's reader: when a file is read

        read_sliding(self, rd, extra, context, check=refuse_boundary_layer)
        read_adaptation(rd, extra)


LAW = AdaptiveSlidingMode()
