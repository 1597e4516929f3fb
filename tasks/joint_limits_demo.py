"""Joints driven into their limits: the closed form breaks them, the lexicographic QP holds them.

Shipped inside the package as ``taskqp.scenario.builtin.joint_limits``. Run:
``taskqp compare tasks/joint_limits_demo.py --plot limits.png``.
"""

from taskqp.scenario.builtin.joint_limits import build

__all__ = ["build"]
