"""The ``taskqp`` command's arguments: the parser, one function per subcommand."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    _Commands = argparse._SubParsersAction[argparse.ArgumentParser]


def _version() -> str:
    from .. import __version__

    return __version__


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand (``main`` dispatches on ``args.command``)."""
    parser = argparse.ArgumentParser(
        prog="taskqp",
        description="Whole-body task-priority control: run, compare and plot task stacks.",
        epilog=(
            "examples:\n"
            "  taskqp demo --plot demo.png\n"
            "  taskqp run tasks/talos_whole_body.py --method lexicographic --solver daqp\n"
            "  taskqp compare joint_limits --plot limits.png\n"
            "  taskqp run tasks/panda_reach.py --record panda.npz && taskqp view panda.npz"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"taskqp {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_demo(sub)
    _add_run(sub)
    _add_compare(sub)
    _add_status_commands(sub)
    sub.add_parser("scenarios", help="list the built-in scenarios")
    _add_view(sub)
    _add_reach(sub)
    return parser


def _add_param(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--param",
        action="append",
        metavar="NAME=VALUE",
        help="argument of the scenario's build(), e.g. --param radius=0.1 (repeatable)",
    )


def _add_run_options(p: argparse.ArgumentParser) -> None:
    """The options ``demo`` and ``run`` share."""
    p.add_argument("--method", help="lexicographic, weighted, nullspace, nullspace_successive, sns")
    p.add_argument("--solver", help="QP backend (see `taskqp solvers`)")
    p.add_argument("--steps", type=int, help="number of control steps")
    p.add_argument("--plot", metavar="FILE.png", help="write a figure of the run")
    p.add_argument("--record", metavar="FILE.npz", help="save the trajectory")
    p.add_argument(
        "--check",
        action="store_true",
        help=(
            "exit 1 if a metric misses its tolerance, a limit breaks, the solver fails, or "
            "a hard frame or CoM constraint leaves its target by more than the scenario's "
            "constraint_tolerance (1 µm / 1 µrad by default)"
        ),
    )
    _add_param(p)


def _add_demo(sub: _Commands) -> None:
    demo = sub.add_parser("demo", help="run the default scenario (planar arm, no files needed)")
    _add_run_options(demo)


def _add_run(sub: _Commands) -> None:
    run = sub.add_parser("run", help="run a scenario file or a built-in scenario")
    run.add_argument("scenario", help="path to a scenario .py file, or a built-in name")
    _add_run_options(run)


def _add_compare(sub: _Commands) -> None:
    compare = sub.add_parser(
        "compare",
        help="closed form vs QP formulations on one scenario",
        description=(
            "Run one scenario from the start with the closed form (nullspace), the "
            "lexicographic and the weighted QP and the closed form inside the limits (sns), "
            "print their summaries side by side and say where SNS and the strict "
            "hierarchy agree with the closed form at the same states."
        ),
        epilog="example:\n  taskqp compare tasks/joint_limits_demo.py --plot limits.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    compare.add_argument(
        "scenario",
        help="path to a scenario .py file, a built-in name (`taskqp scenarios`) or tasks/NAME.py",
    )
    compare.add_argument(
        "--solver",
        help="QP backend of the lexicographic and weighted runs (see `taskqp solvers`; "
        "default: the compiled kernel); the closed form and SNS need none",
    )
    compare.add_argument(
        "--steps", type=int, help="number of control steps of each run (default: the scenario's)"
    )
    compare.add_argument(
        "--methods",
        nargs="+",
        metavar="METHOD",
        help="formulations to run, in order (default: nullspace lexicographic weighted sns)",
    )
    compare.add_argument(
        "--plot",
        metavar="FILE.png",
        help="write one figure with every run overlaid (task errors, joint positions, time)",
    )
    _add_param(compare)


def _add_require_compiled(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--require-compiled",
        action="store_true",
        help="exit 1, with the reasons, unless both compiled paths are in use (for CI)",
    )


def _add_status_commands(sub: _Commands) -> None:
    """``solvers`` and ``info``: what this install has, each with ``--require-compiled``."""
    texts: dict[str, tuple[str, str | None]] = {
        "solvers": (
            "list the installed QP backends and whether the compiled paths are in use",
            "The QP backends --solver accepts here, then whether the compiled step "
            "(taskqp._kernel) and collision scene (taskqp._collision) are in use and why not, "
            "and the versions of the libraries they depend on.",
        ),
        "info": (
            "versions (taskqp, numpy, pin, coal), how mimic joints are read, and whether "
            "the compiled paths are in use",
            None,
        ),
    }
    for name, (help_text, description) in texts.items():
        _add_require_compiled(sub.add_parser(name, help=help_text, description=description))


def _add_view(sub: _Commands) -> None:
    view = sub.add_parser("view", help="replay a recording in the browser (extra: viewer)")
    view.add_argument("recording", metavar="FILE.npz")
    view.add_argument("--dry-run", action="store_true", help="check the replay, open nothing")
    view.add_argument("--speed", type=float, default=1.0, help="playback speed factor")
    view.add_argument("--sticks", action="store_true", help="stick figure instead of meshes")


def _add_reach(sub: _Commands) -> None:
    reach = sub.add_parser(
        "reach",
        help="reachability map of a frame over a slice of the workspace (npz + plot)",
        description="Solve IK to every point of a grid; write success, errors and "
        "manipulability per point. Example: taskqp reach panda --frame panda_hand "
        "--grid x=-0.9:0.9:37 z=-0.3:1.2:31 --at y=0 --workers 2",
    )
    reach.add_argument("target", help="robot name (example-robot-data, planar, planar:N), "
                       "scenario file or built-in scenario")  # fmt: skip
    reach.add_argument("--frame", required=True, help="the frame that reaches")
    reach.add_argument(
        "--grid",
        nargs=2,
        required=True,
        metavar="AXIS=LO:HI:N",
        help="two world axes of the slice (m), e.g. x=-0.8:0.8:41 z=0:1.2:31",
    )
    reach.add_argument(
        "--at",
        metavar="AXIS=VALUE",
        help="the third axis' value (m); default the frame's at the start",
    )
    reach.add_argument(
        "--orientation",
        action="store_true",
        help="keep the frame's start orientation (default: position only)",
    )
    reach.add_argument("--out", default="reach.npz", metavar="FILE.npz")
    reach.add_argument("--plot", default="reach.png", metavar="FILE.png")
    _add_reach_engine(reach)


def _add_reach_engine(reach: argparse.ArgumentParser) -> None:
    """``reach``'s workers and its IK budget."""
    reach.add_argument("--workers", type=int, default=1, help="local processes (default 1)")
    reach.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="run on Ray: 'local' starts it here, else ray://HOST:PORT or auto",
    )
    reach.add_argument("--seed", type=int, default=0, help="seed of the random restarts")
    reach.add_argument("--iterations", type=int, help="IK iteration budget per point")
    reach.add_argument("--restarts", type=int, help="random restarts per point")
    reach.add_argument("--tolerance", type=float, help="position tolerance (m)")
