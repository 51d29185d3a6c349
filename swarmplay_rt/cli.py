"""The `swarmplay` command: argparse subcommands that wire adapters to the core.

Each subcommand is a module of `swarmplay_rt.commands` that exposes `NAME`, `HELP`, `ORDER` (its
place in `--help`), `add_arguments(parser)` and `run(args) -> int`; every such module is a command.
Command modules import heavy libraries (cv2, cflib, filterpy, ruckig) inside `run`, so
`swarmplay --help` stays fast.

Exit codes: 0 success, 2 bad usage or bad input (one line on standard error), 1 a failed check.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence
from typing import NoReturn

from swarmplay_rt import commands
from swarmplay_rt.errors import InputError


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on standard error and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="swarmplay",
        description="SwarmPlay-RT: a Crazyflie swarm plays tic-tac-toe against a person.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    modules = [
        importlib.import_module(f"{commands.__name__}.{info.name}")
        for info in pkgutil.iter_modules(commands.__path__)
        if not info.name.startswith("_")
    ]
    for module in sorted(modules, key=lambda m: (m.ORDER, m.NAME)):
        sub = subparsers.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "run", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.run(args))
    except InputError as exc:
        print(f"swarmplay {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
