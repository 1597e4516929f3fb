"""The compiled kernel (``taskqp._kernel``): whether this install has it.

The kernel is built by ``pip install .`` (scikit-build-core, CMake, a C++17
compiler). A source tree used without installing, or an install whose build
was skipped, has no kernel: then ``solver=None`` falls back to the Python
cascade on DAQP with a :class:`KernelMissingWarning`, and ``solver="kernel"``
raises :class:`~taskqp.exceptions.UnsupportedError` saying how to build it.
"""

from __future__ import annotations

import warnings
from importlib.util import find_spec
from types import ModuleType

from ..exceptions import UnsupportedError


def import_failure(module: str, exc: ImportError) -> str:
    """Why a compiled module did not import: absent from this install, or present but broken.

    Args:
        module: Its full name (``"taskqp._kernel"``).
        exc: The ImportError its import raised.
    """
    try:
        present = find_spec(module) is not None
    except (ImportError, ValueError):  # pragma: no cover - a broken package layout
        present = False
    if not present:
        return f"not built ({module} is not in this install)"
    return f"built, but it does not load ({exc})"


#: Why the compiled kernel is not in use (``""`` when it is); :func:`reason` says the same.
REASON: str

try:
    from .. import _kernel as _extension  # type: ignore[attr-defined]  # compiled, no stub
except ImportError as _exc:  # pragma: no cover - depends on how taskqp was installed
    _extension = None
    _REASON = str(_exc)
    REASON = import_failure("taskqp._kernel", _exc)
else:
    _REASON = ""
    REASON = ""

#: Name of the compiled path in ``solver=`` and in reports.
NAME = "kernel"


class KernelMissingWarning(RuntimeWarning):
    """taskqp runs without its compiled kernel (slower, same results)."""


def available() -> bool:
    """True if the compiled kernel is importable."""
    return _extension is not None


def reason() -> str:
    """Why the compiled kernel is not in use, in words; ``""`` when it is."""
    return "" if available() else REASON or "disabled in this process"


def module() -> ModuleType:
    """The compiled module; raises a clear error when it was not built."""
    if _extension is None:
        raise UnsupportedError(
            f"taskqp's compiled kernel is not built here ({_REASON}). Install taskqp with "
            "`python -m pip install .` (it needs a C++17 compiler such as g++), or choose "
            "a Python backend: solver='daqp'"
        )
    return _extension


_warned = False


def warn_missing() -> None:
    """Say once per process that the default path runs without the kernel."""
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(
            f"taskqp's compiled kernel is not built ({_REASON}); solving with the Python "
            "cascade on DAQP instead (same results, slower). Reinstall with "
            "`python -m pip install .` and a C++17 compiler to build it",
            KernelMissingWarning,
            stacklevel=3,
        )
