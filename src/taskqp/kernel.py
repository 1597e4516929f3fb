"""The compiled kernel (``taskqp._kernel``): whether this install has it.

The kernel is built by ``pip install .`` (scikit-build-core, CMake, a C++17
compiler). A source tree used without installing, or an install whose build
was skipped, has no kernel: then ``solver=None`` falls back to the Python
cascade on DAQP with a :class:`KernelMissingWarning`, and ``solver="kernel"``
raises :class:`~taskqp.exceptions.UnsupportedError` saying how to build it.
"""

from __future__ import annotations

import warnings
from types import ModuleType

from .exceptions import UnsupportedError

try:
    from . import _kernel as _extension  # type: ignore[attr-defined]  # compiled, no stub
except ImportError as _exc:  # pragma: no cover - depends on how taskqp was installed
    _extension = None
    _REASON = str(_exc)
else:
    _REASON = ""

#: Name of the compiled path in ``solver=`` and in reports.
NAME = "kernel"


class KernelMissingWarning(RuntimeWarning):
    """taskqp runs without its compiled kernel (slower, same results)."""


def available() -> bool:
    """True if the compiled kernel is importable."""
    return _extension is not None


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
