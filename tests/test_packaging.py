"""What pyproject.toml and CI's constraints promise about installs.

- ``all`` keeps the stack a default install resolves: it holds no extra that pins
  Pinocchio (``bench``, through placo, pins ``pin==3.8.0``);
- the test tools that release often have tested ranges, and the versions CI pins lie
  inside them (else CI could not install what the README's command resolves to);
- CI's constraints pin every build requirement, and the build's libcoal to the coal
  that runs beside it (the compiled collision scene is used only when they agree).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

if sys.version_info >= (3, 11):
    import tomllib
else:  # the test extra brings tomli on Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
EXTRAS: dict[str, list[str]] = PYPROJECT["project"]["optional-dependencies"]
CONSTRAINTS = ROOT / ".ci" / "constraints.txt"


def _pins() -> dict[str, str]:
    pins = {}
    for line in CONSTRAINTS.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version
    return pins


def _expand(extra: str) -> set[str]:
    """Every distribution an extra asks for, through the project's own extras."""
    names: set[str] = set()
    for spec in EXTRAS[extra]:
        req = Requirement(spec)
        if canonicalize_name(req.name) == "taskqp":
            for inner in req.extras:
                names |= _expand(inner)
        else:
            names.add(canonicalize_name(req.name))
    return names


def test_bench_is_the_only_extra_that_brings_placo():
    assert "placo" in _expand("bench")
    for extra in EXTRAS:
        if extra != "bench":
            assert "placo" not in _expand(extra), f"extra {extra!r} would pin pin==3.8.0"


@pytest.mark.parametrize("tool", ["pytest", "hypothesis"])
def test_fast_moving_test_tools_have_a_tested_range(tool):
    (spec,) = [Requirement(s) for s in EXTRAS["test"] if Requirement(s).name == tool]
    assert any(s.operator in ("<", "<=", "~=", "==") for s in spec.specifier), spec
    assert spec.specifier.contains(_pins()[tool]), f"CI pins {tool} outside {spec}"


def test_constraints_pin_exact_versions():
    lines = [
        line
        for line in CONSTRAINTS.read_text().splitlines()
        if line.strip() and not line.startswith("#")
    ]
    bad = [line for line in lines if not re.fullmatch(r"[A-Za-z0-9_.\-]+==[\w.+!\-]+", line)]
    assert not bad and lines


def test_constraints_pin_every_build_requirement_and_the_coal_it_runs_beside():
    pins = _pins()
    for spec in PYPROJECT["build-system"]["requires"]:
        req = Requirement(spec)
        name = canonicalize_name(req.name)
        assert name in pins, f"build requirement {name} is not pinned in {CONSTRAINTS.name}"
        assert req.specifier.contains(pins[name]), f"{name}=={pins[name]} is outside {spec}"
    assert pins["libcoal"] == pins["coal"]


def test_constraints_pin_what_the_backend_adds_and_the_libpinocchio_of_pin():
    """The one-call step's build requirements (asked for by build_support/taskqp_backend.py)."""
    pins = _pins()
    text = (ROOT / "build_support" / "taskqp_backend.py").read_text()
    for name in ("libpinocchio", "cmeel-urdfdom-headers", "libcoal"):
        (spec,) = re.findall(rf'"({re.escape(name)}[<>=!~][^"]*)"', text)
        req = Requirement(spec)
        assert name in pins, f"build requirement {name} is not pinned in {CONSTRAINTS.name}"
        assert req.specifier.contains(pins[name]), f"{name}=={pins[name]} is outside {spec}"
    assert pins["libpinocchio"] == pins["pin"]  # the step links the library pin loads


def test_every_runtime_and_test_dependency_is_pinned():
    pins = _pins()
    wanted = [*PYPROJECT["project"]["dependencies"], *EXTRAS["test"], *EXTRAS["distributed"]]
    for spec in wanted:
        req = Requirement(spec)
        if req.marker is not None and not req.marker.evaluate():
            continue  # not for this Python (CI's constraints are resolved on 3.11)
        name = canonicalize_name(req.name)
        assert name in pins, f"{name} is not pinned in {CONSTRAINTS.name}"
        assert req.specifier.contains(pins[name]), f"{name}=={pins[name]} is outside {spec}"
