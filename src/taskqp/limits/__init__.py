"""Hard limits on the joint velocity: position, velocity and acceleration limits.

Every QP formulation turns them into the bounds ``lb ≤ v ≤ ub`` through
:func:`velocity_box`, whose precedence rule keeps the QP feasible whatever the
configuration (see :mod:`taskqp.limits.box`).
"""

from .acceleration import AccelerationLimit
from .box import VelocityBox, velocity_box
from .configuration import ConfigurationLimit, OutsideLimitsWarning
from .limit import Limit
from .velocity import VelocityLimit

__all__ = [
    "AccelerationLimit",
    "ConfigurationLimit",
    "Limit",
    "OutsideLimitsWarning",
    "VelocityBox",
    "VelocityLimit",
    "velocity_box",
]
