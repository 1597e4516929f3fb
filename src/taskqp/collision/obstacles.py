"""Obstacles in the world: convex shapes with a pose that can move between control steps.

Each obstacle wraps a coal shape, placed in the world by ``pose``
(``transform_obstacle_to_world``, a ``pin.SE3``). A
:class:`~taskqp.CollisionAvoidanceTask` reads the pose at every step, so
moving an obstacle is ``obstacle.set_pose(new_pose)`` (or, for a sphere,
``set_center``) between two steps.

Shapes are given in the obstacle's own axes:

- :class:`Sphere`: a ball of ``radius`` (m) about the origin;
- :class:`Box`: full side lengths ``size`` (m) along x, y, z, centred on the origin;
- :class:`Capsule` and :class:`Cylinder`: axis z, ``length`` (m) of the straight
  part centred on the origin, ``radius`` (m);
- :class:`HalfSpace`: the solid side ``n · x ≤ offset`` of a plane (a table top, the
  floor); free space is on the side ``n`` points to;
- :class:`ConvexMesh`: the convex hull of points (m), computed by coal (qhull).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from .._validation import as_finite_vector
from ..exceptions import InvalidInputError, ShapeError


def _as_pose(pose: Any, what: str) -> pin.SE3:
    """``pose`` (a ``pin.SE3`` or a 4x4 homogeneous matrix) as a checked ``pin.SE3`` copy."""
    if isinstance(pose, np.ndarray) and pose.shape == (4, 4):
        pose = pin.SE3(pose)
    if not isinstance(pose, pin.SE3):
        raise InvalidInputError(
            f"the pose of {what} must be a pin.SE3 or a 4x4 matrix, got {type(pose).__name__}"
        )
    if not (np.isfinite(pose.translation).all() and np.isfinite(pose.rotation).all()):
        raise InvalidInputError(f"the pose of {what} holds NaN or inf")
    return pose.copy()


def _positive(value: Any, label: str, what: str) -> float:
    x = float(value)
    if not np.isfinite(x) or x <= 0.0:
        raise InvalidInputError(f"{label} of {what} must be a finite length > 0 m, got {value!r}")
    return x


class Obstacle(ABC):
    """A convex shape fixed in the world at ``pose`` (movable between steps).

    Args:
        pose: ``transform_obstacle_to_world`` (``pin.SE3`` or 4x4 matrix).
        name: Label in distance reports (default: the class name).
    """

    def __init__(self, pose: Any = None, name: str | None = None) -> None:
        self.name = name or type(self).__name__.lower()
        self._pose = pin.SE3.Identity() if pose is None else _as_pose(pose, self.name)
        self.geometry = self._make_geometry()
        self.geometry.computeLocalAABB()
        self._aabb_centre = np.asarray(self.geometry.aabb_center, dtype=float).copy()
        self._aabb_radius = float(self.geometry.aabb_radius)
        self._linear = np.zeros(3)
        self._angular = np.zeros(3)

    @abstractmethod
    def _make_geometry(self) -> Any:
        """The coal shape in the obstacle's own axes."""

    @property
    def pose(self) -> pin.SE3:
        """``transform_obstacle_to_world`` (a copy; change it with :meth:`set_pose`)."""
        return self._pose.copy()

    @pose.setter
    def pose(self, pose: Any) -> None:
        self.set_pose(pose)

    def set_pose(self, pose: Any) -> None:
        """Move the obstacle: ``pose`` is ``transform_obstacle_to_world``."""
        self._pose = _as_pose(pose, self.name)

    @property
    def velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """``(linear (m/s), angular (rad/s))``: the obstacle's twist in world axes.

        The linear part is the velocity of the obstacle's origin (``pose.translation``),
        so a point ``p`` of it moves at ``linear + angular × (p − pose.translation)``.
        Zero unless set with :meth:`set_velocity`; moving the pose does not change it.
        """
        return self._linear.copy(), self._angular.copy()

    def set_velocity(self, linear: Any, angular: Any = None) -> None:
        """Say how fast the obstacle moves (world axes; see :attr:`velocity`).

        Args:
            linear: Velocity of the obstacle's origin (3, m/s).
            angular: Angular velocity (3, rad/s; default zero).
        """
        self._linear = as_finite_vector(linear, f"the linear velocity of {self.name}", 3)
        self._angular = (
            np.zeros(3)
            if angular is None
            else as_finite_vector(angular, f"the angular velocity of {self.name}", 3)
        )

    @property
    def moving(self) -> bool:
        """True if :meth:`set_velocity` gave a non-zero twist."""
        return bool(self._linear.any() or self._angular.any())

    def point_velocity(self, points: np.ndarray) -> np.ndarray:
        """Velocities (m/s) of ``points`` (n x 3, world, m) carried by the obstacle."""
        arm = np.asarray(points, dtype=float).reshape(-1, 3) - self._pose.translation
        return self._linear + np.cross(self._angular, arm)

    @property
    def placement(self) -> pin.SE3:
        """The pose itself (no copy), for the task's per-step update."""
        return self._pose

    def bounding_ball(self) -> tuple[np.ndarray, float]:
        """``(centre in world (3, m), radius (m))`` of a ball holding the shape."""
        centre = self._pose.act(self._aabb_centre)
        return centre, self._aabb_radius

    def lower_bound_distance(self, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """A lower bound of the distance (m) to each ball ``(centres[k], radii[k])``."""
        centre, radius = self.bounding_ball()
        return np.linalg.norm(centres - centre, axis=1) - radii - radius

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


class Sphere(Obstacle):
    """A ball of ``radius`` (m) centred at ``center`` (world, m)."""

    def __init__(self, center: Any, radius: float, name: str | None = None) -> None:
        self.radius = _positive(radius, "radius", name or "sphere")
        c = as_finite_vector(center, f"center of {name or 'sphere'}", 3)
        super().__init__(pin.SE3(np.eye(3), c), name)

    def _make_geometry(self) -> Any:
        return coal.Sphere(self.radius)

    @property
    def center(self) -> np.ndarray:
        """Centre in the world (3, m)."""
        return self._pose.translation.copy()

    def set_center(self, center: Any) -> None:
        """Move the centre (3, m, world)."""
        self.set_pose(pin.SE3(self._pose.rotation, as_finite_vector(center, "center", 3)))


class Box(Obstacle):
    """A box of full side lengths ``size`` (3, m) centred on ``pose``'s origin."""

    def __init__(self, pose: Any, size: Any, name: str | None = None) -> None:
        what = name or "box"
        s = as_finite_vector(size, f"size of {what}", 3)
        for value in s:
            _positive(value, "each side in size", what)
        self.size = s
        super().__init__(pose, name)

    def _make_geometry(self) -> Any:
        return coal.Box(*self.size)


class Capsule(Obstacle):
    """A capsule: segment of ``length`` (m) along the local z axis, inflated by ``radius`` (m)."""

    def __init__(self, pose: Any, radius: float, length: float, name: str | None = None) -> None:
        what = name or "capsule"
        self.radius = _positive(radius, "radius", what)
        self.length = _positive(length, "length", what)
        super().__init__(pose, name)

    def _make_geometry(self) -> Any:
        return coal.Capsule(self.radius, self.length)


class Cylinder(Obstacle):
    """A cylinder of ``radius`` (m) and ``length`` (m) along the local z axis."""

    def __init__(self, pose: Any, radius: float, length: float, name: str | None = None) -> None:
        what = name or "cylinder"
        self.radius = _positive(radius, "radius", what)
        self.length = _positive(length, "length", what)
        super().__init__(pose, name)

    def _make_geometry(self) -> Any:
        return coal.Cylinder(self.radius, self.length)


class HalfSpace(Obstacle):
    """The solid side ``n · x ≤ offset`` of a plane (in the obstacle's axes; m).

    ``HalfSpace()`` is the floor ``z ≤ 0``; ``HalfSpace(offset=0.4)`` a table top at
    0.4 m (free space above). With a ``pose``, ``n`` and ``offset`` are read in
    the obstacle's axes.

    Args:
        normal: Outward normal ``n`` (3, normalised here), pointing to free space.
        offset: Plane offset (m) along ``n``.
        pose: ``transform_obstacle_to_world`` (default identity).
    """

    def __init__(
        self,
        normal: Any = (0.0, 0.0, 1.0),
        offset: float = 0.0,
        pose: Any = None,
        name: str | None = None,
    ) -> None:
        what = name or "halfspace"
        n = as_finite_vector(normal, f"normal of {what}", 3)
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise InvalidInputError(f"the normal of {what} must be a nonzero vector")
        self.normal = n / norm
        self.offset = float(offset)
        if not np.isfinite(self.offset):
            raise InvalidInputError(f"the offset of {what} must be finite, got {offset!r}")
        super().__init__(pose, name)

    def _make_geometry(self) -> Any:
        return coal.Halfspace(self.normal, self.offset)

    def plane_in_world(self) -> tuple[np.ndarray, float]:
        """``(n, offset)`` of the plane in the world: the solid side is ``n · x ≤ offset``."""
        n_world = self._pose.rotation @ self.normal
        return n_world, self.offset + float(n_world @ self._pose.translation)

    def lower_bound_distance(self, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Signed distance of each ball to the plane (exact for balls; m)."""
        n_world, offset_world = self.plane_in_world()
        return centres @ n_world - offset_world - radii

    def bounding_ball(self) -> tuple[np.ndarray, float]:
        """No ball holds a half-space: radius +inf (:meth:`lower_bound_distance` is exact)."""
        return self._pose.translation, float("inf")


class ConvexMesh(Obstacle):
    """The convex hull of ``vertices`` (k x 3, m, in the obstacle's axes), k >= 4."""

    def __init__(self, vertices: Any, pose: Any = None, name: str | None = None) -> None:
        what = name or "convexmesh"
        pts = np.asarray(vertices, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 4:
            raise ShapeError(
                f"vertices of {what} must be a (k, 3) array with k >= 4 points, got shape "
                f"{pts.shape}"
            )
        if not np.isfinite(pts).all():
            raise InvalidInputError(f"vertices of {what} hold NaN or inf")
        # Checked here: coal's qhull call crashes the process on a flat point set.
        spread = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        if spread[-1] <= 1e-9 * max(spread[0], 1e-300):
            raise ShapeError(
                f"the vertices of {what} span no volume (all on one plane or line); give "
                "points that are not coplanar"
            )
        self.vertices = pts.copy()
        super().__init__(pose, name)

    def _make_geometry(self) -> Any:
        points = coal.StdVec_Vec3s()
        for p in self.vertices:
            points.append(p)
        return coal.Convex.convexHull(points, False, "Qt")
