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


def _cmd_simulate(args: argparse.Namespace) -> int:
    print("elregion simulate: not yet implemented (the controller issue brings it)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = _Parser(prog="elregion", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True
    sim = sub.add_parser("simulate", help="run one closed-loop simulation")
    sim.set_defaults(func=_cmd_simulate)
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
