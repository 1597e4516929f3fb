"""taskqp's build backend: scikit-build-core, with a build directory kept across installs.

Two things on top of scikit-build-core (``pyproject.toml`` names this module):

* A kept build directory (``build/<wheel tag>``) survives pip's build isolation.
  scikit-build-core empties ``CMakeFiles/``, and with it every object file, whenever
  it runs from another install of itself than last time; under pip's isolation that
  is every ``pip install``. Its reason is the CMake cache, which holds paths into the
  previous, deleted, build environment. Only the cache is dropped here, so CMake
  configures afresh with the current environment's paths and ninja recompiles only
  what a changed command line or header asks for (CMakeLists.txt mirrors the build
  requirements' headers into the build directory, so their paths stay put).
* libcoal is a build requirement only when the target environment has no coal of
  its own: the compiled collision scene is built against the target's libcoal and
  Boost when they are there (see cmeel_prefix.py), and the build environment then
  need not install libcoal and its ~350 MB of Boost (about 20 s of every install).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import scikit_build_core
from cmeel_prefix import target_prefix
from scikit_build_core import build as _skbuild
from scikit_build_core.build import *  # noqa: F403  (the PEP 517 hooks we do not change)

#: PEP 517's config_settings.
ConfigSettings = dict[str, "str | list[str]"] | None

#: What the build environment needs when the target environment has no coal.
COAL_REQUIREMENT = "libcoal>=3.0"

#: Where pyproject.toml's build-dir ("build/{wheel_tag}") puts the build directories.
BUILD_DIRS = "build"


def _coal() -> list[str]:
    return [] if target_prefix("coal") is not None else [COAL_REQUIREMENT]


def adopt_kept_build_dirs(source: Path | None = None) -> list[Path]:
    """Make the kept build directories of ``source`` this scikit-build-core's own.

    For each ``build/*/.skbuild-info.json`` written by another scikit-build-core
    install for this source tree: delete the CMake cache and record the current
    install, so that scikit-build-core keeps the object files. Returns the build
    directories so adopted. Anything unexpected (no such file, another layout of
    it) leaves the directory alone, and scikit-build-core then clears it as usual.
    """
    source = (source or Path.cwd()).resolve()
    ours = os.fspath(Path(scikit_build_core.__file__).parent.resolve())
    adopted = []
    for info_file in sorted((source / BUILD_DIRS).glob("*/.skbuild-info.json")):
        try:
            info = json.loads(info_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(info, dict) or info.get("source_dir") != os.fspath(source):
            continue
        if not isinstance(info.get("skbuild_path"), str) or info["skbuild_path"] == ours:
            continue
        (info_file.parent / "CMakeCache.txt").unlink(missing_ok=True)
        info["skbuild_path"] = ours
        info_file.write_text(json.dumps(info, indent=2), encoding="utf-8")
        adopted.append(info_file.parent)
    return adopted


def get_requires_for_build_wheel(config_settings: ConfigSettings = None) -> list[str]:
    """scikit-build-core's requirements, plus libcoal if the target has none."""
    return [*_skbuild.get_requires_for_build_wheel(config_settings), *_coal()]


def get_requires_for_build_editable(config_settings: ConfigSettings = None) -> list[str]:
    """scikit-build-core's requirements, plus libcoal if the target has none."""
    return [*_skbuild.get_requires_for_build_editable(config_settings), *_coal()]


def build_wheel(
    wheel_directory: str,
    config_settings: ConfigSettings = None,
    metadata_directory: str | None = None,
) -> str:
    """scikit-build-core's wheel, reusing a kept build directory."""
    adopt_kept_build_dirs()
    return _skbuild.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(
    wheel_directory: str,
    config_settings: ConfigSettings = None,
    metadata_directory: str | None = None,
) -> str:
    """scikit-build-core's editable wheel, reusing a kept build directory."""
    adopt_kept_build_dirs()
    return _skbuild.build_editable(wheel_directory, config_settings, metadata_directory)
