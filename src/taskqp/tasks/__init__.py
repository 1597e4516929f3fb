"""Task objects: each computes its rows at the current configuration."""

from .com import ComTask
from .damping import DampingTask
from .frame import FrameTask
from .gradient import GradientTask
from .linear import LinearTask
from .posture import PostureTask
from .task import BaseTask, InequalityRows, InequalityTask, Task, TaskRows

__all__ = [
    "BaseTask",
    "ComTask",
    "DampingTask",
    "FrameTask",
    "GradientTask",
    "InequalityRows",
    "InequalityTask",
    "LinearTask",
    "PostureTask",
    "Task",
    "TaskRows",
]
