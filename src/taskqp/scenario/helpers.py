"""Pieces that several scenarios use: moving targets, standard limits, metrics."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..configuration import Configuration
from ..tasks import FrameTask
from .model import Metric


def circle_point(
    center: np.ndarray,
    radius: float,
    period: float,
    t: float,
    axes: tuple[int, int] = (0, 1),
    phase: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Point on a circle at time ``t`` and its velocity.

    Args:
        center: Centre (3, m, world).
        radius: Radius (m).
        period: Time of one turn (s).
        t: Time (s).
        axes: World axes spanning the circle's plane.
        phase: Angle at t = 0 (rad).

    Returns:
        ``(position (3, m), velocity (3, m/s))``.
    """
    w = 2.0 * np.pi / period
    a = w * t + phase
    p = np.array(center, dtype=float)
    dp = np.zeros(3)
    i, j = axes
    p[i] += radius * np.cos(a)
    p[j] += radius * np.sin(a)
    dp[i] = -radius * w * np.sin(a)
    dp[j] = radius * w * np.cos(a)
    return p, dp


def track_point(
    task: FrameTask,
    cfg: Configuration,
    position: np.ndarray,
    velocity: np.ndarray | None = None,
    free_orientation: bool = False,
) -> None:
    """Move a frame task's target position (keeping its orientation), with feed-forward.

    The feed-forward is the target's linear velocity expressed in the frame's
    own axes (the task's rows are local), so a moving target is followed
    without the lag of pure feedback.

    Args:
        task: The frame task (its target must be set, e.g. from the configuration).
        cfg: Current configuration.
        position: New target position (3, m, world).
        velocity: Target linear velocity (3, m/s, world), or None for none.
        free_orientation: Give the target the frame's current orientation. For a
            task with no orientation cost: its log6 error then holds the position
            error alone (log6 otherwise couples in the rotation).
    """
    target = task.target.copy() if task.target is not None else pin.SE3.Identity()
    if free_orientation:
        target.rotation = cfg.get_transform_frame_to_world(task.frame).rotation
    target.translation = np.asarray(position, dtype=float)
    task.set_target(target)
    if velocity is None:
        task.set_feedforward(None)
        return
    rotation = cfg.get_transform_frame_to_world(task.frame).rotation
    twist = np.zeros(6)
    twist[:3] = rotation.T @ np.asarray(velocity, dtype=float)
    task.set_feedforward(twist)


def hard_limits(configuration_gain: float = 0.5, v_max: np.ndarray | None = None) -> list[Any]:
    """Joint position limits (as velocity bounds over dt) and velocity limits.

    Args:
        configuration_gain: Fraction of the distance to a position limit one step may cover.
        v_max: Velocity limits (nv, rad/s), default the model's.
    """
    from ..limits import ConfigurationLimit, VelocityLimit

    return [ConfigurationLimit(gain=configuration_gain), VelocityLimit(v_max=v_max)]


def frame_drift_metrics(
    cfg: Configuration,
    frame: str,
    label: str,
    position_tolerance: float | None = None,
    orientation_tolerance: float | None = None,
) -> list[Metric]:
    """How far a frame moves from where it is in ``cfg`` (world position in m, angle in rad)."""
    ref = cfg.get_transform_frame_to_world(frame)

    def position(c: Configuration) -> float:
        return float(
            np.linalg.norm(c.get_transform_frame_to_world(frame).translation - ref.translation)
        )

    def orientation(c: Configuration) -> float:
        rel = ref.rotation.T @ c.get_transform_frame_to_world(frame).rotation
        return float(np.linalg.norm(pin.log3(rel)))

    return [
        Metric(f"{label} drift", "m", position, position_tolerance),
        Metric(f"{label} rotation drift", "rad", orientation, orientation_tolerance),
    ]


def com_box_metric(lower: np.ndarray, upper: np.ndarray, tolerance: float | None = 0.0) -> Metric:
    """Distance of the CoM outside a world box (m, 0 inside)."""
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)

    def outside(c: Configuration) -> float:
        x = c.get_com_in_world()
        return float(np.linalg.norm(np.maximum(0.0, lo - x) + np.maximum(0.0, x - hi)))

    return Metric("CoM outside support box", "m", outside, tolerance)
