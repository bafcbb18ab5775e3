"""Errors that end a command with a message instead of a traceback."""

USAGE_EXIT = 2
FAILURE_EXIT = 1


class TandemError(Exception):
    """A user-facing error: printed as 'tandem CMD: message', then exit with exit_code."""

    exit_code = FAILURE_EXIT


class UsageError(TandemError):
    """Bad options, bad configuration or a missing input file (exit code 2)."""

    exit_code = USAGE_EXIT


class RunFailure(TandemError):
    """The system itself failed: a service died, a timeout, a stale state (exit code 1)."""

    exit_code = FAILURE_EXIT
