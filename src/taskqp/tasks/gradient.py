"""Secondary objectives as gradient descent: rows ``v ≈ −α Σ wᵢ ∇Hᵢ(q)``."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import check_nonnegative
from ..configuration import AnyConfiguration, as_configuration
from ..costs.cost import Cost
from ..exceptions import ShapeError, TaskDefinitionError
from .task import Task, TaskRows


class GradientTask(Task):
    """Joint velocity along the descent direction of weighted costs (Liégeois' gradient projection).

    Rows ``I v ≈ −α Σ wᵢ ∇Hᵢ(q)`` over all nv joints. As the level below a
    primary task, the closed form gives ``v = J⁺ẋ − α (I − J⁺J) Σ wᵢ ∇Hᵢ``.

    Args:
        terms: ``[(w1, cost1), (w2, cost2), ...]`` with ``wᵢ >= 0`` and each cost
            a :class:`~taskqp.costs.Cost`.
        alpha: Step gain α (>= 0), in rad/s per unit of gradient.
        cost: Row cost of this task when combined with others.
    """

    def __init__(
        self,
        terms: Sequence[tuple[float, Cost]] | Cost,
        alpha: float = 0.2,
        cost: float | np.ndarray = 1.0,
        name: str | None = None,
    ) -> None:
        super().__init__(cost, 1.0, name or "gradient")
        if isinstance(terms, Cost):
            terms = [(1.0, terms)]
        checked: list[tuple[float, Cost]] = []
        for item in terms:
            try:
                w, fn = item
            except (TypeError, ValueError) as exc:
                raise TaskDefinitionError(
                    f"{self.name!r}: each term must be a (weight, cost) pair, got {item!r}"
                ) from exc
            if not isinstance(fn, Cost):
                raise TaskDefinitionError(
                    f"{self.name!r}: {fn!r} is not a taskqp cost (JointLimitCost, PostureCost...)"
                )
            checked.append((float(check_nonnegative(w, "weight", self.name)), fn))
        if not checked:
            raise TaskDefinitionError(f"{self.name!r} needs at least one (weight, cost) term")
        self.terms = checked
        self.alpha = float(check_nonnegative(alpha, "alpha", self.name))

    def combined_gradient(self, configuration: AnyConfiguration) -> np.ndarray:
        """``Σ wᵢ ∇Hᵢ(q)`` in the tangent space (nv)."""
        configuration = as_configuration(configuration)
        total = np.zeros(configuration.nv)
        for w, fn in self.terms:
            g = np.asarray(fn.gradient(configuration), dtype=float)
            if g.shape != (configuration.nv,):
                raise ShapeError(
                    f"cost {fn!r} in {self.name!r} returned a gradient of shape {g.shape}; "
                    f"expected ({configuration.nv},)"
                )
            total += w * g
        return total

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        return self.alpha * self.combined_gradient(configuration)

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        return np.eye(configuration.nv)

    def compute_rows(self, configuration: AnyConfiguration, dt: float) -> TaskRows:
        configuration = as_configuration(configuration)
        b = -self.alpha * self.combined_gradient(configuration)
        if not np.all(np.isfinite(b)):
            raise TaskDefinitionError(f"{self.name!r}: a cost gradient is NaN or inf")
        return TaskRows(np.eye(configuration.nv), b, self.row_costs(configuration.nv), self.name)
