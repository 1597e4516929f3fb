"""build_support/: the helpers the build backend and CMakeLists.txt run.

cmeel_prefix.py runs inside pip's isolated build, where ``sys.path`` holds the
temporary build environment and ``sysconfig`` still names the target environment;
these tests lay out both as directories and check which prefix it picks.
kept_build_dir.py rewrites scikit-build-core's record of a build directory; these
tests lay out build directories and check what is dropped and what is kept.
cmake/mirror.cmake's ``taskqp_mirror`` (run with ``cmake -P``) copies headers into
the build directory; a test mirrors a small tree, changes it, and mirrors again.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path
from types import ModuleType

import pytest

SUPPORT = Path(__file__).resolve().parents[1] / "build_support"
HELPER = SUPPORT / "cmeel_prefix.py"


def _load(path: Path = HELPER) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"{path.stem}_under_test", path)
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


def test_urdfdom_headers_are_found_where_their_wheel_puts_their_cmake_files(helper) -> None:
    """cmeel-urdfdom-headers: lib/urdfdom_headers/cmake, not lib/cmake/urdfdom_headers."""
    module, target, build = helper
    _site(target)
    config = build / "cmeel.prefix" / "lib" / "urdfdom_headers" / "cmake"
    config.mkdir(parents=True)
    (config / "urdfdom_headers-config.cmake").write_text("# stand-in\n")
    assert module.target_prefix("urdfdom_headers") is None
    assert module.build_prefix("urdfdom_headers") == str(build / "cmeel.prefix")


@pytest.mark.parametrize("target_has", [(), ("coal", "pinocchio"), ("coal",)])
def test_the_backend_asks_for_the_cmeel_libraries_the_target_lacks(
    target_has: tuple[str, ...], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The backend wraps scikit-build-core, which only the build environment has: a
    # stand-in serves, as only the backend's own choice of requirements is tested.
    skbuild = ModuleType("scikit_build_core")
    skbuild.__file__ = str(tmp_path / "scikit_build_core" / "__init__.py")
    skbuild.build = ModuleType("scikit_build_core.build")  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "scikit_build_core", skbuild)
    monkeypatch.setitem(sys.modules, "scikit_build_core.build", skbuild.build)  # type: ignore[attr-defined]
    target = _site(tmp_path / "target", *target_has)
    monkeypatch.syspath_prepend(str(SUPPORT))
    backend = _load(SUPPORT / "taskqp_backend.py")
    helper = sys.modules["cmeel_prefix"]
    monkeypatch.setattr(helper.sysconfig, "get_path", lambda key: str(target))
    wanted = backend._extra()
    assert (backend.COAL_REQUIREMENT in wanted) == ("coal" not in target_has)
    assert (backend.PINOCCHIO_REQUIREMENT in wanted) == ("pinocchio" not in target_has)
    assert backend.URDFDOM_HEADERS_REQUIREMENT in wanted  # no runtime environment has them


def _build_dir(root: Path, name: str, source: Path, skbuild_path: str) -> Path:
    """A build directory as scikit-build-core leaves it: cache, objects, its record."""
    build = root / name
    (build / "CMakeFiles" / "_kernel.dir").mkdir(parents=True)
    (build / "CMakeFiles" / "_kernel.dir" / "qp.cpp.o").write_bytes(b"object")
    (build / "CMakeCache.txt").write_text("nanobind_DIR:PATH=/tmp/gone\n")
    info = {
        "source_dir": str(source.resolve()),
        "build_dir": str(build),
        "skbuild_path": skbuild_path,
    }
    (build / ".skbuild-info.json").write_text(json.dumps(info))
    return build


def test_a_build_dir_from_another_build_environment_keeps_its_objects_not_its_cache(
    tmp_path: Path,
) -> None:
    adopt = _load(SUPPORT / "kept_build_dir.py").adopt
    source = tmp_path / "src"
    source.mkdir()
    build = _build_dir(tmp_path / "build", "cp311", source, "/tmp/env-1/scikit_build_core")
    assert adopt(tmp_path / "build", source, "/tmp/env-2/scikit_build_core") == [build]
    assert not (build / "CMakeCache.txt").exists()
    assert (build / "CMakeFiles" / "_kernel.dir" / "qp.cpp.o").read_bytes() == b"object"
    info = json.loads((build / ".skbuild-info.json").read_text())
    assert info["skbuild_path"] == "/tmp/env-2/scikit_build_core"
    assert info["source_dir"] == str(source.resolve())
    # A second build from the same environment finds nothing to do.
    assert adopt(tmp_path / "build", source, "/tmp/env-2/scikit_build_core") == []


def test_build_dirs_of_the_same_environment_or_another_tree_are_left_alone(
    tmp_path: Path,
) -> None:
    adopt = _load(SUPPORT / "kept_build_dir.py").adopt
    source, other = tmp_path / "src", tmp_path / "other"
    source.mkdir()
    other.mkdir()
    same = _build_dir(tmp_path / "build", "same", source, "/env/scikit_build_core")
    foreign = _build_dir(tmp_path / "build", "foreign", other, "/old/scikit_build_core")
    broken = _build_dir(tmp_path / "build", "broken", source, "/old/scikit_build_core")
    (broken / ".skbuild-info.json").write_text("{not json")
    assert adopt(tmp_path / "build", source, "/env/scikit_build_core") == []
    for build in (same, foreign, broken):
        assert (build / "CMakeCache.txt").is_file()


# ------------------------------------------------------- cmake/mirror.cmake
MIRROR = Path(__file__).resolve().parents[1] / "cmake" / "mirror.cmake"


def _mirror(src: Path, dst: Path) -> None:
    cmake = shutil.which("cmake")
    if cmake is None:  # every machine that builds taskqp has it; a bare test venv may not
        pytest.skip("no cmake on PATH to run cmake/mirror.cmake with")
    script = dst.parent / "run_mirror.cmake"
    script.write_text(
        f'include("{MIRROR.as_posix()}")\ntaskqp_mirror("{src.as_posix()}" "{dst.as_posix()}")\n'
    )
    subprocess.run([cmake, "-P", str(script)], check=True, capture_output=True)


def test_the_header_mirror_rewrites_only_what_changed_and_drops_what_went(tmp_path: Path) -> None:
    """What keeps a second install from compiling again: a header whose content is the
    same keeps its time stamp in the mirror; a changed one is rewritten, a gone one removed."""
    src, dst = tmp_path / "src", tmp_path / "out" / "mirror"
    files = {"a/same.h": "same\n", "a/b/changes.h": "old\n", "gone.h": "soon gone\n"}
    for name, text in {**files, "__pycache__/x.pyc": "bytes"}.items():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(text)
    dst.parent.mkdir(parents=True)
    _mirror(src, dst)
    assert sorted(p.relative_to(dst).as_posix() for p in dst.rglob("*") if p.is_file()) == sorted(
        files
    )
    past = 1_000_000_000  # 2001: a rewrite would give the file today's time stamp
    for name in files:
        os.utime(dst / name, (past, past))
    (src / "a/b/changes.h").write_text("new\n")
    (src / "gone.h").unlink()
    (src / "new.h").write_text("new file\n")
    _mirror(src, dst)
    assert (dst / "a/same.h").stat().st_mtime == past
    assert (dst / "a/b/changes.h").read_text() == "new\n"
    assert (dst / "a/b/changes.h").stat().st_mtime > past
    assert not (dst / "gone.h").exists()
    assert (dst / "new.h").read_text() == "new file\n"
