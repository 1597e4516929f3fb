"""placo (Rhoban's C++ whole-body QP, Python bindings) on the benchmark problems.

    python benchmarks/compare_placo.py --steps 1000 --problems talos/circle panda/circle

:class:`PlacoRunner` builds each :class:`~problems.Problem` with placo's
``KinematicsSolver``: frame tasks (position + orientation), CoM, posture
(``JointsTask`` on every joint but the free-flyer), joint position limits and
velocity limits, ``solver.dt = dt``. A step is ``robot.update_kinematics()``
then ``solver.solve(True)`` (which integrates), like a step of the others.

How the problem maps onto placo:

- placo minimises ``Σ wᵢ‖Aᵢ Δq − bᵢ‖²``: a taskqp/Pink cost ``c`` is the weight
  ``c²``; its regulariser (default 1e-8 on ``Δq``) is set to the problem's
  damping λ, which is the same term as Pink's and taskqp's.
- placo's tasks remove the whole error in one step (taskqp gain 1, which every
  problem uses) and its configuration limit has gain 1 (``q + Δq`` within the
  limits), where the problems use 0.5: the cross-check compares with taskqp on
  the same problem with ``config_gain = 1``.
- Frame error: placo uses the world-frame position error and the SO(3) log of
  the rotation; taskqp (and Pink, mink) the SE(3) log of the relative pose. The
  two agree to first order at the target; with a moving target they differ by a
  little (the cross-check's residual).
- placo always gives the model a free-flyer: fixed-base robots get it masked
  (``mask_fbase``), i.e. six more variables held at zero by a hard equality.
- ``PlacoRunner(problem, hard=("left_sole", "right_sole"))`` makes those tasks
  hard equality constraints (placo's ``"hard"`` priority) instead of weighted.

placo is optional: :func:`available` says whether it imports (it pins its own
``pin`` release, see ``pyproject.toml``'s ``bench`` extra).
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
import pinocchio as pin
from harness import Runner
from problems import Problem, _initial_targets, load_robot, moved, target_offset
from urdf_models import pin_layout_map_for_pinocchio, robot_urdf

#: Task names made hard constraints in the "placo hard soles" contender (Talos only).
HARD_SOLES = ("left_sole", "right_sole")


def available() -> tuple[bool, str]:
    """``(True, version)`` if placo imports, else ``(False, why)``."""
    try:
        import placo  # noqa: F401
    except Exception as exc:  # ImportError, or a binary built for another pin/boost
        return False, f"{type(exc).__name__}: {exc}"
    from importlib import metadata

    try:
        return True, metadata.version("placo")
    except metadata.PackageNotFoundError:
        return True, "?"


class PlacoRunner(Runner):
    """placo's ``KinematicsSolver`` on one problem (solve + integrate in one C++ call)."""

    family = "placo"
    solver = "eiquadprog"
    split_keys = ("kinematics", "solver")  # placo's solve builds rows, limits and QP in C++

    def __init__(self, problem: Problem, hard: tuple[str, ...] = (), tag: str = "") -> None:
        super().__init__(problem)
        unknown = set(hard) - {t.name for t in problem.tasks}
        if unknown:
            raise ValueError(f"no task {sorted(unknown)} in {problem.name}")
        bad_gain = [t.name for t in problem.tasks if t.gain != 1.0]
        if bad_gain:
            raise ValueError(f"placo tasks have gain 1 only; {bad_gain} of {problem.name} differ")
        self.hard = tuple(hard)
        self.method = "weighted" + (f", hard {'+'.join(hard)}" if hard else "")
        self.label = "placo" + (f" {tag or 'hard ' + '+'.join(hard)}" if hard else "")
        # What the cross-check compares with: taskqp weighted with placo's limit gain.
        self.reference_problem = replace(problem, config_gain=1.0)
        self.reference_note = "config gain 1"

    # ------------------------------------------------------------ building
    def reset(self) -> None:
        import placo

        problem = self.problem
        text = robot_urdf(problem.robot)
        pin_robot = load_robot(problem.robot)
        self.robot = placo.RobotWrapper("", placo.Flags.ignore_collisions, text.urdf)
        self.layout = pin_layout_map_for_pinocchio(pin_robot.model, self.robot.model)
        self.robot.state.q = self.layout.q_to_other(pin_robot.q0, self.robot.state.q)
        self.robot.update_kinematics()
        solver = placo.KinematicsSolver(self.robot)
        solver.dt = problem.dt
        solver.problem.regularization = problem.damping
        solver.enable_joint_limits(True)
        solver.enable_velocity_limits(problem.velocity_limit)
        if not text.floating_base:
            solver.mask_fbase(True)
        targets = _initial_targets(problem, pin_robot)
        self._setters = {}
        self._tasks = []  # keep the Python handles alive
        for spec in problem.tasks:
            priority = "hard" if spec.name in self.hard else "soft"
            target = targets[spec.name]
            if spec.kind == "frame":
                wp, wo = spec.position_cost**2, spec.orientation_cost**2
                if wp > 0 and wo > 0:
                    task = solver.add_frame_task(spec.frame, target.homogeneous)
                    task.configure(spec.name, priority, wp, wo)
                    setter = _frame_setter(task)
                elif wp > 0:
                    task = solver.add_position_task(spec.frame, target.translation)
                    task.configure(spec.name, priority, wp)
                    setter = _position_setter(task)
                else:
                    task = solver.add_orientation_task(spec.frame, target.rotation)
                    task.configure(spec.name, priority, wo)
                    setter = _orientation_setter(task)
            elif spec.kind == "com":
                task = solver.add_com_task(np.asarray(target, dtype=float))
                task.configure(spec.name, priority, spec.cost**2)
                setter = _com_setter(task)
            elif spec.kind == "posture":
                task = solver.add_joints_task()
                model = pin_robot.model
                task.set_joints(
                    {
                        model.names[j]: float(target[model.joints[j].idx_q])
                        for j in range(1, model.njoints)
                        if model.joints[j].nq == 1
                    }
                )
                task.configure(spec.name, priority, spec.cost**2)
                setter = None
            else:
                raise ValueError(spec.kind)
            self._tasks.append(task)
            if setter is not None:
                self._setters[spec.name] = setter
        self.solver_obj = solver
        self._start = targets[problem.moving]
        self._target = self._start
        self._move = self._setters[problem.moving]
        # Bound methods looked up once (and wrapped by `instrument` for the split).
        self._update_kinematics = self.robot.update_kinematics
        self._solve = solver.solve
        self._dt = problem.dt

    # ------------------------------------------------------------- stepping
    def set_time(self, t: float) -> None:
        off = target_offset(self.problem, t)
        start = self._start
        self._target = moved(start, off) if isinstance(start, pin.SE3) else start + off
        self._move(self._target)

    def solve(self) -> np.ndarray:
        self._update_kinematics()
        return self._solve(True) / self._dt  # Δq, already integrated by placo

    def integrate(self, v: np.ndarray) -> None:
        pass  # solve(True) integrated q in the same C++ call

    @property
    def q(self) -> np.ndarray:
        return self.layout.q_to_pin(np.array(self.robot.state.q))

    def pin_velocity(self, v: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        return self.layout.v_to_pin(v)

    def tracking_target(self) -> object:
        return self._target

    # ------------------------------------------------------- cross-check
    formulation_note = "placo's QP rebuilt: Pinocchio rows + quadprog"

    def formulation_velocity(
        self, q: np.ndarray, targets: dict[str, object], G: np.ndarray, h: np.ndarray
    ) -> np.ndarray | None:
        """placo's QP at ``q``, rebuilt from Pinocchio and solved by quadprog (``v``, rad/s).

        Position rows ``J_lin Δq = p* − p`` (world-aligned Jacobian), SO(3) rows
        ``J_ang Δq = log3(R* Rᵀ)``, CoM rows, posture rows on every 1-DoF joint,
        weights ``c²``, regulariser λ, hard tasks as equalities; ``G Δq ≤ h``
        are the limit rows (Pink's, at placo's gain 1). Equal to placo's answer
        up to round-off, it shows that what separates placo from taskqp is the
        frame error alone.
        """
        import qpsolvers

        problem = self.problem
        model = load_robot(problem.robot).model
        data = model.createData()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        soft_A, soft_b, weights, hard_A, hard_b = [], [], [], [], []
        one_dof = [j for j in range(1, model.njoints) if model.joints[j].nq == 1]
        for spec in problem.tasks:
            target = targets[spec.name]
            rows: list[tuple[np.ndarray, np.ndarray, float]] = []
            if spec.kind == "frame":
                fid = model.getFrameId(spec.frame)
                J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
                T = data.oMf[fid]
                if spec.position_cost > 0:
                    rows.append((J[:3], target.translation - T.translation, spec.position_cost))
                if spec.orientation_cost > 0:
                    err = pin.log3(target.rotation @ T.rotation.T)
                    rows.append((J[3:], err, spec.orientation_cost))
            elif spec.kind == "com":
                com = pin.centerOfMass(model, data, q)
                rows.append((pin.jacobianCenterOfMass(model, data, q), target - com, spec.cost))
            else:
                A = np.zeros((len(one_dof), model.nv))
                A[np.arange(len(one_dof)), [model.joints[j].idx_v for j in one_dof]] = 1.0
                iq = [model.joints[j].idx_q for j in one_dof]
                rows.append((A, target[iq] - q[iq], spec.cost))
            for A, b, cost in rows:
                if spec.name in self.hard:
                    hard_A.append(A)
                    hard_b.append(b)
                else:
                    soft_A.append(A)
                    soft_b.append(b)
                    weights.append(np.full(len(b), cost**2))
        A, b, w = np.vstack(soft_A), np.concatenate(soft_b), np.concatenate(weights)
        H = A.T @ (w[:, None] * A) + problem.damping * np.eye(model.nv)
        c = -A.T @ (w * b)
        eq = (np.vstack(hard_A), np.concatenate(hard_b)) if hard_A else (None, None)
        x = qpsolvers.solve_qp(H, c, G, h, eq[0], eq[1], solver="quadprog")
        return None if x is None else x / problem.dt

    def instrument(self, buckets):
        self._update_kinematics = buckets.wrap("kinematics", self.robot.update_kinematics)
        self._solve = buckets.wrap("solver", self.solver_obj.solve)
        return lambda: None


def _frame_setter(task):
    def set_target(T: pin.SE3) -> None:
        task.T_world_frame = T.homogeneous

    return set_target


def _position_setter(task):
    def set_target(T: pin.SE3) -> None:
        task.target_world = T.translation

    return set_target


def _orientation_setter(task):
    def set_target(T: pin.SE3) -> None:
        task.R_world_frame = T.rotation

    return set_target


def _com_setter(task):
    def set_target(c: np.ndarray) -> None:
        task.target_world = c

    return set_target


# ------------------------------------------------------------- contenders
def runners(problem: Problem) -> list[Runner]:
    """placo weighted; where the problem has both soles (Talos), also with them hard."""
    out: list[Runner] = [PlacoRunner(problem)]
    if set(HARD_SOLES) <= {t.name for t in problem.tasks}:
        out.append(PlacoRunner(problem, hard=HARD_SOLES, tag="hard soles"))
    return out


def main(argv: list[str] | None = None) -> None:
    import contest

    contest.against_taskqp("placo", __doc__, available, runners, argv)


if __name__ == "__main__":
    main()
