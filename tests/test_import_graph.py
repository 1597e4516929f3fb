"""No import cycles and no upward imports in ``src/taskqp`` and ``benchmarks/``.

The graph comes from the source (``tests/_import_graph.py``), function-level
imports included; the layers from ``docs/architecture.rst``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from _import_graph import (
    Edge,
    cycles,
    edges,
    facade_table,
    layer_of,
    layer_order,
    modules,
    upward,
)

#: Cycles still present, each as its set of modules (none: keep it so).
KNOWN_CYCLES: list[set[str]] = []

#: Packages whose modules sit in more than one layer (none: keep it so).
SPLIT_PACKAGES: set[str] = set()


@pytest.fixture(scope="module")
def graph() -> list[Edge]:
    return edges()


@pytest.fixture(scope="module")
def layers() -> list[tuple[str, list[str]]]:
    return layer_order()


def _components(found: list[list[str]]) -> list[set[str]]:
    return sorted((set(c) for c in found), key=sorted)


def test_no_import_cycles(graph: list[Edge]) -> None:
    found = cycles(graph)
    shown = "\n".join(" -> ".join(c) for c in found)
    # A cycle's component can hold more modules than its shortest cycle shows.
    succ: dict[str, set[str]] = {}
    for e in graph:
        if not facade_table(e):
            succ.setdefault(e.source, set()).add(e.target)

    def reach(v: str) -> set[str]:
        seen, todo = {v}, [v]
        while todo:
            for w in succ.get(todo.pop(), ()):
                if w not in seen:
                    seen.add(w)
                    todo.append(w)
        return seen

    components = [{v for v in reach(c[0]) if c[0] in reach(v)} for c in found]
    assert _components([sorted(c) for c in components]) == _components(
        [sorted(c) for c in KNOWN_CYCLES]
    ), f"import cycles:\n{shown}"


def test_no_upward_imports(graph: list[Edge], layers: list[tuple[str, list[str]]]) -> None:
    assert upward(graph, layers) == []


def test_every_module_has_a_layer(layers: list[tuple[str, list[str]]]) -> None:
    missing = [m for m in modules() if layer_of(m, layers) is None]
    assert missing == [], "add these to the layer-order block of docs/architecture.rst"


def test_layer_names_each_module_once(layers: list[tuple[str, list[str]]]) -> None:
    prefixes = [p for _, members in layers for p in members]
    assert len(prefixes) == len(set(prefixes))
    known = modules()
    unused = [p for p in prefixes if not any(m == p or m.startswith(p + ".") for m in known)]
    assert unused == [], "a layer names no module"


def test_packages_sit_in_one_layer(layers: list[tuple[str, list[str]]]) -> None:
    by_package: dict[str, set[int]] = {}
    for name, path in modules().items():
        if name.startswith("taskqp.") and path.name != "__init__.py" and name.count(".") > 1:
            rank = layer_of(name, layers)
            assert rank is not None
            by_package.setdefault(name.rpartition(".")[0], set()).add(rank)
    split = {p for p, ranks in by_package.items() if len(ranks) > 1}
    assert split == SPLIT_PACKAGES


def test_the_library_does_not_import_its_facade(graph: list[Edge]) -> None:
    """Inside taskqp, import the module that defines a name, not ``import taskqp``.

    The facade loads names lazily (``tq.Solver``), so an import of it hides
    which layer the name comes from; ``from taskqp import __version__`` is fine.
    """
    bare = [f"{e.source}:{e.line}" for e in graph if e.bare and e.source.startswith("taskqp")]
    assert bare == []


# The checks themselves, on small graphs whose answers are known.


def _edge(a: str, b: str, type_only: bool = False) -> Edge:
    return Edge(a, b, 1, type_only, False)


def test_cycles_finds_a_triangle_and_ignores_a_chain() -> None:
    found = cycles([_edge("a", "b"), _edge("b", "c"), _edge("c", "a"), _edge("c", "d")])
    assert [sorted(c) for c in found] == [["a", "a", "b", "c"]]
    assert cycles([_edge("a", "b"), _edge("b", "c")]) == []


def test_type_only_imports_count_except_in_the_facade() -> None:
    assert cycles([_edge("a", "b"), _edge("b", "a", type_only=True)]) != []
    assert cycles([_edge("a", "taskqp"), _edge("taskqp", "a", type_only=True)]) == []


def test_upward_is_reported_with_its_layers() -> None:
    layers = layer_order(
        "x\n\n.. code-block:: text\n   :name: layer-order\n\n   top: p.b\n   bottom: p.a p.b.low\n"
    )
    assert [name for name, _ in layers] == ["bottom", "top"]
    assert layer_of("p.b.low.x", layers) == 0  # the longest prefix wins
    assert layer_of("p.b.x", layers) == 1
    assert upward([_edge("p.a", "p.b.x"), _edge("p.b", "p.a")], layers) == [
        "p.a:1 (bottom) imports p.b.x (top)"
    ]


def test_edges_resolve_relative_and_function_level_imports(tmp_path: Path) -> None:
    pkg = tmp_path / "taskqp"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "low.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from .mod import f\n")
    (pkg / "sub" / "mod.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from ..low import X\n"
        "def f():\n    from .. import low\n    import taskqp\n"
    )
    known = {
        "taskqp": pkg / "__init__.py",
        "taskqp.low": pkg / "low.py",
        "taskqp.sub": pkg / "sub" / "__init__.py",
        "taskqp.sub.mod": pkg / "sub" / "mod.py",
    }
    got = {(e.source, e.target, e.type_only, e.bare) for e in edges(known)}
    assert got == {
        ("taskqp.sub", "taskqp.sub.mod", False, False),
        ("taskqp.sub.mod", "taskqp.low", True, False),
        ("taskqp.sub.mod", "taskqp.low", False, False),
        ("taskqp.sub.mod", "taskqp", False, True),
    }
