"""The collision scene's broad phase: a lower bound of every pair's distance, no query.

Two bounds, the larger kept (docs/theory, eq-broad-ball and eq-broad-motion):

- the bounding balls', ``d ≥ ‖c_a − c_b‖ − (r_a + r_b)``;
- the temporal one, ``d ≥ d_known − (m_a + m_b)``: a bound known earlier (an
  exact distance or a ball bound) less how far either shape can have moved
  since. A point within ``r`` of a shape's centre moves at most
  ``|Δc| + r √(3 − tr RᵀR')`` per step, and a shape turns with its joint.

The state is one budget per pair, ``b = d_known + (m_a + m_b)`` at the time it was
known, so the temporal bound is ``b − (m_a + m_b)`` now. This class is the
readable reference; :func:`make_broad_phase` returns the compiled kernel's twin
(``taskqp._kernel.BroadPhase``, same methods) when the kernel is built, and the
tests hold the two to the same answers.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import kernel

#: The rotation block's entries in a flattened 4x4 homogeneous matrix.
_ROTATION_ENTRIES = np.zeros(16)
_ROTATION_ENTRIES[[0, 1, 2, 4, 5, 6, 8, 9, 10]] = 1.0


class BroadPhase:
    """Lower bounds of pair distances from bounding balls and the shapes' motion.

    Args:
        first, second: Each pair's shapes (robot shapes first, obstacles after).
        slot_of: Each robot shape's joint, as an index into :meth:`place`'s placements.
        centres_joint: ``(robot shapes, 3)`` ball centres in their joint's frame (m).
        radii: Every shape's ball radius (m; +inf for a half-space).
    """

    def __init__(
        self,
        first: np.ndarray,
        second: np.ndarray,
        slot_of: np.ndarray,
        centres_joint: np.ndarray,
        radii: np.ndarray,
    ) -> None:
        self.first = np.asarray(first, dtype=np.int64)
        self.second = np.asarray(second, dtype=np.int64)
        self.slot_of = np.asarray(slot_of, dtype=np.int64)
        self.n_robot = n = self.slot_of.size
        self.radii = np.array(radii, dtype=float)
        self.pair_radius = self.radii[self.first] + self.radii[self.second]
        self.obstacle_pairs = [
            np.flatnonzero(self.second == n + k) for k in range(self.radii.size - n)
        ]
        # Ball centres as homogeneous points in their joint's frame, for one batched
        # product with the joints' placements; in that (4·joints, shapes) product,
        # shape g's centre is rows 4·slot(g) + (0, 1, 2) of column g.
        self.centres_joint_h = np.hstack([np.asarray(centres_joint), np.ones((n, 1))]).T
        rows_of = 4 * self.slot_of[:, None] + np.arange(3)
        self.centre_index = rows_of * n + np.arange(n)[:, None]
        self.centres = np.zeros((self.radii.size, 3))
        self.motion = np.zeros(self.radii.size)
        self.pair_motion = np.zeros(self.first.size)
        self.budget = np.full(self.first.size, -np.inf)
        self.placements = np.zeros((0, 4, 4))
        self.placed = False

    @property
    def pairs(self) -> int:
        return int(self.first.size)

    def set_obstacle(self, k: int, centre: np.ndarray, radius: float) -> None:
        """Obstacle ``k``'s ball (world, m): its pairs' known bounds no longer hold."""
        g = self.n_robot + k
        self.centres[g] = centre
        self.radii[g] = radius
        pairs = self.obstacle_pairs[k]
        self.pair_radius[pairs] = self.radii[self.first[pairs]] + radius
        self.budget[pairs] = -np.inf

    def place(self, placements: np.ndarray) -> None:
        """The joints' world placements ``(joints, 4, 4)``: ball centres and motion."""
        n = self.n_robot
        H = placements
        centres = np.take(H.reshape(-1, 4) @ self.centres_joint_h, self.centre_index)
        if self.placed:
            # ‖R' − R‖₂ = √(3 − tr RᵀR') (eq-broad-motion), tr RᵀR' = Σ R ∘ R'.
            trace = (self.placements * H).reshape(-1, 16) @ _ROTATION_ENTRIES
            turn = np.sqrt(np.maximum(3.0 - trace, 0.0))
            shift = centres - self.centres[:n]
            self.motion[:n] += (
                np.sqrt((shift * shift).sum(axis=1)) + self.radii[:n] * turn[self.slot_of]
            )
            self.pair_motion = self.motion[self.first] + self.motion[self.second]
        self.centres[:n], self.placements, self.placed = centres, H.copy(), True

    def raise_budget(self, lo: int, hi: int, bound: np.ndarray) -> None:
        """Pairs ``lo..hi-1`` are at least ``bound`` apart now (m)."""
        budget = self.budget[lo:hi]
        np.maximum(budget, bound + self.pair_motion[lo:hi], out=budget)

    def _ball_bounds(self, pairs: np.ndarray | slice) -> np.ndarray:
        """eq-broad-ball for ``pairs`` (m; −inf for a half-space)."""
        diff = self.centres[self.first[pairs]] - self.centres[self.second[pairs]]
        return np.sqrt((diff * diff).sum(axis=1)) - self.pair_radius[pairs]

    def candidates(self, limit: float) -> np.ndarray:
        """Pairs whose lower bound is below ``limit`` (m), in increasing order.

        The temporal bound goes first (no geometry); only pairs it cannot rule out
        get a ball bound, remembered like an exact distance.
        """
        maybe = (self.budget - self.pair_motion < limit).nonzero()[0]
        bound = self._ball_bounds(maybe)
        self.budget[maybe] = bound + self.pair_motion[maybe]
        return maybe[bound < limit]

    def remember(self, pairs: np.ndarray, distances: np.ndarray) -> None:
        """Exact distances (m) of ``pairs`` now."""
        self.budget[pairs] = distances + self.pair_motion[pairs]

    def lower_bounds(self) -> np.ndarray:
        """A lower bound of every pair's distance (m)."""
        return np.maximum(self._ball_bounds(slice(None)), self.budget - self.pair_motion)


def make_broad_phase(
    first: np.ndarray,
    second: np.ndarray,
    slot_of: np.ndarray,
    centres_joint: np.ndarray,
    radii: np.ndarray,
    compiled: bool | None = None,
) -> Any:
    """The kernel's :class:`BroadPhase` when it is built (or ``compiled=True``), else this one."""
    if compiled is None:
        compiled = kernel.available()
    cls = kernel.module().BroadPhase if compiled else BroadPhase
    return cls(
        np.ascontiguousarray(first, dtype=np.int64),
        np.ascontiguousarray(second, dtype=np.int64),
        np.ascontiguousarray(slot_of, dtype=np.int64),
        np.ascontiguousarray(centres_joint, dtype=float).reshape(-1, 3),
        np.ascontiguousarray(radii, dtype=float),
    )
