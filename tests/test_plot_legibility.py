"""A run's figure can be read without its code: every curve named, no legend on a curve.

Checked on the matplotlib objects of :func:`taskqp.cli.plotting.runs_figure`, drawn with
the Agg renderer: the legends' and tick labels' boxes are the ones written to the PNG.
"""

from __future__ import annotations

from collections.abc import Iterator
from itertools import combinations
from typing import Any

import numpy as np
import pytest

import taskqp as tq
from taskqp.cli.plotting import LIMIT_COLOR, MAX_NAMED_JOINTS, OTHER_JOINTS_COLOR, runs_figure
from taskqp.scenario import Scenario, load_scenario, run_scenario


@pytest.fixture
def figure() -> Iterator[Any]:
    """Draws the figure of some runs and closes it after the test."""
    import matplotlib.pyplot as plt

    figures: list[Any] = []

    def draw(results: list[Any]) -> Any:
        fig = runs_figure(results)
        fig.canvas.draw()
        figures.append(fig)
        return fig

    yield draw
    for fig in figures:
        plt.close(fig)


def _style(line: Any) -> tuple[str, str]:
    from matplotlib.colors import to_hex

    return to_hex(line.get_color()), line.get_linestyle()


def _curves(ax: Any) -> list[Any]:
    """The data curves of a panel (not the 2-point limit and floor lines, nor legend stubs)."""
    return [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]


def _legend_styles(ax: Any) -> dict[tuple[str, str], str]:
    legend = ax.get_legend()
    assert legend is not None, ax.get_ylabel()
    handles = legend.legend_handles
    styles = [_style(h) for h in handles]
    assert len(set(styles)) == len(styles), f"{ax.get_ylabel()!r}: legend styles repeat"
    return dict(zip(styles, [t.get_text() for t in legend.get_texts()], strict=True))


def _check_readable(fig: Any) -> None:
    """The contract of every figure: see each assertion's message."""
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        where = ax.get_ylabel().replace("\n", " ")
        styles = _legend_styles(ax)
        labels = list(styles.values())
        assert len(set(labels)) == len(labels), f"{where}: legend labels repeat: {labels}"
        # the legend lies outside the plotting area, so it covers no curve
        box = ax.get_legend().get_window_extent(renderer)
        assert not box.overlaps(ax.get_window_extent(renderer)), f"{where}: legend on the data"
        # each curve has its colour and line style in the legend: as one entry, or (the
        # joints of several runs) its colour as a solid entry, its style as a black one
        for line in _curves(ax):
            color, style = _style(line)
            split = (color, "-") in styles and ("#000000", style) in styles
            assert (color, style) in styles or split, f"{where}: {color} {style} not in {styles}"
        # tick labels do not touch one another
        lo, hi = sorted(ax.get_ylim())
        ticks = [
            t.label1.get_window_extent(renderer)
            for t in ax.yaxis.get_major_ticks()
            if t.label1.get_visible() and t.label1.get_text() and lo <= t.get_loc() <= hi
        ]
        for a, b in combinations(ticks, 2):
            assert not a.overlaps(b), f"{where}: y tick labels overlap"
        assert "unitless" not in ax.get_ylabel(), where


def test_the_demo_names_each_joint(figure):
    scenario = load_scenario(None)  # what `taskqp demo` runs
    result = run_scenario(scenario, scenario.default_method, steps=30)
    fig = figure([result])
    _check_readable(fig)
    joints = fig.axes[-2]
    names = [n for n in result.joint_limits.names]
    curves = _curves(joints)
    assert len(curves) == len(names) == 4
    assert sorted(ln.get_label() for ln in curves) == sorted(names)
    assert {t.get_text() for t in joints.get_legend().get_texts()} == set(names)
    assert len({_style(ln) for ln in curves}) == 4  # four colours for four joints


def test_a_cost_panel_says_what_it_shows(figure):
    fig = figure([run_scenario(load_scenario("joint_limits"), "lexicographic", steps=20)])
    cost = next(ax for ax in fig.axes if "cost" in ax.get_ylabel())
    assert cost.get_ylabel() == "cost value"  # the quantity; the legend says of which task
    assert [t.get_text() for t in cost.get_legend().get_texts()] == ["L2 joint-limit cost value"]


def test_several_runs_are_told_apart(figure):
    results = [
        run_scenario(load_scenario("joint_limits"), method, steps=150)
        for method in ("nullspace", "lexicographic", "weighted")
    ]
    fig = figure(results)
    _check_readable(fig)
    joints = fig.axes[-2]
    assert len(_curves(joints)) == 3 * 3
    assert {"nullspace", "lexicographic", "weighted"} <= set(_legend_styles(joints).values())


def _frame_scenario(n_links: int, q_init: np.ndarray, steps: int = 10) -> Scenario:
    """A planar arm holding its tip's pose (position in m, orientation in rad)."""
    robot = tq.Robot.planar(n_links=n_links, link_length=0.3, q_min=-1.0, q_max=1.0)
    cfg = tq.Configuration(robot, q_init)
    tip = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=1.0)
    tip.set_target_from_configuration(cfg)
    return Scenario(
        name="frame",
        robot=robot,
        levels=[[tip], [tq.PostureTask(target=q_init, cost=1.0, gain=0.5)]],
        q_init=q_init,
        steps=steps,
        limits=[tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit(v_max=1.0)],
        methods=("lexicographic",),
    )


def test_a_task_keeps_its_colour_from_panel_to_panel(figure):
    fig = figure([run_scenario(_frame_scenario(3, np.array([0.1, 0.2, 0.3])), "lexicographic")])
    _check_readable(fig)
    colours = {}
    for ax in fig.axes[:-2]:
        for line in _curves(ax):
            colours.setdefault(line.get_label().split()[1], set()).add(_style(line)[0])
    assert len(colours["frame:end_effector"]) == 1  # position (m) and orientation (rad) alike
    assert colours["frame:end_effector"] != colours["posture"]  # in the rad panel together


def test_a_robot_with_many_joints_names_those_near_a_limit(figure):
    n = MAX_NAMED_JOINTS + 2
    q_init = np.full(n, 0.2)
    q_init[[3, 9]] = [0.95, -0.97]  # within 10 % of the range [-1, 1] from a limit
    result = run_scenario(_frame_scenario(n, q_init, steps=5), "lexicographic")
    fig = figure([result])
    _check_readable(fig)
    joints = fig.axes[-2]
    labels = [t.get_text() for t in joints.get_legend().get_texts()]
    assert set(labels[:2]) == {"joint4", "joint10"}
    assert labels[2:] == [f"{n - 2} other joints, none within 10 % of a limit"]
    grey = [ln for ln in _curves(joints) if _style(ln)[0] == OTHER_JOINTS_COLOR]
    assert len(grey) == n - 2 and all(ln.get_label().startswith("_") for ln in grey)
    assert all(_style(ln)[0] != LIMIT_COLOR for ln in _curves(joints))


def test_zero_and_the_smallest_decade_are_apart_on_a_symlog_axis(figure):
    """A CoM held in its box: exact zeros, then a few nm; 0 and 10⁻⁹ must not collide."""
    result = run_scenario(load_scenario("joint_limits"), "lexicographic", steps=60)
    result.errors[:, 0] = 0.0
    result.errors[20:40, 0] = np.linspace(5.7e-9, 3.3e-8, 20)
    fig = figure([result])
    _check_readable(fig)
    ax = fig.axes[0]
    assert ax.get_yscale() == "symlog"
    ticks = [t for t in ax.get_yticks() if ax.get_ylim()[0] <= t <= ax.get_ylim()[1]]
    assert ticks[0] == 0.0 and ticks[1] == pytest.approx(1e-9)
    assert ax.get_ylim()[1] >= 3.3e-8  # the largest value is inside the panel
