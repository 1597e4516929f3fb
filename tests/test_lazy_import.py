"""``import taskqp`` loads nothing heavy; every public name still resolves, lazily.

Each check runs in a fresh interpreter: this test process has long since
imported everything, so its ``sys.modules`` says nothing about an import.
No timings here (they depend on the machine); what is checked is which
modules an import or a command brings in.
"""

from __future__ import annotations

import ast
import importlib
import json
import subprocess
import sys
import textwrap
from pathlib import Path
from types import ModuleType

import pytest

import taskqp as tq

#: Modules that only the parts needing them may import (plots, viewer, IK, Ray, solvers, tests).
HEAVY = (
    "scipy",
    "matplotlib",
    "meshcat",
    "ray",
    "rich",
    "osqp",
    "qpsolvers",
    "proxsuite",
    "multiprocessing",
    "taskqp.testing",
    "taskqp.ik",
    "taskqp.cli.plotting",
    "taskqp.viewer",
)

#: What a control loop touches: robot, tasks, limits, the solver.
CORE_NAMES = (
    "Robot",
    "Configuration",
    "Stack",
    "FrameTask",
    "PostureTask",
    "VelocityLimit",
    "Solver",
    "solve",
    "get_backend",
)


def _loaded_after(code: str) -> set[str]:
    """Top-level and taskqp module names in ``sys.modules`` after ``code`` runs in a new process."""
    probe = textwrap.dedent(code) + textwrap.dedent(
        """
        import json as _json, sys as _sys
        print(_json.dumps(sorted(_sys.modules)))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def _heavy(loaded: set[str]) -> list[str]:
    return [m for m in HEAVY if m in loaded]


def test_import_taskqp_imports_no_other_module_of_its_own_nor_pinocchio():
    loaded = _loaded_after("import taskqp")
    assert "taskqp" in loaded
    assert sorted(m for m in loaded if m.startswith("taskqp.")) == []
    assert "pinocchio" not in loaded and "numpy" not in loaded
    assert _heavy(loaded) == []


def test_the_core_names_load_without_scipy_plots_ik_or_optional_solvers():
    loaded = _loaded_after("import taskqp as tq\n" + "".join(f"tq.{name}\n" for name in CORE_NAMES))
    assert {"taskqp.solver", "taskqp.robot", "pinocchio"} <= loaded  # the names did load
    assert _heavy(loaded) == []


def test_a_closed_form_solver_pays_for_scipy_when_made_not_at_its_first_step():
    made = "import numpy as np\nimport taskqp as tq\n" + (
        "s = tq.Solver([[tq.LinearTask(np.eye(2), [1.0, 2.0])]], method='nullspace')\n"
    )
    assert "scipy.linalg" in _loaded_after(made)
    # and a lexicographic Solver made the same way does not need it
    assert "scipy" not in _loaded_after(made.replace("'nullspace'", "'lexicographic'"))


@pytest.mark.parametrize("argv", [["--version"], ["--help"]])
def test_version_and_help_import_neither_pinocchio_nor_the_solvers(argv):
    loaded = _loaded_after(
        f"""
        import contextlib, io
        from taskqp.cli import main
        with contextlib.redirect_stdout(io.StringIO()) as out:
            try:
                main({argv!r})
            except SystemExit as exc:
                assert exc.code == 0, exc.code
        assert out.getvalue().strip(), "nothing printed"
        """
    )
    assert "pinocchio" not in loaded and "taskqp.solver" not in loaded
    assert _heavy(loaded) == []


def test_testing_and_ik_resolve_on_first_use():
    loaded = _loaded_after(
        """
        import sys, types
        import taskqp as tq
        agree = tq.testing.assert_closed_form_agrees
        ik_solve = tq.ik.solve
        import taskqp.testing
        assert agree is taskqp.testing.assert_closed_form_agrees
        assert ik_solve is sys.modules["taskqp.ik.solve"].solve
        assert isinstance(ik_solve, types.FunctionType)
        """
    )
    assert {"taskqp.testing", "taskqp.ik"} <= loaded


def test_import_taskqp_testing_works_first_and_binds_the_attribute():
    loaded = _loaded_after(
        """
        import taskqp.testing
        import taskqp as tq
        assert tq.testing is taskqp.testing
        assert callable(tq.testing.compare)
        """
    )
    assert "taskqp.testing" in loaded


def test_solve_stays_the_function_when_its_module_is_imported_first():
    """``tq.Solver`` imports the submodule ``taskqp.solver``; ``tq.solve`` is the function."""
    _loaded_after(
        """
        import types
        from taskqp.solver import Solver
        import taskqp as tq
        assert tq.Solver is Solver
        assert isinstance(tq.solve, types.FunctionType), tq.solve
        from taskqp import solve
        assert solve is tq.solve
        """
    )


def test_every_public_name_is_the_object_its_module_defines():
    homes = tq._HOMES
    assert set(homes) | tq._SUBMODULES == set(tq.__all__)
    assert not set(homes) & tq._SUBMODULES
    for name in tq.__all__:
        value = getattr(tq, name)
        if name in tq._SUBMODULES:
            assert value is importlib.import_module(f"taskqp.{name}")
        else:
            assert value is getattr(importlib.import_module(homes[name], "taskqp"), name), name
    assert not isinstance(tq.solve, ModuleType)
    assert set(tq.__all__) <= set(dir(tq))


def test_the_names_mypy_sees_are_the_names_loaded_at_run_time():
    """The ``if TYPE_CHECKING:`` imports in __init__.py and the lazy table say the same."""
    tree = ast.parse(Path(tq.__file__).read_text(encoding="utf-8"))
    guarded = next(
        node
        for node in tree.body
        if isinstance(node, ast.If)
        and isinstance(node.test, ast.Name)
        and node.test.id == "TYPE_CHECKING"
    )
    typed: dict[str, str] = {}
    submodules: set[str] = set()
    for node in guarded.body:
        assert isinstance(node, ast.ImportFrom) and node.level == 1, ast.dump(node)
        for alias in node.names:
            assert alias.asname is None, alias.asname
            if node.module is None:  # from . import testing
                submodules.add(alias.name)
            else:
                typed[alias.name] = f".{node.module}"
    assert submodules == set(tq._SUBMODULES)
    assert typed == tq._HOMES


def test_an_unknown_name_is_an_attribute_error_naming_it():
    with pytest.raises(AttributeError, match="Robto"):
        _ = tq.Robto  # type: ignore[attr-defined]
    assert not hasattr(tq, "no_such_name")
    assert not hasattr(tq, "_private_name")


def test_a_submodule_outside_all_is_still_an_attribute_on_first_use():
    """``tq.kernel`` worked when every module came with the package; it still does."""
    _loaded_after(
        """
        import sys
        import taskqp as tq
        assert "taskqp.kernel" not in sys.modules
        assert tq.kernel is sys.modules["taskqp.kernel"]
        assert tq.backends.qpsolvers is sys.modules["taskqp.backends.qpsolvers"]
        """
    )
