"""A robot's collision geometry: loaded from its URDF by Pinocchio, pairs from its SRDF.

:attr:`taskqp.Robot.collision_model` calls :func:`load_collision_model` on first
use, so robots that never check collisions never read a mesh.

Self-collision pairs are every pair of geometries, less

- the pairs the SRDF disables (``pin.removeCollisionPairs``),
- pairs on the same joint (they cannot move apart: a velocity row of zeros),
- without an SRDF, pairs on a joint and its parent (adjacent links touch at
  their joint by design).

:func:`convex_collision_model` replaces every mesh by its convex hull (built by
coal with qhull): exact mesh–mesh distances cost ~6 ms per step for the
Panda's 44 pairs, hulls ~2 µs per pair. A hull contains its mesh, so the hull
distance is never larger than the mesh distance: the error is on the safe side
(``benchmarks/collision_distance.py`` measures it).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import pinocchio as pin

from ..exceptions import RobotNotFoundError


def load_collision_model(
    model: pin.Model,
    urdf: str | os.PathLike[str],
    package_dirs: Sequence[str] = (),
    srdf: str | os.PathLike[str] | None = None,
) -> pin.GeometryModel:
    """The URDF's collision geometry for ``model``, with its self-collision pairs.

    Args:
        model: Kinematic model built from the same URDF (possibly reduced).
        urdf: The URDF file.
        package_dirs: Folders that hold the packages of ``package://`` mesh URIs.
        srdf: Optional SRDF whose ``disable_collisions`` entries are removed.

    Raises:
        RobotNotFoundError: a mesh could not be found (names the URI and the folders).
    """
    try:
        geom = pin.buildGeomFromUrdf(
            model, str(urdf), pin.GeometryType.COLLISION, package_dirs=list(package_dirs)
        )
    except ValueError as exc:
        raise RobotNotFoundError(
            f"collision geometry of {str(urdf)!r} could not be loaded ({exc}); pass "
            f"package_dirs= folders holding the packages its meshes name (searched: "
            f"{list(package_dirs)})"
        ) from exc
    geom.addAllCollisionPairs()
    if srdf is not None:
        pin.removeCollisionPairs(model, geom, str(srdf))
    drop_fixed_pairs(model, geom, adjacent=srdf is None)
    return geom


def drop_fixed_pairs(model: pin.Model, geom: pin.GeometryModel, adjacent: bool) -> None:
    """Remove pairs on one joint, and with ``adjacent`` pairs on a joint and its parent."""
    parents = model.parents
    keep = []
    for pair in geom.collisionPairs:
        ja = geom.geometryObjects[pair.first].parentJoint
        jb = geom.geometryObjects[pair.second].parentJoint
        if ja == jb:
            continue
        if adjacent and (parents[ja] == jb or parents[jb] == ja):
            continue
        keep.append((pair.first, pair.second))
    geom.removeAllCollisionPairs()
    for a, b in keep:
        geom.addCollisionPair(pin.CollisionPair(a, b))


def convex_collision_model(geom: pin.GeometryModel) -> pin.GeometryModel:
    """A copy of ``geom`` whose meshes are replaced by their convex hulls (primitives kept)."""
    out = geom.copy()
    for obj in out.geometryObjects:
        obj.geometry = convex_shape(obj.geometry)
        obj.geometry.computeLocalAABB()
    return out


def convex_shape(shape: Any) -> Any:
    """A mesh's convex hull (coal ``Convex``); a primitive shape is returned as is."""
    if hasattr(shape, "buildConvexHull"):
        hull_owner = shape.clone()
        hull_owner.buildConvexHull(True, "Qt")
        return hull_owner.convex
    return shape
