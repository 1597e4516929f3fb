"""Reachability maps against the closed-form workspace of a two-link planar arm."""

from __future__ import annotations

import numpy as np
import pytest

import taskqp as tq
from taskqp.cli import main
from taskqp.ik.reach import GridAxis, reach_setup, reachability_map

LINK = 0.5
Q_MAX = 0.75 * np.pi  # Robot.planar's default limits: |q| <= 3π/4


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def reachable_closed_form(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Equal links l: r = 2 l cos(q2/2), and the tip's direction is q1 + q2/2."""
    r = np.hypot(x, y)
    half = np.arccos(np.clip(r / (2 * LINK), -1.0, 1.0))  # |q2| / 2
    phi = np.arctan2(y, x)
    ok_r = (r <= 2 * LINK) & (2 * half <= Q_MAX)
    ok_q1 = (np.abs(wrap(phi - half)) <= Q_MAX) | (np.abs(wrap(phi + half)) <= Q_MAX)
    return ok_r & ok_q1


def margin_to_boundary(x: np.ndarray, y: np.ndarray, h: float = 0.02) -> np.ndarray:
    """True where the closed form gives the same answer everywhere within h (m)."""
    base = reachable_closed_form(x, y)
    same = np.ones_like(base)
    for dx, dy in [(h, 0), (-h, 0), (0, h), (0, -h), (h, h), (-h, -h), (h, -h), (-h, h)]:
        same &= reachable_closed_form(x + dx, y + dy) == base
    return same


def test_planar_map_matches_closed_form_workspace():
    setup = reach_setup("planar:2", "end_effector")
    grid = [GridAxis.parse("x=-1.1:1.1:12"), GridAxis.parse("y=-1.1:1.1:12")]
    reach = reachability_map(
        setup.robot, setup.stack, setup.task, grid, constraints=setup.constraints,
        max_iterations=60, seed=0, workers=2,
    )  # fmt: skip
    x, y = reach.points[..., 0], reach.points[..., 1]
    clear = margin_to_boundary(x, y)
    assert clear.sum() > 80  # most of the grid is away from the workspace's edges
    expected = reachable_closed_form(x, y)
    assert np.array_equal(reach.success[clear], expected[clear])
    assert np.all(reach.position_error[reach.success] <= 1e-4)
    # Manipulability of a 2-link arm: |det J| = l² |sin q2|, from the solution's q2.
    q2 = reach.q[..., 1][reach.success]
    assert np.allclose(reach.manipulability[reach.success], LINK**2 * np.abs(np.sin(q2)), atol=1e-9)
    assert np.all(np.isnan(reach.manipulability[~reach.success]))


def test_reach_cli_writes_map_and_plot(tmp_path):
    out, plot = tmp_path / "map.npz", tmp_path / "map.png"
    code = main([
        "reach", "planar:2", "--frame", "end_effector", "--grid", "x=-1.2:1.2:5",
        "y=-1.2:1.2:5", "--out", str(out), "--plot", str(plot), "--workers", "2",
        "--iterations", "40",
    ])  # fmt: skip
    assert code == 0
    data = np.load(out)
    x, y = data["points"][..., 0], data["points"][..., 1]
    clear = margin_to_boundary(x, y)
    assert np.array_equal(data["success"][clear], reachable_closed_form(x, y)[clear])
    assert data["q"].shape == (5, 5, 2) and plot.stat().st_size > 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--grid", "x=0:1:3", "x=0:1:3"], "two different axes"),
        (["--grid", "x=0:1", "y=0:1:3"], "AXIS=LOWER:UPPER:COUNT"),
        (["--grid", "x=0:1:3", "y=0:1:3", "--at", "x=0"], "z=VALUE"),
        (["--grid", "x=0:1:3", "y=0:1:3", "--frame", "tip"], "tip"),
        (["--grid", "x=0:1:3", "y=0:1:3", "--out", "map.txt"], ".npz"),
        (["--grid", "x=0:1:3", "y=0:1:3", "--workers", "0"], "--workers"),
    ],
)
def test_reach_cli_bad_input(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if "--frame" not in argv:
        argv = [*argv, "--frame", "end_effector"]
    assert main(["reach", "planar:2", *argv]) == 2
    assert message in capsys.readouterr().err


def test_reach_on_a_whole_body_scenario_steps_its_goals_dead_beat():
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tasks" / "talos_whole_body.py"
    setup = reach_setup(str(path), "gripper_left_base_link")
    level = setup.options["levels"]
    goals = [*setup.constraints, *(t for lv in setup.stack.levels[:level] for t in lv.tasks)]
    assert {t.name for t in goals} >= {"left hand", "right hand", "CoM in support box"}
    assert all(t.gain == 1.0 for t in goals)
    assert np.all(np.asarray(setup.task.orientation_cost) == 0.0)  # position only
    posture = [t for t in setup.stack.tasks if isinstance(t, tq.PostureTask)]
    assert posture and posture[0].gain < 1.0  # regularisers below keep theirs
    assert setup.options["restart_spread"] < 1.0  # a floating base restarts near its start


def test_reach_on_a_scenario_uses_its_frame_task():
    setup = reach_setup("planar_arm", "end_effector")
    assert setup.task.gain == 1.0 and setup.options["levels"] >= 1
    with pytest.raises(tq.exceptions.InvalidInputError, match="no frame task on 'link1'"):
        reach_setup("planar_arm", "link1")


def test_manipulability_counts_only_motions_the_constraints_allow():
    """Joint 1 of a 3-link arm held by a hard constraint: the tip's manipulability is that of
    links 2-3 alone, |det| = l2 l3 |sin q3| (two links of 0.4 m)."""
    arm = tq.Robot.planar(n_links=3, link_length=0.4)
    hold_joint1 = tq.LinearTask(np.array([[1.0, 0.0, 0.0]]), np.zeros(1), name="hold joint 1")
    tip = tq.FrameTask("end_effector", orientation_cost=0.0)
    grid = [GridAxis.parse("x=0.3:0.9:4"), GridAxis.parse("y=-0.3:0.3:3")]
    reach = reachability_map(
        arm, tq.Stack([[tip]]), tip, grid, constraints=[hold_joint1], max_iterations=60,
        max_restarts=0,  # a restart draws every joint, joint 1 too
    )  # fmt: skip
    assert reach.success.sum() >= 6
    assert np.all(reach.q[..., 0][reach.success] == 0.0)  # joint 1 never moved
    q3 = reach.q[..., 2][reach.success]
    assert np.allclose(reach.manipulability[reach.success], 0.16 * np.abs(np.sin(q3)), atol=1e-9)
