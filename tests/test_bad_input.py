"""Bad input reaches the user as a specific taskqp error that names the culprit.

A table of (what the user does, the exception class expected, substrings the
message must contain). It complements ``test_foundation_errors.py`` (robot,
configuration and task constructors) and ``test_limits.py`` (limit
constructors) with what goes through ``tq.solve`` /
``tq.Solver``: formulation and backend names, options, eps and damping, hard
limits, contradictory or limit-infeasible hard constraints, and backends that
hit their iteration limit. Every case also checks that the error is a
:class:`taskqp.exceptions.TaskqpError`, never a bare numpy, Pinocchio or solver
exception.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp import exceptions as ex
from taskqp.backends import get_backend
from taskqp.limits import ConfigurationLimit, VelocityLimit

DT = 0.01


@pytest.fixture(scope="module")
def robots(panda: tq.Robot, talos: tq.Robot, planar: tq.Robot) -> SimpleNamespace:
    return SimpleNamespace(panda=panda, talos=talos, planar=planar)


def _posture() -> tq.PostureTask:
    return tq.PostureTask(cost=1.0)


def _panda_cfg(r: SimpleNamespace) -> tq.Configuration:
    return tq.Configuration(r.panda)


def _held(frame: str, cfg: tq.Configuration, name: str, shift=(0.0, 0.0, 0.0)) -> tq.FrameTask:
    """A frame task whose target is the frame's current pose moved by ``shift`` (m, world)."""
    task = tq.FrameTask(frame, name=name)
    task.set_target_from_configuration(cfg)
    pose = task.target.copy()
    pose.translation = pose.translation + np.asarray(shift)
    task.set_target(pose)
    return task


def _lift_stack(nv: int) -> list:
    rng = np.random.default_rng(3)
    return [[tq.LinearTask(rng.standard_normal((2 * nv, nv)), rng.standard_normal(2 * nv))]]


def _hard_qp_stack(nv: int = 7) -> list:
    """A weighted problem whose QP is genuinely constrained (narrow inequality band)."""
    rng = np.random.default_rng(0)
    return [
        [tq.LinearTask(rng.standard_normal((20, nv)), rng.standard_normal(20))],
        [tq.LinearInequalityTask(rng.standard_normal((10, nv)), -0.01, 0.01, name="band")],
    ]


def _iteration_limited(solver: str, **options):
    def run(r: SimpleNamespace):
        return tq.solve(
            _hard_qp_stack(),
            np.zeros(7),
            DT,
            method="weighted",
            solver=get_backend(solver, **options),
            fast_path=False,
        )

    return run


def _two_panda_contacts(r: SimpleNamespace):
    # panda_link8 and panda_hand are rigidly attached: holding the hand still
    # while sliding link8 by 1 cm is impossible whatever the joints do.
    cfg = _panda_cfg(r)
    hand = _held("panda_hand", cfg, "hand_contact")
    flange = _held("panda_link8", cfg, "flange_contact", shift=(0.01, 0.0, 0.0))
    return tq.solve([[_posture()]], cfg, DT, constraints=[hand, flange])


def _two_talos_sole_contacts(r: SimpleNamespace):
    cfg = tq.Configuration(r.talos)
    held = _held("left_sole_link", cfg, "left_sole_contact")
    slid = _held("left_sole_link", cfg, "left_sole_slid", shift=(0.0, 0.02, 0.0))
    right = _held("right_sole_link", cfg, "right_sole_contact")
    return tq.solve([[_posture()]], cfg, DT, constraints=[held, right, slid])


def _linear_contradiction(method: str, solver: str):
    def run(r: SimpleNamespace):
        row = np.array([[1.0, 0.0, 0.0]])
        up = tq.LinearTask(row, [1.0], name="push_up")
        down = tq.LinearTask(row, [-1.0], name="push_down")
        free = tq.LinearTask(np.eye(3), np.zeros(3), name="rest")
        return tq.solve(
            [[free]], np.zeros(3), DT, method=method, solver=solver, constraints=[up, down]
        )

    return run


def _hand_jump(method: str, solver: str):
    # Holding the hand on a target 20 cm away asks ~20 m/s in one 10 ms step:
    # the velocity limits make the hard constraint impossible on its own.
    def run(r: SimpleNamespace):
        cfg = _panda_cfg(r)
        jump = _held("panda_hand", cfg, "hand_jump", shift=(0.2, 0.0, 0.0))
        limits = [ConfigurationLimit(), VelocityLimit()]
        return tq.solve(
            [[_posture()]], cfg, DT, method=method, solver=solver, constraints=[jump], limits=limits
        )

    return run


def _zero_model_velocity_limit(r: SimpleNamespace):
    model = r.panda.model.copy()
    model.velocityLimit[3] = 0.0  # e.g. a URDF that forgot the attribute
    cfg = tq.Configuration(tq.Robot(model, r.panda.q0))
    return tq.solve([[_posture()]], cfg, DT, limits=[VelocityLimit()])


def _nan_frame_target(r: SimpleNamespace):
    pose = pin.SE3.Identity()
    pose.translation = np.array([np.nan, 0.0, 0.0])
    return tq.FrameTask("panda_hand", target=pose)


class _NaNJacobianTask(tq.Task):
    """A user task (the documented extension point) whose Jacobian turns NaN."""

    def compute_error(self, configuration):
        return np.zeros(2)

    def compute_jacobian(self, configuration):
        J = np.ones((2, configuration.nv))
        J[1, 0] = np.nan
        return J


def _nan_rows(r: SimpleNamespace):
    return tq.solve([[_NaNJacobianTask(name="broken_custom")]], np.zeros(3), DT)


def _crossed_band(r: SimpleNamespace):
    return tq.solve(
        [[tq.LinearInequalityTask(np.eye(2), [0.0, 1.0], [1.0, 0.5], name="crossed")]],
        np.zeros(2),
        DT,
    )


# ------------------------------------------- traps a new user (often from Pink) falls into
def _hand_and_posture():
    hand = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=0.0, name="hand")
    return hand, tq.PostureTask(cost=1e-3, name="posture")


def _flat_stack(r: SimpleNamespace):
    return tq.Stack(list(_hand_and_posture()))


def _flat_solve(r: SimpleNamespace):
    hand, posture = _hand_and_posture()
    cfg = _panda_cfg(r)
    hand.set_target_from_configuration(cfg)
    return tq.solve([hand, posture], cfg, DT)


def _repeated_across_levels(r: SimpleNamespace):
    posture = _posture()
    return tq.Stack([[posture], [tq.DampingTask()], [posture]])


def _repeated_in_level(r: SimpleNamespace):
    posture = _posture()
    return tq.solve([[posture, posture]], _panda_cfg(r), DT)


def _constraint_also_in_a_level(r: SimpleNamespace):
    posture = _posture()
    return tq.Solver([[tq.FrameTask("panda_hand")], [posture]], constraints=[posture])


def _constraint_given_twice(r: SimpleNamespace):
    feet = tq.PostureTask(name="hold")
    return tq.Solver([[_posture()]], constraints=[feet, feet])


def _gain_set_by_attribute(r: SimpleNamespace):
    task = _posture()
    task.gain = 1e6
    return task


def _inequality_task_as_limit(r: SimpleNamespace):
    band = tq.LinearInequalityTask(np.eye(7), -1.0, 1.0, name="band")
    return tq.Solver([[_posture()]], limits=[VelocityLimit(), band])


def _equality_task_as_limit(r: SimpleNamespace):
    return tq.Solver([[_posture()]], limits=[tq.DampingTask(name="still")])


def _pink_configuration(r: SimpleNamespace):
    import pink

    return pink.Configuration(r.panda.model, r.panda.model.createData(), r.panda.q0)


def _solve_at_pink_configuration(r: SimpleNamespace):
    return tq.solve([[_posture()]], _pink_configuration(r), DT)


def _daqp_with(**settings):
    return lambda r: tq.Solver([[_posture()]], solver="daqp", backend_options=settings)


# (id, callable(robots), exception class, substrings of the message)
CASES = [
    # configuration through the front door
    (
        "q_wrong_size_in_solve",
        lambda r: tq.solve([[_posture()]], tq.Configuration(r.panda, np.zeros(3)), DT),
        ex.ConfigurationError,
        ["nq=7", "3"],
    ),
    (
        "q_inf_in_update",
        lambda r: _panda_cfg(r).update(np.r_[np.inf, np.zeros(6)]),
        ex.ConfigurationError,
        ["NaN or inf", "[0]"],
    ),
    (
        "talos_quaternion_zero",
        lambda r: tq.Configuration(r.talos, np.r_[r.talos.q0[:3], 0, 0, 0, 0, r.talos.q0[7:]]),
        ex.ConfigurationError,
        ["root_joint", "norm", "normalise"],
    ),
    (
        "unknown_talos_frame",
        lambda r: tq.solve(
            [[tq.FrameTask("left_sole", target=pin.SE3.Identity())]], tq.Configuration(r.talos), DT
        ),
        ex.FrameNotFoundError,
        ["left_sole", "left_sole_link"],
    ),
    ("frame_target_nan", _nan_frame_target, ex.InvalidInputError, ["panda_hand", "NaN"]),
    (
        "frame_without_target",
        lambda r: tq.solve([[tq.FrameTask("panda_hand")]], _panda_cfg(r), DT),
        ex.TaskDefinitionError,
        ["panda_hand", "set_target"],
    ),
    (
        "integrate_nan_velocity",
        lambda r: _panda_cfg(r).integrate(np.full(7, np.nan), DT),
        ex.NonFiniteError,
        ["v", "NaN"],
    ),
    # dt
    (
        "dt_inf_in_solver",
        lambda r: tq.Solver([[_posture()]]).solve(_panda_cfg(r), np.inf),
        ex.InvalidInputError,
        ["dt", "finite"],
    ),
    (
        "dt_not_a_number",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), "fast"),
        ex.InvalidInputError,
        ["dt", "seconds"],
    ),
    # eps, damping, options
    (
        "eps_negative_lexicographic",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, eps=-1e-4),
        ex.InvalidInputError,
        ["eps", ">= 0"],
    ),
    (
        "eps_nan_nullspace",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, method="nullspace", eps=np.nan),
        ex.InvalidInputError,
        ["eps", "finite"],
    ),
    (
        "damping_negative_weighted",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, method="weighted", damping=-0.1),
        ex.InvalidInputError,
        ["damping", ">= 0"],
    ),
    (
        "damping_negative_nullspace",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, method="nullspace", damping=-0.1),
        ex.InvalidInputError,
        ["damping", ">= 0"],
    ),
    (
        "damping_task_cost_nan",
        lambda r: tq.DampingTask(cost=np.nan),
        ex.TaskDefinitionError,
        ["cost", "finite"],
    ),
    (
        "unknown_option",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, max_iter=5),
        ex.UnsupportedError,
        ["max_iter", "fast_path", "backend_options"],
    ),
    (
        "on_infeasible_unknown",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, on_infeasible="ignore"),
        ex.UnsupportedError,
        ["on_infeasible", "soften"],
    ),
    # tasks and stacks through solve
    (
        "linear_task_columns_vs_nv",
        lambda r: tq.solve([[tq.LinearTask(np.eye(3), np.zeros(3))]], _panda_cfg(r), DT),
        ex.ShapeError,
        ["linear", "nv=7"],
    ),
    (
        "linear_constraint_columns_vs_nv",
        lambda r: tq.solve(
            [[_posture()]],
            _panda_cfg(r),
            DT,
            constraints=[tq.LinearTask(np.ones((1, 4)), [0.0], name="bad_rows")],
        ),
        ex.ShapeError,
        ["bad_rows", "nv=7"],
    ),
    (
        "linear_target_nan",
        lambda r: tq.solve([[tq.LinearTask(np.eye(3), [0.0, np.nan, 0.0])]], np.zeros(3), DT),
        ex.NonFiniteError,
        ["linear", "[1]"],
    ),
    ("custom_task_nan_rows", _nan_rows, ex.NonFiniteError, ["broken_custom", "NaN"]),
    (
        "inequality_lower_above_upper",
        _crossed_band,
        ex.TaskDefinitionError,
        ["crossed", "lower", "> upper"],
    ),
    (
        "posture_cost_per_row_negative",
        lambda r: tq.solve(
            [[tq.PostureTask(cost=np.r_[1.0, -1.0, np.ones(5)])]], _panda_cfg(r), DT
        ),
        ex.TaskDefinitionError,
        ["cost", ">= 0"],
    ),
    (
        "posture_cost_wrong_count",
        lambda r: tq.solve([[tq.PostureTask(cost=np.ones(3))]], _panda_cfg(r), DT),
        ex.TaskDefinitionError,
        ["3 costs", "rows"],
    ),
    ("empty_stack_in_solve", lambda r: tq.solve([], _panda_cfg(r), DT), ex.StackError, ["empty"]),
    (
        "empty_level_in_solver",
        lambda r: tq.Solver([[_posture()], []], method="weighted"),
        ex.StackError,
        ["level 2", "empty"],
    ),
    (
        "constraint_not_a_task",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, constraints=["left_sole"]),
        ex.StackError,
        ["'left_sole'", "not a taskqp task"],
    ),
    # names
    (
        "unknown_method",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, method="hierarchical"),
        ex.UnknownMethodError,
        ["hierarchical", "lexicographic", "weighted", "nullspace"],
    ),
    (
        "unknown_solver",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, solver="gurobi"),
        ex.UnknownSolverError,
        ["gurobi", "installed", "daqp", "osqp", "proxqp", "quadprog"],
    ),
    (
        "unknown_qpsolvers_solver",
        lambda r: tq.Solver([[_posture()]], solver="qpsolvers:nosuch"),
        ex.UnknownSolverError,
        ["nosuch", "installed", "quadprog"],
    ),
    (
        "solver_not_a_name",
        lambda r: tq.Solver([[_posture()]], solver=3),
        ex.UnknownSolverError,
        ["int"],
    ),
    # closed form asked for what it cannot do
    (
        "nullspace_with_constraints",
        lambda r: tq.solve(
            [[_posture()]], _panda_cfg(r), DT, method="nullspace", constraints=[_posture()]
        ),
        ex.UnsupportedError,
        ["nullspace", "lexicographic"],
    ),
    # contradictory hard constraints: both named
    (
        "two_panda_contacts",
        _two_panda_contacts,
        ex.InfeasibleError,
        ["hand_contact", "flange_contact", "soften"],
    ),
    (
        "two_talos_sole_contacts",
        _two_talos_sole_contacts,
        ex.InfeasibleError,
        ["left_sole_contact", "left_sole_slid"],
    ),
    (
        "contradiction_lexicographic_osqp",
        _linear_contradiction("lexicographic", "osqp"),
        ex.InfeasibleError,
        ["push_up", "push_down"],
    ),
    (
        "contradiction_weighted_proxqp",
        _linear_contradiction("weighted", "proxqp"),
        ex.InfeasibleError,
        ["push_up", "push_down"],
    ),
    # hard constraints against the robot's limits, named
    (
        "constraint_vs_limits_lexicographic",
        _hand_jump("lexicographic", "daqp"),
        ex.InfeasibleError,
        ["hand_jump (cannot hold within the limits)", "soften"],
    ),
    (
        "constraint_vs_limits_weighted_osqp",
        _hand_jump("weighted", "osqp"),
        ex.InfeasibleError,
        ["osqp", "hand_jump", "within the limits"],
    ),
    # limits given through the front door
    (
        "limit_not_a_limit",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, limits=["velocity"]),
        ex.LimitError,
        ["limits[0]", "'velocity'", "VelocityLimit()"],
    ),
    (
        "model_velocity_limit_zero",
        _zero_model_velocity_limit,
        ex.LimitError,
        ["panda_joint4", "> 0", "v_max"],
    ),
    (
        "velocity_limit_size_vs_nv",
        lambda r: tq.solve(
            [[_posture()]], _panda_cfg(r), DT, limits=[VelocityLimit(v_max=np.ones(3))]
        ),
        ex.LimitError,
        ["3 entries", "nv=7"],
    ),
    # backends that hit their iteration limit: SolverError naming backend and status
    (
        "osqp_iteration_limit",
        _iteration_limited("osqp", max_iter=2, polishing=False),
        ex.SolverError,
        ["osqp", "maximum iterations", "max_iter"],
    ),
    (
        "proxqp_iteration_limit",
        _iteration_limited("proxqp", max_iter=1),
        ex.SolverError,
        ["proxqp", "MAX_ITER"],
    ),
    (
        "daqp_iteration_limit",
        _iteration_limited("daqp", iter_limit=1),
        ex.SolverError,
        ["daqp", "iteration limit"],
    ),
    # traps a new user falls into: each gets the meaning asked for, or this error
    (
        "flat_list_stack",
        _flat_stack,
        ex.StackError,
        ["'hand'", "'posture'", "Stack([[hand, posture]])", "Stack([[hand], [posture]])"],
    ),
    (
        "flat_list_solve",
        _flat_solve,
        ex.StackError,
        ["ambiguous", "Stack.single", "Stack.one_per_level"],
    ),
    (
        "same_task_in_two_levels",
        _repeated_across_levels,
        ex.StackError,
        ["'posture'", "in level 1 and in level 3", "Remove the repeat"],
    ),
    (
        "same_task_twice_in_a_level",
        _repeated_in_level,
        ex.StackError,
        ["'posture'", "twice in level 1"],
    ),
    (
        "constraint_also_in_a_level",
        _constraint_also_in_a_level,
        ex.StackError,
        ["'posture'", "both a hard constraint and in level 2", "constraints=[...]"],
    ),
    (
        "constraint_given_twice",
        _constraint_given_twice,
        ex.StackError,
        ["'hold'", "twice in constraints"],
    ),
    (
        "gain_above_one",
        lambda r: tq.PostureTask(gain=2.0, name="rest"),
        ex.TaskDefinitionError,
        ["gain of 'rest'", "[0, 1]", "got 2"],
    ),
    (
        "gain_huge_by_set_gain",
        lambda r: tq.FrameTask("panda_hand").set_gain(1e6),
        ex.TaskDefinitionError,
        ["gain of 'frame:panda_hand'", "[0, 1]", "1e+06"],
    ),
    (
        "gain_huge_by_attribute",
        _gain_set_by_attribute,
        ex.TaskDefinitionError,
        ["gain of 'posture'", "[0, 1]"],
    ),
    (
        "com_box_gain_above_one",
        lambda r: tq.ComBoxTask(-np.ones(3), np.ones(3), gain=1.5),
        ex.TaskDefinitionError,
        ["gain of 'com_box'", "[0, 1]", "1.5"],
    ),
    (
        "posture_cost_passed_positionally",
        lambda r: tq.PostureTask(1e-3),
        ex.WrongTypeError,
        ["PostureTask", "0.001", "keyword-only", "cost=", "target="],
    ),
    (
        "com_cost_passed_positionally",
        lambda r: tq.ComTask(1.0),
        ex.WrongTypeError,
        ["ComTask", "keyword-only", "cost=", "target="],
    ),
    (
        "frame_costs_in_pink_order",
        lambda r: tq.FrameTask("panda_hand", 1.0, 0.5),
        ex.WrongTypeError,
        ["FrameTask", "keyword-only", "position_cost=", "orientation_cost="],
    ),
    (
        "frame_cost_where_the_target_goes",
        lambda r: tq.FrameTask("panda_hand", 1.0),
        ex.WrongTypeError,
        ["'panda_hand'", "pin.SE3", "position_cost=", "orientation_cost="],
    ),
    (
        "posture_target_of_wrong_size_at_solve",
        lambda r: tq.solve([[tq.PostureTask(target=[1e-3], name="rest")]], _panda_cfg(r), DT),
        ex.ConfigurationError,
        ["PostureTask 'rest'", "target", "nq=7", "PostureTask(target=q)"],
    ),
    (
        "method_is_a_solver_name",
        lambda r: tq.solve([[_posture()]], _panda_cfg(r), DT, "daqp"),
        ex.UnknownMethodError,
        ["'daqp'", "did you mean solver='daqp'?"],
    ),
    (
        "method_is_a_qpsolvers_name",
        lambda r: tq.Solver([[_posture()]], "quadprog"),
        ex.UnknownMethodError,
        ["did you mean solver='quadprog'?"],
    ),
    (
        "inequality_task_in_limits",
        _inequality_task_as_limit,
        ex.LimitError,
        ["limits[1]", "inequality task", "'band'", "constraints=[band]", "level"],
    ),
    (
        "equality_task_in_limits",
        _equality_task_as_limit,
        ex.LimitError,
        ["limits[0]", "'still'", "constraints="],
    ),
    (
        "configuration_limit_given_a_model",
        lambda r: ConfigurationLimit(r.panda.model),
        ex.LimitError,
        ["ConfigurationLimit", "model", "ConfigurationLimit(gain=0.5)"],
    ),
    (
        "velocity_limit_in_pink_order",
        lambda r: VelocityLimit(r.panda.model, np.ones(7)),
        ex.LimitError,
        ["VelocityLimit", "model", "v_max"],
    ),
    (
        "limit_message_prints_plain_numbers",
        lambda r: VelocityLimit(v_max=np.array([1.0, -1.0])),
        ex.LimitError,
        ["'v[1]' is -1,", "> 0"],
    ),
    (
        "pink_configuration_to_solve",
        _solve_at_pink_configuration,
        ex.WrongTypeError,
        ["pink.Configuration", "tq.Configuration(pink_configuration.model, pink_configuration.q)"],
    ),
    (
        "pink_configuration_as_robot",
        lambda r: tq.Configuration(_pink_configuration(r)),
        ex.WrongTypeError,
        ["pink.Configuration", "tq.Configuration(pink_configuration.model"],
    ),
    # backend settings: checked by name and kind when the solver is made, not at a solve
    (
        "daqp_max_iter",
        _daqp_with(max_iter=200),
        ex.BackendSettingError,
        ["'daqp'", "'max_iter'", "iter_limit", "primal_tol"],
    ),
    (
        "daqp_unknown_setting",
        _daqp_with(primal_tolerance=1e-9),
        ex.BackendSettingError,
        ["'daqp'", "'primal_tolerance'", "did you mean 'primal_tol'?"],
    ),
    (
        "daqp_setting_of_wrong_kind",
        _daqp_with(iter_limit=1e4),
        ex.BackendSettingError,
        ["'daqp'", "'iter_limit'", "an integer", "10000.0"],
    ),
    (
        "osqp_unknown_setting_at_construction",
        lambda r: tq.Solver([[_posture()]], solver="osqp", backend_options={"max_itr": 5}),
        ex.BackendSettingError,
        ["'osqp'", "'max_itr'", "did you mean 'max_iter'", "eps_abs"],
    ),
    (
        "osqp_setting_of_wrong_kind",
        lambda r: get_backend("osqp", eps_abs="tight"),
        ex.BackendSettingError,
        ["'osqp'", "'eps_abs'", "a real number", "'tight'"],
    ),
    (
        "osqp_value_out_of_range_at_construction",
        lambda r: tq.Solver([[_posture()]], solver="osqp", backend_options={"alpha": 5.0}),
        ex.BackendSettingError,
        ["'osqp'", "alpha must be strictly between 0 and 2", "alpha=5.0"],
    ),
    (
        "proxqp_setting_of_wrong_kind",
        lambda r: get_backend("proxqp", max_iter=2.5),
        ex.BackendSettingError,
        ["'proxqp'", "'max_iter'", "an integer"],
    ),
    (
        "kernel_unknown_setting",
        lambda r: get_backend("kernel", max_iter=3),
        ex.BackendSettingError,
        ["'kernel'", "'max_iter'", "max_iterations"],
    ),
    (
        "quadprog_takes_no_settings",
        lambda r: get_backend("quadprog", max_iter=3),
        ex.BackendSettingError,
        ["'qpsolvers:quadprog'", "'max_iter'"],
    ),
    (
        "qpsolvers_daqp_unknown_setting",
        lambda r: get_backend("qpsolvers:daqp", max_iter=3),
        ex.BackendSettingError,
        ["'qpsolvers:daqp'", "'max_iter'", "iter_limit"],
    ),
    (
        "nullspace_with_an_option",
        lambda r: tq.Solver([[_posture()]], method="nullspace", fast_path=False),
        ex.UnsupportedError,
        ["'nullspace'", "fast_path", "eps=", "damping="],
    ),
    (
        "nullspace_with_backend_options",
        lambda r: tq.Solver([[_posture()]], method="nullspace", backend_options={"x": 1}),
        ex.UnsupportedError,
        ["'nullspace'", "backend_options"],
    ),
    (
        "native_hierarchy_with_fast_path",
        lambda r: tq.Solver([[_posture()]], solver="daqp", native_hierarchy=True, fast_path=False),
        ex.UnsupportedError,
        ["native_hierarchy=True", "fast_path", "drop native_hierarchy=True"],
    ),
    (
        "native_hierarchy_with_soften",
        lambda r: tq.Solver(
            [[_posture()]], solver="daqp", native_hierarchy=True, on_infeasible="soften"
        ),
        ex.UnsupportedError,
        ["native_hierarchy=True", "on_infeasible"],
    ),
    (
        "native_hierarchy_with_damping",
        lambda r: tq.Solver([[_posture()]], solver="daqp", native_hierarchy=True, damping=1e-3),
        ex.UnsupportedError,
        ["native_hierarchy=True", "damping"],
    ),
    (
        "frame_cost_of_wrong_size",
        lambda r: tq.FrameTask("panda_hand", position_cost=[1.0, 2.0]),
        ex.ShapeError,
        ["position_cost", "'panda_hand'", "2 entries", "scalar or one per local axis (3)"],
    ),
    (
        "com_cost_of_wrong_size",
        lambda r: tq.ComTask(cost=[1.0, 2.0], name="balance"),
        ex.TaskDefinitionError,
        ["'balance'", "2 costs (its cost argument) for 3 rows"],
    ),
    (
        "native_hierarchy_with_backend_options",
        lambda r: tq.Solver(
            [[_posture()]],
            solver="daqp",
            native_hierarchy=True,
            backend_options={"iter_limit": 100},
        ),
        ex.UnsupportedError,
        ["native_hierarchy=True", "backend_options"],
    ),
]


@pytest.mark.parametrize(
    ("case", "expected", "fragments"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_input_gives_specific_error(robots, case, expected, fragments):
    with pytest.raises(Exception) as info:
        case(robots)
    err = info.value
    assert isinstance(err, ex.TaskqpError), f"{type(err).__name__} is not a TaskqpError: {err}"
    assert isinstance(err, expected), (
        f"expected {expected.__name__}, got {type(err).__name__}: {err}"
    )
    message = str(err)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} missing from: {message}"
    assert "np.float64" not in message, f"numpy reprs in: {message}"


def test_catalogue_is_large_enough():
    assert len(CASES) >= 30
    assert len({c[0] for c in CASES}) == len(CASES)


def test_iteration_limit_error_carries_backend_and_status():
    with pytest.raises(ex.SolverError) as info:
        _iteration_limited("osqp", max_iter=2, polishing=False)(None)
    assert not isinstance(info.value, ex.InfeasibleError)
    assert info.value.backend == "osqp"
    assert info.value.status and "iteration" in info.value.status


def test_iteration_limited_problem_is_solvable():
    """The iteration-limit cases fail because of the limit, not because the QP is bad."""
    kw = dict(method="weighted", fast_path=False)
    ref = tq.solve(_hard_qp_stack(), np.zeros(7), DT, solver="quadprog", **kw)
    for name in ("daqp", "proxqp", "osqp"):
        v = tq.solve(_hard_qp_stack(), np.zeros(7), DT, solver=name, **kw)
        assert np.allclose(v, ref, atol=1e-5), name
    # and the band really is active, so the backends had work to do
    band = _hard_qp_stack()[1][0].compute_bounds(tq.JointSpaceConfiguration(np.zeros(7)), DT)
    assert np.any(np.abs(band.A @ ref) > 0.01)


def test_infeasible_error_lists_the_conflicting_pair(robots):
    with pytest.raises(ex.InfeasibleError) as info:
        _two_panda_contacts(robots)
    assert any(
        "hand_contact" in item and "flange_contact" in item for item in info.value.conflicting
    )


def test_contradiction_can_be_softened(robots):
    # The documented escape hatch: demote the hard constraints to a top soft level.
    cfg = _panda_cfg(robots)
    hand = _held("panda_hand", cfg, "hand_contact")
    flange = _held("panda_link8", cfg, "flange_contact", shift=(0.01, 0.0, 0.0))
    v = tq.solve([[_posture()]], cfg, DT, constraints=[hand, flange], on_infeasible="soften")
    assert np.all(np.isfinite(v))
    # The softened contacts are solved in the least-squares sense: the hand moves
    # part of the way, less than the full 1 cm slide of the flange.
    rows_h = hand.compute_rows(cfg, DT)
    rows_f = flange.compute_rows(cfg, DT)
    A = np.vstack([rows_h.A, rows_f.A])
    b = np.concatenate([rows_h.b, rows_f.b])
    ls = np.linalg.lstsq(A, b, rcond=None)[0]
    assert np.linalg.norm(A @ v - b) == pytest.approx(np.linalg.norm(A @ ls - b), rel=1e-6)


@pytest.mark.parametrize("solver", ["daqp", "quadprog", "proxqp", "osqp"])
def test_contradiction_lexicographic_every_backend(solver):
    with pytest.raises(ex.InfeasibleError) as info:
        _linear_contradiction("lexicographic", solver)(None)
    assert "push_up vs push_down" in str(info.value)


def test_backend_options_reach_the_backend():
    """backend_options go to the backend by name: an iteration limit of 1 makes osqp refuse."""
    rng = np.random.default_rng(0)
    task = tq.LinearTask(rng.standard_normal((4, 6)), 5 * rng.standard_normal(4))
    stack = tq.Stack([[task, tq.DampingTask(0.1)]])
    limits = [tq.VelocityLimit(v_max=np.full(6, 0.2))]
    v = tq.solve(
        stack, np.zeros(6), 0.01, method="weighted", solver="osqp", limits=limits, fast_path=False
    )
    assert np.all(np.abs(v) <= 0.2 + 1e-6)
    with pytest.raises(tq.exceptions.SolverError, match="osqp"):
        tq.solve(
            stack,
            np.zeros(6),
            0.01,
            method="weighted",
            solver="osqp",
            limits=limits,
            fast_path=False,
            backend_options={"max_iter": 1},
        )
    with pytest.raises(tq.exceptions.UnknownSolverError, match="no_such_setting"):
        tq.solve(
            stack,
            np.zeros(6),
            0.01,
            method="weighted",
            solver="proxqp",
            limits=limits,
            fast_path=False,
            backend_options={"no_such_setting": 1},
        )


def test_wrong_types_are_taskqp_errors():
    with pytest.raises(tq.exceptions.WrongTypeError, match="from_example"):
        tq.Robot("panda")
    with pytest.raises(tq.exceptions.WrongTypeError, match="Robot"):
        tq.Configuration("panda")
    with pytest.raises(tq.exceptions.TaskDefinitionError, match="row 1"):
        tq.LinearInequalityTask(np.eye(2), lower=[0.0, 1.0], upper=[1.0, 0.0])
