"""generated/ holds the current compiler's output for the examples (rebuild:
``python -m mac.harness.golden``).

The emitted C depends on the CasADi version, so the test environment pins the one that wrote
generated/ (``constraints.txt``, used by the README's test command and so by ``.ci/run``).  With
any other CasADi the golden test fails (it does not skip: a skip would let CI pass without the
check), and says how to install the pinned version.
"""
from __future__ import annotations

import re

import casadi

from mac.harness.golden import GOLDEN, differences

from conftest import ROOT

CONSTRAINTS = ROOT / "constraints.txt"


def _pinned_casadi() -> str:
    pins = re.findall(r"^\s*casadi\s*==\s*([^\s#;]+)", CONSTRAINTS.read_text(), flags=re.M | re.I)
    assert len(pins) == 1, f"{CONSTRAINTS.name} must pin casadi==X.Y.Z exactly once; found {pins}"
    return pins[0]


def test_constraints_pin_the_casadi_that_wrote_generated():
    recorded = (GOLDEN / "CASADI_VERSION").read_text().strip()
    assert _pinned_casadi() == recorded, (
        f"generated/ was written by CasADi {recorded} but constraints.txt pins {_pinned_casadi()}: "
        "regenerate with the pinned version or update the pin")


def test_golden_generated_code_is_current():
    recorded = (GOLDEN / "CASADI_VERSION").read_text().strip()
    assert casadi.__version__ == recorded, (
        f"generated/ was written by CasADi {recorded}, this is CasADi {casadi.__version__}; install the "
        f"pinned test environment: python -m pip install -e '.[test]' -c constraints.txt")
    assert differences() == [], "run `python -m mac.harness.golden` and commit generated/"


def test_literals_may_move_by_lapack_round_off_only():
    """The gains' last digits depend on the CPU's LAPACK kernels; nothing else may differ."""
    from mac.harness.golden import same_text

    assert same_text("k[2] = {41.421356237308984, 82.38575444110674};", "k[2] = {41.42135623730913, 82.38575444110681};")
    assert not same_text("k[2] = {41.4213562, 82.3857544};", "k[2] = {41.4213563, 82.3857544};")  # 2e-9
    assert not same_text("x[1] = 2.0;", "x[2] = 2.0;")
    assert not same_text("a = 1e-3;", "b = 1e-3;")
    assert not same_text("a = 1e-3;", "a = 1e-3; b = 0;")
