"""The package imports and the default demo's law meets its primary task."""

import numpy as np

import taskqp as tq


def test_primary_task_met_by_nullspace_law(planar):
    cfg = tq.Configuration(planar, np.array([0.3, 0.2, 0.1, -0.2, 0.4]))
    task = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0)
    pose = cfg.get_transform_frame_to_world("end_effector")
    pose.translation += np.array([0.05, -0.02, 0.0])
    task.set_target(pose)
    low = tq.GradientTask([(1.0, tq.JointLimitCost()), (0.3, tq.PostureCost())], alpha=0.2)
    dt = 0.01
    v = tq.solve(tq.Stack([[task], [low]]), cfg, dt, method="nullspace")
    rows = task.compute_rows(cfg, dt)
    # planar chain: only x, y of the local linear rows are controllable
    np.testing.assert_allclose(rows.A[:2] @ v, rows.b[:2], atol=1e-10)
