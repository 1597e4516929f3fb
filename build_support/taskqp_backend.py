"""taskqp's build backend: scikit-build-core, with a build directory kept across installs.

Two things on top of scikit-build-core (``pyproject.toml`` names this module):

* The kept build directory (``build/<wheel tag>``) survives pip's build isolation
  (kept_build_dir.py), so a second install recompiles only what changed.
* libcoal is a build requirement only when the target environment has no coal of
  its own: the compiled collision scene is built against the target's libcoal and
  Boost when they are there (cmeel_prefix.py), and the build environment then need
  not install libcoal and its ~350 MB of Boost.
* The same for libpinocchio (Pinocchio's C++ library, for the one-call step
  ``taskqp._step``): a build requirement only when the target has no pin. Its CMake
  package also asks for urdfdom's headers, which a runtime environment lacks:
  cmeel-urdfdom-headers (header only, small) is asked for unless the target has it.
"""

from __future__ import annotations

from pathlib import Path

import kept_build_dir
import scikit_build_core
from cmeel_prefix import target_prefix
from scikit_build_core import build as _skbuild
from scikit_build_core.build import *  # noqa: F403  (the PEP 517 hooks we do not change)

#: PEP 517's config_settings.
ConfigSettings = dict[str, "str | list[str]"] | None

#: What the build environment needs when the target environment has no coal.
COAL_REQUIREMENT = "libcoal>=3.0"

#: What the build environment needs when the target environment has no pin.
PINOCCHIO_REQUIREMENT = "libpinocchio>=3.0"

#: The headers pinocchio's CMake package asks for at configure time.
URDFDOM_HEADERS_REQUIREMENT = "cmeel-urdfdom-headers>=1.0"

#: Where pyproject.toml's build-dir ("build/{wheel_tag}") puts the build directories.
BUILD_DIRS = "build"


def _coal() -> list[str]:
    return [] if target_prefix("coal") is not None else [COAL_REQUIREMENT]


def _pinocchio() -> list[str]:
    out = [] if target_prefix("pinocchio") is not None else [PINOCCHIO_REQUIREMENT]
    if target_prefix("urdfdom_headers") is None:
        out.append(URDFDOM_HEADERS_REQUIREMENT)
    return out


def _extra() -> list[str]:
    return [*_coal(), *_pinocchio()]


def _adopt_kept_build_dirs() -> None:
    source = Path.cwd()  # PEP 517: the hooks run in the source tree
    ours = str(Path(scikit_build_core.__file__).parent.resolve())
    kept_build_dir.adopt(source / BUILD_DIRS, source, ours)


def get_requires_for_build_wheel(config_settings: ConfigSettings = None) -> list[str]:
    """scikit-build-core's requirements, plus libcoal / libpinocchio if the target lacks them."""
    return [*_skbuild.get_requires_for_build_wheel(config_settings), *_extra()]


def get_requires_for_build_editable(config_settings: ConfigSettings = None) -> list[str]:
    """scikit-build-core's requirements, plus libcoal / libpinocchio if the target lacks them."""
    return [*_skbuild.get_requires_for_build_editable(config_settings), *_extra()]


def build_wheel(
    wheel_directory: str,
    config_settings: ConfigSettings = None,
    metadata_directory: str | None = None,
) -> str:
    """scikit-build-core's wheel, reusing a kept build directory."""
    _adopt_kept_build_dirs()
    return _skbuild.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(
    wheel_directory: str,
    config_settings: ConfigSettings = None,
    metadata_directory: str | None = None,
) -> str:
    """scikit-build-core's editable wheel, reusing a kept build directory."""
    _adopt_kept_build_dirs()
    return _skbuild.build_editable(wheel_directory, config_settings, metadata_directory)
