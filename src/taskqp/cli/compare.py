"""Closed form against the QP formulations on one scenario.

Each formulation runs the whole scenario from the same start. Trajectories
part as soon as one formulation does something different, so agreement is
judged at the *same states*: along the lexicographic run, the closed form is
evaluated at every recorded ``q_k`` (targets at ``t_k``) and its velocity
compared with the QP's. Where nothing is active the two are the same law and
must agree to solver precision; where a hard limit is active they differ, and
the closed form's velocity would break that limit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..configuration import Configuration
from ..exceptions import UnsupportedError
from ..scenario import CLOSED_FORM_METHODS, RunResult, Scenario, load_scenario, run_scenario
from .reporting import VIOLATION_TOLERANCE, format_quantity

#: Velocities closer than this times max(1, ‖v_closed‖ in rad/s) count as the same.
AGREE_TOLERANCE = 1e-6
#: The closed form, the two QP formulations and the closed form inside the limits (SNS),
#: in the order of their line styles in a plot.
COMPARED_METHODS = ("nullspace", "lexicographic", "weighted", "sns")
#: Runs held to the closed form at their own states: equal to it where no limit is active.
_HELD_TO_THE_CLOSED_FORM = ("sns", "lexicographic")
_NO_QP = (*CLOSED_FORM_METHODS, "sns")


@dataclass
class StepAgreement:
    """Closed form vs one QP run at the QP run's states."""

    method: str
    difference: np.ndarray  # ‖v_qp − v_closed‖ per step, rad/s (mixed with m/s on a free-flyer)
    active: np.ndarray  # bool per step: a hard limit / inequality was active in the QP
    scale: np.ndarray  # max(1, ‖v_closed‖) per step, the tolerance's scale

    @property
    def agree(self) -> np.ndarray:
        """Bool per step: ``‖Δv‖ ≤ AGREE_TOLERANCE · max(1, ‖v_closed‖)``."""
        return self.difference <= AGREE_TOLERANCE * self.scale

    def describe(self) -> str:
        """One sentence for people."""
        n = self.difference.size
        agree = self.agree
        inactive = ~self.active
        text = (
            f"{self.method} vs closed form at the same states: agree "
            f"(‖Δv‖ ≤ {AGREE_TOLERANCE:g} · max(1, ‖v‖)) on {int(agree.sum())} of {n} steps"
        )
        if inactive.any():
            text += (
                f"; with no limit active, largest ‖Δv‖ "
                f"{format_quantity(float(self.difference[inactive].max()), 'rad/s')}"
            )
        if self.active.any():
            text += (
                f"; a hard limit was active on {int(self.active.sum())} steps, where they differ "
                f"by up to {format_quantity(float(self.difference[self.active].max()), 'rad/s')}"
            )
        return text


@dataclass
class Comparison:
    """Runs of one scenario by several formulations, and what they say together."""

    scenario: str
    results: list[RunResult]
    agreements: list[StepAgreement] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def result(self, method: str) -> RunResult:
        """The run of ``method``."""
        for r in self.results:
            if r.method == method:
                return r
        raise KeyError(f"no run of {method!r}; ran {[r.method for r in self.results]}")


def closed_form_along(reference: RunResult, scenario: Scenario) -> StepAgreement:
    """Closed-form velocity at every state of ``reference``, compared with its velocity.

    Args:
        reference: A QP run.
        scenario: A fresh copy of the same scenario (its targets are moved).
    """
    # With the scenario's eps and damping, as the lexicographic QP and SNS use them (the
    # cascade damps each level by λ² as the closed form's damped inverse does).
    ctrl = scenario.make_solver("nullspace")
    cfg = Configuration(scenario.robot, reference.q[0])
    diff = np.zeros(reference.steps)
    scale = np.ones(reference.steps)
    for k in range(reference.steps):
        cfg.update(reference.q[k])
        if scenario.update is not None:
            scenario.update(k * reference.dt, cfg)
        v_cf = ctrl.solve(cfg, reference.dt)
        scale[k] = max(1.0, float(np.linalg.norm(v_cf)))
        diff[k] = float(np.linalg.norm(reference.v[k] - v_cf))
    return StepAgreement(reference.method, diff, reference.active_steps, scale)


def compare_scenario(
    ref: str | Path | None,
    methods: Sequence[str] = COMPARED_METHODS,
    solver: str | None = None,
    steps: int | None = None,
    progress: bool = False,
    params: dict[str, Any] | None = None,
) -> Comparison:
    """Run ``ref`` with each method (from the start each time) and compare.

    ``params`` are passed to the scenario's ``build()``.

    A method the scenario cannot use (the closed form with inequality tasks, SNS
    without limits) is left out with a note saying why.
    """
    runs: list[RunResult] = []
    notes: list[str] = []
    name = ""
    for method in methods:
        scenario = load_scenario(ref, **(params or {}))
        name = scenario.name
        # The closed form and SNS solve no QP: ``solver`` is the QP runs' backend.
        backend = None if method in _NO_QP else solver
        try:
            runs.append(run_scenario(scenario, method, backend, steps, progress=progress))
        except UnsupportedError as exc:
            notes.append(f"{method}: not run: {exc}")
    comparison = Comparison(name, runs, notes=notes)
    closed = [r for r in runs if r.method in CLOSED_FORM_METHODS]
    if closed:
        for r in runs:
            if r.method in _HELD_TO_THE_CLOSED_FORM:
                agreement = closed_form_along(r, scenario.rebuild())
                comparison.agreements.append(agreement)
                notes.append(agreement.describe())
        if any(r.method == "weighted" for r in runs):
            notes.append(
                "weighted: one QP summing every level by its costs, so lower levels pull on "
                "higher ones; it is not meant to equal the strict hierarchy"
            )
        for r in closed:
            pos, joint = r.worst_position_margin
            if pos < -VIOLATION_TOLERANCE:
                notes.append(
                    f"{r.method} (closed form) ignores hard limits: it drove {joint} "
                    f"{format_quantity(-pos, 'rad')} past its position limit"
                )
            vel, joint = r.worst_velocity_margin
            if vel < -VIOLATION_TOLERANCE:
                notes.append(
                    f"{r.method} (closed form) ignores hard limits: it moved {joint} "
                    f"{format_quantity(-vel, 'rad/s')} faster than its velocity limit"
                )
    for r in runs:
        if r.method == "sns":
            notes.append(_limits_note(r))
    return comparison


def _limits_note(run: RunResult) -> str:
    """Whether a run that enforces the limits kept them, with its worst margins."""
    pos, pos_joint = run.worst_position_margin
    vel, vel_joint = run.worst_velocity_margin
    kept = pos >= -VIOLATION_TOLERANCE and vel >= -VIOLATION_TOLERANCE
    return (
        f"{run.method} (closed form inside the limits) "
        + ("kept every limit" if kept else "BROKE a limit")
        + f": smallest position margin {format_quantity(pos, 'rad')} ({pos_joint}), "
        f"velocity margin {format_quantity(vel, 'rad/s')} ({vel_joint})"
    )
