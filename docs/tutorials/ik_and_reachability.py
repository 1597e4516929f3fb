"""IK to convergence, batches, a warm-started clip, and a reachability map.

``tq.ik.solve`` steps the velocity solver until the goal tasks are within tolerance;
``tq.ik.solve_batch`` solves many targets (or clips) across processes, with the same
results for any number of workers; ``reachability_map`` sweeps a slice of the workspace.

Run it with ``python docs/tutorials/ik_and_reachability.py``.
"""

import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.ik.reach import GridAxis, reachability_map

robot = tq.Robot.from_example("panda")
model, data = robot.model, robot.model.createData()
hand_id = model.getFrameId("panda_hand")


def hand_pose(q):
    """The hand's pose by Pinocchio's forward kinematics (the independent check)."""
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[hand_id].copy()


# 1. One 6-D target, reachable by construction: the hand's pose at a random q.
rng = np.random.default_rng(0)
target = hand_pose(tq.ik.sample_configuration(robot, rng))
hand = tq.FrameTask("panda_hand", target)  # gain 1 (the default): Gauss-Newton steps
result = tq.ik.solve(robot, [[hand]], q_init=tq.ik.sample_configuration(robot, rng), seed=0)
print(result.message)
for error in result.errors:
    print("  ", error)
reached = hand_pose(result.q)
fk_position_error = np.linalg.norm(reached.translation - target.translation)
print(f"independent FK: {fk_position_error:.1e} m from the target")

# 2. Out of reach (3 m away): a result with success=False and the reason, never an exception.
far = pin.SE3(target.rotation, np.array([3.0, 0.0, 0.5]))
unreachable = tq.ik.solve(robot, [[tq.FrameTask("panda_hand", far)]], seed=0, max_iterations=50)
print(unreachable.success, unreachable.reason, "-", unreachable.message)

# 3. A batch: 40 random targets from random starts, in two processes.
targets = [hand_pose(tq.ik.sample_configuration(robot, rng)) for _ in range(40)]
stack = [[tq.FrameTask("panda_hand")]]
batch = tq.ik.solve_batch(robot, stack, targets, q_init="random", seed=1, workers=2)
alone = tq.ik.solve_batch(robot, stack, targets, q_init="random", seed=1, workers=1)
same_results = bool(np.array_equal(batch.q, alone.q))
print(f"batch: {100 * batch.success_rate:.0f} % reached, median {np.median(batch.iterations):.0f} "
      f"iterations; 1 and 2 workers give the same q: {same_results}")  # fmt: skip

# 4. Retargeting a clip: a 5 cm circle of the hand, each frame starting from the last.
start = hand_pose(robot.q0)
circle = [
    pin.SE3(start.rotation, start.translation + 0.05 * np.array([np.cos(a) - 1, np.sin(a), 0]))
    for a in np.linspace(0, 2 * np.pi, 25)
]
[frames] = tq.ik.solve_batch(robot, stack, clips=[circle], seed=2)
q_clip = np.array([r.q for r in frames])
largest_joint_step = float(np.abs(np.diff(q_clip, axis=0)).max())
print(f"clip: {sum(r.success for r in frames)}/{len(frames)} frames, at most "
      f"{max(r.iterations for r in frames[1:])} iterations after the first, largest joint "
      f"step {largest_joint_step:.3f} rad")  # fmt: skip

# 5. A reachability map of a two-link planar arm (1 m long), position only.
arm = tq.Robot.planar(n_links=2, link_length=0.5)
tip = tq.FrameTask("end_effector", orientation_cost=0.0)
grid = [GridAxis.parse("x=-1.2:1.2:25"), GridAxis.parse("y=-1.2:1.2:25")]
reach = reachability_map(arm, tq.Stack([[tip]]), tip, grid, workers=2, max_iterations=60)
out_dir = Path(tempfile.mkdtemp())
reach.save(out_dir / "reach.npz")
reach.plot(out_dir / "reach.png")
print(f"reachability: {100 * reach.success_rate:.0f} % of the slice; "
      f"largest manipulability {np.nanmax(reach.manipulability):.3f} m²")  # fmt: skip
