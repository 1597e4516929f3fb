"""The ``taskqp`` command (a minimal closed-form demo until the full CLI lands)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np


def _demo(steps: int = 200, dt: float = 0.01) -> int:
    import taskqp as tq

    robot = tq.Robot.planar(n_links=4, link_length=0.5)
    cfg = tq.Configuration(robot, np.array([0.4, 0.3, 0.2, 0.1]))
    ee = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0, gain=0.5)
    target = cfg.get_transform_frame_to_world("end_effector")
    target.translation = target.translation + np.array([-0.3, 0.4, 0.0])
    ee.set_target(target)
    secondary = tq.GradientTask([(1.0, tq.JointLimitCost()), (0.3, tq.PostureCost())], alpha=0.2)
    stack = tq.Stack([[ee], [secondary]])
    for _ in range(steps):
        v = tq.solve(stack, cfg, dt, method="nullspace")
        cfg.integrate_inplace(v, dt)
    err = np.linalg.norm(ee.compute_error(cfg)[:2])
    print(f"planar 4-link arm, closed-form null-space law, {steps} steps of {dt * 1e3:.0f} ms")
    print(f"end-effector position error: {err * 1e3:.3f} mm")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``taskqp`` console script."""
    parser = argparse.ArgumentParser(prog="taskqp", description="task-priority control demos")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("demo", help="run the default planar-arm demo")
    args = parser.parse_args(argv)
    if args.command in (None, "demo"):
        return _demo()
    return 0
