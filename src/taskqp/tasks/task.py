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

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._validation import as_float_array, check_gain, check_nonnegative, first_crossed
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


#: The two kinds of task, defined below (BaseTask's subclass hook skips them).
_KINDS = ("Task", "InequalityTask")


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


class BaseTask(ABC):  # noqa: B024 (the abstract methods are its two kinds')
    """What every task has: a name and a cost.

    Not subclassed directly: a task derives from :class:`Task` (rows ``A v ≈ b``)
    or :class:`InequalityTask` (rows ``lower ≤ A v ≤ upper``), and each of the two
    names the one method a subclass must provide. A class that lacks it is refused
    when it is defined (:class:`~taskqp.exceptions.TaskDefinitionError`), not at
    the first solve. An intermediate base meant to be subclassed further says so
    with ``class MyBase(Task, abstract=True)``.
    """

    #: True for :class:`InequalityTask` and its subclasses; set by the base class
    #: (a task chooses its kind by the class it derives from, not by this flag).
    is_inequality: ClassVar[bool] = False

    def __init_subclass__(cls, abstract: bool = False, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__module__ == __name__ and cls.__name__ in _KINDS:
            return  # Task and InequalityTask themselves
        if not issubclass(cls, (Task, InequalityTask)):
            raise TaskDefinitionError(
                f"task class {cls.__name__} derives from BaseTask directly; derive from "
                "taskqp.Task (rows A v ≈ b, from an error and its Jacobian) or "
                "taskqp.InequalityTask (rows lower ≤ A v ≤ upper)"
            )
        if cls.is_inequality is not issubclass(cls, InequalityTask):
            raise TaskDefinitionError(
                f"task class {cls.__name__} sets is_inequality={cls.is_inequality}; the flag "
                "follows the base class: derive from InequalityTask for inequality rows"
            )
        cls._complete_contract()
        if abstract:
            return
        missing = sorted(
            name for name in _REQUIRED[cls.is_inequality] if _is_abstract(getattr(cls, name))
        )
        if missing:
            raise TaskDefinitionError(cls._missing_message(missing))

    @classmethod  # noqa: B027 (an empty hook each kind fills in)
    def _complete_contract(cls) -> None:
        """Fill the required method from an older spelling of it (see the subclasses)."""

    @classmethod
    def _missing_message(cls, missing: list[str]) -> str:
        return f"task class {cls.__name__} does not define {', '.join(missing)}"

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

    def weighted_rows(self, cost: np.ndarray) -> np.ndarray | None:
        """Indices of the rows of ``cost`` (one per row) that are nonzero; None when all are.

        Rows of cost zero add nothing to any objective, so the formulations leave
        them out. The answer is kept for a read-only cost vector (what
        :meth:`row_costs` and the tasks' setters give, which cannot change behind
        the task's back); a writable vector is looked at afresh at every call.
        """
        cached = getattr(self, "_weighted_rows_cache", None)
        if cached is not None and cached[0] is cost:
            return cached[1]
        kept = None if cost.all() else np.flatnonzero(cost)
        if not cost.flags.writeable:
            self._weighted_rows_cache = (cost, kept)
        return kept

    def set_cost(self, cost: float | np.ndarray) -> None:
        """Change the cost (scalar or one per row, >= 0)."""
        self.cost = check_nonnegative(cost, "cost", self.name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


def _is_abstract(method: Any) -> bool:
    return bool(getattr(method, "__isabstractmethod__", False))


class Task(BaseTask):
    """An equality task: error ``e(q)`` (size m) and Jacobian ``J(q) = ∂e/∂q`` (m x nv).

    The one method a subclass provides is :meth:`compute_error_and_jacobian`;
    the base turns its answer into rows ``A = J``, ``b = b_ff − (gain/dt) e``.
    Writing :meth:`compute_error` and :meth:`compute_jacobian` instead is the same
    contract in two halves: the base then combines them. Optional hooks:
    :meth:`compute_feedforward` (a ``b_ff``), and :meth:`compute_rows` for tasks
    whose rows are not an error feedback (constant rows, gradients).

    Args:
        cost: Row cost, a scalar or one per row (>= 0). Unitless weight; its
            square multiplies the row's squared residual.
        gain: Fraction of the error removed per step, in [0, 1] (1 = dead-beat;
            more would overshoot, so it is refused with a TaskDefinitionError).
        name: Label used in messages and reports.

    ``compute_rows`` and ``compute_error_and_jacobian`` accept a configuration
    or, for tasks that need no robot, a plain joint vector ``q``.
    """

    #: The class keeps Task's rows (``A = J``, ``b = b_ff − (gain/dt) e``), so a
    #: formulation may write ``e`` and ``J`` straight into its own buffers. Set
    #: when the class is defined: False once it overrides ``compute_rows``.
    feedback_rows: ClassVar[bool] = True
    #: The class overrides :meth:`compute_feedforward` (set when it is defined).
    has_feedforward: ClassVar[bool] = False

    @classmethod
    def _complete_contract(cls) -> None:
        cls.feedback_rows = (
            cls.compute_rows is Task.compute_rows
            and cls.compute_rows_unchecked is Task.compute_rows_unchecked
        )
        cls.has_feedforward = cls.compute_feedforward is not Task.compute_feedforward
        if _is_abstract(cls.compute_error_and_jacobian) and not cls._halves_missing():
            # The two-method spelling: the base combines the halves.
            cls.compute_error_and_jacobian = Task._error_and_jacobian_from_halves  # type: ignore[method-assign]

    @classmethod
    def _halves_missing(cls) -> list[str]:
        return [
            name
            for name in ("compute_error", "compute_jacobian")
            if getattr(cls, name) is getattr(Task, name)
        ]

    @classmethod
    def _missing_message(cls, missing: list[str]) -> str:
        halves = cls._halves_missing()
        defined = {"compute_error", "compute_jacobian"} - set(halves)
        half = f" It defines {defined.pop()} but not {halves[0]}." if defined else ""
        return (
            f"task class {cls.__name__} does not define compute_error_and_jacobian"
            "(configuration) -> (error, jacobian), the method every taskqp.Task provides "
            f"(or its two halves, compute_error and compute_jacobian).{half} If "
            f"{cls.__name__} is a base for other tasks, declare it with "
            f"class {cls.__name__}(..., abstract=True)"
        )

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

    def compute_error_and_jacobian(
        self, configuration: AnyConfiguration
    ) -> tuple[np.ndarray, np.ndarray]:
        """The error ``e(q)`` (size m) and its Jacobian ``∂e/∂q`` (m x nv, tangent space).

        The one method a task must provide (or its two halves,
        :meth:`compute_error` and :meth:`compute_jacobian`). It runs once per
        task and control step; units are the task's (m, rad, ...).
        """
        raise NotImplementedError(f"{type(self).__name__}.compute_error_and_jacobian")

    # Abstract for ABCMeta and the class-creation check, but not spelled @abstractmethod:
    # a type checker would then call every two-halves task abstract, not knowing that
    # __init_subclass__ fills the method in for them.
    compute_error_and_jacobian.__isabstractmethod__ = True  # type: ignore[attr-defined]

    def _error_and_jacobian_from_halves(
        self, configuration: AnyConfiguration
    ) -> tuple[np.ndarray, np.ndarray]:
        """Both halves at once, for a task that defines them separately."""
        configuration = as_configuration(configuration)
        return self.compute_error(configuration), self.compute_jacobian(configuration)

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        """Task error ``e(q)`` (size m) at the configuration."""
        return self.compute_error_and_jacobian(as_configuration(configuration))[0]

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        """Jacobian ``∂e/∂q`` (m x nv) in the tangent space."""
        return self.compute_error_and_jacobian(as_configuration(configuration))[1]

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
        (:class:`~taskqp.problem.ProblemLayout`).
        """
        configuration = as_configuration(configuration)
        e, A = self.compute_error_and_jacobian(configuration)
        e, A = as_float_array(e), as_float_array(A)
        b = e * (-self.gain / dt)
        if self.has_feedforward:
            ff = self.compute_feedforward(configuration)
            if ff is not None:
                b = b + ff
        cost = self.row_costs(A.shape[0])
        if A.ndim != 2 or A.shape[1] != configuration.nv or b.shape != (A.shape[0],):
            _check_shapes(self, A, configuration.nv, b)
        return TaskRows(A, b, cost, self.name)


class InequalityTask(BaseTask):
    """An inequality task ``lower ≤ A v ≤ upper``; as a priority level, violations are slacks.

    The one method a subclass provides is :meth:`compute_inequality`; the base
    checks its rows in :meth:`compute_bounds`, which is what the formulations call.
    """

    is_inequality = True

    @classmethod
    def _complete_contract(cls) -> None:
        if (
            _is_abstract(cls.compute_inequality)
            and cls.compute_bounds is not InequalityTask.compute_bounds
        ):
            # A class that gives its (already checked) rows through compute_bounds.
            cls.compute_inequality = InequalityTask._inequality_from_bounds  # type: ignore[method-assign]

    @classmethod
    def _missing_message(cls, missing: list[str]) -> str:
        return (
            f"task class {cls.__name__} does not define compute_inequality(configuration, dt) "
            "-> InequalityRows, the method every taskqp.InequalityTask provides. If "
            f"{cls.__name__} is a base for other tasks, declare it with "
            f"class {cls.__name__}(..., abstract=True)"
        )

    @abstractmethod
    def compute_inequality(self, configuration: AnyConfiguration, dt: float) -> InequalityRows:
        """Rows and bounds at the configuration (rows in 1/s of the task's unit per v)."""

    def _inequality_from_bounds(self, configuration: AnyConfiguration, dt: float) -> InequalityRows:
        return self.compute_bounds(configuration, dt)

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
            i = first_crossed(rows.lower, rows.upper)
            if i is not None:
                raise TaskDefinitionError(
                    f"inequality task {self.name!r}: row {i} has lower {rows.lower[i]:.6g} > "
                    f"upper {rows.upper[i]:.6g}"
                )
        if not rows.name:
            rows.name = self.name
        return rows


#: The method each kind must provide, by ``is_inequality``.
_REQUIRED = {False: ("compute_error_and_jacobian",), True: ("compute_inequality",)}
