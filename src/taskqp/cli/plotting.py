"""Figures of runs (matplotlib, Agg backend: no display needed).

One figure per run, or one for several runs of a scenario overlaid:

1. task error of each level over time (log scale; each unit in its own panel;
   a panel holding exact zeros, e.g. a CoM held by a hard constraint, takes a
   symmetric-log axis, linear around 0; a panel of quantities without a unit,
   such as a cost's value, is labelled with what they are),
2. metrics with a floor (a distance against a safety distance), over time,
3. each joint's position inside its range (0 = lower limit, 1 = upper limit;
   limits in red, which no joint is drawn in; the legend names every joint of a
   robot with at most :data:`MAX_NAMED_JOINTS`, else the joints that come within
   :data:`NEAR_LIMIT` of a limit, the others in grey under one entry),
4. solve time per step (µs).

Legends sit beside their panel, never over a curve; a task keeps its colour in
every panel, and when runs are overlaid each has its own line style.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InvalidInputError
from ..scenario import RunResult

_FLOOR = 1e-12  # smallest value a log axis is asked to show
#: A joint is named in the legend when it comes this close to a limit (fraction of its range).
NEAR_LIMIT = 0.1
#: At most this many joints are named: every joint of a robot with this many or fewer,
#: else those closest to their limits, the others drawn in :data:`OTHER_JOINTS_COLOR`.
MAX_NAMED_JOINTS = 12
#: Colour of the limit lines and bands, and of a metric's floor; no curve is drawn in it.
LIMIT_COLOR = "#d62728"
#: Curve colours (tasks, named joints, runs): matplotlib's tab20, dark shades first,
#: without its two reds. Distinct for up to 18 curves.
COLORS = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b",
    "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
    "#aec7e8", "#ffbb78", "#98df8a", "#c5b0d5", "#c49c94",
    "#f7b6d2", "#c7c7c7", "#dbdb8d", "#9edae5",
)  # fmt: skip
#: Colour of the joints the legend does not name (one legend entry for all of them).
OTHER_JOINTS_COLOR = "#bbbbbb"
#: Line style of each run when several are overlaid (the colour is the task or joint).
STYLES = ("-", "--", ":", "-.")
#: Legends sit to the right of their panel, never over its curves.
_LEGEND = dict(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
#: At most this many labelled ticks on a symmetric-log axis (one every k decades).
_MAX_SYMLOG_TICKS = 7


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _error_units(results: Sequence[RunResult]) -> list[str]:
    units: list[str] = []
    for r in results:
        for ch in r.channels:
            if ch.unit not in units:
                units.append(ch.unit)
    return units


def _joint_fractions(result: RunResult) -> list[tuple[int, np.ndarray]]:
    """``(joint, position as a fraction of its range)`` for each joint with a finite range."""
    lim = result.joint_limits
    span = lim.q_upper - lim.q_lower
    finite = np.flatnonzero(np.isfinite(span) & (span > 0))
    return [(int(j), (result.q[:, lim.idx_q[j]] - lim.q_lower[j]) / span[j]) for j in finite]


def joints_near_limits(
    results: Sequence[RunResult], near: float = NEAR_LIMIT, at_most: int = MAX_NAMED_JOINTS
) -> list[str]:
    """Joints that come within ``near`` (a fraction of their range) of a limit in any run.

    The closest first, at most ``at_most`` of them: the joints a plot's legend names.
    """
    closest: dict[str, float] = {}
    for r in results:
        for j, x in _joint_fractions(r):
            distance = float(np.min(np.minimum(x, 1.0 - x)))
            name = r.joint_limits.names[j]
            closest[name] = min(distance, closest.get(name, np.inf))
    near_ones = [name for name, d in closest.items() if d <= near]
    return sorted(near_ones, key=lambda name: closest[name])[:at_most]


def plot_runs(results: Sequence[RunResult], path: str | Path, title: str | None = None) -> Path:
    """Write a PNG of one or several runs (same scenario) and return its path."""
    plt = _pyplot()
    fig = runs_figure(results, title)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def runs_figure(results: Sequence[RunResult], title: str | None = None) -> Any:
    """The matplotlib figure :func:`plot_runs` writes (close it with ``plt.close``).

    Every curve can be told from the legend beside its panel: one colour per task
    (the same in every panel) or per named joint, one line style per run; a panel
    showing one quantity of several runs colours the runs.
    """
    if not results:
        raise InvalidInputError("plot_runs needs at least one run")
    plt = _pyplot()
    units = _error_units(results)
    floored = [
        (i, name)
        for i, (name, floor) in enumerate(
            zip(results[0].metric_names, results[0].metric_floors, strict=False)
        )
        if floor is not None
    ]
    n_panels = len(units) + 2 + len(floored)
    fig, axes = plt.subplots(n_panels, 1, figsize=(12, 2.6 * n_panels), sharex=True, squeeze=False)
    axes = list(axes[:, 0])
    colors = _task_colors(results)
    for ax, unit in zip(axes, units, strict=False):
        _error_panel(ax, results, unit, colors)
    for ax, (i, name) in zip(axes[len(units) :], floored, strict=False):
        _floor_panel(ax, results, i, name)
    _joint_panel(axes[-2], results)
    _time_panel(axes[-1], results)
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(**_LEGEND)
    r0 = results[0]
    if title is None:
        how = ", ".join(r.method for r in results)
        title = f"{r0.scenario} ({r0.robot}): {how}"
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _task_colors(results: Sequence[RunResult]) -> dict[str, str]:
    """One colour per task, in the order the tasks are first measured."""
    tasks = dict.fromkeys(ch.task for r in results for ch in r.channels)
    return {task: COLORS[n % len(COLORS)] for n, task in enumerate(tasks)}


def _error_panel(ax: Any, results: Sequence[RunResult], unit: str, colors: dict[str, str]) -> None:
    """Task errors measured in ``unit``, one curve per task and run."""
    many = len(results) > 1
    series = [
        (ri, i) for ri, r in enumerate(results) for i, ch in enumerate(r.channels)
        if ch.unit == unit
    ]  # fmt: skip
    values = np.concatenate([np.abs(results[ri].errors[:, i]) for ri, i in series])
    has_zero = bool(np.any(values == 0.0))
    if has_zero:
        _symlog_axis(ax, values)
    else:
        ax.set_yscale("log")
    # One colour per task, kept from panel to panel; a second quantity of one task in
    # the same unit takes a free colour. A panel of one quantity seen in several runs
    # colours the runs instead (each run also keeps its line style).
    keys = dict.fromkeys((results[ri].channels[i].task, results[ri].channels[i].quantity)
                         for ri, i in series)  # fmt: skip
    key_color: dict[tuple[str, str], str] = {}
    for task, quantity in keys:
        color = colors[task]
        if color in key_color.values():
            color = next((c for c in COLORS if c not in key_color.values()), color)
        key_color[(task, quantity)] = color
    by_run = many and len(keys) == 1
    for ri, i in series:
        r, ch = results[ri], results[ri].channels[i]
        level = "hard" if ch.level == 0 else f"L{ch.level}"
        label = f"{level} {ch.task} {ch.quantity_after_task}".rstrip()
        e = np.abs(r.errors[:, i])
        if not np.any(e):
            label += " = 0 throughout"
        if many:
            label += f" [{r.method}]"
        color = COLORS[ri % len(COLORS)] if by_run else key_color[(ch.task, ch.quantity)]
        y = e if has_zero else np.maximum(e, _FLOOR)
        ax.plot(r.t + r.dt, y, STYLES[ri % len(STYLES)], color=color, lw=1.2, label=label)
    if unit:
        ax.set_ylabel(f"task error ({unit})")
    else:
        # No physical unit to give: name what the curves are (a cost's value, a residual);
        # the legend says of which task.
        quantities = dict.fromkeys(results[ri].channels[i].quantity for ri, i in series)
        ax.set_ylabel("\n".join(quantities))
    ax.grid(True, which="both", alpha=0.3)


def _symlog_axis(ax: Any, values: np.ndarray) -> None:
    """Linear from 0 up to a decade below the smallest nonzero value, logarithmic above.

    The threshold is a power of ten, so 0 and the decade ticks are evenly spaced and
    never drawn on top of each other; at most :data:`_MAX_SYMLOG_TICKS` are labelled.
    """
    from matplotlib.ticker import FixedLocator, NullLocator

    positive = values[values > 0.0]
    if not positive.size:
        ax.set_yscale("symlog", linthresh=_FLOOR)
        ax.set_ylim(-_FLOOR, _FLOOR)
        ax.yaxis.set_major_locator(FixedLocator([0.0]))
        return
    low = int(np.floor(np.log10(positive.min())))
    top = 2.0 * positive.max()  # a third of a decade above the largest value
    high = max(int(np.floor(np.log10(top))), low + 1)
    ax.set_yscale("symlog", linthresh=10.0**low, linscale=1.0)
    ax.set_ylim(0.0, max(top, 10.0**high))
    step = int(np.ceil((high - low + 1) / (_MAX_SYMLOG_TICKS - 1)))
    decades = [10.0**k for k in range(high, low - 1, -step)]
    ax.yaxis.set_major_locator(FixedLocator([0.0, *sorted(decades)]))
    ax.yaxis.set_minor_locator(NullLocator())


def _floor_panel(ax: Any, results: Sequence[RunResult], i: int, name: str) -> None:
    """Metric ``i`` of each run against its floor (e.g. a distance and a safety distance)."""
    many = len(results) > 1
    for ri, r in enumerate(results):
        label = r.method if many else name
        values = r.metric_values[:, i]
        t = r.t + r.dt
        if values.size == t.size + 1:  # measured at the start too
            t = np.concatenate([[0.0], t])
        color = COLORS[ri % len(COLORS)]
        ax.plot(t, values, STYLES[ri % len(STYLES)], color=color, lw=1.2, label=label)
    floor = results[0].metric_floors[i]
    if floor is not None and np.isfinite(floor):
        unit = results[0].metric_units[i]
        ax.axhline(floor, color=LIMIT_COLOR, lw=1.5, label=f"floor {floor:g} {unit}")
    ax.set_ylabel(f"{name}\n({results[0].metric_units[i]})")
    ax.grid(True, alpha=0.3)


def _joint_panel(ax: Any, results: Sequence[RunResult]) -> None:
    """Each joint's position in its range; colour = joint, line style = run."""
    many = len(results) > 1
    names = [results[0].joint_limits.names[j] for j, _ in _joint_fractions(results[0])]
    named = names if len(names) <= MAX_NAMED_JOINTS else joints_near_limits(results)
    color_of = {name: COLORS[n % len(COLORS)] for n, name in enumerate(named)}
    others = [name for name in names if name not in color_of]
    for ri, r in enumerate(results):
        lim = r.joint_limits
        t = np.concatenate([[0.0], r.t + r.dt])
        style = STYLES[ri % len(STYLES)]
        for j, x in _joint_fractions(r):
            name = lim.names[j]
            if name in color_of:
                label = name if ri == 0 else None
                ax.plot(t, x, style, color=color_of[name], lw=1.2, label=label, zorder=3)
            else:
                ax.plot(t, x, style, color=OTHER_JOINTS_COLOR, lw=0.8, zorder=2)
    if others:
        # Unnamed joints are all far from their limits unless the near ones were cut at
        # MAX_NAMED_JOINTS.
        far = (
            ""
            if len(named) == MAX_NAMED_JOINTS
            else f", none within {100 * NEAR_LIMIT:g} % of a limit"
        )
        ax.plot([], [], "-", color=OTHER_JOINTS_COLOR, lw=0.8,
                label=f"{len(others)} other joints{far}")  # fmt: skip
    ax.axhspan(1.0, max(1.05, ax.get_ylim()[1]), color=LIMIT_COLOR, alpha=0.08)
    ax.axhspan(min(-0.05, ax.get_ylim()[0]), 0.0, color=LIMIT_COLOR, alpha=0.08)
    ax.axhline(0.0, color=LIMIT_COLOR, lw=1.5)
    ax.axhline(1.0, color=LIMIT_COLOR, lw=1.5)
    ax.set_ylabel("joint position\n(0 = lower, 1 = upper limit)")
    ax.grid(True, alpha=0.3)
    if many:
        for ri, r in enumerate(results):
            ax.plot([], [], STYLES[ri % len(STYLES)], color="black", lw=1.0, label=r.method)


def _time_panel(ax: Any, results: Sequence[RunResult]) -> None:
    """Solve time of each step, one curve per run."""
    for ri, r in enumerate(results):
        color = COLORS[ri % len(COLORS)]
        ax.plot(r.t + r.dt, r.solve_time_us, STYLES[ri % len(STYLES)], color=color, lw=1.0,
                label=r.method)  # fmt: skip
    ax.set_yscale("log")
    ax.set_ylabel("solve time (µs)")
    ax.set_xlabel("time (s)")
    ax.grid(True, alpha=0.3)


def plot_run(result: RunResult, path: str | Path, title: str | None = None) -> Path:
    """Write a PNG of one run and return its path."""
    return plot_runs([result], path, title)
