"""The import graph of ``src/taskqp`` and ``benchmarks/``, read from the source (``ast``).

Every ``import`` statement counts, at module level or inside a function, since
a function-level import is still a dependency (it only runs later). Relative
imports are resolved; ``from package import name`` points at the submodule
``package.name`` when there is one, else at the package. Benchmark scripts import
each other as top-level modules (``import problems``); they are named
``benchmarks.<script>`` here.

The layer order is read from ``docs/architecture.rst`` (the literal block named
``layer-order``), so the document and the test cannot disagree.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
BENCHMARKS = ROOT / "benchmarks"
ARCHITECTURE = ROOT / "docs" / "architecture.rst"
#: The compiled modules (no Python source; nothing to parse, they import nothing of ours).
COMPILED = ("taskqp._kernel", "taskqp._collision", "taskqp._step")


@dataclass(frozen=True)
class Edge:
    """One import: ``source`` imports ``target`` (both dotted module names)."""

    source: str
    target: str
    line: int
    #: Inside ``if TYPE_CHECKING:``: read by type checkers, never run.
    type_only: bool
    #: ``import taskqp`` (the lazy facade itself, not ``from taskqp import ...``).
    bare: bool


def modules() -> dict[str, Path]:
    """Every module of the library and the benchmarks, by dotted name."""
    out: dict[str, Path] = {}
    for path in sorted((SRC / "taskqp").rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    for path in sorted(BENCHMARKS.glob("*.py")):
        out[f"benchmarks.{path.stem}"] = path
    for name in COMPILED:
        out[name] = SRC / Path(*name.split("."))
    return out


def facade_table(edge: Edge) -> bool:
    """An import in the ``TYPE_CHECKING`` block of the facade ``taskqp/__init__.py``.

    Those lines tell type checkers what the facade's lazy table loads (it names
    every public module, by design) and never run, so neither check counts them.
    Every other ``TYPE_CHECKING`` import counts: a module that needs another's
    types to be read depends on it, and two that need each other's are a cycle.
    """
    return edge.source == "taskqp" and edge.type_only


def _is_type_checking(test: ast.expr) -> bool:
    if isinstance(test, ast.Name):
        return test.id == "TYPE_CHECKING"
    return isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"


def _package_of(name: str, path: Path) -> str:
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def edges(known: dict[str, Path] | None = None) -> list[Edge]:
    """Every internal import of every module in :func:`modules`."""
    known = modules() if known is None else known
    out: list[Edge] = []

    def resolve(source: str, target: str) -> str | None:
        if source.startswith("benchmarks.") and f"benchmarks.{target}" in known:
            return f"benchmarks.{target}"
        while target and target not in known:  # ``import a.b.c`` depends on its module
            target = target.rpartition(".")[0]
        return target or None

    for source, path in known.items():
        if source in COMPILED:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        type_only_lines: set[int] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and _is_type_checking(node.test):
                for inner in node.body:
                    for sub in ast.walk(inner):
                        if hasattr(sub, "lineno"):
                            type_only_lines.add(sub.lineno)
        for node in ast.walk(tree):
            targets: list[tuple[str, bool]] = []
            if isinstance(node, ast.Import):
                targets = [(alias.name, alias.name == "taskqp") for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = _package_of(source, path).split(".")
                    base = base[: len(base) - (node.level - 1)]
                    module = ".".join(base + ([node.module] if node.module else []))
                else:
                    module = node.module or ""
                for alias in node.names:
                    sub = f"{module}.{alias.name}"
                    targets.append((sub if sub in known else module, False))
            for raw, bare in targets:
                target = resolve(source, raw)
                if target is not None and target != source:
                    out.append(
                        Edge(source, target, node.lineno, node.lineno in type_only_lines, bare)
                    )
    return out


def cycles(graph: list[Edge]) -> list[list[str]]:
    """One cycle per strongly connected component of the imports, as a path."""
    succ: dict[str, set[str]] = {}
    for e in graph:
        if not facade_table(e):
            succ.setdefault(e.source, set()).add(e.target)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[set[str]] = []

    def visit(v: str) -> None:  # Tarjan; the graph is a few hundred nodes, recursion is fine
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(succ.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(component)

    for v in sorted(succ):
        if v not in index:
            visit(v)
    return [_a_cycle(c, succ) for c in components]


def _a_cycle(component: set[str], succ: dict[str, set[str]]) -> list[str]:
    """A shortest cycle through the component's first module (breadth first)."""
    start = min(component)
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(succ.get(v, ()) & component):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return [*reversed(path), start]
                if w not in parent:
                    parent[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"no cycle in component {component}")  # pragma: no cover


def layer_order(text: str | None = None) -> list[tuple[str, list[str]]]:
    """``(layer, module prefixes)`` from the ``layer-order`` block, bottom layer first.

    The block lists the top layer first (as a picture of the house), one layer a
    line: its name, a colon, then the modules or packages it holds.
    """
    text = ARCHITECTURE.read_text(encoding="utf-8") if text is None else text
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == ":name: layer-order")
    rows: list[tuple[str, list[str]]] = []
    for line in lines[start + 1 :]:
        if not line.strip():
            if rows:
                break
            continue
        if not line.startswith("   "):
            break
        name, _, members = line.partition(":")
        rows.append((name.strip(), members.split()))
    return list(reversed(rows))


def layer_of(module: str, layers: list[tuple[str, list[str]]]) -> int | None:
    """Index (0 = bottom) of the layer whose longest prefix names ``module``."""
    best: tuple[int, int] | None = None
    for rank, (_, prefixes) in enumerate(layers):
        for prefix in prefixes:
            named = module == prefix or module.startswith(prefix + ".")
            if named and (best is None or len(prefix) > best[0]):
                best = (len(prefix), rank)
    return None if best is None else best[1]


def upward(graph: list[Edge], layers: list[tuple[str, list[str]]]) -> list[str]:
    """Every import of a module from a higher layer, in words (see :func:`facade_table`)."""
    out = []
    for e in graph:
        if facade_table(e):
            continue
        src, dst = layer_of(e.source, layers), layer_of(e.target, layers)
        assert src is not None and dst is not None
        if dst > src:
            out.append(
                f"{e.source}:{e.line} ({layers[src][0]}) imports {e.target} ({layers[dst][0]})"
            )
    return out


if __name__ == "__main__":  # python tests/_import_graph.py: print what the tests check
    graph = edges()
    layers = layer_order()
    for c in cycles(graph):
        print("cycle:", " -> ".join(c))
    for u in upward(graph, layers):
        print("upward:", u)
