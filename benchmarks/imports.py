"""The import graph of the mac package: its layers, its circles, its upward arrows and its
function-local imports (docs/architecture.md, "The layers").

    python benchmarks/imports.py            # the summary and every finding
    python benchmarks/imports.py --dot      # the module graph in Graphviz's dot language

Each module of mac/ belongs to one layer (:data:`LAYERS`, lowest first; a law package spans
several: its spec, its feedback, its harness part).  An import at module level may only point
to the same or a lower layer, and the module-level graph has no circle.  A function-local
import is allowed only with a one-line reason (a ``#`` comment on its line or the line above):
it keeps ``import mac`` and ``mac schema`` fast, or reaches a heavy optional dependency.

Read with :mod:`ast` (nothing is imported): the analysis cannot be fooled by an import's side
effects, and runs without the package's dependencies.
"""
from __future__ import annotations

import argparse
import ast
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "mac"

#: the layers, lowest first: (name, patterns of dotted module names, first match wins)
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundation", (r"mac\.errors", r"mac\.files", r"mac\.keys", r"mac\.laws\.options")),
    ("laws' specs", (r"mac\.laws", r"mac\.laws\.protocol", r"mac\.laws\.(?!base$|jets$|constrained$)[a-z_]+")),
    ("schema", (r"mac\.schema",)),
    ("describe", (r"mac\.describe(\..+)?", r"mac\.laws\.[a-z_]+\.keys")),
    ("model", (r"mac\.model", r"mac\.regressor")),
    ("linearize", (r"mac\.linearize",)),
    ("laws", (r"mac\.laws\.(base|jets|constrained)", r"mac\.laws\.[a-z_]+\.(law|reaching)")),
    ("design", (r"mac\.design", r"mac\.planning")),
    ("emit", (r"mac\.emit",)),
    ("build", (r"mac\.build", r"mac\.compiler")),
    ("harness", (r"mac\.harness(\..+)?", r"mac\.laws\.[a-z_]+\.harness")),
    ("commands", (r"mac\.campaign", r"mac\.report", r"mac\.cli", r"mac\.__main__", r"mac")),
)


def own_part(i: "Import") -> bool:
    """A law's spec loading a part of its own package on use (``mac.laws.X`` -> ``mac.laws.X.keys``):
    a law package is one unit whose parts sit on the layers they use; the spec reaches them
    only inside its hooks, never at import."""
    parts = i.source.split(".")
    return (len(parts) == 3 and parts[:2] == ["mac", "laws"] and i.local
            and i.target.startswith(i.source + "."))


def layer(module: str) -> int:
    """The index in :data:`LAYERS` of a dotted module name (ValueError: no layer matches)."""
    for i, (_, pats) in enumerate(LAYERS):
        if any(re.fullmatch(p, module) for p in pats):
            return i
    raise ValueError(f"{module}: no layer of benchmarks/imports.py matches it")


@dataclass
class Import:
    source: str
    target: str
    line: int
    local: bool
    reason: str = ""
    type_only: bool = False


@dataclass
class Graph:
    modules: dict[str, Path] = field(default_factory=dict)
    imports: list[Import] = field(default_factory=list)

    def module_level(self, local: bool = False) -> dict[str, set[str]]:
        """source -> targets at module level (`local`: function-local imports too)."""
        out: dict[str, set[str]] = {m: set() for m in self.modules}
        for i in self.imports:
            if (local or not i.local) and not i.type_only and i.target != i.source and not own_part(i):
                out[i.source].add(i.target)
        return out


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(source: str, is_package: bool, node: ast.ImportFrom | ast.Import, modules: set[str]) -> list[str]:
    """The mac modules an import statement reads (a ``from pkg import name`` of a submodule
    names that submodule, else the package)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name == "mac" or a.name.startswith("mac.")]
    if node.level:
        base = source.split(".")
        if not is_package:
            base = base[:-1]
        base = base[:len(base) - (node.level - 1)]
        pkg = ".".join(base + ([node.module] if node.module else []))
    else:
        pkg = node.module or ""
    if not (pkg == "mac" or pkg.startswith("mac.")):
        return []
    out = []
    for a in node.names:
        sub = f"{pkg}.{a.name}"
        out.append(sub if sub in modules else pkg)
    return out


def _reason(lines: list[str], lineno: int) -> str:
    """The ``#`` comment on an import's line, or above the block of import lines it is in."""
    here = lines[lineno - 1]
    if "#" in here:
        return here.split("#", 1)[1].strip()
    k = lineno - 2
    while k >= 0:
        t = lines[k].strip()
        if t.startswith("#"):
            return t[1:].strip()
        if not (t.startswith(("import ", "from ")) or t.endswith((",", "(")) or t.startswith(")")
                or (t and not t[0].isalpha() and t[0] not in "#@")):
            return ""
        k -= 1
    return ""


def graph() -> Graph:
    """Every import of a mac module in mac/."""
    g = Graph()
    for p in sorted(PACKAGE.rglob("*.py")):
        g.modules[_module_name(p)] = p
    names = set(g.modules)
    for mod, p in g.modules.items():
        text = p.read_text()
        tree = ast.parse(text)
        lines = text.splitlines()
        is_pkg = p.name == "__init__.py"
        type_blocks = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                for sub in ast.walk(node):
                    type_blocks.add(id(sub))
        local = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for sub in ast.walk(node):
                    local.add(id(sub))
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for t in _resolve(mod, is_pkg, node, names):
                    is_local = id(node) in local
                    g.imports.append(Import(mod, t, node.lineno, is_local,
                                            _reason(lines, node.lineno) if is_local else "",
                                            id(node) in type_blocks))
    return g


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            nxt = next(it, None)
            if nxt is not None:
                if nxt not in edges:
                    continue
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on.add(nxt)
                    work.append((nxt, iter(sorted(edges[nxt]))))
                elif nxt in on:
                    low[v] = min(low[v], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def upward(g: Graph, local: bool = False) -> list[Import]:
    """Module-level imports (`local`: function-local ones too) of a higher layer from a lower one."""
    seen, out = set(), []
    for i in g.imports:
        if ((local or not i.local) and not i.type_only and not own_part(i) and i.target != i.source and not i.source.startswith(i.target + ".")
                and layer(i.target) > layer(i.source) and (i.source, i.target, i.line) not in seen):
            seen.add((i.source, i.target, i.line))
            out.append(i)
    return out


def unexplained_local(g: Graph) -> list[Import]:
    """Function-local imports without a one-line reason."""
    return [i for i in g.imports if i.local and not i.reason]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dot", action="store_true", help="print the module-level graph in dot")
    args = ap.parse_args(argv)
    g = graph()
    if args.dot:
        print("digraph mac {")
        for s, ts in sorted(g.module_level().items()):
            for t in sorted(ts):
                print(f'  "{s}" -> "{t}";')
        print("}")
        return 0
    circ, up, loc = cycles(g.module_level()), upward(g), unexplained_local(g)
    circ_all = cycles(g.module_level(local=True))
    up_local = [i for i in upward(g, local=True) if i.local]
    sizes = sorted(((len(p.read_text().splitlines()), m) for m, p in g.modules.items()), reverse=True)
    print(f"{len(g.modules)} modules; largest: " + ", ".join(f"{m} {n}" for n, m in sizes[:5]))
    print(f"{len(circ)} import circles (module level)")
    for c in circ:
        print("  circle: " + " <-> ".join(c))
    print(f"{len(circ_all)} import circles counting function-local imports")
    for c in circ_all:
        print("  circle: " + " <-> ".join(c[:12]) + (f" ... ({len(c)} modules)" if len(c) > 12 else ""))
    print(f"{len(up)} upward imports (module level)")
    for i in up:
        print(f"  {g.modules[i.source].relative_to(ROOT)}:{i.line}: {i.source} ({LAYERS[layer(i.source)][0]}) "
              f"-> {i.target} ({LAYERS[layer(i.target)][0]})")
    print(f"{len(up_local)} upward function-local imports")
    for i in up_local:
        print(f"  {g.modules[i.source].relative_to(ROOT)}:{i.line}: {i.source} ({LAYERS[layer(i.source)][0]}) "
              f"-> {i.target} ({LAYERS[layer(i.target)][0]})")
    n_local = sum(i.local for i in g.imports)
    print(f"{sum(own_part(i) for i in g.imports)} of them a law's spec loading its own parts")
    print(f"{n_local} function-local imports, {len(loc)} without a reason")
    return 0 if not (circ or circ_all or up or up_local) else 1


if __name__ == "__main__":
    sys.exit(main())
