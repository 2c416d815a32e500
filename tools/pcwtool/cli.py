"""pcwtool command line: one subcommand per module of pcwtool.subcommands.

What every subcommand gets from here: --version, --debug anywhere on the line, errors as one line
with a hint (exit status in pcwtool.errors), Ctrl-C and SIGTERM raised as pcwtool.errors.
Interrupted (commands that enable the robot send DISABLE before they exit), shell completion.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import signal
import sys

from pcwtool import subcommands
from pcwtool.args import PcwArgumentParser, finish_interface_args
from pcwtool.errors import EXIT_FAILED, EXIT_USAGE, Interrupted, ToolError, UsageError
from pcwtool.safety import signals_to

EPILOG = """exit status:
  0    done
  1    the bus or the robot refused or failed: rejected, faulted, no answer in time,
       no such interface (`status`: the robot is in FAULT or ESTOP)
  2    usage error: unknown option or value, a value outside the protocol's range
  130  interrupted by Ctrl-C (143: SIGTERM); a command that had the robot enabled sent
       DISABLE first. monitor, log and status --watch run until Ctrl-C and exit 0.

Add --debug anywhere for a traceback. Shell completion: eval "$(pcwtool completion bash)"."""


def version_text() -> str:
    from importlib.metadata import PackageNotFoundError, version

    import pcwproto

    try:
        ours = version("pcw")
    except PackageNotFoundError:  # run from a source tree without installing
        ours = "unknown"
    return f"pcwtool {ours} (protocol version {pcwproto.PROTOCOL_VERSION}, protocol/pcw.dbc)"


class _Version(argparse.Action):
    """--version, computed when asked (the protocol version needs the DBC)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="print pcwtool's version and protocol version, then exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = PcwArgumentParser(
        prog="pcwtool",
        description="Bench tools for the pcw four-caster robot: talk to the controller board "
        "(or its simulation) over any python-can interface, decode and log its CAN traffic, "
        "and evaluate the firmware's control core offline.",
        epilog=EPILOG,
    )
    parser.add_argument("--version", action=_Version)
    parser.add_argument("--debug", action="store_true",
                        help="show tracebacks on errors (accepted anywhere on the line)")
    sub = parser.add_subparsers(dest="subcommand", metavar="SUBCOMMAND")
    sub.required = True
    # Lazy: a module is imported to register its parser, its heavy imports happen in its func.
    for info in sorted(pkgutil.iter_modules(subcommands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{subcommands.__name__}.{info.name}")
        module.add_subparser(sub)
    return parser


def _take_debug(argv: list[str]) -> bool:
    """Remove --debug wherever it is (before a `--`), so it works after the subcommand too."""
    end = argv.index("--") if "--" in argv else len(argv)
    found = "--debug" in argv[:end]
    argv[:end] = [a for a in argv[:end] if a != "--debug"]
    return found


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


def _autocomplete(parser: argparse.ArgumentParser) -> None:
    """argcomplete's hook: completes and exits when the shell asks (_ARGCOMPLETE set)."""
    if "_ARGCOMPLETE" not in os.environ:
        return
    try:
        import argcomplete
    except ImportError:
        return
    argcomplete.autocomplete(parser)


def _report(args: argparse.Namespace | None, exc: BaseException, usage: bool = False) -> None:
    name = f"pcwtool {args.subcommand}" if args is not None and args.subcommand else "pcwtool"
    text = str(exc) or type(exc).__name__
    label = "error: " if usage or not isinstance(exc, ToolError) else ""
    print(f"{name}: {label}{text}", file=sys.stderr)
    hint = getattr(exc, "hint", None)
    if hint is None and args is not None and hasattr(args, "interface"):
        from pcwtool.interfaces import open_error_hint

        hint = open_error_hint(args, text)
    if usage and hint is None:
        hint = f"`{name} --help` explains the arguments"
    if hint:
        print(f"{name}: hint: {hint}", file=sys.stderr)


def _logging(debug: bool) -> None:
    """python-can's warnings in pcwtool's one-line style; its socketcand client's note on a frame
    split across two TCP reads (normal on a stream, handled) only with --debug."""
    import logging

    if not logging.getLogger().handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("pcwtool: %(name)s: %(message)s"))
        logging.getLogger().addHandler(handler)
    logging.getLogger("can").setLevel(logging.WARNING)
    logging.getLogger("can.interfaces.socketcand").setLevel(logging.WARNING if debug else logging.ERROR)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = _take_debug(argv)
    _logging(debug)
    parser = build_parser()
    _autocomplete(parser)
    args = None
    # SIGINT and SIGTERM raise Interrupted while a command runs
    with signals_to(_raise_interrupted):
        try:
            args = parser.parse_args(argv)
            args.debug = debug or args.debug
            finish_interface_args(args)
            if hasattr(args, "interface"):
                from pcwtool.interfaces import check_reachable

                check_reachable(args)
            return int(args.func(args) or 0)
        except Interrupted as exc:
            if debug:
                raise
            return exc.exit_code
        except KeyboardInterrupt:  # a Ctrl-C on another thread's handler, or before ours
            return 128 + signal.SIGINT
        except BrokenPipeError:
            # `pcwtool dbc --signals | head`: the reader left. Point stdout at /dev/null so the
            # interpreter's final flush does not fail again (the recipe of the Python docs).
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            return 128 + signal.SIGPIPE
        except UsageError as exc:
            if debug:
                raise
            _report(args, exc, usage=True)
            return EXIT_USAGE
        except ToolError as exc:
            if debug:
                raise
            _report(args, exc)
            return exc.exit_code
        except Exception as exc:  # noqa: BLE001 - a CLI reports, --debug shows the traceback
            if debug:
                raise
            _report(args, exc)
            return EXIT_FAILED
