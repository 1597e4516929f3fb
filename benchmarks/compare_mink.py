"""mink (differential IK on MuJoCo, Pink's formulation) on the benchmark problems.

    python benchmarks/compare_mink.py --steps 1000 --problems talos/circle panda/circle

:class:`MinkRunner` compiles the problem's robot with MuJoCo from the same
URDF (example-robot-data's, read offline; ``<visual>``/``<collision>``
stripped, static links kept as bodies so every task frame exists) and, for a
floating-base robot, adds the base as a freejoint with ``mujoco.MjSpec``. Tasks,
costs, gains, the configuration-limit gain, the velocity limits (the URDF's,
as Pinocchio reads them) and the damping are the problem's: mink builds the
same QP as Pink and taskqp weighted. A step is ``mink.solve_ik`` then
``Configuration.integrate_inplace`` (which runs the kinematics).

Layouts differ from Pinocchio's: MuJoCo stores the base quaternion ``w x y z``
and its linear velocity in the world frame; :class:`urdf_models.LayoutMap`
converts, by joint name, for the limit checks and the cross-check.

mink is optional: :func:`available` says whether it imports.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
import pinocchio as pin
from harness import Runner
from problems import Problem, _initial_targets, load_robot, moved, target_offset
from urdf_models import FREE_JOINT, LayoutMap, robot_urdf

#: QP solvers mink is timed with (daqp comes with mink's own requirements).
MINK_SOLVERS = ("daqp",)


def available() -> tuple[bool, str]:
    """``(True, version)`` if mink and mujoco import, else ``(False, why)``."""
    try:
        import mink  # noqa: F401
        import mujoco  # noqa: F401
    except Exception as exc:
        return False, f"{type(exc).__name__}: {exc}"
    from importlib import metadata

    try:
        return True, f"{metadata.version('mink')} (mujoco {metadata.version('mujoco')})"
    except metadata.PackageNotFoundError:
        return True, "?"


def _root_link(root: ET.Element) -> str:
    children = {j.find("child").get("link") for j in root.findall("joint")}
    roots = [link.get("name") for link in root.findall("link") if link.get("name") not in children]
    if len(roots) != 1:
        raise ValueError(f"URDF has {len(roots)} root links: {roots}")
    return roots[0]


@cache
def mujoco_model(key: str):
    """``(MjModel, LayoutMap)`` of :func:`problems.load_robot` ``(key)``, compiled once."""
    import mujoco

    text = robot_urdf(key)
    root = ET.fromstring(text.urdf)
    # Keep links on fixed joints as bodies (task frames such as soles and hands live there).
    compiler = ET.SubElement(ET.SubElement(root, "mujoco"), "compiler")
    compiler.attrib.update(fusestatic="false", balanceinertia="true", discardvisual="true")
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    if text.floating_base:
        spec.body(_root_link(root)).add_freejoint(name=FREE_JOINT)
    model = spec.compile()
    q_index = {model.joint(j).name: int(model.jnt_qposadr[j]) for j in range(model.njnt)}
    v_index = {model.joint(j).name: int(model.jnt_dofadr[j]) for j in range(model.njnt)}
    free = (q_index[FREE_JOINT], v_index[FREE_JOINT]) if text.floating_base else None
    layout = LayoutMap(
        load_robot(key).model,
        q_index,
        v_index,
        model.nq,
        model.nv,
        free=free,
        quat_wxyz=True,
        world_linear=True,
    )
    return model, layout


class MinkRunner(Runner):
    """mink's ``solve_ik`` + ``integrate_inplace`` on one problem."""

    family = "mink"
    method = "weighted"
    split_keys = ("kinematics", "task rows", "limits", "solver")

    def __init__(self, problem: Problem, solver: str = "daqp") -> None:
        super().__init__(problem)
        self.solver = solver
        self.label = f"mink {solver}"
        self.reference_problem = problem  # same limit gain as taskqp: nothing to adjust
        self.reference_note = ""

    def reset(self) -> None:
        import mink

        problem = self.problem
        model, self.layout = mujoco_model(problem.robot)
        pin_robot = load_robot(problem.robot)
        q0 = self.layout.q_to_other(pin_robot.q0, model.qpos0)
        self.configuration = mink.Configuration(model, q0)
        targets = _initial_targets(problem, pin_robot)
        self.tasks = {}
        for spec in problem.tasks:
            if spec.kind == "frame":
                task = mink.FrameTask(
                    spec.frame, "body", spec.position_cost, spec.orientation_cost, gain=spec.gain
                )
                task.set_target(mink.SE3.from_matrix(targets[spec.name].homogeneous))
            elif spec.kind == "com":
                task = mink.ComTask(cost=spec.cost, gain=spec.gain)
                task.set_target(np.asarray(targets[spec.name], dtype=float))
            elif spec.kind == "posture":
                task = mink.PostureTask(model, cost=spec.cost, gain=spec.gain)
                task.set_target(self.layout.q_to_other(targets[spec.name], model.qpos0))
            else:
                raise ValueError(spec.kind)
            self.tasks[spec.name] = task
        self._task_list = list(self.tasks.values())
        self.limits = [mink.ConfigurationLimit(model, gain=problem.config_gain)]
        if problem.velocity_limit:
            pm = pin_robot.model
            velocities = {
                pm.names[j]: float(pm.velocityLimit[pm.joints[j].idx_v])
                for j in range(1, pm.njoints)
                if pm.joints[j].nv == 1 and 1e-10 < pm.velocityLimit[pm.joints[j].idx_v] < 1e20
            }
            self.limits.append(mink.VelocityLimit(model, velocities))
        self._start = targets[problem.moving]
        self._target = self._start
        self._is_pose = isinstance(self._start, pin.SE3)

    def set_time(self, t: float) -> None:
        import mink

        off = target_offset(self.problem, t)
        task = self.tasks[self.problem.moving]
        if self._is_pose:
            self._target = moved(self._start, off)
            task.set_target(mink.SE3.from_matrix(self._target.homogeneous))
        else:
            self._target = self._start + off
            task.set_target(self._target)

    def solve(self) -> np.ndarray:
        from mink import solve_ik

        return solve_ik(
            self.configuration,
            self._task_list,
            self.problem.dt,
            solver=self.solver,
            damping=self.problem.damping,
            safety_break=False,
            limits=self.limits,
        )

    def integrate(self, v: np.ndarray) -> None:
        self.configuration.integrate_inplace(v, self.problem.dt)

    @property
    def q(self) -> np.ndarray:
        return self.layout.q_to_pin(np.array(self.configuration.q))

    def pin_velocity(self, v: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        # The base's world-frame linear velocity is rotated with the base orientation at
        # `q`; in the timed loop that is the post-step one, which only the (unchecked)
        # free-flyer rows see.
        return self.layout.v_to_pin(v, self.q if q is None else q)

    def tracking_target(self) -> object:
        return self._target

    def instrument(self, buckets):
        """Wrap mink's kinematics, task rows, limits and QP call (like Pink's split)."""
        import harness

        cfg = self.configuration
        cfg.update = buckets.wrap("kinematics", cfg.update)
        cfg.check_limits = buckets.wrap("limits", cfg.check_limits)
        for task in self._task_list:
            for name in ("compute_qp_residual", "compute_qp_objective"):
                setattr(task, name, buckets.wrap("task rows", getattr(task, name)))
        for lim in self.limits:
            lim.compute_qp_inequalities = buckets.wrap("limits", lim.compute_qp_inequalities)
        return harness.shim_qpsolvers("mink.solve_ik", buckets)


def runners(problem: Problem) -> list[Runner]:
    """mink with each of :data:`MINK_SOLVERS` that qpsolvers has."""
    import qpsolvers

    return [MinkRunner(problem, s) for s in MINK_SOLVERS if s in qpsolvers.available_solvers]


def main(argv: list[str] | None = None) -> None:
    import contest

    contest.against_taskqp("mink", __doc__, available, runners, argv)


if __name__ == "__main__":
    main()
