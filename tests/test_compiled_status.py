"""``taskqp solvers`` / ``taskqp info``: are the compiled paths in use, and if not, why."""

from __future__ import annotations

import importlib
import importlib.util
import subprocess
import sys

import coal
import numpy as np
import pinocchio
import pytest

from taskqp import kernel
from taskqp.cli import EXIT_CHECK_FAILED, main
from taskqp.kernel import collision as collision_kernel
from taskqp.kernel import step as step_kernel
from taskqp.kernel.status import compiled_paths, versions

KERNEL_WHY = "not built (libboost_serialization.so.1.90.0: cannot open shared object file)"
SCENE_WHY = "built against coal 0.0.1, but coal 3.0.3 is installed; reinstall taskqp to rebuild it"
STEP_WHY = step_kernel.mismatch("0.0.1", pinocchio.__version__)


def _flat(text: str) -> str:
    """Output with rich's line wrapping undone."""
    return " ".join(text.split())


def _imports(module: str) -> bool:
    """Independent of taskqp's own bookkeeping: does the compiled module import here?"""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


@pytest.fixture
def neither_compiled(monkeypatch):
    """This process as if the kernel did not load and the scene had the wrong coal."""
    monkeypatch.setattr(kernel, "_extension", None)
    monkeypatch.setattr(kernel, "REASON", KERNEL_WHY)
    monkeypatch.setattr(collision_kernel, "_extension", None)
    monkeypatch.setattr(collision_kernel, "REASON", SCENE_WHY)
    monkeypatch.setattr(step_kernel, "_extension", None)
    monkeypatch.setattr(step_kernel, "REASON", STEP_WHY)


def test_available_and_reason_agree_with_importing_the_modules():
    assert kernel.available() == _imports("taskqp._kernel")
    assert (kernel.reason() == "") == kernel.available()
    built_scene = _imports("taskqp._collision")
    same_coal = (
        built_scene
        and importlib.import_module("taskqp._collision").COAL_VERSION == coal.__version__
    )
    assert collision_kernel.available() == same_coal
    assert (collision_kernel.reason() == "") == collision_kernel.available()
    assert collision_kernel.REASON == collision_kernel.reason()  # the old name says the same


def test_a_module_that_is_absent_is_not_built_and_one_that_fails_to_load_is_built():
    absent = kernel.import_failure("taskqp._no_such_extension", ImportError("no"))
    assert absent == "not built (taskqp._no_such_extension is not in this install)"
    assert importlib.util.find_spec("json") is not None  # present, so it "does not load"
    broken = kernel.import_failure("json", ImportError("libfoo.so: cannot open shared object"))
    assert broken == "built, but it does not load (libfoo.so: cannot open shared object)"


def test_solvers_says_each_compiled_path_is_in_use_or_why_not(capsys):
    assert main(["solvers"]) == 0
    out = _flat(capsys.readouterr().out)
    for module, ok, why in (
        ("taskqp._kernel", kernel.available(), kernel.reason()),
        ("taskqp._step", step_kernel.available(), step_kernel.reason()),
        ("taskqp._collision", collision_kernel.available(), collision_kernel.reason()),
    ):
        expected = "in use" if ok else f"not in use: {_flat(why)}"
        assert f"({module}): {expected}" in out
    for name, version in (
        ("numpy", np.__version__),
        ("pin", pinocchio.__version__),
        ("coal", coal.__version__),
    ):
        assert f"{name} {version}" in out


def test_solvers_prints_the_reasons_when_the_compiled_paths_are_not_in_use(
    neither_compiled, capsys
):
    assert not kernel.available() and kernel.reason() == KERNEL_WHY
    assert main(["solvers"]) == 0  # only reported; --require-compiled makes it fail
    out = _flat(capsys.readouterr().out)
    assert f"step (taskqp._kernel): not in use: {KERNEL_WHY}" in out
    assert f"collision scene (taskqp._collision): not in use: {SCENE_WHY}" in out
    assert f"one-call step (taskqp._step): not in use: {_flat(STEP_WHY)}" in out
    assert f"coal {coal.__version__}" in out


@pytest.mark.parametrize("command", ["solvers", "info"])
def test_require_compiled_fails_with_the_reasons(neither_compiled, command, capsys):
    assert main([command, "--require-compiled"]) == EXIT_CHECK_FAILED
    err = _flat(capsys.readouterr().err)
    assert err.startswith("taskqp: error: --require-compiled:")
    assert KERNEL_WHY in err and SCENE_WHY in err


def test_require_compiled_fails_when_only_one_path_is_missing(monkeypatch, capsys):
    monkeypatch.setattr(collision_kernel, "_extension", None)
    monkeypatch.setattr(collision_kernel, "REASON", SCENE_WHY)
    assert main(["solvers", "--require-compiled"]) == EXIT_CHECK_FAILED
    err = _flat(capsys.readouterr().err)
    assert SCENE_WHY in err and "taskqp._kernel" not in err


def test_require_compiled_passes_exactly_when_both_paths_are_in_use(capsys):
    both = _imports("taskqp._kernel") and collision_kernel.available()
    assert main(["solvers", "--require-compiled"]) == (0 if both else EXIT_CHECK_FAILED)
    assert ("--require-compiled" in capsys.readouterr().err) == (not both)


def test_info_lists_the_versions_and_the_compiled_paths(capsys):
    assert main(["info"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert f"numpy: {np.__version__}" in lines
    assert f"pin: {pinocchio.__version__}" in lines
    assert f"coal: {coal.__version__}" in lines
    for path in compiled_paths():
        assert any(line.strip().startswith(f"{path.label} ({path.module}):") for line in lines)
    assert versions()["numpy"] == np.__version__


def test_help_lists_info_and_the_ci_flag(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = _flat(capsys.readouterr().out)
    assert "info" in out and "compiled paths are in use" in out
    with pytest.raises(SystemExit):
        main(["solvers", "--help"])
    assert "--require-compiled" in capsys.readouterr().out


def test_a_process_without_the_compiled_modules_says_they_are_not_built():
    """The real import failure, not patched state: both modules blocked before taskqp loads."""
    code = (
        "import sys\n"
        "sys.modules['taskqp._kernel'] = sys.modules['taskqp._collision'] = None\n"
        "from taskqp.cli import main\n"
        "raise SystemExit(main(['solvers', '--require-compiled']))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == EXIT_CHECK_FAILED, proc.stderr
    out, err = _flat(proc.stdout), _flat(proc.stderr)
    for module in ("taskqp._kernel", "taskqp._collision"):
        assert f"not in use: not built ({module} is not in this install)" in out
        assert f"not built ({module} is not in this install)" in err
    assert "Traceback" not in err
    assert "daqp" in out and "│ kernel" not in out  # the kernel backend is not offered
