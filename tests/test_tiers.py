"""tests/tiers.py names tests that exist, and the fast tier keeps every law's exactness test."""
from __future__ import annotations

import ast

import pytest

import tiers
from conftest import ROOT

TESTS = ROOT / "tests"


def _functions(module: str) -> set[str]:
    tree = ast.parse((TESTS / module).read_text())
    return {n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name.startswith("test_")}


@pytest.mark.parametrize("entry", sorted(tiers.SLOW) + sorted(tiers.NEEDS_CPP) + sorted(tiers.EXACTNESS.values()))
def test_every_named_test_exists(entry):
    module, _, name = entry.partition("::")
    assert module not in tiers.SLOW_MODULES or entry not in tiers.EXACTNESS.values()
    assert name in _functions(module), f"{entry}: no such test (renamed? update tests/tiers.py)"


def test_the_slow_modules_exist():
    for module in tiers.SLOW_MODULES:
        assert (TESTS / module).is_file() and _functions(module), module


def test_every_registered_law_has_its_exactness_test():
    """A law added to mac.laws.REGISTRY without a test that proves it exact fails here."""
    from mac.laws import REGISTRY

    assert {law.name for law in REGISTRY} - set(tiers.EXACTNESS) == set()


@pytest.mark.parametrize("law, entry", sorted(tiers.EXACTNESS.items()))
def test_every_laws_exactness_is_in_the_fast_tier(law, entry):
    module, _, name = entry.partition("::")
    assert not tiers.is_slow(f"tests/{entry}"), f"{law}: {entry} is in the slow tier"
    tree = ast.parse((TESTS / module).read_text())
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == name)
    marks = [ast.unparse(d) for d in fn.decorator_list]
    assert not any("slow" in m for m in marks), f"{law}: {entry} is marked slow in place"
    assert not any(isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "pytestmark" for t in n.targets)
                   and "slow" in ast.unparse(n.value) for n in tree.body), f"{module}: the whole module is slow"
