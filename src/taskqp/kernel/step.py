"""The one-call step (``taskqp._step``): whether this install can use it.

The module links Pinocchio's C++ library (the ``libpinocchio`` wheel that ``pin``
loads) and runs a whole control step in one call: the kinematics on its own copy
of the model, the rows of the built-in tasks, the limits' velocity box and the
cascade or weighted QP (``cpp/step/``; :mod:`taskqp.problem.step_plan` drives it).

A C++ library is bound to the exact Pinocchio it was compiled against: the model
crosses as Pinocchio's own serialization, whose format may change between
versions, and the library's types are laid out per version. So the module
records the version it was built with (``PINOCCHIO_VERSION``), and it is used only
when the ``pin`` imported here is that version. Otherwise (or when it does not
load) taskqp steps as before, the kernel called from Python with the same results;
:data:`REASON` says why, and a :class:`StepUnavailableWarning` says it once per
process, at the first solve that would have used it.
"""

from __future__ import annotations

import os
import tempfile
import warnings
import weakref
from functools import partial
from importlib import import_module
from types import ModuleType
from typing import Any

import pinocchio

from . import import_failure


class StepUnavailableWarning(RuntimeWarning):
    """The one-call step cannot be used (a Pinocchio mismatch, or it does not load)."""


def mismatch(built: str, runtime: str) -> str:
    """Why a module built against Pinocchio ``built`` is refused beside ``runtime`` (or "")."""
    if built == runtime:
        return ""
    return (
        f"built against Pinocchio {built}, but pin {runtime} is installed; reinstall taskqp "
        "(`python -m pip install .`) to rebuild it against this pin"
    )


def _load() -> tuple[ModuleType | None, str, str]:
    """(module or None, why not, the Pinocchio it was built against)."""
    try:
        module = import_module(".._step", __package__)  # compiled, no stub
    except ImportError as exc:  # pragma: no cover - depends on how taskqp was installed
        return None, import_failure("taskqp._step", exc), ""
    built = str(module.PINOCCHIO_VERSION)
    why = mismatch(built, str(pinocchio.__version__))
    return (None if why else module), why, built


_loaded = _load()
_extension: ModuleType | None = _loaded[0]
#: Why the one-call step is not in use (``""`` when it is); :func:`reason` says the same.
REASON: str = _loaded[1]
#: Pinocchio version the module was built against (``""`` when it did not import).
BUILT_WITH_PINOCCHIO: str = _loaded[2]

_warned = False


def available() -> bool:
    """True if the one-call step can be used with the installed pin."""
    return _extension is not None


def reason() -> str:
    """Why the one-call step is not in use, in words; ``""`` when it is."""
    return "" if available() else REASON or "disabled in this process"


def module() -> ModuleType:
    """The compiled module (check :func:`available` first)."""
    if _extension is None:
        raise RuntimeError(f"taskqp's one-call step is unavailable: {reason()}")
    return _extension


def warn_unavailable() -> None:
    """Say once per process that steps run without the one-call step, and why."""
    global _warned
    if _warned or available():
        return
    _warned = True
    warnings.warn(
        f"taskqp's one-call step is not in use ({reason()}); each step calls the kernel "
        "from Python instead (same results, slower)",
        StepUnavailableWarning,
        stacklevel=4,
    )


def copies(model: Any) -> bool:
    """True if the step module can work on a copy of ``model`` (see :func:`robot_of`).

    False for a model with Pinocchio mimic joints (``nvExtended > nv``): the copy goes
    through Pinocchio's serialization, which (4.1) restores a ``JointModelMimic`` whose
    kinematics crash, so such a model stays with Python's kinematics.
    """
    return int(getattr(model, "nvExtended", model.nv)) == int(model.nv)


def robot_of(model: Any) -> Any:
    """The step module's copy of ``model`` (a ``pin.Model``), made once per model object.

    Kept on a side table keyed by the model object, for as long as the model lives:
    every solver of the same robot shares the copy (each step has its own data). A
    model edited after its first solve is not seen by the copy; make a new model.
    """
    key = id(model)
    entry = _ROBOTS.get(key)
    if entry is not None and entry[0]() is model:
        return entry[1]
    robot = copy_model(model)
    _ROBOTS[key] = (weakref.ref(model, partial(_forget, key)), robot)
    return robot


def copy_model(model: Any, binary: bool = False) -> Any:
    """A new step-module copy of ``model``: Pinocchio's text serialization, or its binary
    one through a temporary file (``binary``, or when the text does not read back:
    Pinocchio 3's text archives cannot read an infinite limit back)."""
    if not binary:
        try:
            return module().Robot(model.saveToString())
        except RuntimeError:  # "input stream error"
            pass
    with tempfile.TemporaryDirectory(prefix="taskqp-model-") as folder:
        path = os.path.join(folder, "model.bin")
        model.saveToBinary(path)
        return module().Robot(path, binary_file=True)


def _forget(key: int, _ref: Any) -> None:
    _ROBOTS.pop(key, None)


#: id(model) -> (a weak reference to the model, the step module's copy of it).
_ROBOTS: dict[int, tuple[Any, Any]] = {}
