"""Figures of runs (matplotlib, Agg backend: no display needed).

One figure per run, or one for several runs of a scenario overlaid:

1. task error of each level over time (log scale; each unit in its own panel;
   a panel holding exact zeros, e.g. a CoM held by a hard constraint, takes a
   symmetric-log axis, linear around 0),
2. metrics with a floor (a distance against a safety distance), over time,
3. each joint's position inside its range (0 = lower limit, 1 = upper limit;
   limits in red, which no joint is drawn in; the legend names the joints
   that come within :data:`NEAR_LIMIT` of a limit),
4. solve time per step (µs).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import InvalidInputError
from .scenario import RunResult

_FLOOR = 1e-12  # smallest value a log axis is asked to show
#: A joint is named in the legend when it comes this close to a limit (fraction of its range).
NEAR_LIMIT = 0.1
#: At most this many joints are named (the closest to their limits).
MAX_NAMED_JOINTS = 12
#: Colour of the limit lines and bands; joint colours are chosen without it.
LIMIT_COLOR = "#d62728"
#: Joint colours: matplotlib's tab10 without its red.
JOINT_COLORS = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b",
    "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
)  # fmt: skip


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
    """The matplotlib figure :func:`plot_runs` writes (close it with ``plt.close``)."""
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
    fig, axes = plt.subplots(n_panels, 1, figsize=(10, 2.6 * n_panels), sharex=True)
    styles = ["-", "--", ":", "-."]
    many = len(results) > 1
    for ax, unit in zip(axes, units, strict=False):
        series = [
            (ri, i) for ri, r in enumerate(results) for i, ch in enumerate(r.channels)
            if ch.unit == unit
        ]  # fmt: skip
        values = np.concatenate([np.abs(results[ri].errors[:, i]) for ri, i in series])
        has_zero = bool(np.any(values == 0.0))
        if has_zero:
            # linear around 0 up to the smallest nonzero error, logarithmic above
            positive = values[values > 0.0]
            ax.set_yscale("symlog", linthresh=float(positive.min()) if positive.size else _FLOOR)
            ax.set_ylim(bottom=0.0)
        else:
            ax.set_yscale("log")
        for ri, i in series:
            r, ch = results[ri], results[ri].channels[i]
            level = "hard" if ch.level == 0 else f"L{ch.level}"
            label = f"{level} {ch.task} {ch.quantity_after_task}".rstrip()
            e = np.abs(r.errors[:, i])
            if not np.any(e):
                label += " = 0 throughout"
            if many:
                label += f" [{r.method}]"
            y = e if has_zero else np.maximum(e, _FLOOR)
            ax.plot(r.t + r.dt, y, styles[ri % 4], lw=1.2, label=label)
        ax.set_ylabel(f"task error ({unit})" if unit else "task error (unitless)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best", ncol=2)

    for n, (i, name) in enumerate(floored):
        ax = axes[len(units) + n]
        for ri, r in enumerate(results):
            label = r.method if many else name
            values = r.metric_values[:, i]
            t = r.t + r.dt
            if values.size == t.size + 1:  # measured at the start too
                t = np.concatenate([[0.0], t])
            ax.plot(t, values, styles[ri % 4], lw=1.2, label=label)
        floor = results[0].metric_floors[i]
        if floor is not None and np.isfinite(floor):
            unit = results[0].metric_units[i]
            ax.axhline(floor, color="red", lw=1.5, label=f"floor {floor:g} {unit}")
        ax.set_ylabel(f"{name}\n({results[0].metric_units[i]})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")

    ax = axes[-2]
    named = set(joints_near_limits(results))
    for ri, r in enumerate(results):
        lim = r.joint_limits
        t = np.concatenate([[0.0], r.t + r.dt])
        for n, (j, x) in enumerate(_joint_fractions(r)):
            # colour = joint, line style = formulation
            joint_label = lim.names[j] if ri == 0 and lim.names[j] in named else None
            color = JOINT_COLORS[n % len(JOINT_COLORS)]
            ax.plot(t, x, styles[ri % 4], color=color, lw=1.0, label=joint_label)
    ax.axhspan(1.0, max(1.05, ax.get_ylim()[1]), color=LIMIT_COLOR, alpha=0.08)
    ax.axhspan(min(-0.05, ax.get_ylim()[0]), 0.0, color=LIMIT_COLOR, alpha=0.08)
    ax.axhline(0.0, color=LIMIT_COLOR, lw=1.5)
    ax.axhline(1.0, color=LIMIT_COLOR, lw=1.5)
    ax.set_ylabel("joint position\n(0 = lower, 1 = upper limit)")
    ax.grid(True, alpha=0.3)
    if many:
        for ri, r in enumerate(results):
            ax.plot([], [], styles[ri % 4], color="black", lw=1.0, label=r.method)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best", ncol=2)

    ax = axes[-1]
    for ri, r in enumerate(results):
        ax.plot(r.t + r.dt, r.solve_time_us, styles[ri % 4], lw=1.0, label=r.method)
    ax.set_yscale("log")
    ax.set_ylabel("solve time (µs)")
    ax.set_xlabel("time (s)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")

    r0 = results[0]
    if title is None:
        how = ", ".join(r.method for r in results)
        title = f"{r0.scenario} ({r0.robot}): {how}"
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_run(result: RunResult, path: str | Path, title: str | None = None) -> Path:
    """Write a PNG of one run and return its path."""
    return plot_runs([result], path, title)
