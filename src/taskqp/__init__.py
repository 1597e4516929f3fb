"""taskqp: whole-body task-priority control at the velocity level.

Declare a stack of tasks, pick a formulation (closed-form null space, weighted
QP, lexicographic QP) and a backend, and get the joint velocity.

``import taskqp`` itself imports nothing else: each public name (``tq.Robot``,
``tq.solve``, ``tq.testing`` ...) imports the module that defines it the first
time it is used (PEP 562), so ``taskqp --version`` and scripts that need one
part do not pay for pinocchio, scipy, the QP solvers or the IK engines.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.2.0"

#: Each public name and the module (relative to this package) that defines it.
#: Kept equal to the imports under ``TYPE_CHECKING`` below (tests/test_lazy_import.py).
_HOMES: dict[str, str] = {
    **dict.fromkeys(("available_solvers", "get_backend"), ".backends"),
    **dict.fromkeys(("Configuration", "JointSpaceConfiguration"), ".configuration"),
    **dict.fromkeys(("Cost", "JointLimitCost", "ManipulabilityCost", "PostureCost"), ".costs"),
    **dict.fromkeys(("LevelReport", "SolveResult"), ".formulations.result"),
    **dict.fromkeys(
        ("AccelerationLimit", "ConfigurationLimit", "VelocityLimit", "velocity_box"), ".limits"
    ),
    **dict.fromkeys(
        (
            "damped_pinv",
            "nullspace_basis",
            "nullspace_projector",
            "nullspace_projector_svd",
            "truncated_pinv",
        ),
        ".linalg",
    ),
    **dict.fromkeys(
        ("Box", "Capsule", "ConvexMesh", "Cylinder", "HalfSpace", "Obstacle", "Sphere"),
        ".collision.obstacles",
    ),
    **dict.fromkeys(("ConstraintProjection", "ProjectionReport"), ".problem.projection"),
    **dict.fromkeys(("EXAMPLE_ROBOTS", "Robot"), ".robot"),
    **dict.fromkeys(
        ("Metric", "RunResult", "Scenario", "load_scenario", "run_scenario"), ".scenario"
    ),
    **dict.fromkeys(("METHODS", "Solver", "solve"), ".solver"),
    **dict.fromkeys(("Level", "Stack"), ".stack"),
    **dict.fromkeys(
        (
            "BaseTask",
            "CollisionAvoidanceTask",
            "ComBoxTask",
            "ComTask",
            "DampingTask",
            "FrameTask",
            "GradientTask",
            "InequalityRows",
            "InequalityTask",
            "JointCouplingTask",
            "LinearInequalityTask",
            "LinearTask",
            "PairDistance",
            "PostureTask",
            "RelativeFrameTask",
            "Task",
            "TaskRows",
        ),
        ".tasks",
    ),
}

#: Submodules reachable as attributes (``tq.testing``) without importing them first.
_SUBMODULES = frozenset({"exceptions", "ik", "linalg", "problem", "testing"})

if TYPE_CHECKING:  # what the names are, for mypy and editors; at run time __getattr__ loads them
    from . import exceptions, ik, linalg, problem, testing
    from .backends import available_solvers, get_backend
    from .collision.obstacles import Box, Capsule, ConvexMesh, Cylinder, HalfSpace, Obstacle, Sphere
    from .configuration import Configuration, JointSpaceConfiguration
    from .costs import Cost, JointLimitCost, ManipulabilityCost, PostureCost
    from .formulations.result import LevelReport, SolveResult
    from .limits import AccelerationLimit, ConfigurationLimit, VelocityLimit, velocity_box
    from .linalg import (
        damped_pinv,
        nullspace_basis,
        nullspace_projector,
        nullspace_projector_svd,
        truncated_pinv,
    )
    from .problem.projection import ConstraintProjection, ProjectionReport
    from .robot import EXAMPLE_ROBOTS, Robot
    from .scenario import Metric, RunResult, Scenario, load_scenario, run_scenario
    from .solver import METHODS, Solver, solve
    from .stack import Level, Stack
    from .tasks import (
        BaseTask,
        CollisionAvoidanceTask,
        ComBoxTask,
        ComTask,
        DampingTask,
        FrameTask,
        GradientTask,
        InequalityRows,
        InequalityTask,
        JointCouplingTask,
        LinearInequalityTask,
        LinearTask,
        PairDistance,
        PostureTask,
        RelativeFrameTask,
        Task,
        TaskRows,
    )


if not TYPE_CHECKING:  # hidden from mypy, which would otherwise accept any `tq.<typo>` as Any

    def __getattr__(name: str) -> Any:
        """Import the module behind a public name on first use and keep the value (PEP 562)."""
        home = _HOMES.get(name)
        if home is not None:
            value = getattr(importlib.import_module(home, __name__), name)
        elif name in _SUBMODULES or not name.startswith("_"):
            # Any submodule, as when they all came with the package (``tq.kernel``).
            try:
                value = importlib.import_module(f".{name}", __name__)
            except ModuleNotFoundError as exc:
                if exc.name != f"{__name__}.{name}":
                    raise
                raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
        else:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "EXAMPLE_ROBOTS",
    "METHODS",
    "AccelerationLimit",
    "BaseTask",
    "Box",
    "Capsule",
    "CollisionAvoidanceTask",
    "ComBoxTask",
    "ComTask",
    "Configuration",
    "ConfigurationLimit",
    "ConstraintProjection",
    "ConvexMesh",
    "Cost",
    "Cylinder",
    "DampingTask",
    "FrameTask",
    "GradientTask",
    "HalfSpace",
    "InequalityRows",
    "InequalityTask",
    "JointCouplingTask",
    "JointLimitCost",
    "JointSpaceConfiguration",
    "Level",
    "LevelReport",
    "LinearInequalityTask",
    "LinearTask",
    "ManipulabilityCost",
    "Metric",
    "Obstacle",
    "PairDistance",
    "PostureCost",
    "PostureTask",
    "ProjectionReport",
    "RelativeFrameTask",
    "Robot",
    "RunResult",
    "Scenario",
    "SolveResult",
    "Solver",
    "Sphere",
    "Stack",
    "Task",
    "TaskRows",
    "VelocityLimit",
    "available_solvers",
    "damped_pinv",
    "exceptions",
    "get_backend",
    "ik",
    "linalg",
    "load_scenario",
    "nullspace_basis",
    "nullspace_projector",
    "nullspace_projector_svd",
    "problem",
    "run_scenario",
    "solve",
    "testing",
    "truncated_pinv",
    "velocity_box",
]
