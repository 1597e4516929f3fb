"""What a benchmark ran on: the machine, the versions, and which taskqp step ran.

:func:`taskqp_path` reads :mod:`taskqp.kernel` defensively (``available()``,
``reason()``, ``REASON`` and whatever says whether the one-call compiled step is in
use), so the same harness reports before and after that step lands.
"""

from __future__ import annotations

import datetime as _dt
import importlib
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

#: Distributions whose versions matter for the timings.
DISTRIBUTIONS = (
    "numpy",
    "pin",
    "libpinocchio",
    "pin-pink",
    "qpsolvers",
    "daqp",
    "proxsuite",
    "osqp",
    "quadprog",
    "placo",
    "mink",
    "mujoco",
    "pytracik",
)

#: Where the one-call step's status may live: modules, then attributes of taskqp.kernel.
_STEP_MODULES = ("taskqp.kernel.step", "taskqp.kernel.one_call", "taskqp.kernel.pinocchio")
_STEP_FUNCTIONS = ("one_call_available", "step_available", "compiled_step_available")
_STEP_REASONS = ("one_call_reason", "step_reason", "compiled_step_reason")
_BUILT_WITH_PIN = ("BUILT_WITH_PIN", "BUILT_WITH_PINOCCHIO", "PINOCCHIO_VERSION", "PIN_VERSION")


def version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


#: What the timed code is built from: the library, the kernel and the build.
SOURCE_PATHS = ("src", "cpp", "CMakeLists.txt", "pyproject.toml", "build_support")


def _git(*args: str) -> str:
    try:
        return subprocess.run(
            ["git", *args], capture_output=True, text=True, check=False, cwd=Path(__file__).parent
        ).stdout.strip()
    except OSError:
        return ""


def _commit() -> str:
    """The last commit of taskqp's source (not of the benchmarks), ``+changes`` if edited since."""
    commit = os.environ.get("TASKQP_COMMIT", "")  # set when benchmarking a snapshot
    if commit:
        return commit
    root = _git("rev-parse", "--show-toplevel")
    if not root:
        return ""
    paths = [str(Path(root) / p) for p in SOURCE_PATHS]
    commit = _git("log", "-1", "--format=%h", "--", *paths)
    if _git("status", "--porcelain", "--", *paths):
        commit += "+changes"
    return commit


def machine() -> dict:
    """CPU, core count, load, date, commit and the versions that matter for the timings."""
    out = {
        "date_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": _cpu(),
        "nproc": os.cpu_count(),
        "load_avg": os.getloadavg(),
        "python": platform.python_version(),
    }
    out.update({dist: version(dist) for dist in DISTRIBUTIONS})
    out["taskqp_commit"] = _commit()
    return out


def _call(obj: object, name: str) -> object:
    fn = getattr(obj, name, None)
    if fn is None:
        return None
    try:
        return fn() if callable(fn) else fn
    except Exception as exc:  # a status probe must not stop the benchmark; say what it raised
        return f"{type(exc).__name__}: {exc}"


def _one_call_step(kernel: object) -> dict:
    """Whether this install has the one-call compiled step, is using it, and why not."""
    for name in _STEP_MODULES:
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        in_use = _call(module, "available")
        return {
            "found": f"{name}.available()" if in_use is not None else name,
            "in_use": in_use is True,
            "reason": _call(module, "reason") or getattr(module, "REASON", "") or "",
        }
    for fn, why in zip(_STEP_FUNCTIONS, _STEP_REASONS, strict=True):
        in_use = _call(kernel, fn)
        if in_use is not None:
            return {
                "found": f"taskqp.kernel.{fn}()",
                "in_use": in_use is True,
                "reason": _call(kernel, why) or "",
            }
    try:
        from taskqp.kernel import status

        for path in status.compiled_paths():
            # Today's two paths are "step" (the kernel) and "collision scene"; any other
            # that names a step is the one-call step, whatever its exact label.
            label = path.label.lower()
            if label not in ("step", "collision scene") and "step" in label:
                return {
                    "found": f"taskqp.kernel.status: {path.label}",
                    "in_use": bool(path.in_use),
                    "reason": path.reason,
                }
    except ImportError:
        pass
    return {"found": None, "in_use": False, "reason": "not in this install"}


def taskqp_path() -> dict:
    """Which step ``solver=None`` runs: the one-call compiled step, today's kernel, or Python.

    Returns ``path`` (words), ``pin`` (the runtime Pinocchio), the kernel's
    ``available()`` / ``reason()`` / ``REASON``, the one-call step's status, the
    Pinocchio the kernel was built against when it says, and every compiled path
    that :mod:`taskqp.kernel.status` lists.
    """
    import pinocchio

    from taskqp import kernel

    out: dict = {
        "pin": pinocchio.__version__,
        "kernel_available": bool(kernel.available()),
        "kernel_reason": _call(kernel, "reason") or "",
        "kernel_REASON": getattr(kernel, "REASON", None),
        "one_call_step": _one_call_step(kernel),
        "kernel_built_with_pin": next(
            (str(v) for v in (_call(kernel, n) for n in _BUILT_WITH_PIN) if v), None
        ),
    }
    try:
        from taskqp.kernel import status

        out["compiled_paths"] = [status.describe(p) for p in status.compiled_paths()]
    except (ImportError, AttributeError):
        out["compiled_paths"] = []
    if not out["kernel_available"]:
        out["path"] = "pure Python"
        out["note"] = f"no compiled kernel: {out['kernel_reason']}"
    elif out["one_call_step"]["in_use"]:
        out["path"] = "the one-call compiled step"
        out["note"] = ""
    else:
        out["path"] = "the compiled kernel with the step in Python around it"
        why = out["one_call_step"]["reason"]
        out["note"] = f"one-call step: {why}" if why else ""
    if out["kernel_built_with_pin"] and out["kernel_built_with_pin"] != out["pin"]:
        out["note"] = (out["note"] + "; " if out["note"] else "") + (
            f"kernel built against pin {out['kernel_built_with_pin']}"
        )
    return out
