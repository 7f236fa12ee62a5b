"""The ``elregion`` command line.

Exit codes: 0 success; 2 bad input (one line on stderr, no output file written); 3 the run
diverged (results up to the divergence are still written); 130 interrupted (Ctrl-C);
1 an internal error (a bug: rerun with ``ELREGION_DEBUG=1`` for the traceback).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from elregion.exceptions import ElregionError

__all__ = ["EXIT_BAD_INPUT", "EXIT_DIVERGED", "EXIT_INTERRUPTED", "main"]

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_robot_options(p: argparse.ArgumentParser) -> None:
    group = p.add_argument_group("robot")
    which = group.add_mutually_exclusive_group()
    which.add_argument("--urdf", metavar="PATH", help="URDF file of a fixed-base robot")
    which.add_argument("--robot", metavar="NAME",
                       help="bundled (exo2dof) or example-robot-data robot name (ur5, panda, ...)")
    group.add_argument("--frame", metavar="NAME", help="task frame (default: the tool frame)")
    group.add_argument("--task", choices=("position", "pose"),
                       help="task space (default: pose for 6 or more joints, else position)")


def _load_robot(args: argparse.Namespace, default: str = "exo2dof"):
    from elregion.robot import Robot

    if args.urdf:
        return Robot.from_urdf(args.urdf, frame=args.frame, task=args.task)
    return Robot.from_name(args.robot or default, frame=args.frame, task=args.task)


def _cmd_singularities(args: argparse.Namespace) -> int:
    from elregion.io import check_output_path, write_json
    from elregion.singularity import find_singular_sets

    check_output_path(args.json, what="--json")
    check_output_path(args.plot, what="--plot")
    robot = _load_robot(args)
    report = find_singular_sets(robot, measure=args.measure, samples=args.samples, seed=args.seed)
    if args.json != "-":
        print(report.table())
    if args.json:
        write_json(args.json, report.to_json())
    if args.plot:
        from elregion.viz.singularity_plot import plot_singularity_slice

        plot_singularity_slice(robot, report, args.plot)
    return 0


def _cmd_fuzzy_surface(args: argparse.Namespace) -> int:
    from elregion.io import check_output_path
    from elregion.viz.fuzzy_surface import plot_fuzzy_surface

    check_output_path(args.out, what="--out")
    plot_fuzzy_surface(args.system, args.out)
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    print("elregion simulate: not yet implemented (the controller issue brings it)")
    return 0


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {value}")
    return value


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = _Parser(prog="elregion", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True

    sim = sub.add_parser("simulate", help="run one closed-loop simulation")
    sim.set_defaults(func=_cmd_simulate)

    sing = sub.add_parser("singularities", help="find and classify a robot's singular sets")
    _add_robot_options(sing)
    sing.add_argument("--measure", choices=("abs_det", "sigma_min", "manipulability"),
                      help="singularity measure (default: abs_det for square J, else sigma_min)")
    sing.add_argument("--samples", type=_positive_int, help="random start configurations")
    sing.add_argument("--seed", type=_int, default=0, help="seed of the start configurations")
    sing.add_argument("--json", metavar="FILE|-", help="write the report as JSON ('-': stdout)")
    sing.add_argument("--plot", metavar="FILE.png", help="draw s(q) over a 2-D joint slice")
    sing.set_defaults(func=_cmd_singularities)

    fz = sub.add_parser("fuzzy-surface", help="draw a fuzzy tuner's input-output surface")
    fz.add_argument("--system", required=True, choices=("table_i", "table_ii", "kp", "kx"))
    fz.add_argument("--out", required=True, metavar="FILE.png", help="PNG to write")
    fz.set_defaults(func=_cmd_fuzzy_surface)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ElregionError as e:
        print(f"elregion {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"elregion {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:  # a bug: say so in one line unless asked for the traceback
        if os.environ.get("ELREGION_DEBUG"):
            raise
        print(
            f"elregion {args.command}: internal error: {type(e).__name__}: {e} "
            "(rerun with ELREGION_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
