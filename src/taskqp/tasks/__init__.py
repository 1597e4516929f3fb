"""Task objects: each computes its rows at the current configuration."""

from .collision import CollisionAvoidanceTask, PairDistance
from .com import ComTask
from .com_box import ComBoxTask
from .damping import DampingTask
from .frame import FrameTask
from .gradient import GradientTask
from .joint_coupling import JointCouplingTask
from .linear import LinearTask
from .linear_inequality import LinearInequalityTask
from .posture import PostureTask
from .relative_frame import RelativeFrameTask
from .task import BaseTask, InequalityRows, InequalityTask, Task, TaskRows

__all__ = [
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
]
