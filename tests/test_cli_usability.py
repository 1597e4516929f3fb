"""What a person meets on the command line: version, help, hints, table width, plots."""

from __future__ import annotations

import argparse
import importlib.metadata
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import taskqp as tq
from taskqp.backends import PIP_PACKAGES, available_solvers, install_hint
from taskqp.cli import _parser, main
from taskqp.cli.plotting import LIMIT_COLOR, joints_near_limits, runs_figure
from taskqp.cli.reporting import STARTS_AT_LIMIT, summary_rows
from taskqp.exceptions import UnknownSolverError
from taskqp.scenario import Channel, Scenario, load_scenario, run_scenario
from taskqp.scenario.builtin import joint_limits

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ version
def test_the_version_is_written_once():
    tomllib = pytest.importorskip("tomllib")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    source = project["tool"]["scikit-build"]["metadata"]["version"]
    assert source["input"] == "src/taskqp/__init__.py"
    # the installed metadata was read from that file
    assert importlib.metadata.version("taskqp") == tq.__version__, (
        "the installed metadata is older than __version__: reinstall (pip install -e .)"
    )


def test_version_flag_prints_the_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out == f"taskqp {tq.__version__}\n"


def test_changelog_starts_with_the_current_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    versions = re.findall(r"^## (\d+)\.(\d+)\.(\d+)", text, re.M)
    assert versions, "no release heading in CHANGELOG.md"
    assert ".".join(versions[0]) == tq.__version__
    as_tuples = [tuple(map(int, v)) for v in versions]
    assert as_tuples == sorted(as_tuples, reverse=True) and len(set(as_tuples)) == len(as_tuples)


# --------------------------------------------------------------------- help
def _subparser(name: str) -> argparse.ArgumentParser:
    parser = _parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def test_compare_help_explains_every_argument(capsys):
    compare = _subparser("compare")
    options = [a for a in compare._actions if not isinstance(a, argparse._HelpAction)]
    assert {a.dest for a in options} >= {"scenario", "solver", "steps", "plot", "param"}
    for action in options:
        assert action.help and action.help != argparse.SUPPRESS, action.dest
    with pytest.raises(SystemExit):
        main(["compare", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    for action in options:
        assert " ".join(action.help.split()) in out


# ------------------------------------------------------------------- params
def test_unknown_param_lists_what_build_accepts(capsys):
    assert main(["compare", "joint_limits", "--param", "foo=1"]) == 2
    err = capsys.readouterr().err
    assert "'foo'" in err
    for name, p in inspect.signature(joint_limits.build).parameters.items():
        assert f"{name}={p.default!r}" in err


def test_build_with_keyword_catch_all_takes_any_param(tmp_path):
    path = tmp_path / "anything.py"
    path.write_text(
        "from taskqp.scenario.builtin.joint_limits import build as _b\n"
        "def build(**kwargs):\n"
        "    return _b(steps=kwargs.get('steps', 5))\n"
    )
    assert load_scenario(path, steps=3, colour="red").steps == 3


# ------------------------------------------------------------------ solvers
def _uninstalled_solver() -> str:
    installed = set(available_solvers())
    for name in ("clarabel", "piqp", "highs", "mosek", "gurobi"):
        if name not in installed:
            return name
    pytest.skip("every solver with a known package is installed here")


def test_uninstalled_solver_says_what_to_install(capsys):
    name = _uninstalled_solver()
    assert main(["demo", "--steps", "2", "--solver", name]) == 2
    err = capsys.readouterr().err
    assert "unknown or uninstalled solver" in err
    assert f"pip install {PIP_PACKAGES[name]}" in err
    if name in ("clarabel", "piqp", "highs"):
        # the all extra lists them
        assert name.replace("highs", "highspy") in (ROOT / "pyproject.toml").read_text()
        assert "taskqp[all]" in err
    # the library's error says the same
    stack = tq.Stack([[tq.LinearTask(np.eye(2), [0.1, 0.2])]])
    with pytest.raises(UnknownSolverError, match=re.escape(f"pip install {PIP_PACKAGES[name]}")):
        tq.solve(stack, np.zeros(2), 0.01, method="weighted", solver=name)


def test_install_hint_knows_only_real_packages():
    assert install_hint("qpsolvers:highs").startswith("; install it with `pip install highspy`")
    assert install_hint("no-such-solver") == ""


# -------------------------------------------------------------- table width
def _compare_output(env_extra: dict[str, str]) -> list[str]:
    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    env.update(env_extra)
    out = subprocess.run(
        [sys.executable, "-m", "taskqp", "compare", "joint_limits", "--steps", "150"],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        env=env,
        check=True,
    ).stdout
    return out.splitlines()


def test_piped_tables_are_not_wrapped_at_80_columns():
    lines = _compare_output({})
    row = next(line for line in lines if "joint position margin (min)" in line)
    # the whole row on one line: the closed form's violation and the QPs' margins
    assert "VIOLATED by" in row and row.count("rad") >= 3
    assert max(len(line) for line in lines if "│" in line) > 80


def test_tables_fit_a_given_width():
    lines = _compare_output({"COLUMNS": "70"})
    assert max(len(line) for line in lines if "│" in line) <= 70


# ------------------------------------------------------------------ reports
def test_labels_do_not_repeat_the_task_name():
    assert Channel(2, "joint-limit cost", "cost value", "").quantity_after_task == "value"
    assert Channel(4, "posture", "posture", "rad").quantity_after_task == ""
    assert Channel(1, "tip", "position", "m").quantity_after_task == "position"
    result = run_scenario(load_scenario("joint_limits"), "lexicographic", steps=5)
    labels = [row.label for row in summary_rows(result)]
    assert "L2 joint-limit cost: value (unitless)" in labels
    assert not any("cost cost" in label for label in labels)


def _at_limit_scenario() -> Scenario:
    robot = tq.Robot.planar(n_links=2, link_length=0.5, q_min=-1.0, q_max=1.0)
    q_init = np.array([0.3, 1.0])  # the elbow exactly on its upper limit
    return Scenario(
        name="at_limit",
        robot=robot,
        levels=[[tq.PostureTask(target=q_init, cost=1.0, gain=0.5)]],
        q_init=q_init,
        steps=5,
        limits=[tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit(v_max=1.0)],
        methods=("lexicographic",),
    )


def test_a_joint_that_starts_on_its_limit_is_said_to():
    result = run_scenario(_at_limit_scenario(), "lexicographic")
    row = next(r for r in summary_rows(result) if r.label == "joint position margin (min)")
    assert row.ok and STARTS_AT_LIMIT in row.cells[1] and "joint2" in row.cells[1]
    # a joint that reaches its limit during the run is not said to have started there
    result = run_scenario(load_scenario("joint_limits"), "lexicographic")
    row = next(r for r in summary_rows(result) if r.label == "joint position margin (min)")
    assert result.worst_position_margin[0] <= 1e-9 and STARTS_AT_LIMIT not in row.cells[1]


# -------------------------------------------------------------------- plots
def _joint_panel(fig):
    return fig.axes[-2]


def test_joint_legend_names_the_joints_near_a_limit():
    import matplotlib.pyplot as plt

    results = [run_scenario(load_scenario("joint_limits"), m, steps=150) for m in
               ("lexicographic", "nullspace")]  # fmt: skip
    # the runner's own margins, as a fraction of each range: an independent measure
    expected = set()
    for r in results:
        span = r.joint_limits.q_upper - r.joint_limits.q_lower
        near = np.min(r.position_margin, axis=0) / span <= 0.1
        expected |= {n for n, is_near in zip(r.joint_limits.names, near, strict=True) if is_near}
    assert expected and expected != set(results[0].joint_limits.names)  # some, not all
    assert set(joints_near_limits(results)) == expected
    fig = runs_figure(results)
    try:
        ax = _joint_panel(fig)
        legend = {t.get_text() for t in ax.get_legend().get_texts()}
        # three joints: every one is named (a robot with more than MAX_NAMED_JOINTS names
        # only the near ones: test_plot_legibility.py)
        assert legend - {"lexicographic", "nullspace"} == set(results[0].joint_limits.names)
        # the joints' curves (one point per sample) are never in the limit lines' red
        joint_lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 151]
        assert len(joint_lines) == 2 * 3
        assert all(ln.get_color() != LIMIT_COLOR for ln in joint_lines)
        assert any(ln.get_color() == LIMIT_COLOR for ln in ax.get_lines())  # the limits are
    finally:
        plt.close(fig)


def test_exact_zero_errors_are_drawn_on_a_symlog_axis():
    import matplotlib.pyplot as plt

    result = run_scenario(load_scenario("joint_limits"), "lexicographic", steps=20)
    result.errors[:, 0] = 0.0  # the tip error, as a hard constraint would hold it
    fig = runs_figure([result])
    try:
        ax = fig.axes[0]
        assert ax.get_yscale() == "symlog"
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert any(label.endswith("= 0 throughout") for label in labels)
        line = next(ln for ln in ax.get_lines() if ln.get_label().endswith("0 throughout"))
        assert np.all(np.asarray(line.get_ydata()) == 0.0)  # drawn at 0, not at a floor
        # a panel without zeros keeps its log axis
        assert fig.axes[1].get_yscale() == "log"
    finally:
        plt.close(fig)
