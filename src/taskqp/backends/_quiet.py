"""Silence a C library's own prints to the process's standard output.

OSQP 1.x prints "Polishing not needed ..." from C even with ``verbose=False``;
in a control loop at 1 kHz that floods the terminal. The file descriptor is
redirected to the null device around the call (two ``dup2`` system calls,
a few µs against OSQP's own hundreds).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def c_stdout_silenced() -> Iterator[None]:
    """Send file descriptor 1 to the null device for the duration of the block."""
    try:
        fd = sys.__stdout__.fileno() if sys.__stdout__ is not None else 1
    except (AttributeError, OSError, ValueError):  # no real stdout (embedded, notebooks)
        yield
        return
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


@contextlib.contextmanager
def c_stdout_captured(lines: list[str]) -> Iterator[None]:
    """Collect what a C extension prints during the block into ``lines``.

    Both routes are caught: file descriptor 1 (C's ``printf``) and Python's
    ``sys.stdout`` (extensions such as OSQP's print through ``PySys_WriteStdout``).
    """
    import io
    import tempfile

    python_side = io.StringIO()
    try:
        fd = sys.__stdout__.fileno() if sys.__stdout__ is not None else 1
    except (AttributeError, OSError, ValueError):
        fd = -1
    if fd < 0:
        with contextlib.redirect_stdout(python_side):
            yield
        lines.extend(python_side.getvalue().splitlines())
        return
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    saved = os.dup(fd)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        try:
            os.dup2(sink.fileno(), fd)
            with contextlib.redirect_stdout(python_side):
                yield
        finally:
            _flush_c_stdio()  # printf output still buffered would land after the restore
            os.dup2(saved, fd)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode(errors="replace").splitlines())
            lines.extend(python_side.getvalue().splitlines())


def _flush_c_stdio() -> None:
    """``fflush(NULL)`` in the C library: empty every C stdio buffer now."""
    import ctypes

    with contextlib.suppress(Exception):
        ctypes.CDLL(None).fflush(None)
