"""Timing harness: runners for Pink and taskqp, timed loops, checks and cross-checks.

placo's and mink's runners (``compare_placo.py``, ``compare_mink.py``) plug into
the same loops: they keep their own joint layout and convert, untimed, through
:meth:`Runner.q` and :meth:`Runner.pin_velocity`; :func:`cross_check_other`
compares them with taskqp weighted.

Every runner steps one library through a :class:`~problems.Problem` from its
initial posture: set the targets for time ``t`` (untimed), then solve and
integrate (timed, one ``perf_counter_ns`` pair per step). After each step the
harness checks, untimed, that ``q`` and ``v`` respect the hard limits and
measures the tracking error of the moving target.

Cross-checks run in a separate untimed pass (:func:`cross_check`), so the
extra solves never disturb the timed runs' caches.

The pieces live in their own modules: :mod:`runners` (the contenders),
:mod:`timing` (timed runs in child processes with a budget), :mod:`summary`
(pooled statistics), :mod:`split` (where a step's time goes) and
:mod:`crosschecks` (agreement with references). This module gathers them under
the one name the benchmark scripts use (``harness.X``).
"""

from __future__ import annotations

import logging

from crosschecks import CrossCheck, cross_check, cross_check_other
from runners import (
    PINK_SOLVERS_PREFERRED,
    TASKQP_SOLVERS_PREFERRED,
    NumpyPinvRunner,
    PinkRunner,
    Runner,
    TaskqpRunner,
    import_everything,
    pink_solvers,
    taskqp_methods,
    taskqp_solvers,
)
from split import measure_split, shim_qpsolvers
from summary import RunRecord, Summary, summarise
from timing import (
    Q_TOL,
    RUN_BUDGET_S,
    V_RTOL,
    LimitChecker,
    Tracker,
    alternate,
    guarded_run,
    isolated,
    timed_run,
)

from taskqp.backends._quiet import c_stdout_silenced as c_stdout_to_devnull

logging.getLogger().setLevel(logging.ERROR)  # Pink logs a warning per out-of-limit joint

__all__ = [
    "PINK_SOLVERS_PREFERRED",
    "Q_TOL",
    "RUN_BUDGET_S",
    "TASKQP_SOLVERS_PREFERRED",
    "V_RTOL",
    "CrossCheck",
    "LimitChecker",
    "NumpyPinvRunner",
    "PinkRunner",
    "RunRecord",
    "Runner",
    "Summary",
    "TaskqpRunner",
    "Tracker",
    "alternate",
    "c_stdout_to_devnull",
    "cross_check",
    "cross_check_other",
    "guarded_run",
    "import_everything",
    "isolated",
    "measure_split",
    "pink_solvers",
    "shim_qpsolvers",
    "summarise",
    "taskqp_methods",
    "taskqp_solvers",
    "timed_run",
]
