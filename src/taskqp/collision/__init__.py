"""The collision engine: obstacles, robot geometry, the scene, broad phase and damper rows.

``obstacles`` (the shapes a user places), ``geometry`` (a robot's collision model,
read from its URDF or made convex), ``scene`` (pairs, bounding balls and the
distance queries, through pinocchio or the compiled scene of
:mod:`taskqp.kernel.collision`), ``broad_phase`` (the pairs that cannot touch this
step) and ``damper_rows`` (the velocity-damper inequality rows of the near pairs).
The task that uses them is :class:`taskqp.CollisionAvoidanceTask`
(``taskqp/tasks/collision.py``).
"""
