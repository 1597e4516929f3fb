"""Input checks shared by robots, tasks, limits and formulations."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import numpy as np

from .exceptions import InvalidInputError, NonFiniteError, ShapeError, WrongTypeError

_F = TypeVar("_F", bound=Callable[..., Any])

_FLOAT = np.dtype(float)


def all_finite(arr: np.ndarray) -> bool:
    """True if every entry is finite (one reduction instead of an elementwise mask on the
    hot path).

    A sum, or a vector's sum of squares, is finite iff every entry is, barring overflow,
    which the exact (slower) test then settles. For a float vector the sum of squares
    (one BLAS dot) is the cheaper of the two.
    """
    if arr.ndim == 1 and arr.dtype == _FLOAT:
        total = float(arr.dot(arr))
    else:
        total = float(np.add.reduce(arr, axis=None)) if arr.size else 0.0
    return math.isfinite(total) or bool(np.isfinite(arr).all())


def first_crossed(lower: np.ndarray, upper: np.ndarray) -> int | None:
    """Index of the first entry whose lower side is above its upper side, or None.

    The one test behind every "lower > upper" message (limits, inequality tasks,
    boxes): each caller words its own error, naming its own rows. NaN compares
    false, so NaN bounds are not reported here (the callers check them first).
    """
    crossed = np.flatnonzero(np.asarray(lower) > np.asarray(upper))
    return int(crossed[0]) if crossed.size else None


def plain(value: Any, digits: int = 6) -> str:
    """``value`` for a message: numbers as ``-1`` or ``0.25``, not ``np.float64(-1.0)``."""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.{digits}g}"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
        return np.array2string(value, precision=digits, separator=", ", threshold=12)
    return repr(value)


def keyword_only(positional: int, pink: str, spelling: str) -> Callable[[_F], _F]:
    """Refuse positional arguments past the first ``positional`` of an ``__init__``, saying why.

    For constructors whose argument order differs from Pink's (``pink``), so that
    a Pink habit such as ``PostureTask(1e-3)`` fails at once with the keyword
    ``spelling`` instead of silently meaning something else.
    """

    def decorate(init: _F) -> _F:
        @functools.wraps(init)
        def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
            if len(args) > positional:
                cls = type(self).__name__
                given = ", ".join(plain(a) for a in args[positional:])
                raise WrongTypeError(
                    f"{cls} got positional argument(s) {given}; its arguments "
                    f"{f'after the first {positional} ' if positional else ''}are keyword-only "
                    "because "
                    f"their order differs from Pink's {pink}. Write {spelling}"
                )
            return init(self, *args, **kwargs)

        return wrapper  # type: ignore[return-value]

    return decorate


def as_list(value: Any) -> list[Any]:
    """``limits=`` / ``constraints=`` as a list: None is empty, one object is one item.

    A limit or a task is never a sequence, so ``limits=VelocityLimit()`` can only mean
    the one-element list (Pink and mink fail on it with a bare ``TypeError``); a string
    counts as one (wrong) object, which the caller's own check then names.
    """
    if value is None:
        return []
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        return [value]
    return list(value)


def as_float_array(x: Any) -> np.ndarray:
    """``x`` as a float64 array; an array that already is one is returned as is (no copy)."""
    if type(x) is np.ndarray and x.dtype == _FLOAT:
        return x
    return np.asarray(x, dtype=float)


def as_finite_vector(
    value: Any, name: str, size: int | None = None, copy: bool = True
) -> np.ndarray:
    """Return ``value`` as a 1-D float array (a copy), checking its size and finiteness.

    ``copy=False``: a float vector that passes is returned itself, for a caller that
    only reads it.
    """
    # The control loop's own vectors skip the generic conversion (same checks).
    if (
        type(value) is np.ndarray
        and value.ndim == 1
        and value.dtype == _FLOAT
        and (size is None or value.size == size)
        and all_finite(value)
    ):
        return value.copy() if copy else value
    try:
        arr = np.array(value, dtype=float).reshape(-1) if np.ndim(value) <= 1 else None
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name} must be a vector of numbers, got {_describe(value)}"
        ) from exc
    if arr is None:
        raise ShapeError(f"{name} must be a 1-D vector, got an array of shape {np.shape(value)}")
    if size is not None and arr.size != size:
        raise ShapeError(f"{name} must have {size} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr))
        raise NonFiniteError(f"{name} holds NaN or inf at index {bad.tolist()}; pass finite values")
    return arr


def _describe(value: Any) -> str:
    """A short description of a value that is not a vector (its repr, or its type if long)."""
    kind = type(value)
    text = repr(value)
    return text if len(text) <= 80 else f"a {kind.__name__}"


def as_finite_matrix(
    value: Any, name: str, cols: int | None = None, rows: int | None = None
) -> np.ndarray:
    """Return ``value`` as a 2-D float array, checking its shape and finiteness."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a matrix of numbers") from exc
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2:
        raise ShapeError(f"{name} must be a 2-D matrix, got shape {arr.shape}")
    if cols is not None and arr.shape[1] != cols:
        raise ShapeError(f"{name} must have {cols} columns (nv), got shape {arr.shape}")
    if rows is not None and arr.shape[0] != rows:
        raise ShapeError(f"{name} must have {rows} rows, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} holds NaN or inf; pass finite values")
    return arr


def check_dt(dt: Any) -> float:
    """Check a control period (s): finite and strictly positive."""
    try:
        value = float(dt)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"dt must be a number of seconds, got {dt!r}") from exc
    if not 0.0 < value < math.inf:  # False for NaN too; math, not numpy: once per step
        raise InvalidInputError(
            f"dt must be a positive, finite number of seconds, got {plain(dt)}; "
            "pass the control period, e.g. dt=0.005"
        )
    return value


def check_gain(value: Any, owner: str, what: str = "of the error removed per step") -> float:
    """A feedback gain: a finite number in [0, 1], the fraction ``what`` (1 = all of it)."""
    try:
        gain = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"gain of {owner!r} must be a number, got {value!r}") from exc
    if not (math.isfinite(gain) and 0.0 <= gain <= 1.0):
        from .exceptions import TaskDefinitionError

        raise TaskDefinitionError(
            f"gain of {owner!r} must be in [0, 1] (the fraction {what}; 1 removes it in "
            f"one step, more overshoots), got {plain(value)}; for a faster response use "
            "gain=1 or a shorter dt"
        )
    return gain


def check_nonnegative(value: Any, name: str, owner: str = "") -> float | np.ndarray:
    """Check a scalar or vector of costs/gains: finite and >= 0. Returns float or array."""
    where = f" of {owner}" if owner else ""
    arr = np.array(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        from .exceptions import TaskDefinitionError

        raise TaskDefinitionError(f"{name}{where} must be finite, got {plain(value)}")
    if np.any(arr < 0.0):
        from .exceptions import TaskDefinitionError

        raise TaskDefinitionError(
            f"{name}{where} must be >= 0, got {plain(value)}; use 0 to switch a term off"
        )
    if arr.ndim == 0:
        return float(arr)
    # Read-only: the value is our own copy, and per-step caches key on its identity
    # (change it through the owner's setter, e.g. Task.set_cost).
    arr = arr.reshape(-1)
    arr.setflags(write=False)
    return arr
