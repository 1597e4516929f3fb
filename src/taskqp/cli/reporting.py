"""Human-readable summaries of runs: numbers with units, no raw arrays.

:func:`summary_rows` turns a :class:`~taskqp.scenario.RunResult` into labelled
rows; :func:`print_summary` and :func:`print_comparison` lay them out as rich tables.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scenario import RunResult

_PREFIXES = ((1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n"))
#: Width of the tables when the output is neither a terminal nor sized by ``COLUMNS``
#: (a pipe or a log file): wide enough that no row wraps.
UNBOUNDED_WIDTH = 240
#: Below this, a position margin counts as touching the limit (rad or m), not violating it.
VIOLATION_TOLERANCE = 1e-9


def _terminal_columns() -> int | None:
    """Columns of the terminal the user sits at, even when stdout is piped (``| tee log``)."""
    for stream in (sys.__stderr__, sys.__stdin__, sys.__stdout__):
        try:
            return os.get_terminal_size(stream.fileno()).columns if stream else None
        except (AttributeError, OSError, ValueError):
            continue
    return None


def make_console(stderr: bool = False) -> Any:
    """A rich console whose tables take the terminal's width.

    On a terminal rich measures it; ``COLUMNS`` sets it explicitly. Piped
    output takes the width of the terminal still attached to stderr or stdin,
    and output with no terminal at all (a log file) is not wrapped, instead of
    rich's fallback of 80 columns.
    """
    from rich.console import Console

    probe = Console(stderr=stderr, highlight=False)
    if probe.is_terminal or os.environ.get("COLUMNS", "").isdigit():
        return probe
    return Console(stderr=stderr, highlight=False, width=_terminal_columns() or UNBOUNDED_WIDTH)


def format_quantity(value: float, unit: str, digits: int = 3) -> str:
    """``0.00123, "m"`` → ``"1.23 mm"``; SI prefixes for m, rad, rad/s, s; µs → ms above 1000."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if math.isinf(value):
        return "∞" if value > 0 else "−∞"
    if unit == "µs":
        if abs(value) >= 1000:
            return f"{value / 1000:.{digits}g} ms"
        return f"{value:.{digits}g} µs"
    if unit in ("m", "rad", "rad/s", "m/s", "s"):
        if value == 0:
            return f"0 {unit}"
        mag = abs(value)
        for scale, prefix in _PREFIXES:
            if mag >= scale * 0.9995:
                return f"{value / scale:.{digits}g} {prefix}{unit}"
        return f"{value:.{digits - 1}e} {unit}"
    text = f"{value:.{digits}g}"
    return f"{text} {unit}".strip()


@dataclass
class Row:
    """One line of a summary: section, label, then formatted cells."""

    section: str
    label: str
    cells: tuple[str, ...]
    ok: bool | None = None
    #: Cell shown when runs are compared side by side.
    key: int = -1


def _level_name(level: int) -> str:
    return "hard" if level == 0 else f"L{level}"


#: Quantities of a hard equality constraint held to the run's ``constraint_tolerance``.
HELD_QUANTITIES = ("position", "orientation")


def held_to_tolerance(errors: np.ndarray, tolerance: float) -> bool:
    """A hard equality's error within ``tolerance`` at every step from the first one it is.

    A constraint that starts on its target (a foot) must stay within it throughout;
    one that starts off (a gain below 1 closing the gap) from when it gets there.
    Never within it is a failure too.
    """
    inside = np.flatnonzero(errors <= tolerance)
    return bool(inside.size) and bool(np.all(errors[inside[0] :] <= tolerance))


def task_rows(result: RunResult) -> list[Row]:
    """Median and max of each task quantity over the run.

    A hard constraint's position and orientation (level 0, in m and rad) carry a
    verdict when the run has a ``constraint_tolerance``: :func:`held_to_tolerance`.
    """
    rows = []
    tol = result.constraint_tolerance
    for i, ch in enumerate(result.channels):
        e = result.errors[:, i]
        held = tol is not None and ch.level == 0 and ch.quantity in HELD_QUANTITIES
        rows.append(
            Row(
                "task",
                f"{_level_name(ch.level)} {ch.task}"
                + (f": {ch.quantity_after_task}" if ch.quantity_after_task else "")
                + ("" if ch.unit else " (unitless)"),
                (
                    format_quantity(float(np.median(e)), ch.unit),
                    format_quantity(float(np.max(e)), ch.unit)
                    + (f" (≤ {format_quantity(tol, ch.unit)})" if held and tol else ""),
                ),
                held_to_tolerance(e, tol) if held and tol is not None else None,
            )
        )
    return rows


#: Said of a joint whose smallest margin is the one it started with: on its limit.
STARTS_AT_LIMIT = "at its limit in the initial posture"


def margin_text(
    margin: float,
    joint: str,
    unit: str,
    starts_at_limit: bool = False,
    tolerance: float = 0.0,
) -> tuple[str, bool]:
    """``"0.12 rad (joint3)"`` or ``"VIOLATED by 0.3 rad (joint3)"``, and whether it holds.

    ``starts_at_limit``: the joint sat on its limit from the first sample (e.g. a
    model's reference posture with a gripper closed), which the text says.
    ``tolerance``: how far past the limit the run's backend may go by its stated
    accuracy (:attr:`~taskqp.scenario.RunResult.limit_tolerance`: 1e-8 relative
    for DAQP, 1e-6 for OSQP); an overshoot within it holds, and the text says by
    how much and why.
    """
    if math.isinf(margin):
        return "no finite limit", True
    if margin < -max(VIOLATION_TOLERANCE, tolerance):
        return f"VIOLATED by {format_quantity(-margin, unit)} ({joint})", False
    if margin < -VIOLATION_TOLERANCE:
        return (
            f"past by {format_quantity(-margin, unit)} ({joint}), within the backend's "
            f"tolerance {format_quantity(tolerance, unit)}",
            True,
        )
    where = f"{joint}, {STARTS_AT_LIMIT}" if starts_at_limit else joint
    return f"{format_quantity(max(margin, 0.0), unit)} ({where})", True


def _starts_at_limit(result: RunResult, joint: str) -> bool:
    names = result.joint_limits.names
    if joint not in names or result.position_margin.shape[0] == 0:
        return False
    return abs(float(result.position_margin[0, names.index(joint)])) <= VIOLATION_TOLERANCE


def summary_rows(result: RunResult) -> list[Row]:
    """Every row of a run's summary: tasks, metrics, limits, then the solver."""
    return [*task_rows(result), *_metric_rows(result), *_limit_rows(result), *_solver_rows(result)]


def _metric_rows(result: RunResult) -> list[Row]:
    floors = result.metric_floors or [None] * len(result.metric_names)
    columns = zip(
        result.metric_names,
        result.metric_units,
        result.metric_tolerances,
        result.metric_worst,
        result.metric_values.T,
        floors,
        strict=True,
    )
    return [
        _floor_row(name, unit, values, floor)
        if floor is not None
        else _metric_row(name, unit, tol, which, values)
        for name, unit, tol, which, values, floor in columns
    ]


def _floor_row(name: str, unit: str, values: np.ndarray, floor: float) -> Row:
    """A signed quantity kept above a floor (a distance): its median and its lowest."""
    lowest = float(np.min(values))
    return Row(
        "metric",
        name,
        (
            format_quantity(float(np.median(values)), unit),
            f"{format_quantity(lowest, unit)} (min, ≥ {format_quantity(floor, unit)})",
        ),
        lowest >= floor,
    )


def _metric_row(name: str, unit: str, tol: float | None, which: str, values: np.ndarray) -> Row:
    """A metric's median size and its worst (largest, or smallest for a ``"min"`` metric)."""
    worst = float(np.max(np.abs(values)) if which == "max" else np.min(np.abs(values)))
    ok = None if tol is None else float(np.max(np.abs(values))) <= tol
    limit = "" if tol is None else f" (≤ {format_quantity(tol, unit)})"
    if which == "min":
        limit += " (min)"
    return Row(
        "metric",
        name,
        (
            format_quantity(float(np.median(np.abs(values))), unit),
            format_quantity(worst, unit) + limit,
        ),
        ok,
    )


def _limit_rows(result: RunResult) -> list[Row]:
    pos, pos_joint = result.worst_position_margin
    vel, vel_joint = result.worst_velocity_margin
    tolerance = result.limit_tolerance
    starts = _starts_at_limit(result, pos_joint)
    pos_text, pos_ok = margin_text(pos, pos_joint, "rad", starts, tolerance * result.dt)
    vel_text, vel_ok = margin_text(vel, vel_joint, "rad/s", tolerance=tolerance)
    return [
        Row("limits", "joint position margin (min)", ("", pos_text), pos_ok),
        Row("limits", "joint velocity margin (min)", ("", vel_text), vel_ok),
    ]


def _solver_rows(result: RunResult) -> list[Row]:
    n_fail = len(result.failures)
    times = result.solve_time_us
    return [
        Row("solver", "solver failures", ("", f"{n_fail} of {result.steps} steps"), n_fail == 0),
        Row(
            "solver",
            "solve time per step (median / p95)",
            (
                format_quantity(float(np.median(times)), "µs"),
                format_quantity(float(np.percentile(times, 95)), "µs"),
            ),
            key=0,
        ),
    ]


def _mark(ok: bool | None) -> str:
    return "" if ok is None else ("[green]ok[/green]" if ok else "[bold red]FAIL[/bold red]")


def run_title(result: RunResult) -> str:
    """``"planar_arm · lexicographic (daqp) · 400 steps × 10 ms"``."""
    how = result.method if result.solver == "closed form" else f"{result.method} ({result.solver})"
    limits = "" if result.limits_enforced else " · hard limits not enforced"
    return (
        f"{result.scenario} · {how} · {result.steps} steps × "
        f"{format_quantity(result.dt, 's')}{limits}"
    )


def print_summary(result: RunResult, console: Any = None) -> None:
    """Print a run's summary table (rich)."""
    from rich.table import Table

    console = console or make_console()
    table = Table(title=run_title(result), title_justify="left")
    table.add_column("what")
    table.add_column("median", justify="right")
    table.add_column("max / worst", justify="right")
    table.add_column("", justify="left")
    section = None
    for row in summary_rows(result):
        if section is not None and row.section != section:
            table.add_section()
        section = row.section
        table.add_row(row.label, *row.cells, _mark(row.ok))
    console.print(table)
    if result.failures:
        step, message = result.failures[0]
        console.print(f"[red]first solver failure at step {step}:[/red] {message}")


def print_comparison(results: Sequence[RunResult], console: Any = None) -> None:
    """Print several runs of one scenario side by side: worst value of each row per run."""
    from rich.table import Table

    console = console or make_console()
    table = Table(
        title=f"{results[0].scenario}: formulations side by side (worst over the run; time: median)"
    )
    table.add_column("what")
    for r in results:
        head = r.method if r.solver == "closed form" else f"{r.method}\n({r.solver})"
        table.add_column(head, justify="right")
    per_run = [summary_rows(r) for r in results]
    section = None
    for i, row in enumerate(per_run[0]):
        if section is not None and row.section != section:
            table.add_section()
        section = row.section
        cells = []
        for rows in per_run:
            other = rows[i]
            cell = other.cells[other.key]
            if other.ok is False:
                cell = f"[bold red]{cell}[/bold red]"
            cells.append(cell)
        table.add_row(row.label, *cells)
    console.print(table)
