"""pcwtool command line: one subcommand per module of pcwtool.subcommands."""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from pcwtool import subcommands
from pcwtool.errors import ToolError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pcwtool",
        description="Bench tools for the pcw four-caster robot: talk to the controller board "
        "(or its simulation) over any python-can interface, decode and log its CAN traffic, "
        "and evaluate the firmware's control core offline.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="subcommand", metavar="SUBCOMMAND")
    sub.required = True
    # Lazy: a module is imported to register its parser, its heavy imports happen in its func.
    for info in sorted(pkgutil.iter_modules(subcommands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{subcommands.__name__}.{info.name}")
        module.add_subparser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # `pcwtool dbc --signals | head`: the reader left. Point stdout at /dev/null so the
        # interpreter's final flush does not fail again (the recipe of the Python docs).
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except ToolError as exc:
        if args.debug:
            raise
        print(f"pcwtool {args.subcommand}: {exc}", file=sys.stderr)
        return exc.exit_code
    except Exception as exc:  # noqa: BLE001 - a CLI reports, --debug shows the traceback
        if args.debug:
            raise
        print(f"pcwtool {args.subcommand}: error: {exc}", file=sys.stderr)
        return 1
