"""Position-level inverse kinematics to convergence, one target or many.

``taskqp.ik.solve`` steps the velocity solver until the goal tasks are within
tolerance (with a line search and seeded random restarts); ``taskqp.ik.solve_batch``
solves many targets, or clips of targets warm-started frame to frame, across local
processes or on a Ray cluster, with results in input order whatever the worker count.
"""

from .batch import solve_batch
from .result import BatchResult, IKResult, StopReason, TaskError
from .sampling import sample_configuration
from .solve import solve

__all__ = [
    "BatchResult",
    "IKResult",
    "StopReason",
    "TaskError",
    "sample_configuration",
    "solve",
    "solve_batch",
]
