"""A custom task for the tests of what stays in Python: its own rows, not a built-in's."""

from __future__ import annotations

import numpy as np

import taskqp as tq


class PullTask(tq.Task):
    """The frame's world position toward a point (m), through ``compute_error`` /
    ``compute_jacobian`` of its own."""

    def __init__(self, frame: str, point: np.ndarray, gain: float = 1.0) -> None:
        super().__init__(cost=1.0, gain=gain, name="pull")
        self.frame, self.point = frame, point

    def compute_error(self, configuration):
        return configuration.get_transform_frame_to_world(self.frame).translation - self.point

    def compute_jacobian(self, configuration):
        pose = configuration.get_transform_frame_to_world(self.frame)
        return pose.rotation @ configuration.get_frame_jacobian(self.frame)[:3]
