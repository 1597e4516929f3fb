"""Every scenario of tasks/ runs with each formulation it declares; the Talos and
joint-limit scenarios show what they claim, checked from the recorded
configurations with Pinocchio directly (not through the runner's own metrics)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp.cli.compare import closed_form_along
from taskqp.exceptions import ScenarioError
from taskqp.scenario import Scenario, builtin_scenarios, load_scenario, run_scenario
from taskqp.scenario.recording import load_recording, save_recording

TASKS = Path(__file__).resolve().parents[1] / "tasks"
SCENARIO_FILES = sorted(TASKS.glob("*.py"))
# Few steps: this checks that every declared formulation runs, not how well.
SMOKE_STEPS = 8


def _declared() -> list[tuple[Path, str]]:
    cases = []
    for path in SCENARIO_FILES:
        for method in load_scenario(path).methods:
            cases.append((path, method))
    return cases


def test_tasks_folder_has_the_library():
    names = {p.stem for p in SCENARIO_FILES}
    assert {"planar_arm", "panda_reach", "ur5_circle", "talos_whole_body"} <= names
    assert "joint_limits_demo" in names


@pytest.mark.parametrize(("path", "method"), _declared(), ids=lambda x: getattr(x, "stem", x))
def test_every_scenario_runs_each_declared_method(path, method):
    scenario = load_scenario(path)
    result = run_scenario(scenario, method, steps=SMOKE_STEPS)
    assert result.failures == []
    assert result.q.shape == (SMOKE_STEPS + 1, scenario.robot.nq)
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.errors))
    # the recorded q really is the integration of the recorded v
    model = scenario.robot.model
    for k in range(SMOKE_STEPS):
        expected = pin.integrate(model, result.q[k], result.v[k] * scenario.dt)
        np.testing.assert_allclose(result.q[k + 1], expected, atol=1e-12)


def test_builtin_default_needs_no_files():
    assert "planar_arm" in builtin_scenarios()
    scenario = load_scenario()  # the default
    assert scenario.name == "planar_arm"
    assert scenario.source == "planar_arm"


# ---------------------------------------------------------------- Talos
TALOS_STEPS = 60


@pytest.fixture(scope="module")
def talos_runs():
    path = TASKS / "talos_whole_body.py"
    runs = {}
    for method in load_scenario(path).methods:
        scenario = load_scenario(path)
        runs[method] = (scenario, run_scenario(scenario, method, steps=TALOS_STEPS))
    return runs


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_talos_soles_stay_fixed(talos_runs, method):
    scenario, result = talos_runs[method]
    model = scenario.robot.model
    data = model.createData()
    start = {}
    worst = 0.0
    for q in result.q:
        pin.framesForwardKinematics(model, data, q)
        for frame in ("left_sole_link", "right_sole_link"):
            pose = data.oMf[model.getFrameId(frame)]
            start.setdefault(frame, pose.copy())
            worst = max(worst, float(np.linalg.norm(pose.translation - start[frame].translation)))
            angle = np.linalg.norm(pin.log3(start[frame].rotation.T @ pose.rotation))
            assert angle <= 1e-6, f"{frame} turned by {angle:.3g} rad"
    assert worst <= 1e-6, f"a sole moved by {worst:.3g} m"
    assert result.failures == []


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_talos_com_stays_in_its_box(talos_runs, method):
    scenario, result = talos_runs[method]
    box = next(t for t in scenario.stack.tasks if isinstance(t, tq.ComBoxTask))
    model = scenario.robot.model
    data = model.createData()
    for q in result.q:
        com = pin.centerOfMass(model, data, q)
        outside = np.maximum(0.0, box.lower - com) + np.maximum(0.0, com - box.upper)
        assert np.linalg.norm(outside) <= 1e-5  # the linearised box; see COM_TOLERANCE


def test_talos_hands_error_decreases_lexicographic(talos_runs):
    _, result = talos_runs["lexicographic"]
    for name in ("left hand", "right hand"):
        e = result.channel(f"{name} position")
        # starts 1 cm off its circle, then converges (gain 0.05 per 5 ms step)
        assert e[0] > 5e-3
        assert e[-1] < 0.3 * e[0]
        assert np.all(np.diff(e) < 0), f"{name}: error not decreasing"


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_talos_never_violates_a_hard_limit(talos_runs, method):
    scenario, result = talos_runs[method]
    model = scenario.robot.model
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    q = result.q[:, 7:]
    assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
    vmax = model.velocityLimit[6:]
    assert np.all(np.abs(result.v[:, 6:]) <= vmax + 1e-9)


def test_talos_does_not_declare_the_closed_form():
    scenario = load_scenario(TASKS / "talos_whole_body.py")
    assert "nullspace" not in scenario.methods
    with pytest.raises(tq.exceptions.UnsupportedError, match="inequality"):
        run_scenario(scenario, "nullspace", steps=1)


# --------------------------------------------------------- joint limits
def test_joint_limit_scenario_closed_form_violates_and_qp_holds():
    path = TASKS / "joint_limits_demo.py"
    closed = run_scenario(load_scenario(path), "nullspace")
    qp = run_scenario(load_scenario(path), "lexicographic")
    model = load_scenario(path).robot.model
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    over_closed = np.max(np.maximum(lo - closed.q, closed.q - hi))
    over_qp = np.max(np.maximum(lo - qp.q, qp.q - hi))
    assert over_closed > 0.1  # rad: the closed form folds well past the limit
    assert over_qp <= 1e-9
    # the QP paid for it in its primary task: the target is out of reach within the limits
    assert qp.channel("tip position").max() > 100 * closed.channel("tip position").max()
    # the summary says so
    assert closed.worst_position_margin[0] < -0.1
    assert qp.worst_position_margin[0] >= -1e-9


def test_lexicographic_equals_closed_form_where_no_limit_is_active():
    scenario = load_scenario(TASKS / "joint_limits_demo.py")
    qp = run_scenario(scenario, "lexicographic", steps=150)
    agreement = closed_form_along(qp, load_scenario(TASKS / "joint_limits_demo.py"))
    inactive = ~agreement.active
    assert inactive.any() and agreement.active.any()
    assert np.all(agreement.difference[inactive] < 1e-8)
    assert agreement.agree[inactive].all()
    # with a limit active the QP does not follow the closed form
    assert np.max(agreement.difference[agreement.active]) > 1e-3


@pytest.mark.parametrize("method", ["lexicographic", "sns"])
def test_a_damped_scenario_is_held_to_the_damped_closed_form(method):
    """ur5_circle sets damping 0.05: the cascade and SNS damp each level as the closed
    form's damped inverse does, so along their runs they equal the closed form with that
    damping where no limit is active, and not the truncated one."""
    scenario = load_scenario(TASKS / "ur5_circle.py")
    assert scenario.options.get("damping", 0.0) > 0.0  # the case this test is about
    run = run_scenario(scenario, method, steps=30)
    agreement = closed_form_along(run, scenario.rebuild())
    inactive = ~agreement.active
    assert inactive.any()
    assert np.all(agreement.difference[inactive] < 1e-8)
    fresh = scenario.rebuild()
    truncated = fresh.make_solver("nullspace", damping=False)
    cfg = tq.Configuration(fresh.robot, run.q[5])
    assert fresh.update is not None
    fresh.update(5 * run.dt, cfg)  # the targets of step 5, on this copy's tasks
    assert np.linalg.norm(truncated.solve(cfg, run.dt) - run.v[5]) > 1e-4


# --------------------------------------------------------------- loading
def test_missing_file_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "nope.py")


def test_unknown_name_lists_the_builtins():
    with pytest.raises(ScenarioError, match="planar_arm"):
        load_scenario("no_such_scenario_name")


def test_file_without_build(tmp_path):
    path = tmp_path / "empty.py"
    path.write_text("x = 1\n")
    with pytest.raises(ScenarioError, match=r"does not define build\(\)"):
        load_scenario(path)


def test_build_returning_something_else(tmp_path):
    path = tmp_path / "wrong.py"
    path.write_text("def build():\n    return 42\n")
    with pytest.raises(ScenarioError, match="returned int"):
        load_scenario(path)


def test_file_that_fails_to_import(tmp_path):
    path = tmp_path / "broken.py"
    path.write_text("import no_such_module_here\n")
    with pytest.raises(ScenarioError, match="failed to import"):
        load_scenario(path)


def test_scenario_rejects_unknown_method():
    with pytest.raises(ScenarioError, match="unknown methods"):
        Scenario("x", tq.Robot.planar(2), [[tq.PostureTask()]], methods=("fastest",))


# ------------------------------------------------------------- recording
def test_recording_round_trip(tmp_path):
    result = run_scenario(load_scenario(), "nullspace", steps=12)
    path = save_recording(result, tmp_path / "run.npz")
    back = load_recording(path)
    for name in ("t", "q", "v", "errors", "metric_values", "position_margin", "solve_time_us"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    assert back.channels == result.channels
    assert (back.scenario, back.method, back.dt) == (result.scenario, result.method, result.dt)


def test_recording_rejects_other_files(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, x=np.zeros(3))
    with pytest.raises(ScenarioError, match="not a taskqp recording"):
        load_recording(path)


def test_rebuild_starts_afresh_with_the_same_parameters():
    scenario = load_scenario("joint_limits", steps=40, closest=0.5)
    first = run_scenario(scenario, "nullspace")
    again = run_scenario(scenario.rebuild(), "nullspace")
    assert again.steps == 40
    np.testing.assert_array_equal(first.q, again.q)


@pytest.mark.parametrize("method", ["lexicographic", "weighted", "nullspace"])
def test_ur5_stays_sane_through_the_elbow_singularity(method):
    scenario = load_scenario(TASKS / "ur5_circle.py")
    result = run_scenario(scenario, method)
    vmax = scenario.robot.model.velocityLimit
    # the circle does take the arm to (near) the stretched-elbow singularity
    assert result.metric("elbow bend (0 = singular)").min() < 0.3
    # bounded joint speeds: the QPs by their limits, the closed form by its damping
    assert np.all(np.abs(result.v) <= vmax + 1e-9)
    # and the tool is back on its circle once the far side is passed
    assert result.channel("tool position")[-50:].max() < 5e-3
    if method != "weighted":  # the weighted QP trades some tracking for its damping
        assert result.channel("tool position")[-50:].max() < 1e-3


def test_panda_reach_qp_holds_limits_and_converges_between_jumps():
    path = TASKS / "panda_reach.py"
    scenario = load_scenario(path)
    qp = run_scenario(scenario, "lexicographic")
    closed = run_scenario(load_scenario(path), "nullspace")
    model = scenario.robot.model
    lo, hi, vmax = model.lowerPositionLimit, model.upperPositionLimit, model.velocityLimit
    assert np.all(qp.q >= lo - 1e-9) and np.all(qp.q <= hi + 1e-9)
    assert np.all(np.abs(qp.v) <= vmax + 1e-9)
    assert qp.active_steps.any()  # the jumps do saturate the QP
    # each jump (every 100 steps after step 300) is reached before the next one
    hand = qp.channel("hand position")
    for end in (398, 498, 598):
        assert hand[end] < 1e-6
        assert hand[end - 97] > 1e-3  # ...and right after the jump it was far
    # the closed form gets there faster by breaking the velocity limits
    assert np.max(np.abs(closed.v) - vmax) > 1.0
