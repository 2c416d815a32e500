"""Errors the CLI reports in one line, each with its exit status (no heavy imports here)."""


class ToolError(Exception):
    """A failure the tool reports in one line; ``exit_code`` is the process's exit status."""

    exit_code = 1


class CommandFailed(ToolError):
    """The controller rejected a command, faulted, or did not do what was asked."""

    exit_code = 2


class NoResponse(ToolError):
    """The controller did not answer in time."""

    exit_code = 3


__all__ = ["CommandFailed", "NoResponse", "ToolError"]
