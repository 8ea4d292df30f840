"""``ilc config``: print or check the pipeline configuration."""

from __future__ import annotations

import json

from .configuration import default_text, load_config

__all__ = ["register", "run"]


def register(subparsers) -> None:
    parser = subparsers.add_parser("config", help="print the default configuration or check a file",
                                   description="Print the documented default configuration of `ilc run` "
                                   "(--dump), or check a configuration file and print the merged result.")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--dump", action="store_true", help="print the default TOML, comments included")
    group.add_argument("--check", metavar="CONFIG.toml", help="check a file; print the merged configuration as JSON")
    parser.set_defaults(handler=run)


def run(args) -> int:
    if args.dump:
        print(default_text(), end="")
    else:
        print(json.dumps(load_config(args.check), indent=1))
    return 0
