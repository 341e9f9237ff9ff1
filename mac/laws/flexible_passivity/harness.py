"""004's passivity-based law in the harness: its words in a run's status line; the rest (free
arms, each tip pose an output, the flexible plant's report lines) is the defaults'."""
from __future__ import annotations

from ...harness.lawharness import LawHarness

__all__ = ["HARNESS"]


class PassivityHarness(LawHarness):
    law_words = "004's passivity-based law"


HARNESS = PassivityHarness
