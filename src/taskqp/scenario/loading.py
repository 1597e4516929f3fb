"""Finding a scenario file or built-in name, importing it and calling its ``build()``."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..exceptions import ScenarioError, TaskqpError

#: Package holding the scenarios that ship with taskqp (the default among them).
BUILTIN_PACKAGE = "taskqp.scenario.builtin"
#: Scenario run by ``taskqp demo``.
DEFAULT_SCENARIO = "planar_arm"


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped inside the package."""
    folder = Path(__file__).resolve().parent / "builtin"
    return sorted(p.stem for p in folder.glob("*.py") if not p.stem.startswith("_"))


def _import_file(path: Path) -> Any:
    mod_name = f"taskqp_scenario_{path.stem}_{abs(hash(str(path.resolve())))}"
    spec = importlib.util.spec_from_file_location(mod_name, path)
    if spec is None or spec.loader is None:
        raise ScenarioError(f"cannot import scenario file {str(path)!r}; is it a .py file?")
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        spec.loader.exec_module(module)
    except TaskqpError:
        raise
    except Exception as exc:
        del sys.modules[mod_name]
        raise ScenarioError(
            f"scenario file {str(path)!r} failed to import: {type(exc).__name__}: {exc}"
        ) from exc
    return module


def _resolve(ref: str) -> tuple[Any, str]:
    path = Path(ref)
    if path.suffix == ".py" or path.exists():
        if not path.is_file():
            raise ScenarioError(
                f"scenario file {ref!r} does not exist; give the path to a .py file that "
                f"defines build(), or a built-in name: {', '.join(builtin_scenarios())}"
            )
        return _import_file(path), str(path.resolve())
    if ref in builtin_scenarios():
        return importlib.import_module(f"{BUILTIN_PACKAGE}.{ref}"), ref
    local = Path("tasks") / f"{ref}.py"
    if local.is_file():
        return _import_file(local), str(local.resolve())
    raise ScenarioError(
        f"no scenario named {ref!r}: it is neither a file nor a built-in scenario "
        f"({', '.join(builtin_scenarios())}) nor tasks/{ref}.py in the current folder; "
        "give the path to a scenario file, e.g. tasks/talos_whole_body.py"
    )


def build_parameters(build: Callable[..., Any]) -> dict[str, Any]:
    """Keyword parameters of a scenario's ``build()`` and their defaults (``...`` if none)."""
    import inspect

    out: dict[str, Any] = {}
    for name, p in inspect.signature(build).parameters.items():
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
            out[name] = ... if p.default is p.empty else p.default
    return out


def _check_params(build: Callable[..., Any], params: dict[str, Any], source: str) -> None:
    import inspect

    kinds = [p.kind for p in inspect.signature(build).parameters.values()]
    if inspect.Parameter.VAR_KEYWORD in kinds:
        return  # build(**kwargs) takes any name
    accepted = build_parameters(build)
    unknown = [name for name in params if name not in accepted]
    if unknown:
        listing = ", ".join(
            name if default is ... else f"{name}={default!r}" for name, default in accepted.items()
        )
        raise ScenarioError(
            f"scenario {source!r} has no parameter {', '.join(map(repr, unknown))}; its build() "
            + (f"accepts: {listing}" if listing else "takes no parameters")
        )


def build_from(ref: str | Path | None, params: dict[str, Any]) -> tuple[Any, str]:
    """What the ``build()`` of scenario ``ref`` returns, and where it came from.

    :func:`~taskqp.load_scenario` (next to :class:`~taskqp.Scenario`, whose
    ``rebuild`` calls it) checks that a scenario came back: this module knows no
    scenario type, so the model imports it and not the other way round.

    Args:
        ref: A path to a ``.py`` file, a built-in name, ``tasks/<name>.py``'s name,
            or None (the default scenario).
        params: Keyword arguments for ``build()``.

    Raises:
        ScenarioError: the file is missing or fails to import, has no ``build()``,
            or ``params`` names a parameter ``build()`` does not have.
    """
    ref = DEFAULT_SCENARIO if ref is None else str(ref)
    module, source = _resolve(ref)
    build = getattr(module, "build", None)
    if not callable(build):
        raise ScenarioError(
            f"scenario {source!r} does not define build(); add "
            "`def build() -> taskqp.Scenario:` that returns the robot, stack and limits"
        )
    _check_params(build, params, source)
    try:
        return build(**params), source
    except TaskqpError:
        raise
    except TypeError as exc:
        raise ScenarioError(f"scenario {source!r}: build({params or ''}) failed: {exc}") from exc
