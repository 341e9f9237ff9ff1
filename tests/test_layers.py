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
    """pyproject.toml lists the packages a wheel carries (setuptools cannot find mac.csrc, which
    lives in csrc/): every folder of mac/ with an __init__.py must be in the list, or a
    non-editable install lacks it (a new law's package is the usual case)."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "mac").rglob("__init__.py")}
    assert found - listed == set(), "add these to [tool.setuptools] packages in pyproject.toml"
    assert listed - found == {"mac.csrc"}
