"""`swarmplay bench`: run the benchmark sections and write BENCHMARKS.md.

Every module of `swarmplay_rt.bench` (not starting with "_") is a section with `TITLE`,
`run(quick) -> dict` and `markdown(result) -> str`.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import os
import pkgutil
import platform
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from swarmplay_rt.errors import InputError

NAME = "bench"
HELP = "measure speed (loop lateness, training, vision, flight tick, demo) and write BENCHMARKS.md"
ORDER = 70


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print all figures as one JSON object")
    parser.add_argument("--only", metavar="SECTION[,SECTION...]", help="run only these sections")
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke run (seconds)")
    parser.add_argument("--write", metavar="FILE", type=Path, help="write the figures as Markdown to FILE")
    parser.add_argument("--list", action="store_true", help="list the sections and exit")
    parser.add_argument(
        "--images",
        metavar="DIR",
        type=Path,
        help="vision: score the reader on a labelled recording (record-camera, then label) instead",
    )


def sections() -> dict[str, ModuleType]:
    from swarmplay_rt import bench

    return {
        info.name: importlib.import_module(f"{bench.__name__}.{info.name}")
        for info in sorted(pkgutil.iter_modules(bench.__path__), key=lambda i: i.name)
        if not info.name.startswith("_")
    }


def selected(only: str | None) -> dict[str, ModuleType]:
    available = sections()
    if not only:
        return available
    names = [name.strip() for name in only.split(",") if name.strip()]
    unknown = [name for name in names if name not in available]
    if unknown:
        raise InputError(f"unknown bench section {', '.join(unknown)}; choose from {', '.join(available)}")
    return {name: available[name] for name in names}


def machine_line() -> str:
    cores = os.cpu_count()
    return f"{platform.machine()}, {cores} cores, Python {platform.python_version()}, {platform.system()}"


def run(args: argparse.Namespace) -> int:
    chosen = selected(args.only)
    if args.list:
        for name, module in chosen.items():
            print(f"{name}: {module.TITLE}")
        return 0
    results: dict[str, dict[str, Any]] = {}
    for name, module in chosen.items():
        if not args.json:
            print(f"running {name} ...", file=sys.stderr, flush=True)
        if args.images is not None and "images" in inspect.signature(module.run).parameters:
            results[name] = module.run(quick=args.quick, images=args.images)
        else:
            results[name] = module.run(quick=args.quick)
    if args.write is not None:
        command = "swarmplay bench" + (" --quick" if args.quick else "")
        if args.only:
            command += f" --only {args.only}"
        command += f" --write {args.write}"
        parts = [
            "# Benchmarks",
            "",
            f"Made by `{command}` on {machine_line()}.",
            "Wall-clock figures on a shared virtual machine: medians are the figures to compare;",
            "tails measure the host as much as the code. Ratios are measured side by side in one run.",
            "",
        ]
        for name, module in chosen.items():
            parts += [f"## {module.TITLE}", "", module.markdown(results[name]).rstrip(), ""]
        args.write.write_text("\n".join(parts))
    if args.json:
        print(json.dumps(results, sort_keys=True))
    elif args.write is None:
        print(json.dumps(results, indent=2, sort_keys=True))
    return 0
