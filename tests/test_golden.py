"""generated/ holds the current compiler's output for the examples (rebuild:
``python -m mac.harness.golden``)."""
from __future__ import annotations

import casadi
import pytest

from mac.harness.golden import GOLDEN, differences


def test_golden_generated_code_is_current():
    recorded = (GOLDEN / "CASADI_VERSION").read_text().strip()
    if recorded != casadi.__version__:
        pytest.skip(f"generated/ was written by CasADi {recorded}, this is {casadi.__version__}")
    assert differences() == [], "run `python -m mac.harness.golden` and commit generated/"
