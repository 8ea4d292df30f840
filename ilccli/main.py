"""Entry point of the ``ilc`` command.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``handler`` to a function
``(args) -> int``. Errors the toolkit raises on purpose become one line on stderr and exit
code 2; no subcommand writes a partial artifact (they write through the atomic writer).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from ilcbase.errors import ToolkitError
from ilcbase.progress import set_quiet

__all__ = ["main", "COMMANDS"]

# Order is the order of the pipeline; it is also the order of `ilc --help`.
COMMANDS: tuple[str, ...] = ("identify", "reduce", "analyze", "design", "export", "simulate", "adaptive", "report", "run", "config", "init")

EXIT_OK = 0
EXIT_ERROR = 2
EXIT_RP_NOT_ACHIEVED = 3   # ilc design --require-rp: the robust performance condition (5.1) fails
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ilc",
        description="Identify a plant from closed-loop data, design a robust ILC controller, "
        "export it, and simulate it before it goes on the rig.",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bars or status lines")
    parser.add_argument("-v", "--verbose", action="store_true", help="log details to stderr")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"ilccli.{name}").register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    set_quiet(args.quiet)
    console = logging.StreamHandler(sys.stderr)
    # the handler's own level keeps INFO records meant for log files (ilc run) off the console
    console.setLevel(logging.DEBUG if args.verbose else logging.WARNING)
    console.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    logging.getLogger().handlers[:] = [console]
    logging.getLogger().setLevel(logging.DEBUG if args.verbose else logging.WARNING)
    try:
        return int(args.handler(args) or EXIT_OK)
    except ToolkitError as exc:
        print(f"ilc {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"ilc {args.command}: interrupted; finished artifacts are kept", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
