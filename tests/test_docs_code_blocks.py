"""Every Python code block of the docs' pages runs alone, or says it is a fragment.

The tutorials' scripts are run by ``test_tutorials.py``; this runs the blocks
written into the pages themselves (the front page's first stack among them), each
in a fresh interpreter, as a reader who copies one would.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from _snippets import Block, rst_blocks, run_alone

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.rst") if "_build" not in p.parts)
BLOCKS = [b for page in PAGES for b in rst_blocks(page.read_text(), str(page.relative_to(ROOT)))]
RUNNABLE = [b for b in BLOCKS if b.fragment is None]
FRAGMENTS = [b for b in BLOCKS if b.fragment is not None]


def test_blocks_are_found() -> None:
    """Not vacuous: every code-block directive is found, the front page's among the runnable."""
    directives = sum(p.read_text().count(".. code-block:: python") for p in PAGES)
    assert len(BLOCKS) == directives
    assert any(b.where.startswith("docs/index.rst:") for b in RUNNABLE)


def test_rst_block_reader() -> None:
    page = (
        "Text:\n\n.. fragment: x is defined in\n   elsewhere.py.\n\n.. code-block:: python\n"
        "   :caption: c\n\n   print(x)\n\n   y = 1\n\nAfter.\n\n.. code-block:: python\n\n"
        "   import os\n"
    )
    assert rst_blocks(page, "p.rst") == [
        Block("p.rst:6", "print(x)\n\ny = 1\n", "x is defined in elsewhere.py."),
        Block("p.rst:15", "import os\n"),
    ]


@pytest.mark.parametrize("block", RUNNABLE, ids=[b.where for b in RUNNABLE])
def test_block_runs_on_its_own(block: Block, tmp_path: Path) -> None:
    run_alone(block, tmp_path)


@pytest.mark.parametrize("block", FRAGMENTS, ids=[b.where for b in FRAGMENTS])
def test_fragment_is_python_and_names_what_runs_it(block: Block) -> None:
    """A fragment is valid Python and names an existing file that runs it in full."""
    compile(block.code, block.where, "exec")
    page_dir = (ROOT / block.where.split(":")[0]).parent
    files = re.findall(r"[\w./]+\.py\b", block.fragment or "")
    assert files, f"{block.where}: the fragment note names no .py file: {block.fragment!r}"
    for name in files:
        assert (ROOT / name).is_file() or (page_dir / name).is_file(), (block.where, name)
