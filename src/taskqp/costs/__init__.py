"""Scalar cost functions H(q) used as secondary objectives.

Joint-limit avoidance, manipulability and a preferred posture.
"""

from .cost import Cost
from .joint_limit import JointLimitCost
from .manipulability import ManipulabilityCost
from .posture import PostureCost

__all__ = ["Cost", "JointLimitCost", "ManipulabilityCost", "PostureCost"]
