"""``formulation: closed_chain``: m arms rigidly holding one object, the object pose the
output (000, eq. 3-12; 001, eq. 32-34; 002, eq. 7-8 and 36-37); the feedback is in :mod:`.law`."""
from __future__ import annotations

from ..options import ClosedChainOptions
from ..protocol import Law


class ClosedChain(Law):
    """Rigid arms holding one object, its pose the output."""
    name = "closed_chain"
    formulation = "closed_chain"
    options = ClosedChainOptions
    holds_object = True
    summary = "m arms holding one object, the object pose the output"


LAW = ClosedChain()
