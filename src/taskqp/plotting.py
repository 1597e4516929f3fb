"""Figures of runs (matplotlib, Agg backend: no display needed).

One figure per run, or one for several runs of a scenario overlaid:

1. task error of each level over time (log scale; each unit in its own panel),
2. metrics with a floor (a distance against a safety distance), over time,
3. each joint's position inside its range (0 = lower limit, 1 = upper limit),
4. solve time per step (µs).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .exceptions import InvalidInputError
from .scenario import RunResult

_FLOOR = 1e-12  # log axes cannot show exact zeros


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


def plot_runs(results: Sequence[RunResult], path: str | Path, title: str | None = None) -> Path:
    """Write a PNG of one or several runs (same scenario) and return its path."""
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
        for ri, r in enumerate(results):
            t = r.t + r.dt
            for i, ch in enumerate(r.channels):
                if ch.unit != unit:
                    continue
                level = "hard" if ch.level == 0 else f"L{ch.level}"
                label = f"{level} {ch.task} {ch.quantity}"
                if many:
                    label += f" [{r.method}]"
                ax.semilogy(
                    t, np.maximum(r.errors[:, i], _FLOOR), styles[ri % 4], lw=1.2, label=label
                )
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
        if np.isfinite(floor):
            unit = results[0].metric_units[i]
            ax.axhline(floor, color="red", lw=1.5, label=f"floor {floor:g} {unit}")
        ax.set_ylabel(f"{name}\n({results[0].metric_units[i]})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")

    ax = axes[-2]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ri, r in enumerate(results):
        lim = r.joint_limits
        span = lim.q_upper - lim.q_lower
        t = np.concatenate([[0.0], r.t + r.dt])
        finite = np.flatnonzero(np.isfinite(span) & (span > 0))
        for n, j in enumerate(finite):
            x = (r.q[:, lim.idx_q[j]] - lim.q_lower[j]) / span[j]
            # colour = joint, line style = formulation
            label = lim.names[j] if ri == 0 and len(finite) <= 10 else None
            ax.plot(t, x, styles[ri % 4], color=colors[n % len(colors)], lw=1.0, label=label)
    ax.axhspan(1.0, max(1.05, ax.get_ylim()[1]), color="red", alpha=0.08)
    ax.axhspan(min(-0.05, ax.get_ylim()[0]), 0.0, color="red", alpha=0.08)
    ax.axhline(0.0, color="red", lw=1.5)
    ax.axhline(1.0, color="red", lw=1.5)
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
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_run(result: RunResult, path: str | Path, title: str | None = None) -> Path:
    """Write a PNG of one run and return its path."""
    return plot_runs([result], path, title)
