"""SE(3) log and its Jacobian: the kernel's (``cpp/rows/se3.cpp``) when built, else Pinocchio's.

The Python tasks use these so their rows equal the kernel's frame rows (which
call the same C++ functions) whether a task is batched or not.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from . import available, module


def log6(err: pin.SE3) -> np.ndarray:
    """``log6`` of a pose (6; m, rad), by the kernel when built (as its frame rows do)."""
    if available():
        return module().log6(err.homogeneous)
    return pin.log6(err).vector


def jlog6(err: pin.SE3) -> np.ndarray:
    """``Jlog6`` of a pose (6 x 6), by the kernel when built.

    The kernel's is accurate to ~1e-11 at every angle; Pinocchio's (4.1, 3.8)
    loses digits for rotation errors around 1e-4 rad (~3e-6 relative against
    central differences), which would make the Python and compiled paths differ.
    """
    if available():
        return module().jlog6(err.homogeneous)
    return pin.Jlog6(err)
