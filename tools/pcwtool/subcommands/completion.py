"""pcwtool completion SHELL: the shell code that completes pcwtool's command line (argcomplete).

    eval "$(pcwtool completion bash)"      # in ~/.bashrc; zsh and fish alike

Completes subcommands, options and their choices, interface names, parameter names (from the
firmware's table when the SIL or core library is built) and message names for monitor --filter.
"""
from __future__ import annotations

import argparse

SHELLS = ("bash", "zsh", "fish", "tcsh", "powershell")


def _run(args: argparse.Namespace) -> int:
    from pcwtool.errors import ToolError

    try:
        import argcomplete
    except ImportError:
        raise ToolError("argcomplete is not installed", hint="`pip install argcomplete` "
                        "(make venv installs it)") from None
    print(argcomplete.shellcode(["pcwtool"], shell=args.shell), end="")
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "completion", help="print the shell code for tab completion (eval it in your shell rc)",
        description="Print the shell code that completes pcwtool's command line (argcomplete): "
        "subcommands, options, choices, interfaces, parameter and message names. "
        "bash: eval \"$(pcwtool completion bash)\" in ~/.bashrc; zsh: the same in ~/.zshrc; "
        "fish: pcwtool completion fish | source.")
    p.add_argument("shell", nargs="?", choices=SHELLS, default="bash",
                   help="the shell (default: bash)")
    p.set_defaults(func=_run)
