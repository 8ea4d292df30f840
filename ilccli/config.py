"""``ilc config``: print the documented keys or a bundled case, or check a configuration file."""

from __future__ import annotations

import json

from .configuration import case_names, case_text, default_text, load_config

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "config", help="print the documented configuration keys or a bundled case, or check a file",
        description="Print every key of an `ilc run` configuration with its default and what it does (--dump), "
        f"a bundled case (--dump CASE; bundled: {', '.join(case_names())}), or check a configuration file: "
        "every key, type, range and choice, the record and model files, the memory the run needs; the checked "
        "configuration is printed as JSON.")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--dump", nargs="?", const="", metavar="CASE",
                       help="print the documented defaults (or the bundled case CASE), comments included")
    group.add_argument("--check", metavar="CONFIG.toml", help="check a file (or a bundled case by name); print the "
                       "checked configuration as JSON")
    parser.set_defaults(handler=run)


def run(args) -> int:
    if args.dump is not None:
        print(case_text(args.dump) if args.dump else default_text(), end="")
    else:
        print(json.dumps(load_config(args.check), indent=1))
    return 0
