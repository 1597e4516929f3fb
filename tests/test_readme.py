"""The README is for users: no word of the project's internals, and what it shows is true."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from _snippets import Block, markdown_blocks, run_alone

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()

README_BLOCKS = markdown_blocks(README, "README.md")

#: Words of the development process that a user has no use for.
INTERNAL_WORDS = (
    "seed",
    "session",
    "issue",
    "helper",
    "the lead",
    "the notes",
    "notes'",
    "ticket",
    "todo",
    "fixme",
    "worktree",
    "shared/",
    "we took",
    "this session",
)


@pytest.mark.parametrize("word", INTERNAL_WORDS)
def test_readme_says_nothing_of_the_development_process(word):
    hits = [line for line in README.splitlines() if word in line.lower()]
    assert not hits, f"{word!r} in README: {hits}"


def test_quickstart_commands_are_the_ones_ci_runs():
    block = README[README.index("## Quickstart") :]
    commands = re.findall(r"^python -m pip .*$", block.split("```")[1], re.M)
    assert commands == [
        "python -m pip install . && taskqp demo --plot demo.png",
        'python -m pip install -e ".[test]" && python -m pytest',
    ]
    ci = (ROOT / ".ci" / "run").read_text()
    assert commands[1] in ci
    assert "taskqp demo --plot demo.png" in ci


def test_viewer_install_keeps_the_editable_install():
    assert 'pip install -e ".[viewer]"' in README
    assert 'pip install ".[viewer]"' not in README


def test_images_exist():
    for path in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README, re.S):
        image = ROOT / path
        assert image.is_file() and image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path


def test_local_paths_exist():
    for path in ("tasks/", "benchmarks/", "benchmarks/results/", "CHANGELOG.md", "docs/"):
        assert path in README and (ROOT / path).exists(), path
    for name in re.findall(r"`(tasks/[\w.]+\.py)", README):
        assert (ROOT / name).is_file(), name


STEP_TABLE = ROOT / "benchmarks" / "results" / "step_table.json"


def _step_report():
    """benchmarks/step_report.py (standard library only), loaded by path."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "step_report", ROOT / "benchmarks" / "step_report.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _benchmark_medians() -> dict[tuple[str, str], float]:
    """Median µs per step from benchmarks/results/step_table.json, per (problem, contender)."""
    data = json.loads(STEP_TABLE.read_text())
    out: dict[tuple[str, str], float] = {}
    for problem in data["problems"]:
        best: dict[str, float] = {}
        clean: dict[str, bool] = {}
        for s in problem["summaries"]:
            if s["label"] == "placo hard soles":
                continue  # another problem: the soles hard
            family = s["label"].split()[0]
            key = (
                f"taskqp {s['method']}"
                if family == "taskqp"
                else {"pink": "Pink"}.get(family, family)
            )
            ok = not (s["failures"] or s["q_violations"] or s["v_violations"])
            # A contender's best is its fastest run without failures, if it has one.
            if (ok, -s["median_us"]) > (clean.get(key, False), -best.get(key, float("inf"))):
                best[key], clean[key] = s["median_us"], ok
        for key, value in best.items():
            out[(problem["problem"], key)] = value
    return out


def test_benchmark_section_is_the_one_the_command_writes():
    """The README's step section is what `run_all.py --readme --render` writes from the JSON."""
    report = _step_report()
    data = json.loads(STEP_TABLE.read_text())
    assert report.current_block(README) == report.readme_block(data)


def test_benchmark_table_is_taken_from_the_results():
    """The medians in the README's table, against the JSON read here without step_report."""
    section = README[README.index("## Benchmarks") : README.index("## Links")]
    table = section[section.index("| problem | nv |") :].split("\n\n")[0]
    rows = [line for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    header = [c.strip() for c in rows[0].strip("|").split("|")]
    names = {
        "Talos whole body, circle": "talos/circle",
        "Talos whole body, target jumps": "talos/jump",
        "Panda reach, circle": "panda/circle",
        "Panda reach, target jumps": "panda/jump",
    }
    columns = {
        "placo": "placo",
        "Pink (best solver)": "Pink",
        "mink": "mink",
        "taskqp weighted": "taskqp weighted",
        "taskqp lexicographic": "taskqp lexicographic",
    }
    medians = _benchmark_medians()
    checked = 0
    for row in rows[1:]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        problem = names[cells[0]]
        for head, cell in zip(header[2:], cells[2:], strict=True):
            p50 = float(cell.split("/")[0])
            assert p50 == pytest.approx(medians[(problem, columns[head])], abs=0.5 + 1e-9), (
                problem,
                head,
            )
            checked += 1
    assert checked == 4 * 5


def test_benchmark_targets_are_judged_from_the_medians():
    """Each ratio to placo and its pass/miss, recomputed from the JSON's medians."""
    section = README[README.index("## Benchmarks") : README.index("## Links")]
    table = section[section.index("| problem | taskqp |") :].split("\n\n")[0]
    rows = [line for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    names = {
        "Talos whole body, circle": "talos/circle",
        "Talos whole body, target jumps": "talos/jump",
        "Panda reach, circle": "panda/circle",
        "Panda reach, target jumps": "panda/jump",
    }
    limits = {("talos", "weighted"): 1.0, ("talos", "lexicographic"): 1.5}
    limits |= {("panda", "weighted"): 1.5, ("panda", "lexicographic"): 2.0}
    medians = _benchmark_medians()
    for row in rows[1:]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        problem, method = names[cells[0]], cells[1]
        ratio = medians[(problem, f"taskqp {method}")] / medians[(problem, "placo")]
        assert float(cells[2].rstrip("×")) == pytest.approx(ratio, abs=0.005 + 1e-9)
        limit = limits[(problem.split("/")[0], method)]
        assert cells[4] == f"≤ {limit:.1f}×"
        assert cells[5] == ("pass" if ratio <= limit else "**miss**")
    assert len(rows) == 1 + 4 * 2


def test_docs_cite_the_textbooks_not_the_project_notes():
    pages = [p for p in (ROOT / "docs").rglob("*") if p.suffix in (".rst", ".py")]
    pages = [p for p in pages if "_static" not in p.parts and "_build" not in p.parts]
    assert pages
    for page in pages:
        text = page.read_text().lower()
        for phrase in ("seed notes", "seed's", "seed eq", "the notes'"):
            assert phrase not in text, (page.name, phrase)
    theory = (ROOT / "docs" / "theory.rst").read_text()
    for author in ("Liégeois", "Siciliano", "Yoshikawa"):
        assert author in theory


def test_python_blocks_are_found():
    """The block tests below are not vacuous: the README has Python blocks, each found."""
    assert len(README_BLOCKS) == README.count("```python")
    assert len(README_BLOCKS) >= 4
    assert all("import taskqp as tq" in block.code for block in README_BLOCKS)


def test_python_block_finder_reads_indented_blocks():
    text = "x\n\n  ```python\n  import os\n  print(os.sep)\n  ```\n\n```bash\nls\n```\n"
    assert markdown_blocks(text, "t.md") == [Block("t.md:3", "import os\nprint(os.sep)\n")]


@pytest.mark.parametrize("block", README_BLOCKS, ids=[b.where for b in README_BLOCKS])
def test_python_block_runs_on_its_own(block: Block, tmp_path: Path) -> None:
    """Each ```python block runs as written, alone, in a fresh interpreter.

    Every block must run with the ``test`` extra installed; none is skipped.
    """
    run_alone(block, tmp_path)
