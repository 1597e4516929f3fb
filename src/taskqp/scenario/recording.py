"""Save a run to ``.npz`` and load it back (numpy arrays + a JSON header, no pickle).

The file holds every array of a :class:`~taskqp.scenario.RunResult` and, in
``header``, the scenario name and source, method, solver, dt, channel and
metric descriptions, joint names and failures, so that :func:`load_recording`
rebuilds an equal result and the viewer can rebuild the robot.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..exceptions import ScenarioError
from .probes import Channel
from .result import JointLimits, RunResult

#: Bumped when the layout changes; older files are refused with a clear message.
FORMAT_VERSION = 1

_ARRAYS = (
    "t",
    "q",
    "v",
    "errors",
    "metric_values",
    "position_margin",
    "velocity_margin",
    "solve_time_us",
)


def save_recording(result: RunResult, path: str | Path) -> Path:
    """Write ``result`` to ``path`` (``.npz``) and return the path."""
    lim = result.joint_limits
    header = {
        "format": "taskqp-recording",
        "version": FORMAT_VERSION,
        "scenario": result.scenario,
        "source": result.source,
        "method": result.method,
        "solver": result.solver,
        "dt": result.dt,
        "robot": result.robot,
        "channels": [asdict(c) for c in result.channels],
        "metric_names": result.metric_names,
        "metric_units": result.metric_units,
        "metric_tolerances": result.metric_tolerances,
        "metric_worst": result.metric_worst,
        "metric_floors": result.metric_floors,
        "limit_tolerance": result.limit_tolerance,
        "constraint_tolerance": result.constraint_tolerance,
        "joint_names": lim.names,
        "failures": [[int(k), str(m)] for k, m in result.failures],
        "limits_enforced": result.limits_enforced,
        "active": result.active,
    }
    path = Path(path)
    np.savez_compressed(
        path,
        header=np.array(json.dumps(header)),
        **{name: getattr(result, name) for name in _ARRAYS},
        joint_idx_q=lim.idx_q,
        joint_idx_v=lim.idx_v,
        joint_q_lower=lim.q_lower,
        joint_q_upper=lim.q_upper,
        joint_v_max=lim.v_max,
    )
    return path


def load_recording(path: str | Path) -> RunResult:
    """Read a file written by :func:`save_recording`.

    Raises:
        ScenarioError: the file is missing or is not a taskqp recording.
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"recording {str(path)!r} does not exist; make one with --record")
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(str(data["header"]))
            arrays = {name: np.array(data[name]) for name in _ARRAYS}
            lim = JointLimits(
                list(header["joint_names"]),
                np.array(data["joint_idx_q"]),
                np.array(data["joint_idx_v"]),
                np.array(data["joint_q_lower"]),
                np.array(data["joint_q_upper"]),
                np.array(data["joint_v_max"]),
            )
    except (KeyError, ValueError, OSError) as exc:
        raise ScenarioError(
            f"{str(path)!r} is not a taskqp recording ({type(exc).__name__}: {exc})"
        ) from exc
    if header.get("format") != "taskqp-recording" or header.get("version") != FORMAT_VERSION:
        raise ScenarioError(
            f"{str(path)!r} is a recording of format {header.get('version')!r}; "
            f"this taskqp reads version {FORMAT_VERSION}: record it again"
        )
    return RunResult(
        scenario=header["scenario"],
        method=header["method"],
        solver=header["solver"],
        dt=float(header["dt"]),
        robot=header["robot"],
        source=header["source"],
        channels=[Channel(**c) for c in header["channels"]],
        metric_names=list(header["metric_names"]),
        metric_units=list(header["metric_units"]),
        metric_tolerances=list(header["metric_tolerances"]),
        metric_worst=list(header["metric_worst"]),
        metric_floors=list(header.get("metric_floors", [None] * len(header["metric_names"]))),
        joint_limits=lim,
        failures=[(int(k), str(m)) for k, m in header["failures"]],
        limits_enforced=bool(header["limits_enforced"]),
        active=[list(a) for a in header.get("active", [])],
        limit_tolerance=float(header.get("limit_tolerance", 0.0)),
        constraint_tolerance=header.get("constraint_tolerance"),
        **arrays,  # type: ignore[arg-type]
    )
