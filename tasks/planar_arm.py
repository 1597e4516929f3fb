"""Planar 4-link arm drawing a circle (the default of ``taskqp demo``).

The scenario ships inside the package (``taskqp.scenario.builtin.planar_arm``) so
that ``taskqp demo`` works from any installation; this file is its entry in
the ``tasks/`` library. Run: ``taskqp run tasks/planar_arm.py``.
"""

from taskqp.scenario.builtin.planar_arm import build

__all__ = ["build"]
