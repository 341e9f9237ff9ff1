"""The import graph (benchmarks/imports.py, read with ast): no circle, counting function-local
imports too, and no import from a lower layer to a higher one (docs/architecture.md, "The
layers")."""
from __future__ import annotations

import sys

from conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
import imports as graph  # noqa: E402  (benchmarks/ is not a package)


def _where(g, found) -> list[str]:
    return [f"{g.modules[i.source].relative_to(ROOT)}:{i.line}: {i.source} -> {i.target}" for i in found]


def test_every_module_has_a_layer():
    g = graph.graph()
    assert len(g.modules) > 50
    for m in g.modules:
        graph.layer(m)  # raises for a module no layer names


def test_no_import_circle():
    g = graph.graph()
    assert graph.cycles(g.module_level()) == []
    assert graph.cycles(g.module_level(local=True)) == []


def test_no_upward_import():
    g = graph.graph()
    assert _where(g, graph.upward(g, local=True)) == []


def test_the_checks_find_what_they_look_for():
    """The analysis itself against a graph whose answer is known: a circle a -> b -> c -> a,
    and a lower layer's module importing a higher one's."""
    assert graph.cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert graph.cycles({"a": {"b"}, "b": set()}) == []
    g = graph.Graph(modules={"mac.model": ROOT / "mac/model.py", "mac.emit": ROOT / "mac/emit.py"},
                    imports=[graph.Import("mac.model", "mac.emit", 1, local=True)])
    assert [(i.source, i.target) for i in graph.upward(g, local=True)] == [("mac.model", "mac.emit")]
    assert graph.upward(g) == []  # a function-local one only with local=True
    assert graph.layer("mac.laws.closed_chain") < graph.layer("mac.schema") < graph.layer("mac.describe.reader") \
        < graph.layer("mac.model") < graph.layer("mac.laws.closed_chain.law") < graph.layer("mac.emit") \
        < graph.layer("mac.harness.simulate") == graph.layer("mac.laws.closed_chain.harness") < graph.layer("mac.cli")


def test_every_package_ships():
    """setup.py ships every package setuptools finds under mac/ (and csrc/ as mac.csrc), so a
    new law's package needs no line of configuration: every folder of mac/ holding Python
    files must then be a package (find_packages skips a folder without __init__.py, and a
    non-editable install would lack its files), and pyproject.toml must not list packages by
    hand (its list would replace setup.py's)."""
    import tomllib

    from setuptools import find_packages

    assert "packages" not in tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    folders = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "mac").rglob("*.py")
               if "__pycache__" not in p.parts}
    assert folders - set(find_packages(str(ROOT), include=["mac", "mac.*"])) == set(), "add an __init__.py"
    assert 'find_packages(include=["mac", "mac.*"]) + ["mac.csrc"]' in (ROOT / "setup.py").read_text()
