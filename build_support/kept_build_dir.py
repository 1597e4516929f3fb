"""A kept build directory that survives pip's build isolation (stdlib only).

scikit-build-core empties ``CMakeFiles/``, and with it every object file, whenever it
runs from another install of itself than the one recorded in the build directory's
``.skbuild-info.json``; under pip's build isolation that is every ``pip install``.
Its reason is the CMake cache, which holds paths into the previous, deleted, build
environment. :func:`adopt` drops only the cache, so CMake configures afresh with
the current environment's paths, and records the current install, so the object
files stay and ninja recompiles only what a changed command line or header asks for
(CMakeLists.txt mirrors the build requirements' headers into the build directory,
so their paths stay put).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

#: The file in which scikit-build-core records the source tree and its own install.
INFO = ".skbuild-info.json"


def adopt(build_dirs: Path, source: Path, skbuild_path: str) -> list[Path]:
    """Make the build directories under ``build_dirs`` of ``source`` usable by ``skbuild_path``.

    For each ``build_dirs/*/.skbuild-info.json`` of this source tree written by
    another scikit-build-core install (``skbuild_path``: the directory of the
    ``scikit_build_core`` package now running): delete the CMake cache and record
    ``skbuild_path``. Returns the directories so adopted. Anything unexpected (an
    unreadable file, another layout of it) leaves a directory alone, and
    scikit-build-core then clears it as it always does.
    """
    source_dir = os.fspath(source.resolve())
    adopted = []
    for info_file in sorted(build_dirs.glob(f"*/{INFO}")):
        try:
            info = json.loads(info_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(info, dict) or info.get("source_dir") != source_dir:
            continue
        recorded = info.get("skbuild_path")
        if not isinstance(recorded, str) or recorded == skbuild_path:
            continue
        (info_file.parent / "CMakeCache.txt").unlink(missing_ok=True)
        info["skbuild_path"] = skbuild_path
        info_file.write_text(json.dumps(info, indent=2), encoding="utf-8")
        adopted.append(info_file.parent)
    return adopted
