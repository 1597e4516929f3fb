"""Scenarios: a robot, a task stack, limits and targets that move over time.

A scenario file is a Python file that defines ``build() -> taskqp.Scenario``.
The ``taskqp`` command, the tests, the docs and the benchmarks all run
scenarios through :func:`run_scenario`, which steps the control loop and
records, per step, the configuration, the velocity, every task's error, the
margins to the joint limits, the solver failures and the time spent solving.

The loop at step k (time ``t_k = k·dt``):

1. ``scenario.update(t_k, cfg)`` moves the targets;
2. the formulation computes ``v_k`` at ``q_k`` (timed);
3. ``q_{k+1} = q_k ⊕ v_k dt``;
4. ``scenario.update(t_{k+1}, cfg)``, then errors, metrics and margins are
   measured at ``q_{k+1}``: a task with feed-forward aims at where its target
   is when the step ends, so that is what its error is measured against.

``update`` must therefore set targets as functions of ``t`` (calling it twice
with the same ``t`` changes nothing).

The package's modules do one job each: ``model`` (what a scenario declares,
and :func:`load_scenario`), ``loading`` (finding files and built-in names),
``probes`` (what is measured of each task type), ``run`` (the loop),
``result`` (what a run recorded), ``recording`` (a run saved to and read from
a file), ``helpers`` (pieces that scenario files share) and ``builtin`` (the
scenarios shipped with taskqp).
"""

from .loading import (
    BUILTIN_PACKAGE,
    DEFAULT_SCENARIO,
    build_parameters,
    builtin_scenarios,
)
from .model import (
    CLOSED_FORM_METHODS,
    CLOSED_FORM_OPTIONS,
    Metric,
    Scenario,
    UnusedOptionsWarning,
    load_scenario,
)
from .probes import Channel, Measurement, task_measurements
from .result import JointLimits, RunResult
from .run import run_scenario

__all__ = [
    "BUILTIN_PACKAGE",
    "CLOSED_FORM_METHODS",
    "CLOSED_FORM_OPTIONS",
    "DEFAULT_SCENARIO",
    "Channel",
    "JointLimits",
    "Measurement",
    "Metric",
    "RunResult",
    "Scenario",
    "UnusedOptionsWarning",
    "build_parameters",
    "builtin_scenarios",
    "load_scenario",
    "run_scenario",
    "task_measurements",
]
