"""Scenarios shipped inside the package, and pieces that scenario files share.

``planar_arm`` (the default of ``taskqp demo``) and ``joint_limits`` use the
planar chain built in code, so they run from any installation, in any folder.
The scenario files of the repository's ``tasks/`` folder import the helpers
below rather than repeating them.
"""

from ._shared import (
    circle_point,
    com_box_metric,
    frame_drift_metrics,
    hard_limits,
    track_point,
)

__all__ = ["circle_point", "com_box_metric", "frame_drift_metrics", "hard_limits", "track_point"]
