"""Collision avoidance as an inequality task: the velocity damper on signed distances.

For every pair of shapes closer than the influence distance ``dᵢ`` the task
gives one row (docs/theory, eq-damper)

    ḋ ≥ −ξ (d − dₛ) / (dᵢ − dₛ)

with ``d`` the signed distance between the pair (negative when the shapes
penetrate), ``dₛ`` the safety distance and ``ξ`` the gain (m/s): a pair at
``dᵢ`` may approach at ``ξ``, the allowed speed falls linearly to zero at
``dₛ``, and below ``dₛ`` the row asks the pair to move apart. With ``p₁`` and
``p₂`` coal's nearest points and ``n`` the unit normal from the first shape
to the second (``p₂ = p₁ + d n``), the rate is (eq-damper-rate)

    ḋ = nᵀ (J₂(p₂) − J₁(p₁)) v

where ``Jᵢ(p)`` is the Jacobian of the point ``p`` carried by shape i's joint
(zero for an obstacle). From Pinocchio's world-axes joint Jacobian
``J^W = [J_v; J_ω]`` (the twist at the world origin), a point ``p`` moves at
``J_v v + (J_ω v) × p``, so each side's row is ``[n; p × n]ᵀ J^W``; since
``p₂ − p₁ = d n`` is parallel to ``n``, ``p₁ × n = p₂ × n`` and both sides share it.

Pairs: the robot's self-collision pairs (:attr:`taskqp.Robot.collision_model`)
and every robot geometry against every obstacle. Meshes are replaced by their
convex hulls (:func:`taskqp.collision.geometry.convex_collision_model`). A
broad phase bounds each pair's distance from below (bounding balls, a
half-space's plane, and the last known bound less the shapes' motion since);
pairs whose bound exceeds ``dᵢ`` get no distance query and no row.

The first rows are the pairs inside ``dᵢ``; the block is padded with free
rows (``−inf ≤ 0·v ≤ inf``) up to a capacity that grows by half whenever more
pairs than it come inside ``dᵢ``, so its size changes seldom and a compiled
solver lays its problem out again only then.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import numpy as np
import pinocchio as pin

from .._validation import check_nonnegative
from ..collision.obstacles import Obstacle
from ..collision.scene import CollisionScene, PairDistance
from ..configuration import AnyConfiguration, Configuration
from ..exceptions import (
    TaskDefinitionError,
    UnsupportedError,
    WrongTypeError,
)
from .task import InequalityRows, InequalityTask

#: With ``gain=None``, the fraction of the gap to ``dₛ`` one step may close.
DEFAULT_GAIN_FRACTION = 0.75


class CollisionAvoidanceTask(InequalityTask):
    """Keep robot shapes at least ``safety_distance`` apart, and away from obstacles.

    One row ``ḋ ≥ −ξ (d − dₛ)/(dᵢ − dₛ)`` per pair closer than
    ``influence_distance`` (see the module docstring and docs/theory,
    eq-damper). Use it as a hard constraint (``constraints=[task]``) or as an
    inequality level of a :class:`~taskqp.Stack` (its violations are then
    slacks weighted by ``cost``). The closed-form methods cannot hold it.

    Args:
        obstacles: :class:`~taskqp.collision.obstacles.Obstacle` objects (their poses are read
            at every step).
        self_collision: Include the robot's self-collision pairs.
        safety_distance: ``dₛ`` (m): the distance the damper keeps (may be 0 or < 0).
        influence_distance: ``dᵢ`` (m, > dₛ): pairs farther apart give no row.
        gain: ``ξ`` (m/s, > 0): the approach speed allowed at ``dᵢ``. The step
            ``dt`` must satisfy ``ξ dt ≤ dᵢ − dₛ``, else one step could cross ``dₛ``.
            None (default): ``DEFAULT_GAIN_FRACTION · (dᵢ − dₛ)/dt`` at each step, so
            that a step closes at most that fraction of the gap to ``dₛ``; a larger
            gain lets a pair sag less below ``dₛ`` where the first-order rate misses
            motion (docs/theory, theory-collision).
        geometries: Names of the robot's collision geometries (or of their links)
            checked against the obstacles (default: every geometry not fixed to the
            world). Self-collision pairs are not filtered by it.
        ignore: Pairs of names (geometry, link or obstacle) to leave out.
        cost: Slack cost of each row when used as a soft priority level.
    """

    #: ``ξ`` (m/s), or None for a fraction of its largest value at each step.
    gain: float | None

    def __init__(
        self,
        obstacles: Sequence[Obstacle] = (),
        self_collision: bool = True,
        safety_distance: float = 0.01,
        influence_distance: float = 0.05,
        gain: float | None = None,
        geometries: Sequence[str] | None = None,
        ignore: Sequence[tuple[str, str]] = (),
        cost: float = 1.0,
        name: str | None = None,
    ) -> None:
        super().__init__(cost, name or "collision")
        if np.ndim(self.cost) != 0:
            raise TaskDefinitionError(
                f"{self.name!r}: the cost must be a scalar (the number of rows changes)"
            )
        for obstacle in obstacles:
            if not isinstance(obstacle, Obstacle):
                raise WrongTypeError(
                    f"{self.name!r}: obstacles must be taskqp obstacles (tq.Sphere, tq.Box, "
                    f"...), got {type(obstacle).__name__}"
                )
        names = [o.name for o in obstacles]
        if len(set(names)) != len(names):
            raise TaskDefinitionError(
                f"{self.name!r}: obstacle names {names} repeat; give each a distinct name="
            )
        if not obstacles and not self_collision:
            raise TaskDefinitionError(
                f"{self.name!r} has nothing to check: give obstacles or self_collision=True"
            )
        self.obstacles = list(obstacles)
        self.self_collision = bool(self_collision)
        self.geometries = None if geometries is None else list(geometries)
        self.ignore = [(str(a), str(b)) for a, b in ignore]
        self.set_distances(safety_distance, influence_distance)
        self.set_gain(gain)
        self._scene: CollisionScene | None = None
        self._active: list[int] = []
        self._active_distances = np.zeros(0)
        self._active_index = np.zeros(0, dtype=np.int64)
        self._active_key: Any = None
        self._active_poses: list[pin.SE3 | None] = []
        self._capacity = 0
        self._free_key: tuple[int, float] | None = None
        self._free: tuple[np.ndarray, ...] = ()
        self.queries = 0

    # ---------------------------------------------------------- parameters
    def set_distances(self, safety_distance: float, influence_distance: float) -> None:
        """Change ``dₛ`` and ``dᵢ`` (m, dᵢ > dₛ)."""
        ds, di = float(safety_distance), float(influence_distance)
        if not (np.isfinite(ds) and np.isfinite(di)) or di <= ds:
            raise TaskDefinitionError(
                f"{self.name!r}: influence_distance ({influence_distance!r} m) must be finite and "
                f"larger than safety_distance ({safety_distance!r} m)"
            )
        self.safety_distance, self.influence_distance = ds, di

    def set_gain(self, gain: float | None) -> None:
        """Change ``ξ`` (m/s, > 0; None: a fraction of its largest value at each step)."""
        if gain is None:
            self.gain = None
            return
        xi = float(check_nonnegative(gain, "gain", self.name))
        if xi <= 0.0:
            raise TaskDefinitionError(f"{self.name!r}: gain must be > 0 m/s, got {gain!r}")
        self.gain = xi

    # --------------------------------------------------------------- scene
    def _scene_for(self, configuration: AnyConfiguration) -> CollisionScene:
        if not getattr(configuration, "has_model", False):
            raise UnsupportedError(
                f"{self.name!r} needs a robot model with collision geometry, but the "
                "configuration is a plain joint vector; pass tq.Configuration(robot, q)"
            )
        scene = self._scene
        if scene is None or scene.model is not configuration.model:
            scene = self._scene = CollisionScene(
                configuration.robot,
                self.obstacles,
                self.self_collision,
                self.geometries,
                self.ignore,
            )
        return scene

    def _update(self, configuration: AnyConfiguration) -> CollisionScene:
        # The scene's results are rewritten: the rows' cache no longer matches them.
        self._active_key = None
        scene = self._scene_for(configuration)
        scene.update(configuration)
        return scene

    @property
    def pair_names(self) -> list[tuple[str, str]]:
        """``(first, second)`` names of every checked pair (after the first use)."""
        if self._scene is None:
            return []
        s = self._scene
        return [
            (s.names[a], s.names[b].removeprefix("obstacle:"))
            for a, b in zip(s.first, s.second, strict=True)
        ]

    def active_pairs(self, configuration: AnyConfiguration) -> list[PairDistance]:
        """Pairs closer than ``dᵢ`` at ``configuration`` (those that give rows)."""
        within = self._within(configuration)
        scene = self._scene
        assert scene is not None
        return [scene.witness(k) for k in within]

    def _within(self, configuration: AnyConfiguration) -> list[int]:
        """Indices of the pairs closer than ``dᵢ`` (their results hold the witnesses)."""
        key = (getattr(configuration, "version", None), self.influence_distance)
        if (
            key[0] is not None
            and key == self._active_key
            and self._scene is not None
            # Same configuration: the obstacles may still have moved.
            and all(
                o.placement == p for o, p in zip(self.obstacles, self._active_poses, strict=True)
            )
        ):
            return self._active
        scene = self._update(configuration)
        di = self.influence_distance
        candidates = scene.candidates(di)
        distances = scene.distances(candidates)
        inside = distances < di
        self._active_index = candidates[inside]
        out = self._active_index.tolist()
        #: Distance queries the last step needed (pairs the broad phase could not rule out).
        self.queries = int(candidates.size)
        self._active, self._active_key = out, key
        self._active_distances = distances[inside]
        self._active_poses = list(scene.obstacle_poses)  # the poses just placed
        return out

    # ------------------------------------------------------------- reports
    def pair_distances(self, configuration: AnyConfiguration) -> list[PairDistance]:
        """The exact signed distance of every checked pair, closest first (no broad phase)."""
        scene = self._update(configuration)
        pairs = []
        for k in range(scene.n_pairs):
            scene.distance(k)
            pairs.append(scene.witness(k))
        return sorted(pairs, key=lambda p: p.distance)

    def min_distance(self, configuration: AnyConfiguration) -> float:
        """The smallest signed distance over every checked pair (m; +inf if there is none).

        Pairs are visited by increasing lower bound and the search stops when the
        bound exceeds the best distance found, so this is exact.
        """
        scene = self._update(configuration)
        if scene.n_pairs == 0:
            return float("inf")
        bounds = scene.lower_bounds()
        best = float("inf")
        for k in np.argsort(bounds):
            if bounds[k] >= best:
                break
            best = min(best, scene.distance(int(k)))
        return best

    # ---------------------------------------------------------------- rows
    def compute_inequality(self, configuration: AnyConfiguration, dt: float) -> InequalityRows:
        ds, di = self.safety_distance, self.influence_distance
        xi = DEFAULT_GAIN_FRACTION * (di - ds) / dt if self.gain is None else self.gain
        if xi * dt > di - ds + 1e-12:
            raise TaskDefinitionError(
                f"{self.name!r}: gain·dt = {xi * dt:.4g} m exceeds influence − safety distance "
                f"({di - ds:.4g} m), so one step could cross the safety distance; lower the gain "
                f"below {(di - ds) / dt:.4g} m/s or widen the influence distance"
            )
        within = self._within(configuration)
        scene = self._scene
        assert scene is not None
        m = len(within)
        nv = configuration.nv
        # Rows are padded with free rows (−inf ≤ 0 v ≤ inf) to a capacity that grows by
        # half when more pairs come inside dᵢ: a compiled solver lays its problem out
        # again only then (a few times as a scene closes in, not once per new pair), and
        # the solvers drop free rows before they solve.
        if m > self._capacity:
            self._capacity = max(m, -(-3 * self._capacity // 2))
        rows = self._capacity
        key = (rows, float(self.cost))
        if key != self._free_key:  # free rows to copy (np.full costs more every step)
            self._free_key = key
            self._free = (np.full(rows, -np.inf), np.full(rows, np.inf), np.full(rows, key[1]))
        A = np.zeros((rows, nv))
        lower, upper, cost = self._free[0].copy(), self._free[1].copy(), self._free[2].copy()
        if m == 0:
            return InequalityRows(A, lower, upper, cost, self.name)
        cfg = cast(Configuration, configuration)
        G = cfg.tangent_map
        if G is None:
            scene.damper_rows(
                self._active_index, self._active_distances, cfg.data.J, ds, di, xi, A, lower
            )
        else:
            # Pinocchio mimic joints: rows over data.J's columns (one per joint), then onto v.
            wide = np.zeros((rows, G.shape[0]))
            scene.damper_rows(
                self._active_index, self._active_distances, cfg.data.J, ds, di, xi, wide, lower
            )
            np.matmul(wide, G, out=A)
        if any(o.moving for o in self.obstacles):
            self._feed_forward(scene, lower)
        return InequalityRows(A, lower, upper, cost, self.name)

    def _feed_forward(self, scene: CollisionScene, lower: np.ndarray) -> None:
        """Moving obstacles' approach speeds into the rows' lower sides (eq-damper-moving).

        With the obstacle second in its pairs, ḋ = nᵀ(J₂ − J₁)v + nᵀ ṗ₂, ṗ₂ the obstacle's
        velocity at its nearest point: the row ``nᵀ(J₂ − J₁)v ≥ −ξ (d − dₛ)/(dᵢ − dₛ)``
        becomes ``… ≥ −ξ (d − dₛ)/(dᵢ − dₛ) − nᵀ ṗ₂``.
        """
        obstacle_of = scene.obstacle_of
        for row, pair in enumerate(self._active):
            k = int(obstacle_of[pair])
            if k < 0 or not self.obstacles[k].moving:
                continue
            witness = scene.witness(pair)
            approach = witness.normal @ self.obstacles[k].point_velocity(witness.point_second)[0]
            lower[row] -= approach

    def __repr__(self) -> str:
        return (
            f"CollisionAvoidanceTask(obstacles={[o.name for o in self.obstacles]}, "
            f"self_collision={self.self_collision}, safety_distance={self.safety_distance}, "
            f"influence_distance={self.influence_distance}, gain={self.gain})"
        )
