"""Base classes of tasks: a task computes its error and Jacobian; the base forms the rows.

At the current configuration an equality task gives rows ``A v ≈ b`` with

    A = J(q),   b = b_ff − (gain / dt) · e(q)

so that applying ``v`` for ``dt`` removes the fraction ``gain`` of the error
(first order). Each row carries a cost ``c``; formulations minimise
``½ ‖diag(c) (A v − b)‖²`` (the same convention as Pink and mink: the weight of
a row is ``c²``).

An inequality task gives ``lower ≤ A v ≤ upper``.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass

import numpy as np

from .._validation import as_float_array, check_gain, check_nonnegative
from ..configuration import AnyConfiguration, as_configuration
from ..exceptions import NonFiniteError, ShapeError, TaskDefinitionError


@dataclass
class TaskRows:
    """Rows ``A v ≈ b`` with a cost per row (objective ``½‖diag(cost)(A v − b)‖²``)."""

    A: np.ndarray
    b: np.ndarray
    cost: np.ndarray
    name: str = ""

    @property
    def weighted(self) -> tuple[np.ndarray, np.ndarray]:
        """``(diag(cost) A, cost ∘ b)``: the rows as one least-squares block."""
        return self.A * self.cost[:, None], self.b * self.cost


@dataclass
class InequalityRows:
    """Rows ``lower ≤ A v ≤ upper`` (±inf for a missing side), with a cost per row for slacks."""

    A: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    cost: np.ndarray
    name: str = ""


def _check_shapes(task: BaseTask, A: np.ndarray, nv: int, *vectors: np.ndarray) -> None:
    if A.ndim != 2 or A.shape[1] != nv:
        raise ShapeError(
            f"task {task.name!r} produced a Jacobian of shape {A.shape}; it must have nv={nv} "
            "columns (does the task belong to this robot?)"
        )
    for vec in vectors:
        if vec.shape != (A.shape[0],):
            raise ShapeError(
                f"task {task.name!r} produced {vec.shape} values for {A.shape[0]} rows"
            )


def check_finite_rows(task: BaseTask, rows: TaskRows) -> None:
    """Raise :class:`NonFiniteError` naming ``task`` if its rows hold NaN or inf."""
    if not (np.isfinite(rows.A).all() and np.isfinite(rows.b).all()):
        raise NonFiniteError(f"task {task.name!r} produced NaN or inf rows")


class BaseTask:
    """What every task has: a name and a cost."""

    #: Inequality tasks set this to True.
    is_inequality: bool = False

    def __init__(self, cost: float | np.ndarray = 1.0, name: str | None = None) -> None:
        self.name = name or type(self).__name__
        self.cost = check_nonnegative(cost, "cost", self.name)

    def row_costs(self, m: int) -> np.ndarray:
        """Cost of each of ``m`` rows (broadcast from a scalar or a vector).

        The result is kept for the next call with the same ``m`` and the same
        ``cost`` object (reassigning ``cost``, as :meth:`set_cost` does, makes a
        new one); a broadcast scalar is read-only since it is shared between steps.
        """
        cached = getattr(self, "_row_costs_cache", None)
        if cached is not None and cached[0] is self.cost and cached[1] == m:
            return cached[2]
        cost = np.asarray(self.cost, dtype=float)
        if cost.ndim == 0:
            out = np.full(m, float(cost))
            out.setflags(write=False)
        elif cost.size != m:
            raise TaskDefinitionError(
                f"task {self.name!r} has {cost.size} costs (its cost argument) for {m} rows; "
                "give one cost per row or a scalar"
            )
        else:
            out = cost
        self._row_costs_cache = (self.cost, m, out)
        return out

    def set_cost(self, cost: float | np.ndarray) -> None:
        """Change the cost (scalar or one per row, >= 0)."""
        self.cost = check_nonnegative(cost, "cost", self.name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


class Task(BaseTask):
    """An equality task: error ``e(q)`` (size m) and Jacobian ``J(q) = ∂e/∂q`` (m x nv).

    Subclasses implement :meth:`compute_error` and :meth:`compute_jacobian`;
    the base turns them into rows. Tasks whose rows are not an error feedback
    (constant rows, gradients) override :meth:`compute_rows` instead.

    Args:
        cost: Row cost, a scalar or one per row (>= 0). Unitless weight; its
            square multiplies the row's squared residual.
        gain: Fraction of the error removed per step, in [0, 1] (1 = dead-beat;
            more would overshoot, so it is refused with a TaskDefinitionError).
        name: Label used in messages and reports.

    ``compute_rows`` and ``compute_error_and_jacobian`` accept a configuration
    or, for tasks that need no robot, a plain joint vector ``q``.
    """

    def __init__(
        self, cost: float | np.ndarray = 1.0, gain: float = 1.0, name: str | None = None
    ) -> None:
        super().__init__(cost, name)
        self.gain = gain

    @property
    def gain(self) -> float:
        """Fraction of the error removed per step, in [0, 1] (checked when set)."""
        return self._gain

    @gain.setter
    def gain(self, value: float) -> None:
        self._gain = check_gain(value, getattr(self, "name", type(self).__name__))

    def set_gain(self, gain: float) -> None:
        """Change the feedback gain (in [0, 1])."""
        self.gain = gain

    @abstractmethod
    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        """Task error ``e(q)`` (size m) at the configuration."""

    @abstractmethod
    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        """Jacobian ``∂e/∂q`` (m x nv) in the tangent space."""

    def compute_error_and_jacobian(
        self, configuration: AnyConfiguration
    ) -> tuple[np.ndarray, np.ndarray]:
        """Both at once (what the rows need); a task whose two share work overrides this."""
        configuration = as_configuration(configuration)
        return self.compute_error(configuration), self.compute_jacobian(configuration)

    def compute_feedforward(self, configuration: AnyConfiguration) -> np.ndarray | None:
        """Feed-forward term ``b_ff`` (size m), or None."""
        return None

    def compute_rows(self, configuration: AnyConfiguration, dt: float) -> TaskRows:
        """Rows ``A v ≈ b`` with ``b = b_ff − (gain/dt) e``."""
        rows = self.compute_rows_unchecked(as_configuration(configuration), dt)
        check_finite_rows(self, rows)
        return rows

    def compute_rows_unchecked(self, configuration: AnyConfiguration, dt: float) -> TaskRows:
        """:meth:`compute_rows` without its NaN/inf check (shapes are still checked).

        For callers that check the stacked rows of many tasks at once and name
        the culprit with :func:`check_finite_rows` when that fails
        (:func:`~taskqp.formulations.rows.level_equality_rows`).
        """
        configuration = as_configuration(configuration)
        e, A = self.compute_error_and_jacobian(configuration)
        e, A = as_float_array(e), as_float_array(A)
        b = e * (-self.gain / dt)
        if type(self).compute_feedforward is not Task.compute_feedforward:
            ff = self.compute_feedforward(configuration)
            if ff is not None:
                b = b + ff
        cost = self.row_costs(A.shape[0])
        if A.ndim != 2 or A.shape[1] != configuration.nv or b.shape != (A.shape[0],):
            _check_shapes(self, A, configuration.nv, b)
        return TaskRows(A, b, cost, self.name)


class InequalityTask(BaseTask):
    """An inequality task ``lower ≤ A v ≤ upper``; as a priority level, violations are slacks."""

    is_inequality = True

    @abstractmethod
    def compute_inequality(self, configuration: AnyConfiguration, dt: float) -> InequalityRows:
        """Rows and bounds at the configuration."""

    def compute_bounds(self, configuration: AnyConfiguration, dt: float) -> InequalityRows:
        """Validated :meth:`compute_inequality` (a plain ``q`` is accepted as a configuration)."""
        configuration = as_configuration(configuration)
        rows = self.compute_inequality(configuration, dt)
        if rows.A.ndim != 2 or rows.A.shape[1] != configuration.nv:
            raise ShapeError(
                f"inequality task {self.name!r} has rows of shape {rows.A.shape}; "
                f"it needs nv={configuration.nv} columns"
            )
        # One pass each on the hot path (lower ≤ upper fails on NaN too); the slow path
        # tells NaN from crossed bounds.
        if not (np.isfinite(rows.A).all() and (rows.lower <= rows.upper).all()):
            if (
                not np.all(np.isfinite(rows.A))
                or np.any(np.isnan(rows.lower))
                or np.any(np.isnan(rows.upper))
            ):
                raise NonFiniteError(f"inequality task {self.name!r} produced NaN rows or bounds")
            if np.any(rows.lower > rows.upper):
                i = int(np.flatnonzero(rows.lower > rows.upper)[0])
                raise TaskDefinitionError(
                    f"inequality task {self.name!r}: row {i} has lower {rows.lower[i]:.6g} > "
                    f"upper {rows.upper[i]:.6g}"
                )
        if not rows.name:
            rows.name = self.name
        return rows
