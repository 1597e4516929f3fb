"""The collision scene behind CollisionAvoidanceTask: shapes, broad phase, signed distances.

The robot's convex geometry (:func:`taskqp.collision.geometry.convex_collision_model`)
and the obstacles live in one ``pin.GeometryModel``. Each step the scene places
them, bounds every pair's distance from below without a query (bounding balls,
a half-space's plane, and the last known bound less how far the shapes can
have moved since: :mod:`taskqp.collision.broad_phase`), asks coal for the exact
signed distance of the pairs whose bound is inside the influence distance only,
and hands back their distances, nearest points and normals (:class:`PairDistance`).
The damper's rows come from :mod:`taskqp.collision.damper_rows`; the task that
uses the scene is :mod:`taskqp.tasks.collision`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError, SolverError
from ..kernel import collision as collision_kernel
from .broad_phase import make_broad_phase
from .damper_rows import write_damper_rows
from .geometry import convex_collision_model
from .obstacles import HalfSpace, Obstacle


@dataclass(frozen=True)
class PairDistance:
    """The signed distance of one pair and where it is reached (world frame, m).

    ``point_second = point_first + distance · normal``; ``distance < 0`` when the
    shapes penetrate.
    """

    first: str
    second: str
    distance: float
    point_first: np.ndarray
    point_second: np.ndarray
    normal: np.ndarray


#: Convergence tolerance (m) of coal's GJK for every distance query.
GJK_TOLERANCE = 1e-10
#: EPA's iteration budget (penetration depth; its tolerance stays coal's: at 1e-10 m
#: it fails to converge on deep hull overlaps and reports -DBL_MAX).
EPA_MAX_ITERATIONS = 256
#: coal reports ±DBL_MAX for a distance it could not compute.
_UNSET = 1e300


def _ball_radius(shape: Any) -> float:
    """Radius (m) of a ball about the shape's AABB centre that holds it.

    For a hull, the farthest vertex (tighter than the AABB's half diagonal).
    """
    points = getattr(shape, "points", None)
    if callable(points):
        pts = np.asarray(points(), dtype=float).reshape(-1, 3)
        if pts.size:
            centre = np.asarray(shape.aabb_center, dtype=float)
            return float(np.sqrt(((pts - centre) ** 2).sum(axis=1).max()))
    return float(shape.aabb_radius)


class CollisionScene:
    """The robot's convex geometry and the obstacles in one ``pin.GeometryModel``.

    Robot geometries keep their indices; obstacles follow, on the universe joint
    (their placement is their pose, copied in at every step).

    The constructor builds what stays fixed (shapes, bounding balls, pairs), then
    starts the engines that answer the queries: the compiled scene, or coal through
    pinocchio with the broad phase. Each step, :meth:`update` places the shapes and
    :meth:`candidates`, :meth:`distances`, :meth:`witness` and :meth:`damper_rows` answer.

    Args:
        robot: The robot (its ``collision_model`` is read).
        obstacles: The obstacles, each paired with every robot geometry in ``geometries``.
        self_collision: Include the robot's self-collision pairs.
        geometries: Robot geometries (or links) paired with the obstacles (None: all).
        ignore: Pairs of names to leave out.
        compiled: Step the scene in C++ (:mod:`taskqp.kernel.collision`): None (default)
            when this install can, False to query coal through pinocchio. It falls
            back to pinocchio for a shape the compiled scene does not build.
    """

    def __init__(
        self,
        robot: Any,
        obstacles: Sequence[Obstacle],
        self_collision: bool,
        geometries: Sequence[str] | None,
        ignore: Sequence[tuple[str, str]],
        compiled: bool | None = None,
    ) -> None:
        # The build: shapes, bounding balls, pairs (fixed for the scene's life) ...
        self.model = robot.model
        source = robot.collision_model
        self._build_robot_geometry(source)
        self._add_obstacles(obstacles)
        self._set_pairs(self._select_pairs(source, robot.name, self_collision, geometries, ignore))
        self._plan_half_spaces()
        # ... then the engines that answer the queries, and their per-step state.
        self._prepare_pinocchio_queries()
        self._start_engines(compiled)

    # ------------------------------------------------------------------ the build
    def _build_robot_geometry(self, source: pin.GeometryModel) -> None:
        """The robot's convex shapes, each one's bounding ball, and the joints that move it."""
        model = self.model
        self.geom = convex_collision_model(source)
        self.n_robot = self.geom.ngeoms
        objects = self.geom.geometryObjects
        self.names = [obj.name for obj in objects]
        self._frame_names = [model.frames[obj.parentFrame].name for obj in objects]
        self.joint_of = np.array([obj.parentJoint for obj in objects], dtype=np.int64)
        # Broad phase: each geometry's bounding ball, its centre in its joint's frame.
        self.joints_used = np.unique(self.joint_of)
        self.slot_of = np.searchsorted(self.joints_used, self.joint_of)
        self.centres_joint = np.array(
            [
                obj.placement.act(np.asarray(obj.geometry.aabb_center, dtype=float))
                for obj in objects
            ]
        ).reshape(-1, 3)
        self.radii = np.array([_ball_radius(obj.geometry) for obj in objects])
        # Columns of data.J that move each joint (its supporting joints), for the rows.
        # With Pinocchio mimic joints data.J has a column per joint (nvExtended), a
        # mimic joint's included; the collision task maps the rows back onto v.
        n_ext = int(getattr(model, "nvExtended", model.nv))
        self.support = np.zeros((model.njoints, n_ext))
        for j in range(1, model.njoints):
            for i in model.supports[j]:
                if i:
                    joint = model.joints[i]
                    col = int(getattr(joint, "idx_vExtended", joint.idx_v))
                    self.support[j, col : col + int(getattr(joint, "nvExtended", joint.nv))] = 1.0

    def _add_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """The obstacles, after the robot's shapes, on the universe joint."""
        self.obstacles = list(obstacles)
        for obstacle in self.obstacles:
            obj = pin.GeometryObject(
                f"obstacle:{obstacle.name}", 0, 0, obstacle.placement, obstacle.geometry
            )
            self.geom.addGeometryObject(obj)
            self.names.append(obj.name)

    def _select_pairs(
        self,
        source: pin.GeometryModel,
        robot_name: str,
        self_collision: bool,
        geometries: Sequence[str] | None,
        ignore: Sequence[tuple[str, str]],
    ) -> list[tuple[int, int]]:
        """The self pairs (if asked), then each obstacle with each robot shape, less ``ignore``."""
        pairs: list[tuple[int, int]] = []
        if self_collision:
            pairs += [(p.first, p.second) for p in source.collisionPairs]
        self.n_self = len(pairs)
        movable = self._movable(geometries, robot_name)
        for k in range(len(self.obstacles)):
            pairs += [(g, self.n_robot + k) for g in movable]
        ignored = {frozenset(pair) for pair in ignore}
        return [(a, b) for a, b in pairs if not self._ignored(a, b, ignored)]

    def _movable(self, geometries: Sequence[str] | None, robot_name: str) -> list[int]:
        """Robot shapes paired with the obstacles: those named (or on a named link) that move."""
        n_robot, names, frame_names = self.n_robot, self.names, self._frame_names
        if geometries is None:
            return [g for g in range(n_robot) if self.joint_of[g] != 0]
        wanted = set(geometries)
        unknown = wanted - set(names[:n_robot]) - set(frame_names)
        if unknown:
            raise InvalidInputError(
                f"geometries {sorted(unknown)} are neither collision geometries nor links "
                f"of robot {robot_name!r}; known geometries: {names[:n_robot]}"
            )
        return [
            g
            for g in range(n_robot)
            if (names[g] in wanted or frame_names[g] in wanted) and self.joint_of[g] != 0
        ]

    def _ignored(self, a: int, b: int, ignored: set[frozenset[str]]) -> bool:
        """Whether ``ignore`` names the pair, by geometry, link or obstacle name."""

        def keys(g: int) -> set[str]:
            out = {self.names[g], self._frame_names[g] if g < self.n_robot else self.names[g]}
            return out | {n.removeprefix("obstacle:") for n in out}

        keys_a, keys_b = keys(a), keys(b)
        return any(frozenset((x, y)) in ignored for x in keys_a for y in keys_b)

    def _set_pairs(self, pairs: list[tuple[int, int]]) -> None:
        """The pairs into the geometry model, and each one's sides, joints and columns."""
        n_robot = self.n_robot
        self.geom.removeAllCollisionPairs()
        for a, b in pairs:
            self.geom.addCollisionPair(pin.CollisionPair(a, b))
        self.first = np.array([a for a, _ in pairs], dtype=np.int64)
        self.second = np.array([b for _, b in pairs], dtype=np.int64)
        self.obstacle_of = np.where(self.second >= n_robot, self.second - n_robot, -1)
        # Each side's joint (0, the universe, for an obstacle), for the rows.
        self.joint_first = self.joint_of[self.first]
        self.joint_second = np.where(
            self.obstacle_of < 0, self.joint_of[np.minimum(self.second, n_robot - 1)], 0
        )
        # Per pair, +1 on the velocity columns moving the second shape only, −1 on those
        # moving the first only (the rate's mask, eq-damper-rate).
        self.support_difference = self.support[self.joint_second] - self.support[self.joint_first]
        self.self_pairs = np.flatnonzero(self.obstacle_of < 0)
        self.obstacle_pairs = [
            np.flatnonzero(self.obstacle_of == k) for k in range(len(self.obstacles))
        ]

    def _plan_half_spaces(self) -> None:
        """Which pair blocks a half-space bounds by its plane (it has no bounding ball)."""
        # An obstacle's pairs are one block of the pair list (built obstacle by obstacle).
        self.planes = [
            (k, int(self.obstacle_pairs[k][0]), int(self.obstacle_pairs[k][-1]) + 1)
            for k, o in enumerate(self.obstacles)
            if o.bounding_ball()[1] == np.inf and self.obstacle_pairs[k].size
        ]
        self.plane_in_world: dict[int, tuple[np.ndarray, float]] = {}

    # ---------------------------------------------------------------- the engines
    def _prepare_pinocchio_queries(self) -> None:
        """coal's requests and results through pinocchio, and the map of pairs to query."""
        self.data = pin.GeometryData(self.geom)
        for req in self.data.distanceRequests:
            req.enable_signed_distance = True
            # coal's default 1e-6 m leaves ~1e-8 m of noise between queries: too coarse for
            # a rate read over one step, and for finite differences.
            req.gjk_tolerance = GJK_TOLERANCE
            req.epa_max_iterations = EPA_MAX_ITERATIONS
        # References into the GeometryData's results (coal writes them in place): a list
        # reads faster than the bound vector.
        self.results = list(self.data.distanceResults)
        # Each result's normal is exposed as a view of its memory (coal rewrites it in
        # place; the results are never reallocated): held once, read without a call.
        self.normals = [res.normal for res in self.results]
        # The pairs to query, marked in a (geometries, geometries) map for pinocchio: each
        # pair's cell in the flattened map, and the cells the last query marked.
        self.active_map = np.zeros((self.geom.ngeoms, self.geom.ngeoms), dtype=bool)
        self._active_flat = self.active_map.reshape(-1)  # a view
        self.pair_cell = self.first * self.geom.ngeoms + self.second
        self._marked = np.zeros(0, dtype=np.int64)

    def _start_engines(self, compiled: bool | None) -> None:
        """The compiled scene or the broad phase, and the state the steps refresh."""
        # Ball radii of every geometry, obstacles after the robot's (+inf for a
        # half-space: its pairs use the plane instead).
        radii_all = np.concatenate([self.radii, [o.bounding_ball()[1] for o in self.obstacles]])
        # The compiled scene (coal in C++, taskqp.kernel.collision) when this install has
        # it and it builds every shape; else queries through pinocchio and the broad phase.
        if compiled is None:
            compiled = collision_kernel.available()
        self.compiled = self._compiled_scene(radii_all) if compiled else None
        self.broad = self.compiled or make_broad_phase(
            self.first, self.second, self.slot_of, self.centres_joint, radii_all
        )
        # Each obstacle's pose when last placed (a copy: a pose may change in place).
        self.obstacle_poses: list[pin.SE3 | None] = [None] * len(self.obstacles)
        # References into a pin.Data's joint placements (updated in place by the
        # kinematics): reading ``.homogeneous`` from held references costs half as much
        # as indexing ``data.oMi`` every step.
        self._kinematics: Any = None
        self._placements: list[Any] = []

    def _compiled_scene(self, radii_all: np.ndarray) -> Any:
        """The compiled scene of these shapes and pairs, or None if a shape is not one it builds."""
        specs = []
        for g, obj in enumerate(self.geom.geometryObjects):
            # Robot hulls were built keeping qhull's triangles, obstacle meshes not.
            spec = collision_kernel.shape_spec(obj.geometry, keep_triangles=g < self.n_robot)
            if spec is None:
                return None
            specs.append(spec)
        robot_objects = list(self.geom.geometryObjects)[: self.n_robot]
        local = np.array([obj.placement.homogeneous for obj in robot_objects]).reshape(-1, 4, 4)
        return collision_kernel.module().CoalScene(
            specs,
            np.ascontiguousarray(self.slot_of, dtype=np.int64),
            np.ascontiguousarray(local),
            self.first,
            self.second,
            np.ascontiguousarray(self.centres_joint, dtype=float).reshape(-1, 3),
            np.ascontiguousarray(radii_all, dtype=float),
            GJK_TOLERANCE,
            EPA_MAX_ITERATIONS,
        )

    # ---------------------------------------------------------------- the queries
    @property
    def n_pairs(self) -> int:
        return int(self.first.size)

    def _joint_placements(self, data: Any) -> np.ndarray:
        """``(len(joints_used), 4, 4)`` world placements of the joints carrying geometry."""
        if data is not self._kinematics:
            placements = list(data.oMi)
            self._placements = [placements[j] for j in self.joints_used.tolist()]
            self._kinematics = data
        return np.array([m.homogeneous for m in self._placements])

    def update(self, configuration: Any) -> None:
        """Geometry placements at ``configuration`` (joint placements already computed)."""
        n = self.n_robot
        broad = self.broad
        for k, obstacle in enumerate(self.obstacles):
            pose = obstacle.placement
            seen = self.obstacle_poses[k]
            if seen is None or pose != seen:  # (pin.SE3 compares exactly, in C++)
                self.geom.geometryObjects[n + k].placement = obstacle.placement
                centre, radius = obstacle.bounding_ball()
                centre = np.asarray(centre, dtype=float)
                if self.compiled is not None:
                    self.compiled.set_obstacle(k, pose.homogeneous, centre, float(radius))
                else:
                    broad.set_obstacle(k, centre, float(radius))
                if isinstance(obstacle, HalfSpace):
                    self.plane_in_world[k] = obstacle.plane_in_world()
                self.obstacle_poses[k] = pose.copy()
        data = configuration.data
        if self.compiled is None:  # (the compiled scene places its own shapes)
            pin.updateGeometryPlacements(self.model, data, self.geom, self.data)
        broad.place(self._joint_placements(data))
        if self.planes:
            centres = broad.centres
            for k, lo, hi in self.planes:
                # A half-space bounds its pairs exactly for balls: into their budgets, so
                # the temporal test rules them out (their ball bound is −inf).
                g = self.first[lo:hi]
                plane = self.plane_in_world.get(k)
                if plane is None:
                    bound = self.obstacles[k].lower_bound_distance(centres[g], self.radii[g])
                else:
                    bound = centres[g] @ plane[0] - plane[1] - self.radii[g]
                broad.raise_budget(lo, hi, np.ascontiguousarray(bound, dtype=float))

    def lower_bounds(self) -> np.ndarray:
        """A lower bound of every pair's distance (m), from the broad phase.

        Obstacles count by their own ball, a half-space by its plane (exact for a ball,
        refreshed into the pair budgets at every update).
        """
        return np.asarray(self.broad.lower_bounds())

    def candidates(self, limit: float) -> np.ndarray:
        """Pairs whose lower bound is below ``limit`` (m): those that need a query."""
        return np.asarray(self.broad.candidates(limit))

    def _remember(self, pairs: np.ndarray, distances: np.ndarray) -> None:
        """Exact distances of ``pairs`` now, for the temporal bound of later steps."""
        self.broad.remember(pairs, distances)

    def distances(self, pairs: np.ndarray) -> np.ndarray:
        """Exact signed distances (m) of ``pairs``, in one call looping in C++."""
        if self.compiled is not None:
            out = np.asarray(self.compiled.distances(pairs))
            if out.size and not (-_UNSET < out.min() and out.max() < _UNSET):  # (NaN too)
                bad = int(np.flatnonzero(~(np.abs(out) < _UNSET))[0])
                raise self._unset_error(int(pairs[bad]), float(out[bad]))
            return out
        flat = self._active_flat
        flat[self._marked] = False  # only the last call's pairs are marked
        self._marked = self.pair_cell[pairs]
        flat[self._marked] = True
        self.data.setActiveCollisionPairs(self.geom, self.active_map, True)
        pin.computeDistances(self.geom, self.data)
        results = self.results
        values = [results[k].min_distance for k in pairs.tolist()]
        out = np.array(values)
        if values and not (-_UNSET < min(values) and max(values) < _UNSET):  # (NaN fails too)
            for i in np.flatnonzero(~(np.abs(out) < _UNSET)):
                out[i] = self.distance(int(pairs[i]))
        self._remember(pairs, out)
        return out

    def distance(self, k: int) -> float:
        """Exact signed distance (m) of pair ``k`` (coal, convex shapes)."""
        if self.compiled is not None:
            return float(self.distances(np.array([k], dtype=np.int64))[0])
        pin.computeDistance(self.geom, self.data, k)
        d = float(self.results[k].min_distance)
        if not abs(d) < _UNSET:
            raise self._unset_error(k, d)
        self._remember(np.array([k], dtype=np.int64), np.array([d]))
        return d

    def _unset_error(self, k: int, d: float) -> SolverError:
        return SolverError(
            f"coal could not compute the signed distance between {self.names[self.first[k]]!r} "
            f"and {self.names[self.second[k]]!r} (got {d:.3g}: its penetration-depth search "
            "did not converge; the shapes overlap deeply)"
        )

    def witness(self, k: int) -> PairDistance:
        """Pair ``k``'s last computed distance with its nearest points and normal."""
        if self.compiled is not None:
            d, p1, p2, n = self.compiled.witness(k)
        else:
            res = self.results[k]
            p1, p2 = res.getNearestPoint1(), res.getNearestPoint2()
            d, n = res.min_distance, res.normal
        return PairDistance(
            self.names[self.first[k]],
            self.names[self.second[k]].removeprefix("obstacle:"),
            float(d),
            np.array(p1, dtype=float),
            np.array(p2, dtype=float),
            np.array(n, dtype=float),
        )

    def damper_rows(
        self,
        pairs: np.ndarray,
        distances: np.ndarray,
        J_world: np.ndarray,
        ds: float,
        di: float,
        xi: float,
        A: np.ndarray,
        lower: np.ndarray,
    ) -> None:
        """The damper rows (eq-damper) of ``pairs``, just queried, into ``A`` and ``lower``.

        ``distances`` are their distances (m), ``J_world`` Pinocchio's world-axes joint
        Jacobian (``data.J``), ``ds``, ``di`` (m) and ``xi`` (m/s) the damper's.
        """
        if self.compiled is not None:
            self.compiled.damper_rows(pairs, J_world, self.support_difference, ds, di, xi, A, lower)
            return
        # coal's results: the normals (held views) and the first nearest points.
        m = len(pairs)
        ks = pairs.tolist()
        normals, results = self.normals, self.results
        read = np.concatenate(
            [normals[k] for k in ks] + [results[k].getNearestPoint1() for k in ks]
        ).reshape(2, m, 3)
        sd = self.support_difference
        write_damper_rows(read[0], read[1], J_world, sd, pairs, distances, ds, di, xi, A, lower)
