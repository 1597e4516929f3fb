"""Run every tutorial in docs/tutorials as a script and check what it claims.

Each ``docs/tutorials/*.py`` must have a checker below; a new tutorial without
one fails ``test_every_tutorial_is_checked``. The checkers read the variables
the script leaves behind and compare them with what its page says.
"""

from __future__ import annotations

import runpy
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

TUTORIALS = Path(__file__).resolve().parents[1] / "docs" / "tutorials"


def _run(name: str, capsys: pytest.CaptureFixture[str]) -> tuple[dict[str, Any], str]:
    namespace = runpy.run_path(str(TUTORIALS / f"{name}.py"), run_name="__main__")
    return namespace, capsys.readouterr().out


def check_first_stack(ns: dict[str, Any], out: str) -> None:
    assert ns["initial_error"] > 0.4
    assert ns["final_error"] < 1e-5
    # Level 2 lowered the secondary cost compared with the reach alone, while
    # the reach alone got there too.
    assert ns["with_comfort"] < ns["without_comfort"] - 0.01
    alone_tip = ns["alone"].get_transform_frame_to_world("end_effector").translation
    assert np.linalg.norm(alone_tip - ns["target"].translation) < 1e-5
    assert "secondary cost" in out


def check_backends_and_methods(ns: dict[str, Any], out: str) -> None:
    # The worked example of the theory page: J1 = [1 0], J2 = [1 1], targets 1 and 0.
    assert abs(ns["second_task_velocity"]["nullspace"]) < 1e-12
    assert abs(ns["second_task_velocity"]["lexicographic"]) < 1e-9
    assert ns["second_task_velocity"]["nullspace_successive"] == pytest.approx(1.0, abs=1e-12)
    diffs = ns["differences"]
    assert {m for m, _ in diffs} == {"lexicographic", "weighted"}
    for (method, name), d in diffs.items():
        if method == "lexicographic":
            assert d < 1e-6, (name, d)
        else:  # a soft compromise, not the strict hierarchy
            assert d > 1e-3, (name, d)
    assert ns["solver"].last_result.levels[0].residual < 1e-9


def check_testing_your_stack(ns: dict[str, Any], out: str) -> None:
    runs = ns["report"].runs
    assert len(runs) == 6 and all(r.agrees and not r.active for r in runs)
    assert np.max(np.abs(ns["v_free"])) > 0.5  # the bound really binds
    # Bounds hold to the backend's tolerance (DAQP: 1e-8 relative).
    assert np.max(np.abs(ns["v_capped"])) <= 0.5 + 1e-7
    assert ns["solver"].last_result.active
    assert ns["residual_qp"] == pytest.approx(ns["residual_best"], abs=1e-6)


def check_custom_task_and_cost(ns: dict[str, Any], out: str) -> None:
    assert ns["gradient_error"] < 1e-6
    assert ns["jacobian_error"] < 1e-6
    assert ns["hand_z"] == pytest.approx(0.35, abs=1e-3)
    assert ns["elbow_end"] > ns["elbow_start"] + 0.01


def check_talos_whole_body(ns: dict[str, Any], out: str) -> None:
    assert ns["foot_drift"] < 1e-6
    assert ns["com_drift"] < 1e-6
    assert ns["hand_error"] < 1e-3
    freedoms = [r.freedom for r in ns["solver"].last_result.levels]
    assert freedoms == sorted(freedoms, reverse=True) and freedoms[0] == 38 - 12


def check_humanoid_from_urdf(ns: dict[str, Any], out: str) -> None:
    """Recomputed with Pinocchio from the final q, not from the script's own figures."""
    import pinocchio as pin

    urdf, robot, q_start = ns["urdf"], ns["robot"], ns["q_start"]
    assert urdf.is_file() and robot.name == urdf.stem  # loaded by path, not by example name
    assert (robot.nq, robot.nv) == (36, 35)  # free-flyer + 29 joints
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    data = model.createData()

    def placement(q: np.ndarray, frame: str) -> pin.SE3:
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[model.getFrameId(frame)].copy()

    q = ns["cfg"].q
    for foot in ("left_ankle_roll_link", "right_ankle_roll_link"):
        start, end = placement(q_start, foot), placement(q, foot)
        assert np.linalg.norm(pin.log6(start.actInv(end)).vector) < 1e-8, foot
    feet = [placement(q, f).translation for f in ("left_ankle_roll_link", "right_ankle_roll_link")]
    com = pin.centerOfMass(model, data, q)
    assert np.linalg.norm(com[:2] - 0.5 * (feet[0] + feet[1])[:2]) < 1e-6
    # the base is the pelvis: it went 4 cm down, upright
    assert q_start[2] - q[2] == pytest.approx(0.04, abs=1e-4)
    assert np.linalg.norm(pin.log3(placement(q, "pelvis").rotation)) < 1e-6
    hand_start = placement(q_start, "right_rubber_hand").translation
    hand = placement(q, "right_rubber_hand").translation
    np.testing.assert_allclose(hand - hand_start, [0.12, 0.0, 0.0], atol=1e-4)
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    assert np.all(q[7:] >= lo - 1e-9) and np.all(q[7:] <= hi + 1e-9)
    assert "joint limits:      held" in out


def check_from_pink(ns: dict[str, Any], out: str) -> None:
    """Replay the Pink original beside the port: same model, targets and solver."""
    import pink
    from pink.tasks import FrameTask, PostureTask

    robot = ns["robot"]
    configuration = pink.Configuration(robot.model, robot.model.createData(), robot.q0)
    hand = FrameTask("panda_hand", position_cost=1.0, orientation_cost=1.0)
    posture = PostureTask(cost=1e-3)
    tasks = [hand, posture]
    for task in tasks:
        task.set_target_from_configuration(configuration)
    start = hand.transform_target_to_world.translation.copy()
    dt = ns["dt"]
    assert len(ns["velocities"]) == 40
    for step, v_port in enumerate(ns["velocities"]):
        target = hand.transform_target_to_world.copy()
        target.translation = start + np.array([0.0, 0.1, -0.05]) * min(1.0, step / 20)
        hand.set_target(target)
        v_pink = pink.solve_ik(configuration, tasks, dt, solver="daqp", damping=1e-12)
        np.testing.assert_allclose(v_port, v_pink, rtol=0, atol=1e-6, err_msg=f"step {step}")
        configuration.integrate_inplace(v_pink, dt)
    assert np.max(np.abs(ns["velocities"][5])) > 0.1  # the comparison is not between zeros
    assert ns["tracking_error"] < 1e-4


def check_panda_reach(ns: dict[str, Any], out: str) -> None:
    res = ns["results"]
    q_max7 = ns["q_max"][6]
    # The closed form runs joint 7 past its limit; both QPs keep every limit.
    assert res["nullspace"]["position_excess"] > 0.1 and res["nullspace"]["q7"] > q_max7
    assert res["nullspace"]["velocity_ratio"] > 1.5
    for method in ("lexicographic", "weighted"):
        assert res[method]["position_excess"] <= 1e-7, method
        assert res[method]["velocity_ratio"] <= 1.0 + 1e-7, method
        assert res[method]["q7"] == pytest.approx(q_max7, abs=1e-6), method
    # Strict priority still reaches the pose with the other joints; soft priority does not.
    assert res["lexicographic"]["pose_error"] < 1e-5
    assert res["weighted"]["pose_error"] > 100 * res["lexicographic"]["pose_error"]


def check_ik_and_reachability(ns: dict[str, Any], out: str) -> None:
    res = ns["result"]
    assert res.success and ns["fk_position_error"] <= 1e-4
    assert not ns["unreachable"].success and "not converged" in out
    assert ns["same_results"] and ns["batch"].success_rate == 1.0
    assert all(r.success for r in ns["frames"]) and ns["largest_joint_step"] < 0.1
    reach = ns["reach"]
    # A two-link arm of links l: |det J| = l² |sin q2| <= l², reached at q2 = ±π/2.
    assert np.nanmax(reach.manipulability) == pytest.approx(0.25, abs=2e-3)
    r = np.hypot(reach.points[..., 0], reach.points[..., 1])
    assert not reach.success[r > 1.05].any()  # beyond the arm's length
    assert not reach.success[r < 0.35].any()  # inside the hole its elbow limits leave


def check_obstacles(ns: dict[str, Any], out: str) -> None:
    runs = ns["runs"]
    # Without the task the hand enters the ball (6 cm: its target is the centre).
    assert runs["off"]["closest"] < -0.05
    # As a hard constraint: no pair closer than dₛ − 1 mm; held off the target until the
    # ball moves, then on it.
    assert runs["constraint"]["closest"] >= 0.02 - 1e-3
    assert runs["constraint"]["error_at_half"] > 0.05
    assert runs["constraint"]["error"] < 1e-4
    # Below the hand: the hand has priority and goes through.
    assert runs["below"]["error_at_half"] < 1e-4
    assert runs["below"]["closest"] < -0.05
    assert "constraint" in out


def check_closed_form_checks(ns: dict[str, Any], out: str) -> None:
    assert ns["full_svd_failed"]
    # The thin-SVD inverse is a true pseudoinverse of the tall J (Penrose conditions).
    J, Jp = ns["J_tall"], ns["J_pinv"]
    np.testing.assert_allclose(J @ Jp @ J, J, atol=1e-12)
    np.testing.assert_allclose(Jp @ J @ Jp, Jp, atol=1e-12)
    assert np.max(np.abs(ns["N_tall"])) < 1e-12
    assert ns["closed_vs_formula"] < 1e-12
    assert ns["qp_vs_formula"] < 1e-9
    # The secondary term really acts on the redundant task (the comparison is not trivial).
    assert np.max(np.abs(ns["v_formula"] - ns["Jp"] @ ns["x_dot"])) > 1e-3


def check_sns_at_the_limits(ns: dict[str, Any], out: str) -> None:
    """Recomputed from the trajectories the script leaves, not from its printed figures."""
    res = ns["results"]
    q_max, v_max, dt = 1.2, 1.5, ns["dt"]
    closed = res["nullspace"]["q"]
    assert np.max(np.abs(closed)) > q_max + 0.1  # the closed form does bend past the limit
    for method in ("sns", "lexicographic"):
        q = res[method]["q"]
        assert np.max(np.abs(q)) <= q_max + 1e-9, method
        assert np.max(np.abs(np.diff(q, axis=0))) / dt <= v_max + 1e-9, method
        assert res[method]["tip_error"] < 1e-3, method
    scales = np.array(res["sns"]["scales"])
    assert 0.0 < scales.min() < 0.1 and scales[-1] == 1.0  # scaled at first, whole at the end
    assert any(res["sns"]["saturated"]) and not res["sns"]["saturated"][-1]
    check = ns["check"]
    assert check.consistent and check.first_difference is not None
    assert "saturates joint3" in out


def check_mimic_joints(ns: dict[str, Any], out: str) -> None:
    assert ns["panda"].mimic_mode == "pinocchio" and ns["alex"].mimic_mode == "coupling"
    # Panda: the gripper fully open, both fingers 4 cm off the hand's mid-plane.
    assert ns["opening"] == pytest.approx(0.04, abs=1e-6)
    assert ns["gap"] == pytest.approx(0.08, abs=1e-5)
    # Alex: q2 = s q1 + o <= 2.6586 caps q1, and the tip drove the finger onto that cap.
    index = ns["index"]
    assert ns["upper"] == pytest.approx((2.6586 - index.offset) / index.multiplier)
    assert ns["q1"] == pytest.approx(ns["upper"], abs=1e-4)
    assert ns["q2"] == pytest.approx(index.multiplier * ns["q1"] + index.offset, abs=1e-12)
    assert ns["q2"] <= 2.6586 + 1e-9 and ns["drift"] < 1e-12
    assert ns["same"] < 1e-8
    assert "mimic='coupling'" in out


CHECKS: dict[str, Callable[[dict[str, Any], str], None]] = {
    "sns_at_the_limits": check_sns_at_the_limits,
    "mimic_joints": check_mimic_joints,
    "closed_form_checks": check_closed_form_checks,
    "panda_reach": check_panda_reach,
    "from_pink": check_from_pink,
    "first_stack": check_first_stack,
    "backends_and_methods": check_backends_and_methods,
    "testing_your_stack": check_testing_your_stack,
    "custom_task_and_cost": check_custom_task_and_cost,
    "talos_whole_body": check_talos_whole_body,
    "humanoid_from_urdf": check_humanoid_from_urdf,
    "ik_and_reachability": check_ik_and_reachability,
    "obstacles": check_obstacles,
}


def test_every_tutorial_is_checked() -> None:
    files = {p.stem for p in TUTORIALS.glob("*.py")}
    assert files, f"no tutorial found in {TUTORIALS}"
    assert files == set(CHECKS), f"tutorials without a check: {files - set(CHECKS)}"


def test_every_tutorial_has_a_page() -> None:
    for name in CHECKS:
        page = (TUTORIALS / f"{name}.rst").read_text()
        assert f"literalinclude:: {name}.py" in page, name


@pytest.mark.parametrize("name", sorted(CHECKS))
def test_tutorial(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    ns, out = _run(name, capsys)
    CHECKS[name](ns, out)


def test_pink_port_matches_with_limits_active() -> None:
    """The guide's claim that Pink's limits and taskqp's have the same form.

    The Panda wrist turn of the joint-limit tutorial, with a posture task in the
    same level, hits velocity limits and joint 7's position limit at every step;
    Pink's solve_ik and taskqp's weighted QP must still give the same velocity.
    """
    import pink
    import pinocchio as pin
    from pink.tasks import FrameTask, PostureTask

    import taskqp as tq

    robot = tq.Robot.from_example("panda")
    cfg = tq.Configuration(robot)
    configuration = pink.Configuration(robot.model, robot.model.createData(), robot.q0)
    turn = pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, np.deg2rad(150.0)), np.array([0.1, 0.0, 0.0]))
    target = cfg.get_transform_frame_to_world("panda_hand") * turn
    hand = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=1.0, gain=0.2)
    hand.set_target(target)
    posture = tq.PostureTask(cost=0.1, gain=0.1)
    pink_hand = FrameTask("panda_hand", position_cost=1.0, orientation_cost=1.0, gain=0.2)
    pink_hand.set_target(target)
    pink_posture = PostureTask(cost=0.1, gain=0.1)
    pink_posture.set_target_from_configuration(configuration)
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    solver = tq.Solver(
        tq.Stack([[hand, posture]]), method="weighted", solver="daqp", damping=1e-12, limits=limits
    )
    active_steps = 0
    for step in range(150):
        v = solver.solve(cfg, 0.01)
        active_steps += bool(solver.last_result.active)
        v_pink = pink.solve_ik(
            configuration, [pink_hand, pink_posture], 0.01, solver="daqp", damping=1e-12
        )
        np.testing.assert_allclose(v, v_pink, rtol=0, atol=1e-6, err_msg=f"step {step}")
        cfg.integrate_inplace(v, 0.01)
        configuration.integrate_inplace(v_pink, 0.01)
    assert active_steps == 150
    assert cfg.q[6] == pytest.approx(robot.model.upperPositionLimit[6], abs=1e-3)
