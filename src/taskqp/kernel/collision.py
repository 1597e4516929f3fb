"""The compiled collision scene (``taskqp._collision``): whether this install can use it.

The module is built with the kernel when the build environment has coal's C++
library (the ``libcoal`` wheel). It holds its own coal shapes, built once from
each shape's parameters, and steps the broad phase, coal's signed distances and
the damper rows in C++ (``cpp/collision/``), so a control step hands it the
joints' placements and gets rows back.

It is used only when the coal that Python imports is the version it was built
against: coal's C++ library carries no version in its file name, so another
version would load and then disagree on memory layouts. Otherwise, or for a shape
it cannot build, :class:`~taskqp.collision.scene.CollisionScene` queries coal
through pinocchio; both give the same answers (the tests hold them together).
"""

from __future__ import annotations

from importlib import import_module
from types import ModuleType
from typing import Any

import coal
import numpy as np

from . import import_failure

#: Why the compiled scene is not in use (``""`` when it is); :func:`reason` says the same.
REASON: str
#: coal version the compiled scene was built against (``""`` when it did not import).
BUILT_WITH_COAL = ""

_extension: ModuleType | None = None
try:
    _collision = import_module(".._collision", __package__)  # compiled, no stub
except ImportError as _exc:  # pragma: no cover - depends on how taskqp was installed
    REASON = import_failure("taskqp._collision", _exc)
else:
    BUILT_WITH_COAL = str(_collision.COAL_VERSION)
    if BUILT_WITH_COAL != coal.__version__:  # pragma: no cover - a mismatched install
        REASON = (
            f"built against coal {BUILT_WITH_COAL}, but coal {coal.__version__} is "
            "installed; reinstall taskqp to rebuild it"
        )
    else:
        _extension = _collision
        REASON = ""

#: Shape kinds of the compiled scene (``cpp/collision/coal_scene.hpp``, ShapeSpec).
_HULL, _SPHERE, _BOX, _CAPSULE, _CYLINDER, _HALFSPACE = range(6)


def available() -> bool:
    """True if the compiled collision scene can be used with the installed coal."""
    return _extension is not None


def reason() -> str:
    """Why the compiled collision scene is not in use, in words; ``""`` when it is."""
    return "" if available() else REASON or "disabled in this process"


def module() -> ModuleType:
    """The compiled module (check :func:`available` first)."""
    if _extension is None:
        raise RuntimeError(f"taskqp's compiled collision scene is unavailable: {REASON}")
    return _extension


def shape_spec(shape: Any, keep_triangles: bool) -> tuple[int, list[float], np.ndarray] | None:
    """``(kind, parameters, points)`` of a coal shape for the compiled scene, or None.

    None for a shape it does not build (any other type, or a swept-sphere radius).
    """
    if shape.getSweptSphereRadius() != 0.0:
        return None
    none = np.zeros((0, 3))
    if isinstance(shape, coal.ConvexBase):
        points = np.asarray(shape.points(), dtype=float).reshape(-1, 3)
        return _HULL, [float(keep_triangles)], np.ascontiguousarray(points)
    if isinstance(shape, coal.Sphere):
        return _SPHERE, [float(shape.radius)], none
    if isinstance(shape, coal.Box):
        return _BOX, [float(x) for x in shape.halfSide], none
    if isinstance(shape, coal.Capsule):
        return _CAPSULE, [float(shape.radius), float(shape.halfLength)], none
    if isinstance(shape, coal.Cylinder):
        return _CYLINDER, [float(shape.radius), float(shape.halfLength)], none
    if isinstance(shape, coal.Halfspace):
        return _HALFSPACE, [*map(float, shape.n), float(shape.d)], none
    return None
