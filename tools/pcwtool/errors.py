"""Errors the CLI reports in one line (plus a hint), each with its exit status; no heavy imports.

Exit status (README "Exit status"): 0 done; 1 the bus or the robot refused or failed (rejected,
faulted, no answer in time, no such interface, a file the robot's ranges refuse); 2 a usage error
(argparse's, and arguments found wrong after parsing: an unknown bus option, a value outside the
protocol's range); 128 + N interrupted by signal N (130 Ctrl-C, 143 SIGTERM), after DISABLE was
sent when the command had the robot enabled; 141 the reader of stdout went away.
"""

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2


class ToolError(Exception):
    """A failure the tool reports in one line; ``exit_code`` is the process's exit status and
    ``hint`` (optional) says what to do about it."""

    exit_code = EXIT_FAILED

    def __init__(self, message: str, hint: str | None = None) -> None:
        super().__init__(message)
        self.hint = hint


class CommandFailed(ToolError):
    """The controller rejected a command, faulted, or did not do what was asked."""


class NoResponse(ToolError):
    """The controller did not answer in time."""

    def __init__(self, message: str, hint: str | None = None) -> None:
        super().__init__(message, hint or "is the controller powered and on this channel? "
                         "`pcwtool monitor` shows what is on the bus")


class UsageError(ToolError):
    """Arguments that parse but are wrong (reported like argparse's errors, exit status 2)."""

    exit_code = EXIT_USAGE


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM (a KeyboardInterrupt, so every `except KeyboardInterrupt` sees both)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + self.signum

    @property
    def name(self) -> str:
        import signal

        return signal.Signals(self.signum).name


__all__ = ["CommandFailed", "EXIT_FAILED", "EXIT_OK", "EXIT_USAGE", "Interrupted", "NoResponse",
           "ToolError", "UsageError"]
