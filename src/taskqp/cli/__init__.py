"""The ``taskqp`` command: run scenarios, compare formulations, plot, record, replay.

    taskqp demo [--plot demo.png]                      the default scenario (ships in the package)
    taskqp run SCENARIO [--method M] [--solver S] [--steps N] [--plot F.png] [--record F.npz]
    taskqp compare SCENARIO [--solver S] [--steps N] [--plot F.png]
    taskqp solvers [--require-compiled]                installed QP backends, compiled paths
    taskqp info [--require-compiled]                   versions, compiled paths in use or why not
    taskqp scenarios                                   built-in scenarios
    taskqp view F.npz [--dry-run]                      replay a recording (extra: viewer)
    taskqp reach ROBOT|SCENARIO --frame F --grid x=A:B:N z=A:B:N [--workers N] [--ray ADDR]
                                                       reachability map (npz + plot)

Errors that the user can fix (a missing file, an unknown method or solver)
print one line saying what to do and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .parser import build_parser as _parser

#: Runs at least this long show a progress bar.
PROGRESS_MIN_STEPS = 100
EXIT_USAGE = 2
#: ``--check``: a metric missed its tolerance, a limit was broken, the solver failed or a
#: hard constraint left its target (position level);
#: ``--require-compiled``: a compiled path is not in use.
EXIT_CHECK_FAILED = 1


class _UsageError(Exception):
    """A mistake on the command line; printed without a traceback."""


def _console(stderr: bool = False) -> Any:
    from .reporting import make_console

    return make_console(stderr=stderr)


def _solver_names() -> list[str]:
    from ..backends import available_solvers

    return available_solvers()


def _check_method(method: str | None) -> None:
    from ..solver import METHODS

    if method is not None and method not in METHODS:
        raise _UsageError(f"unknown method {method!r}; choose one of: {', '.join(METHODS)}")


def _checked_methods(methods: list[str]) -> list[str]:
    """``--methods``: each a known method, none twice."""
    for method in methods:
        _check_method(method)
    twice = sorted({m for m in methods if methods.count(m) > 1})
    if twice:
        raise _UsageError(f"--methods names {', '.join(twice)} twice; name each method once")
    return methods


def _check_solver(solver: str | None) -> None:
    if solver is None:
        return
    from ..backends.registry import backend_entry

    names = _solver_names()
    entry = backend_entry(solver)  # also finds aliases ("proxsuite")
    if solver.lower() not in names and (entry is None or not entry.installed()):
        from ..backends import install_hint

        raise _UsageError(
            f"unknown or uninstalled solver {solver!r}; installed: {', '.join(names)} "
            f"(see `taskqp solvers`){install_hint(solver)}"
        )


def _check_output(path: str | None, suffix: str) -> None:
    if path is None:
        return
    p = Path(path)
    if p.suffix.lower() != suffix:
        raise _UsageError(f"{path!r} must end in {suffix}")
    if not p.parent.exists():
        raise _UsageError(f"folder {str(p.parent)!r} for {path!r} does not exist; create it first")


def _params(items: Sequence[str] | None) -> dict[str, Any]:
    """``["radius=0.1", "name=x"]`` → ``{"radius": 0.1, "name": "x"}`` (literals, else text)."""
    import ast

    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        if not sep or not key.isidentifier():
            raise _UsageError(f"--param {item!r}: write NAME=VALUE, e.g. --param radius=0.1")
        try:
            out[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            out[key] = text
    return out


def _run(args: argparse.Namespace, scenario_ref: str | None) -> int:
    from ..scenario import CLOSED_FORM_METHODS, load_scenario, run_scenario
    from .reporting import print_summary

    _check_method(args.method)
    _check_solver(args.solver)
    _check_output(args.plot, ".png")
    _check_output(args.record, ".npz")
    if args.steps is not None and args.steps < 1:
        raise _UsageError(f"--steps must be at least 1, got {args.steps}")
    scenario = load_scenario(scenario_ref, **_params(args.param))
    method = args.method or scenario.default_method
    steps = args.steps or scenario.steps
    out = _console()
    if scenario.description:
        out.print(f"[bold]{scenario.name}[/bold]: {scenario.description}")
    if method not in scenario.methods:
        out.print(
            f"note: {scenario.name} declares {', '.join(scenario.methods)}; running {method} anyway"
        )
    if args.solver and method in CLOSED_FORM_METHODS:
        out.print(f"note: --solver {args.solver} is not used by the closed form ({method})")
    result = run_scenario(
        scenario, method, args.solver, steps, progress=steps >= PROGRESS_MIN_STEPS
    )
    print_summary(result, out)
    if args.plot:
        from .plotting import plot_run

        plot_run(result, args.plot)
        out.print(f"plot written to {args.plot}")
    if args.record:
        from ..scenario.recording import save_recording

        save_recording(result, args.record)
        out.print(f"recording written to {args.record} (replay: taskqp view {args.record})")
    if args.check:
        from .reporting import summary_rows

        failed = [row.label for row in summary_rows(result) if row.ok is False]
        if failed:
            out.print(f"check failed: {', '.join(failed)}")
            return EXIT_CHECK_FAILED
    return 0


def _compare(args: argparse.Namespace) -> int:
    from .compare import COMPARED_METHODS, compare_scenario
    from .reporting import print_comparison

    _check_solver(args.solver)
    _check_output(args.plot, ".png")
    if args.steps is not None and args.steps < 1:
        raise _UsageError(f"--steps must be at least 1, got {args.steps}")
    out = _console()
    comparison = compare_scenario(
        args.scenario,
        methods=_checked_methods(args.methods) if args.methods else COMPARED_METHODS,
        solver=args.solver,
        steps=args.steps,
        progress=True,
        params=_params(args.param),
    )
    print_comparison(comparison.results, out)
    for line in comparison.notes:
        out.print(line)
    if args.plot:
        from .plotting import plot_runs

        plot_runs(comparison.results, args.plot)
        out.print(f"plot written to {args.plot}")
    return 0


def _solvers(args: argparse.Namespace) -> int:
    from rich.table import Table

    from ..backends import DEFAULT_BACKEND
    from ..backends.registry import backend_entry
    from ..kernel.status import versions

    table = Table(title="QP backends installed here (use with --solver)", title_justify="left")
    table.add_column("name")
    table.add_column("note")
    for name in _solver_names():
        entry = backend_entry(name) if not name.startswith("qpsolvers:") else None
        note = entry.note if entry is not None else "through qpsolvers"
        if name == DEFAULT_BACKEND:
            note = "default when the kernel is not built"
        table.add_row(name, note)
    out = _console()
    out.print(table)
    code = _compiled_report(out, args.require_compiled)
    line = ", ".join(f"{name} {version}" for name, version in versions().items())
    out.print(f"versions: {line}", markup=False, highlight=False)
    return code


def _info(args: argparse.Namespace) -> int:
    from ..kernel.status import versions
    from ..mimic import mimic_support

    out = _console()
    for name, version in versions().items():
        out.print(f"{name}: {version}", markup=False, highlight=False)
    out.print(f"mimic joints (mimic=True): {mimic_support()}", markup=False, highlight=False)
    return _compiled_report(out, args.require_compiled)


def _compiled_report(out: Any, require: bool) -> int:
    """Say whether each compiled path is in use and why not; ``require``: fail if one is not."""
    from ..kernel.status import compiled_paths, describe

    paths = compiled_paths()
    out.print("compiled paths:")
    for path in paths:
        out.print(f"  {describe(path)}", markup=False, highlight=False)
    missing = [describe(p) for p in paths if not p.in_use]
    if require and missing:
        print(
            f"taskqp: error: --require-compiled: {'; '.join(missing)}. Reinstall taskqp "
            "(`python -m pip install .`, needs a C++17 compiler) to build them",
            file=sys.stderr,
        )
        return EXIT_CHECK_FAILED
    return 0


def _scenarios() -> int:
    from ..scenario import DEFAULT_SCENARIO, builtin_scenarios, load_scenario

    out = _console()
    for name in builtin_scenarios():
        s = load_scenario(name)
        default = " (default)" if name == DEFAULT_SCENARIO else ""
        out.print(f"[bold]{name}[/bold]{default}: {s.description}; methods {', '.join(s.methods)}")
    local = sorted(Path("tasks").glob("*.py"))
    if local:
        out.print(f"in ./tasks: {', '.join(p.name for p in local)}")
    out.print("Scenario files (e.g. tasks/talos_whole_body.py) run with `taskqp run FILE`.")
    return 0


def _view(args: argparse.Namespace) -> int:
    from ..viewer import replay

    frames = replay(args.recording, dry_run=args.dry_run, speed=args.speed, sticks=args.sticks)
    if args.dry_run:
        _console().print(f"dry run: {frames} frames checked against the model, nothing displayed")
    return 0


def _reach(args: argparse.Namespace) -> int:
    from ..ik.reach import GridAxis, reach_setup, reachability_map

    _check_output(args.out, ".npz")
    _check_output(args.plot, ".png")
    for name, value, least in (("--workers", args.workers, 1), ("--iterations", args.iterations, 1),
                               ("--restarts", args.restarts, 0)):  # fmt: skip
        if value is not None and value < least:
            raise _UsageError(f"{name} must be at least {least}, got {value}")
    grid = [GridAxis.parse(text) for text in args.grid]
    at = None
    if args.at is not None:
        axis, sep, value = args.at.partition("=")
        fixed = ({"x", "y", "z"} - {g.name for g in grid}).pop() if len(grid) == 2 else "?"
        if not sep or axis != fixed:
            raise _UsageError(f"--at {args.at!r}: write {fixed}=VALUE (m), the axis off the grid")
        try:
            at = float(value)
        except ValueError as exc:
            raise _UsageError(f"--at {args.at!r}: {value!r} is not a number") from exc
    setup = reach_setup(args.target, args.frame, keep_orientation=args.orientation)
    options = dict(setup.options)
    if args.iterations is not None:
        options["max_iterations"] = args.iterations
    if args.restarts is not None:
        options["max_restarts"] = args.restarts
    if args.tolerance is not None:
        from ..ik.goals import DEFAULT_TOLERANCE

        options["tolerance"] = (args.tolerance, DEFAULT_TOLERANCE[1])
    out = _console()
    engine = "ray" if args.ray else "process"
    where = f"Ray at {args.ray}" if args.ray else f"{args.workers} process(es)"
    out.print(f"reach: {setup.source}, frame {args.frame!r}, {grid[0].count * grid[1].count} "
              f"points on {where}")  # fmt: skip
    reach = reachability_map(
        setup.robot, setup.stack, setup.task, grid, at,
        constraints=setup.constraints, q_init=setup.q_init, seed=args.seed,
        workers=args.workers, engine=engine,
        address=None if args.ray in (None, "local") else args.ray,
        progress=True, **options,
    )  # fmt: skip
    reach.save(args.out)
    out.print(f"reached {100 * reach.success_rate:.1f} % of the grid; map written to {args.out}")
    if args.plot:
        reach.plot(args.plot)
        out.print(f"plot written to {args.plot}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``taskqp`` console script; returns the exit status."""
    from ..exceptions import TaskqpError

    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command in (None, "demo"):
            if args.command is None:
                args = parser.parse_args(["demo"])
            code = _run(args, None)
            _console().print(
                "next: `taskqp compare joint_limits --plot limits.png` (closed form vs QPs at "
                "the joint limits), `taskqp scenarios`, `taskqp --help`"
            )
            return code
        if args.command == "run":
            return _run(args, args.scenario)
        if args.command == "compare":
            return _compare(args)
        if args.command == "solvers":
            return _solvers(args)
        if args.command == "info":
            return _info(args)
        if args.command == "scenarios":
            return _scenarios()
        if args.command == "view":
            return _view(args)
        if args.command == "reach":
            return _reach(args)
    except (_UsageError, TaskqpError) as exc:
        print(f"taskqp: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("taskqp: interrupted", file=sys.stderr)
        return 130
    parser.error(f"unknown command {args.command!r}")
    return EXIT_USAGE
