"""Whether this install runs its compiled paths, why not, and the versions they depend on.

Three compiled modules can speed taskqp up; each falls back to Python with the
same results when it cannot be used:

* the step (``taskqp._kernel``, :mod:`taskqp.kernel`): the cascade, the
  weighted QP, frame rows, the broad phase;
* the one-call step (``taskqp._step``, :mod:`taskqp.kernel.step`): kinematics,
  built-in rows, the box and the solve of a whole step in C++, linked to
  Pinocchio's C++ library, only with the pin it was built against;
* the collision scene (``taskqp._collision``, :mod:`taskqp.kernel.collision`):
  coal distances and damper rows in C++, only with the coal it was built against.

``taskqp solvers`` and ``taskqp info`` print :func:`compiled_paths` and
:func:`versions`; ``--require-compiled`` turns a path not in use into a failure.
"""

from __future__ import annotations

import platform
from dataclasses import dataclass


@dataclass(frozen=True)
class CompiledPath:
    """One compiled module and whether this process uses it."""

    #: What it does, in words ("step", "collision scene").
    label: str
    #: Its full module name (``"taskqp._kernel"``).
    module: str
    in_use: bool
    #: Why it is not in use (``""`` when it is).
    reason: str


def compiled_paths() -> list[CompiledPath]:
    """The step kernel, the one-call step and the collision scene, in that order."""
    from .. import kernel
    from . import collision as collision_kernel
    from . import step as step_kernel

    return [
        CompiledPath("step", "taskqp._kernel", kernel.available(), kernel.reason()),
        CompiledPath(
            "one-call step", "taskqp._step", step_kernel.available(), step_kernel.reason()
        ),
        CompiledPath(
            "collision scene",
            "taskqp._collision",
            collision_kernel.available(),
            collision_kernel.reason(),
        ),
    ]


def versions() -> dict[str, str]:
    """Versions of taskqp, Python and the libraries the compiled paths are built with.

    ``collision scene built with coal`` is the coal the compiled scene was
    compiled against; it must equal ``coal`` for the scene to be used. So must
    ``one-call step built with pin`` equal ``pin`` for the one-call step.
    """
    import coal
    import numpy
    import pinocchio

    from .. import __version__
    from . import collision as collision_kernel
    from . import step as step_kernel

    out = {
        "taskqp": __version__,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "pin": pinocchio.__version__,
        "coal": coal.__version__,
    }
    if step_kernel.BUILT_WITH_PINOCCHIO:
        out["one-call step built with pin"] = step_kernel.BUILT_WITH_PINOCCHIO
    if collision_kernel.BUILT_WITH_COAL:
        out["collision scene built with coal"] = collision_kernel.BUILT_WITH_COAL
    return out


def describe(path: CompiledPath) -> str:
    """``"step (taskqp._kernel): in use"`` or ``"...: not in use: <reason>"``."""
    state = "in use" if path.in_use else f"not in use: {path.reason}"
    return f"{path.label} ({path.module}): {state}"
