"""The ``taskqp`` command: each subcommand, the files it writes, and its error paths."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from taskqp.cli import main
from taskqp.scenario.recording import load_recording

TASKS = Path(__file__).resolve().parents[1] / "tasks"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _flat(text: str) -> str:
    """Output with rich's line wrapping undone."""
    return " ".join(text.split())


def _no_array_dump(text: str) -> None:
    assert "array(" not in text and "[[" not in text and "Traceback" not in text


def test_demo_prints_a_summary_with_units_and_writes_a_plot(tmp_path, capsys):
    plot = tmp_path / "demo.png"
    assert main(["demo", "--steps", "40", "--plot", str(plot)]) == 0
    out = _flat(capsys.readouterr().out)
    assert "planar_arm" in out and "tip: position" in out
    assert "time per step" in out and "µs" in out
    assert "solver failures" in out and "0 of 40 steps" in out
    assert any(u in out for u in (" µm", " mm", " nm"))
    _no_array_dump(out)
    assert plot.read_bytes()[:8] == PNG_MAGIC


def test_run_records_a_trajectory_that_matches_a_fresh_run(tmp_path, capsys):
    rec = tmp_path / "limits.npz"
    code = main(
        [
            "run",
            str(TASKS / "joint_limits_demo.py"),
            "--method",
            "nullspace",
            "--steps",
            "25",
            "--record",
            str(rec),
        ]
    )
    assert code == 0
    out = _flat(capsys.readouterr().out)
    assert "VIOLATED" not in out  # 25 steps are too few to reach the limit
    back = load_recording(rec)
    assert back.method == "nullspace" and back.steps == 25
    # the closed form is deterministic: a second run gives the same trajectory
    from taskqp.scenario import load_scenario, run_scenario

    again = run_scenario(load_scenario(TASKS / "joint_limits_demo.py"), "nullspace", steps=25)
    np.testing.assert_allclose(back.q, again.q, atol=1e-12)


def test_run_summary_flags_the_closed_form_violation(capsys):
    assert main(["run", "joint_limits", "--method", "nullspace"]) == 0
    out = _flat(capsys.readouterr().out)
    assert "VIOLATED by" in out and "rad" in out and "hard limits not enforced" in out


def test_solvers_lists_the_installed_backends(capsys):
    from taskqp.backends import available_solvers

    assert main(["solvers"]) == 0
    out = _flat(capsys.readouterr().out)
    for name in available_solvers():
        if not name.startswith("qpsolvers:"):
            assert name in out
    assert "daqp" in out


def test_compare_reports_agreement_and_the_limit_difference(tmp_path, capsys):
    plot = tmp_path / "cmp.png"
    assert main(["compare", "joint_limits", "--steps", "150", "--plot", str(plot)]) == 0
    out = _flat(capsys.readouterr().out)
    assert "nullspace" in out and "lexicographic" in out and "weighted" in out
    assert "agree" in out and "a hard limit was active" in out
    assert "ignores hard limits" in out
    _no_array_dump(out)
    assert plot.read_bytes()[:8] == PNG_MAGIC


def test_scenarios_lists_the_builtins(capsys):
    assert main(["scenarios"]) == 0
    out = _flat(capsys.readouterr().out)
    assert "planar_arm (default)" in out and "joint_limits" in out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["run", "no/such/file.py"], "does not exist"),
        (["run", "no_such_scenario"], "planar_arm"),
        (["demo", "--method", "fastest"], "lexicographic"),
        (["demo", "--solver", "nosuchqp"], "daqp"),
        (["demo", "--plot", "figure.jpg"], ".png"),
        (["demo", "--record", "/no/such/dir/run.npz"], "does not exist"),
        (["view", "missing.npz", "--dry-run"], "does not exist"),
        (["demo", "--steps", "0"], "at least 1"),
        (["run", "joint_limits", "--param", "no_such_arg=1"], "has no parameter 'no_such_arg'"),
        (["run", "joint_limits", "--param", "closest"], "NAME=VALUE"),
        (["compare", "planar_arm", "--steps", "-3"], "at least 1"),
    ],
)
def test_errors_say_what_to_do_and_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = _flat(capsys.readouterr().err)
    assert err.startswith("taskqp: error: ")
    assert needle in err
    assert "Traceback" not in err


def test_scenario_without_build_is_a_clean_error(tmp_path, capsys):
    path = tmp_path / "bad.py"
    path.write_text("STACK = []\n")
    assert main(["run", str(path)]) == 2
    assert "build()" in capsys.readouterr().err


def test_console_script_runs_from_any_folder(tmp_path):
    """``python -m taskqp demo`` in an empty folder: the default ships in the package."""
    proc = subprocess.run(
        [sys.executable, "-m", "taskqp", "demo", "--steps", "20", "--plot", "d.png"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "d.png").read_bytes()[:8] == PNG_MAGIC


def test_unknown_method_from_the_shell_exits_2_without_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "taskqp", "demo", "--method", "nope"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "choose one of" in proc.stderr and "Traceback" not in proc.stderr


def test_param_reaches_the_scenario_build(tmp_path, capsys):
    rec = tmp_path / "short.npz"
    argv = ["run", "joint_limits", "--param", "steps=12", "--param", "closest=0.9"]
    assert main([*argv, "--record", str(rec)]) == 0
    assert "0.9 m from its base" in _flat(capsys.readouterr().out)
    assert load_recording(rec).steps == 12


@pytest.mark.parametrize(
    ("value", "unit", "text"),
    [
        (0.00123, "m", "1.23 mm"),
        (2e-7, "m", "200 nm"),
        (1.5, "rad", "1.5 rad"),
        (-0.3, "rad", "-300 mrad"),
        (6.9e-16, "rad/s", "6.90e-16 rad/s"),
        (0.0, "m", "0 m"),
        (250.0, "µs", "250 µs"),
        (1234.0, "µs", "1.23 ms"),
        (0.4, "", "0.4"),
        (float("inf"), "rad", "∞"),
    ],
)
def test_quantities_carry_their_units(value, unit, text):
    from taskqp.cli.reporting import format_quantity

    assert format_quantity(value, unit) == text


def test_summary_marks_a_violated_limit_as_failed():
    from taskqp.cli.reporting import summary_rows
    from taskqp.scenario import load_scenario, run_scenario

    closed = run_scenario(load_scenario("joint_limits"), "nullspace")
    held = run_scenario(load_scenario("joint_limits"), "lexicographic")
    row = {r.label: r for r in summary_rows(closed)}["joint position margin (min)"]
    assert row.ok is False and "VIOLATED" in row.cells[-1] and "joint3" in row.cells[-1]
    row = {r.label: r for r in summary_rows(held)}["joint position margin (min)"]
    assert row.ok is True


def test_an_overshoot_within_a_first_order_backends_tolerance_holds_but_is_shown():
    from taskqp.cli.reporting import margin_text

    text, ok = margin_text(-8e-8, "joint6", "rad/s", tolerance=3.6e-6)
    assert ok and "past by" in text and "tolerance" in text and "joint6" in text
    text, ok = margin_text(-8e-6, "joint6", "rad/s", tolerance=3.6e-6)
    assert not ok and "VIOLATED" in text
    text, ok = margin_text(-8e-8, "joint6", "rad/s")  # no stated tolerance: no leeway
    assert not ok and "VIOLATED" in text


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_a_run_states_the_limit_tolerance_of_its_backend(solver):
    from taskqp.backends import get_backend
    from taskqp.scenario import load_scenario, run_scenario

    result = run_scenario(load_scenario("joint_limits"), "lexicographic", solver=solver, steps=5)
    backend = get_backend(solver)
    v_max = result.joint_limits.v_max
    expected = backend.tolerance * (1 + np.max(v_max[np.isfinite(v_max)]))
    assert result.limit_tolerance == pytest.approx(expected, rel=1e-12, abs=0.0)


def test_check_flag_sets_the_exit_status(capsys):
    assert main(["run", "joint_limits", "--method", "nullspace", "--check"]) == 1
    assert "check failed: joint position margin" in _flat(capsys.readouterr().out)
    assert main(["run", "joint_limits", "--method", "lexicographic", "--check"]) == 0


def test_compare_runs_sns_which_keeps_the_limits_the_closed_form_breaks():
    """SNS beside the closed form on joint_limits: its run stays inside the model's limits
    (read from q and v, not from the note), and where no limit is active it is the closed
    form's velocity."""
    from taskqp.cli.compare import compare_scenario
    from taskqp.scenario import load_scenario

    comparison = compare_scenario("joint_limits", steps=150)
    assert [r.method for r in comparison.results] == [
        "nullspace",
        "lexicographic",
        "weighted",
        "sns",
    ]
    model = load_scenario("joint_limits").robot.model
    lo, hi, vmax = model.lowerPositionLimit, model.upperPositionLimit, model.velocityLimit
    sns, closed = comparison.result("sns"), comparison.result("nullspace")
    assert np.all(sns.q >= lo - 1e-9) and np.all(sns.q <= hi + 1e-9)
    assert np.all(np.abs(sns.v) <= vmax + 1e-9)
    assert np.any(closed.q > hi + 1e-3) or np.any(closed.q < lo - 1e-3)  # the case is real
    agreement = next(a for a in comparison.agreements if a.method == "sns")
    assert agreement.active.any() and (~agreement.active).any()
    assert np.all(agreement.agree[~agreement.active])
    assert any(n.startswith("sns (closed form inside the limits) kept every limit")
               for n in comparison.notes)  # fmt: skip


def test_compare_runs_the_methods_asked_for_and_refuses_a_repeat(capsys):
    assert main(["compare", "planar_arm", "--steps", "5", "--methods", "sns", "weighted"]) == 0
    out = _flat(capsys.readouterr().out)
    assert "sns" in out and "weighted" in out and "nullspace" not in out
    # --solver is the QP runs' backend: SNS, which solves no QP, still runs beside them.
    assert main(["compare", "planar_arm", "--steps", "5", "--solver", "daqp",
                 "--methods", "sns", "lexicographic"]) == 0  # fmt: skip
    out = _flat(capsys.readouterr().out)
    assert "not run" not in out and "daqp" in out
    assert main(["compare", "planar_arm", "--methods", "sns", "sns"]) == 2
    assert "twice" in capsys.readouterr().err
