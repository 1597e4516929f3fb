"""Which ``cmeel.prefix`` the compiled modules are built against (stdlib only).

The cmeel wheels (libcoal, cmeel-boost, libpinocchio, ...) ship C++ libraries with
their headers and CMake files under ``site-packages/cmeel.prefix``. A module that
links them must be built against the very files it will load beside at run time,
and those are the target environment's: the one whose interpreter runs the build
(``sysconfig``'s ``platlib``, also inside pip's isolated build, where only
``sys.path`` points at the temporary build environment). Only when the target
environment has no such library is the build environment's used, e.g. the first
install into an empty virtual environment; pip then installs the same newest
versions beside it.

Run as a script (CMakeLists.txt does) it prints the prefix that has the CMake
package named on its command line, and where it was found, or nothing.
"""

from __future__ import annotations

import os
import sys
import sysconfig


def _has(prefix: str, package: str) -> bool:
    # Most cmeel wheels put a package's CMake files in lib/cmake/<package>; urdfdom's
    # headers (cmeel-urdfdom-headers) put them in lib/<package>/cmake.
    configs = (
        os.path.join(prefix, "lib", "cmake", package, f"{package}Config.cmake"),
        os.path.join(prefix, "lib", package, "cmake", f"{package}-config.cmake"),
    )
    return any(os.path.isfile(config) for config in configs)


def target_prefix(package: str) -> str | None:
    """The target environment's ``cmeel.prefix`` if it has CMake package ``package``."""
    for key in ("platlib", "purelib"):
        prefix = os.path.join(sysconfig.get_path(key), "cmeel.prefix")
        if _has(prefix, package):
            return prefix
    return None


def build_prefix(package: str) -> str | None:
    """A ``cmeel.prefix`` on ``sys.path`` (the build environment) with ``package``."""
    for entry in sys.path:
        prefix = os.path.join(entry, "cmeel.prefix")
        if _has(prefix, package):
            return prefix
    return None


def main(argv: list[str]) -> int:
    """Print ``<prefix>;<target|build>`` for the CMake package ``argv[0]``, or nothing."""
    package = argv[0]
    prefix = target_prefix(package)
    if prefix is not None:
        print(f"{prefix};target")
        return 0
    prefix = build_prefix(package)
    if prefix is not None:
        print(f"{prefix};build")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
