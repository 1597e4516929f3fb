"""taskqp: whole-body task-priority control at the velocity level.

Declare a stack of tasks, pick a formulation (closed-form null space, weighted
QP, lexicographic QP) and a backend, and get the joint velocity.
"""

from . import exceptions, ik, linalg, problem, testing
from .backends import available_solvers, get_backend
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
from .obstacles import Box, Capsule, ConvexMesh, Cylinder, HalfSpace, Obstacle, Sphere
from .robot import EXAMPLE_ROBOTS, Robot
from .scenario import Metric, RunResult, Scenario, load_scenario, run_scenario
from .solve import METHODS, Solver, solve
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

__version__ = "0.2.0"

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
