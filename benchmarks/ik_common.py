"""Shared pieces of the IK benchmarks: reachable targets by forward kinematics, reporting."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import environment
import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp import ik

RESULTS = Path(__file__).parent / "results"


def reachable_targets(
    robot: tq.Robot, frame: str, n: int, seed: int
) -> tuple[list[pin.SE3], np.ndarray, np.ndarray]:
    """``n`` poses of ``frame`` at random q within the limits, the q's, and random starts."""
    rng = np.random.default_rng(seed)
    data = robot.model.createData()
    fid = robot.model.getFrameId(frame)
    poses, q_goal, q_start = [], [], []
    for _ in range(n):
        q = ik.sample_configuration(robot, rng)
        pin.framesForwardKinematics(robot.model, data, q)
        poses.append(data.oMf[fid].copy())
        q_goal.append(q)
        q_start.append(ik.sample_configuration(robot, rng))
    return poses, np.array(q_goal), np.array(q_start)


def pose_errors(robot: tq.Robot, frame: str, q: np.ndarray, target: pin.SE3) -> tuple[float, float]:
    """Position (m) and rotation angle (rad) from ``frame`` at ``q`` to ``target``, by FK."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    err = target.actInv(data.oMf[robot.model.getFrameId(frame)])
    angle = float(np.arccos(np.clip((np.trace(err.rotation) - 1.0) / 2.0, -1.0, 1.0)))
    return float(np.linalg.norm(err.translation)), angle


def machine() -> dict:
    """Cores, load, versions and which taskqp step ran (:func:`environment.taskqp_path`)."""
    return {
        "cpus": os.cpu_count(),
        "load_average_at_start": os.getloadavg(),
        "python": platform.python_version(),
        "pinocchio": pin.__version__,
        "pytracik": environment.version("pytracik"),
        "taskqp_commit": environment.machine()["taskqp_commit"],
        "taskqp_path": environment.taskqp_path(),
        "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
    }


def write(name: str, payload: dict, markdown: str) -> None:
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(payload, indent=1, default=float) + "\n")
    (RESULTS / f"{name}.md").write_text(markdown)
    print(markdown)
