"""A Pink script, ported to taskqp line by line.

The original builds a configuration, a frame task on the hand and a low-cost
posture task, then calls ``solve_ik`` in a loop; the Pink line is kept as a
comment above each ported one. The only structural change: tasks go into a
:class:`taskqp.Stack`. One level solved by ``method="weighted"`` is Pink's
single weighted QP, and the test suite replays the Pink original next to this
file and compares the velocities.

Run it with ``python docs/tutorials/from_pink.py``.
"""

import numpy as np

import taskqp as tq

robot = tq.Robot.from_example("panda")  # pink: robot = load_robot_description(...)
cfg = tq.Configuration(robot)  # pink: pink.Configuration(robot.model, robot.data, q)

hand = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=1.0)  # [cost]/m, [cost]/rad
posture = tq.PostureTask(cost=1e-3)  # [cost]/rad
tasks = [hand, posture]
for task in tasks:
    task.set_target_from_configuration(cfg)

# Pink applies the model's configuration and velocity limits when limits=None;
# taskqp asks for them explicitly (same forms: gain (q_max − q)/dt and ±v_max).
limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
stack = tq.Stack([tasks])  # one level: tasks combined by their costs, like Pink

dt = 0.005  # s
velocities = []
start = hand.target.translation.copy()
for step in range(40):
    # A target sliding along a short line (m, world frame).
    target = hand.target.copy()
    target.translation = start + np.array([0.0, 0.1, -0.05]) * min(1.0, step / 20)
    hand.set_target(target)
    # pink: velocity = solve_ik(configuration, tasks, dt, solver="daqp")
    velocity = tq.solve(
        stack, cfg, dt, method="weighted", solver="daqp", damping=1e-12, limits=limits
    )
    velocities.append(velocity)
    cfg.integrate_inplace(velocity, dt)  # pink: configuration.integrate_inplace(velocity, dt)

tip = cfg.get_transform_frame_to_world("panda_hand").translation
tracking_error = float(np.linalg.norm(tip - hand.target.translation))
print(f"{len(velocities)} steps, final hand position error {tracking_error * 1e3:.3f} mm")
