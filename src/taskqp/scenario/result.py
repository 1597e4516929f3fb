"""What a run recorded: per-step arrays, the joint limits they are held to, summaries."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._joints import one_dof_indices
from ..configuration import Configuration
from .model import Scenario
from .probes import Channel


@dataclass
class JointLimits:
    """Position and velocity limits of the one-DoF joints, as a run measures them."""

    names: list[str]
    idx_q: np.ndarray
    idx_v: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    v_max: np.ndarray

    @classmethod
    def of(cls, scenario: Scenario, cfg: Configuration) -> JointLimits:
        model = cfg.model
        iq, iv, names = one_dof_indices(cfg)
        v_max = np.asarray(model.velocityLimit, dtype=float)[iv]
        q_lower = np.asarray(model.lowerPositionLimit, dtype=float)[iq]
        q_upper = np.asarray(model.upperPositionLimit, dtype=float)[iq]
        # A scenario's own limits (tighter than the model's) are what its run is held to.
        for limit in scenario.limits:
            custom = getattr(limit, "v_max", None)
            if custom is not None and np.size(custom) in (1, cfg.nv):
                custom = np.broadcast_to(np.abs(np.asarray(custom, dtype=float)), (cfg.nv,))
                v_max = np.minimum(v_max, custom[iv])
            lo, hi = getattr(limit, "q_min", None), getattr(limit, "q_max", None)
            if lo is not None and hi is not None and np.size(lo) == cfg.nq:
                q_lower = np.maximum(q_lower, np.asarray(lo, dtype=float)[iq])
                q_upper = np.minimum(q_upper, np.asarray(hi, dtype=float)[iq])
        return cls(names, iq, iv, q_lower, q_upper, v_max)

    def position_margins(self, q: np.ndarray) -> np.ndarray:
        """``min(q − q_min, q_max − q)`` per joint (rad or m; < 0 = violated; inf if unlimited)."""
        x = q[self.idx_q]
        with np.errstate(invalid="ignore"):
            m = np.minimum(x - self.q_lower, self.q_upper - x)
        return np.where(np.isfinite(m), m, np.inf)

    def velocity_margins(self, v: np.ndarray) -> np.ndarray:
        """``v_max − |v|`` per joint (rad/s or m/s; < 0 = violated; inf if unlimited)."""
        m = self.v_max - np.abs(v[self.idx_v])
        return np.where(np.isfinite(m) & (self.v_max > 0), m, np.inf)


@dataclass
class RunResult:
    """What a run recorded. Arrays are per step (``steps``) or per sample (``steps + 1``).

    Attributes:
        t: Time of each step (steps,), s.
        q: Configurations (steps + 1, nq), ``q[0]`` the initial one.
        v: Velocities (steps, nv), rad/s or m/s.
        channels: What each column of ``errors`` measures (level, task, quantity, unit).
        errors: Task errors after each step (steps, n_channels), in each channel's unit.
        metrics: The scenario's metrics; ``metric_values`` (steps + 1, n_metrics).
        joint_limits: Limits of the one-DoF joints; ``position_margin`` (steps + 1, n_joints)
            and ``velocity_margin`` (steps, n_joints) against them.
        solve_time_us: Wall time of each solve (steps,), µs.
        failures: ``(step, message)`` of each step whose solver failed (the loop then holds v = 0).
    """

    scenario: str
    method: str
    solver: str
    dt: float
    robot: str
    source: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    channels: list[Channel]
    errors: np.ndarray
    metric_names: list[str]
    metric_units: list[str]
    metric_tolerances: list[float | None]
    metric_worst: list[str]
    metric_values: np.ndarray
    joint_limits: JointLimits
    position_margin: np.ndarray
    velocity_margin: np.ndarray
    solve_time_us: np.ndarray
    failures: list[tuple[int, str]]
    limits_enforced: bool
    #: Per step, the hard limits / inequality rows the QP found active (empty for the closed form).
    active: list[list[str]] = field(default_factory=list)
    #: Per metric, the floor its signed value must keep (None: none); see :class:`Metric`.
    metric_floors: list[float | None] = field(default_factory=list)
    #: How far past a hard limit the backend's stated accuracy lets an answer go
    #: (rad or rad/s): its ``tolerance`` times ``1 +`` the largest finite velocity
    #: limit (the scale its answers are checked at); 0 for the closed form.
    limit_tolerance: float = 0.0
    #: How far (m or rad) a hard equality constraint's position or orientation may
    #: be from its target after a step (the scenario's ``constraint_tolerance``;
    #: None: not checked, as in recordings made before it existed).
    constraint_tolerance: float | None = None

    @property
    def active_steps(self) -> np.ndarray:
        """Boolean (steps,): a hard limit or inequality was active at the step."""
        if not self.active:
            return np.zeros(self.steps, dtype=bool)
        return np.array([bool(a) for a in self.active])

    @property
    def steps(self) -> int:
        """Number of control steps."""
        return int(self.v.shape[0])

    @property
    def levels(self) -> list[int]:
        """Levels that have at least one channel."""
        return sorted({c.level for c in self.channels})

    def channel(self, quantity_label: str) -> np.ndarray:
        """Errors of the channel whose label contains ``quantity_label`` (first match)."""
        for i, c in enumerate(self.channels):
            if quantity_label in c.label:
                return self.errors[:, i]
        raise KeyError(
            f"no channel {quantity_label!r}; channels: {[c.label for c in self.channels]}"
        )

    def metric(self, name: str) -> np.ndarray:
        """Values of a metric (steps + 1)."""
        if name not in self.metric_names:
            raise KeyError(f"no metric {name!r}; metrics: {self.metric_names}")
        return self.metric_values[:, self.metric_names.index(name)]

    @property
    def worst_position_margin(self) -> tuple[float, str]:
        """Smallest joint-position margin over the run and its joint (rad or m)."""
        return _worst(self.position_margin, self.joint_limits.names)

    @property
    def worst_velocity_margin(self) -> tuple[float, str]:
        """Smallest velocity margin over the run and its joint (rad/s or m/s)."""
        return _worst(self.velocity_margin, self.joint_limits.names)


def _worst(margins: np.ndarray, names: list[str]) -> tuple[float, str]:
    if margins.size == 0 or not np.isfinite(margins).any():
        return float("inf"), ""
    flat = int(np.argmin(margins))
    return float(margins.flat[flat]), names[flat % margins.shape[1]]
