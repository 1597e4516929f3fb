"""What a timed run measured, and the pooled statistics of a contender over its rounds."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from runners import Runner


@dataclass
class RunRecord:
    """What one timed run measured (times in µs)."""

    label: str
    times_us: np.ndarray
    failures: int = 0
    failure_messages: list[str] = field(default_factory=list)
    q_violations: int = 0  # steps with a joint beyond its position limit (> Q_TOL)
    v_violations: int = 0  # steps with a joint velocity beyond its limit
    max_q_violation: float = 0.0
    max_v_violation: float = 0.0
    track_err_mean_mm: float = 0.0
    track_err_max_mm: float = 0.0
    timed_out: bool = False  # killed after the wall-clock budget (see isolated)
    steps_done: int = 0
    #: This thread's CPU time per step (µs), the same steps as ``times_us``.
    cpu_us: np.ndarray = field(default_factory=lambda: np.empty(0))


@dataclass
class Summary:
    """Pooled statistics of one contender over every round."""

    label: str
    family: str
    method: str
    solver: str
    median_us: float
    p95_us: float
    p99_us: float
    round_medians_us: list[float]
    steps: int
    failures: int
    q_violations: int
    v_violations: int
    max_q_violation: float
    max_v_violation: float
    track_err_mean_mm: float
    track_err_max_mm: float
    failure_messages: list[str]
    timeouts: int = 0
    split_us: dict[str, float] = field(default_factory=dict)
    #: The thread's CPU time per step (µs): preemption by other jobs left out.
    cpu_median_us: float = float("nan")
    cpu_p99_us: float = float("nan")

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def summarise(runner: Runner, records: list[RunRecord]) -> Summary:
    done = [r for r in records if r.times_us.size]
    pooled = np.concatenate([r.times_us for r in done]) if done else np.empty(0)
    cpu = np.concatenate([r.cpu_us for r in done]) if done else np.empty(0)
    nan = float("nan")
    return Summary(
        label=runner.label,
        family=runner.family,
        method=runner.method,
        solver=runner.solver,
        median_us=float(np.median(pooled)) if pooled.size else nan,
        p95_us=float(np.percentile(pooled, 95)) if pooled.size else nan,
        p99_us=float(np.percentile(pooled, 99)) if pooled.size else nan,
        round_medians_us=[float(np.median(r.times_us)) for r in done],
        steps=int(pooled.size),
        failures=sum(r.failures for r in records),
        q_violations=sum(r.q_violations for r in records),
        v_violations=sum(r.v_violations for r in records),
        max_q_violation=max(r.max_q_violation for r in records),
        max_v_violation=max(r.max_v_violation for r in records),
        track_err_mean_mm=float(np.mean([r.track_err_mean_mm for r in done])) if done else nan,
        track_err_max_mm=max((r.track_err_max_mm for r in done), default=nan),
        failure_messages=next((r.failure_messages for r in records if r.failure_messages), []),
        timeouts=sum(r.timed_out for r in records),
        cpu_median_us=float(np.median(cpu)) if cpu.size else nan,
        cpu_p99_us=float(np.percentile(cpu, 99)) if cpu.size else nan,
    )
