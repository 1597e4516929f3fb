"""Python code blocks of the README (Markdown) and the docs (reStructuredText), run alone.

A reader copies one block, not a page: each block must run as written in a fresh
interpreter, using nothing another block defines. A docs block that cannot (a loop
lifted out of a longer script, a method signature) says so in a reStructuredText
comment just above it, ``.. fragment: WHY``, naming the file that runs it in full.
"""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest

#: A fenced block of Python, at any indentation (a block inside a list item is indented).
MARKDOWN_FENCE = re.compile(
    r"^(?P<indent> *)```python[ \t]*\n(?P<body>.*?)^(?P=indent)```[ \t]*$", re.M | re.S
)
RST_DIRECTIVE = re.compile(r"^(?P<indent> *)\.\. code-block:: python\s*$")
RST_FRAGMENT = re.compile(r"^ *\.\. fragment: (?P<why>.+)$")
#: Seconds one block may take (the README's IK batch starts two worker processes).
BLOCK_TIMEOUT = 300


@dataclass(frozen=True)
class Block:
    """One Python block: where it starts (1-based line), its code, why it is a fragment."""

    where: str
    code: str
    fragment: str | None = None


def markdown_blocks(text: str, name: str) -> list[Block]:
    """Every fenced ```python block of a Markdown text, dedented."""
    blocks = []
    for match in MARKDOWN_FENCE.finditer(text):
        indent = len(match["indent"])
        lines = [line[indent:] for line in match["body"].splitlines()]
        line = text.count("\n", 0, match.start()) + 1
        blocks.append(Block(f"{name}:{line}", "\n".join(lines) + "\n"))
    return blocks


def rst_blocks(text: str, name: str) -> list[Block]:
    """Every ``.. code-block:: python`` of a reStructuredText page, dedented.

    The body is the lines after the directive's options, up to the first non-blank line
    indented no deeper than the directive. A ``.. fragment: WHY`` comment on the line
    before the directive (blank lines between allowed) marks the block as a fragment.
    """
    lines = text.splitlines()
    blocks = []
    for i, line in enumerate(lines):
        match = RST_DIRECTIVE.match(line)
        if match is None:
            continue
        indent = len(match["indent"])
        body: list[str] = []
        j = i + 1
        while j < len(lines) and lines[j].strip().startswith(":"):  # options
            j += 1
        while j < len(lines) and (not lines[j].strip() or _indent(lines[j]) > indent):
            body.append(lines[j])
            j += 1
        code = textwrap.dedent("\n".join(body)).strip("\n") + "\n"
        blocks.append(Block(f"{name}:{i + 1}", code, _fragment_note(lines, i, indent)))
    return blocks


def _fragment_note(lines: list[str], directive: int, indent: int) -> str | None:
    """The text of a ``.. fragment:`` comment just above line ``directive``, if any."""
    end = directive - 1
    while end >= 0 and not lines[end].strip():
        end -= 1
    start = end
    while start > 0 and _indent(lines[start]) > indent:  # the comment's continuation lines
        start -= 1
    match = RST_FRAGMENT.match(lines[start]) if start >= 0 else None
    if match is None or _indent(lines[start]) != indent:
        return None
    return " ".join([match["why"], *(line.strip() for line in lines[start + 1 : end + 1])])


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def run_alone(block: Block, cwd: Path) -> None:
    """Run ``block`` in a fresh interpreter in ``cwd``; fail with its first lines and stderr."""
    head = "\n".join(f"    {line}" for line in block.code.splitlines()[:4]) + "\n    ..."
    try:
        done = subprocess.run(
            [sys.executable, "-c", block.code],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=BLOCK_TIMEOUT,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{block.where}: still running after {BLOCK_TIMEOUT} s:\n{head}", False)
    if done.returncode != 0:
        pytest.fail(
            f"{block.where}: the block exits with status {done.returncode}:\n{head}\n"
            f"--- stderr ---\n{done.stderr[-3000:]}",
            pytrace=False,
        )
