"""pcwsim command line: `pcwsim serve` (also `python -m pcwsim serve`).

The simulator's other entry points keep their own modules: `python -m pcwsim.paper` (the
paper's runs), `python -m pcwsim.scenario` (one move), `python -m pcwsim.hil` (the HIL rig),
`python -m pcwsim.sil` (the SIL benchmark).
"""
from __future__ import annotations

import argparse
import sys


def build_parser() -> argparse.ArgumentParser:
    from . import serve

    parser = argparse.ArgumentParser(
        prog="pcwsim", description="The simulated pcw robot (SIL firmware + plant) as a service.")
    sub = parser.add_subparsers(dest="subcommand", metavar="SUBCOMMAND", required=True)
    serve.add_subparser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
