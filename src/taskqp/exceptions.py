"""Errors raised by taskqp on purpose.

Every error derives from :class:`TaskqpError`, so a control loop can catch one
class. Each subclass also derives from the closest built-in (``ValueError``,
``KeyError``, ``RuntimeError``) so generic handlers keep working. Messages name
the offending frame, joint, task, level or backend and say what to do.
"""

from __future__ import annotations


class TaskqpError(Exception):
    """Base class of every error taskqp raises on purpose."""


class InvalidInputError(TaskqpError, ValueError):
    """An argument has the wrong shape, a non-finite value or an illegal value."""


class WrongTypeError(InvalidInputError, TypeError):
    """An argument is of the wrong kind (e.g. a string where a ``pin.Model`` is expected)."""


class WrongAttributeError(TaskqpError, AttributeError):
    """Another library's attribute name (e.g. Pink's ``transform_target_to_world``) was
    read or set on a taskqp object; the message gives taskqp's spelling."""


class ShapeError(InvalidInputError):
    """An array does not have the size the model or the task needs."""


class NonFiniteError(InvalidInputError):
    """An array holds NaN or infinity."""


class ConfigurationError(InvalidInputError):
    """A configuration vector is invalid for the model (size, finiteness, quaternion norm)."""


class FrameNotFoundError(TaskqpError, KeyError):
    """A frame name is not in the model; the message lists the nearest names."""

    def __str__(self) -> str:  # KeyError would print the repr of the message
        return str(self.args[0]) if self.args else ""


class JointNotFoundError(TaskqpError, KeyError):
    """A joint name is not in the model; the message lists the nearest names."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class RobotNotFoundError(TaskqpError, KeyError):
    """An example-robot-data name is unknown or its files are not installed."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class TaskDefinitionError(InvalidInputError):
    """A task or cost is ill-defined (negative cost or gain, rows that do not match nv...)."""


class StackError(InvalidInputError):
    """A stack is empty, has an empty level, or holds something that is not a task."""


class LimitError(InvalidInputError):
    """A limit is ill-defined (q_min > q_max, a non-positive velocity limit...)."""


class MimicError(InvalidInputError):
    """A URDF's ``<mimic>`` tags cannot be read: none, a bad attribute, or a joint not found."""


class UnsupportedError(TaskqpError, ValueError):
    """A formulation was asked for something it cannot do (e.g. limits in the closed form)."""


class UnknownMethodError(UnsupportedError):
    """The method name is not one of taskqp's formulations."""


class UnknownSolverError(UnsupportedError):
    """The backend name is unknown or the solver is not installed."""


class BackendSettingError(UnknownSolverError):
    """A backend was given a setting it does not take, or a value of the wrong kind.

    Raised when the backend is made (``get_backend``, ``tq.Solver(...,
    backend_options=...)``), not at its first solve; the message names the
    backend, the setting and the settings it takes.
    """


class BackendDefinitionError(InvalidInputError, TypeError):
    """A backend class or registration is ill-formed.

    A :class:`~taskqp.backends.Backend` subclass that implements no solve method
    (refused when the class is created), or a ``register_backend`` call with a
    name already taken or a factory that is not callable.
    """


class SolverError(TaskqpError, RuntimeError):
    """A QP backend failed or did not converge; no velocity is returned.

    Attributes:
        backend: Name of the backend that failed.
        status: The backend's own status, as text.
        level: Priority level (1-based) being solved, or None for a single QP.
    """

    def __init__(
        self,
        message: str,
        backend: str | None = None,
        status: str | None = None,
        level: int | None = None,
    ) -> None:
        super().__init__(message)
        self.backend = backend
        self.status = status
        self.level = level


class InfeasibleError(SolverError):
    """Hard constraints and limits cannot all hold.

    Attributes:
        conflicting: Names of the constraints (or limits) found to conflict, when known.
    """

    def __init__(
        self,
        message: str,
        backend: str | None = None,
        status: str | None = None,
        level: int | None = None,
        conflicting: list[str] | None = None,
    ) -> None:
        super().__init__(message, backend=backend, status=status, level=level)
        self.conflicting = list(conflicting or [])


class ClusterError(TaskqpError, ConnectionError):
    """A compute cluster (Ray) did not answer at the address given, or is not usable.

    Attributes:
        address: The address that was tried.
    """

    def __init__(self, message: str, address: str | None = None) -> None:
        super().__init__(message)
        self.address = address

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (type(self), (str(self), self.address))


class ScenarioError(TaskqpError, ValueError):
    """A scenario file is missing or does not define what it must."""
