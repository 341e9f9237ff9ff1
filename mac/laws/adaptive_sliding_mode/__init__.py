"""``formulation: adaptive_sliding_mode``: m arms holding one object that slides on a rigid
surface, by adaptive sliding mode (003, eq. 35-43); the law is in :mod:`.law`."""
from __future__ import annotations

from ..variable_structure import VariableStructure


class AdaptiveSlidingMode(VariableStructure):
    """The surface law of 003: adaptive sliding mode with the inertial-parameter regressor."""
    name = "adaptive_sliding_mode"
    formulation = "adaptive_sliding_mode"
    summary = "the same by adaptive sliding mode with the regressor (003, eq. 35-43)"


LAW = AdaptiveSlidingMode()
