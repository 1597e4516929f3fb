"""build_support/cmeel_prefix.py: the compiled modules link the target environment's C++ libraries.

The helper runs inside pip's isolated build, where ``sys.path`` holds the temporary
build environment and ``sysconfig`` still names the target environment; these tests
lay out both as directories and check which prefix it picks.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import sysconfig
from pathlib import Path
from types import ModuleType

import pytest

HELPER = Path(__file__).resolve().parents[1] / "build_support" / "cmeel_prefix.py"


def _load() -> ModuleType:
    spec = importlib.util.spec_from_file_location("cmeel_prefix_under_test", HELPER)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _site(root: Path, *packages: str) -> Path:
    """A site-packages directory whose cmeel.prefix has the CMake packages ``packages``."""
    for package in packages:
        config = root / "cmeel.prefix" / "lib" / "cmake" / package / f"{package}Config.cmake"
        config.parent.mkdir(parents=True)
        config.write_text("# stand-in\n")
    root.mkdir(parents=True, exist_ok=True)
    return root


@pytest.fixture
def helper(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[ModuleType, Path, Path]:
    module = _load()
    target, build = tmp_path / "target", tmp_path / "build"
    monkeypatch.setattr(module.sysconfig, "get_path", lambda key: str(target))
    monkeypatch.setattr(module.sys, "path", [str(build)])
    return module, target, build


def test_the_target_environment_wins_over_the_build_environment(helper) -> None:
    module, target, build = helper
    _site(target, "coal")
    _site(build, "coal")
    assert module.target_prefix("coal") == str(target / "cmeel.prefix")
    assert module.build_prefix("coal") == str(build / "cmeel.prefix")


def test_the_build_environment_serves_when_the_target_has_no_such_library(
    helper, capsys: pytest.CaptureFixture[str]
) -> None:
    module, target, build = helper
    _site(target, "pinocchio")  # another library is not coal
    _site(build, "coal")
    assert module.target_prefix("coal") is None
    module.main(["coal"])
    assert capsys.readouterr().out.strip() == f"{build / 'cmeel.prefix'};build"


def test_nothing_is_printed_when_no_environment_has_the_library(
    helper, capsys: pytest.CaptureFixture[str]
) -> None:
    module, target, build = helper
    _site(target)
    _site(build)
    module.main(["coal"])
    assert capsys.readouterr().out == ""


def test_the_script_names_this_environments_coal() -> None:
    """Run as CMake runs it: pin's dependencies put libcoal in this environment."""
    prefix = Path(sysconfig.get_path("platlib")) / "cmeel.prefix"
    assert (prefix / "lib" / "cmake" / "coal" / "coalConfig.cmake").is_file()
    out = subprocess.run(
        [sys.executable, str(HELPER), "coal"], check=True, capture_output=True, text=True
    ).stdout.strip()
    assert out == f"{prefix};target"
