"""Scalar cost functions H(q) used as secondary objectives (seed eqs. 79, 83)."""

from .cost import Cost
from .joint_limit import JointLimitCost
from .posture import PostureCost

__all__ = ["Cost", "JointLimitCost", "PostureCost"]
