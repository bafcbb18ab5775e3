"""tandem monitor: the vendor-neutral DDS monitor (docs/monitoring.md).

The monitor is a C++ program, tandem-monitor, beside the services (it needs the bus and the
message types); this command replaces itself with it, passing every argument on, so that
`tandem monitor --help` is the monitor's own help and Ctrl-C reaches it directly."""

import os

from .errors import UsageError
from .paths import bin_dir


def run(argv, invoked_as):
    executable = os.path.join(bin_dir(invoked_as), "tandem-monitor")
    if not os.access(executable, os.X_OK):
        raise UsageError(f"{executable} not found or not executable: expected the build's "
                         f"tandem-monitor (cmake --build build --target tandem-monitor)")
    os.execv(executable, [executable, *argv])


class _Passthrough:
    """The arguments go to tandem-monitor untouched (it parses them itself)."""

    passthrough = True
    run = staticmethod(run)


COMMAND = _Passthrough()


class _Push:
    """`tandem push ...` is `tandem-monitor push ...` (a participant, keys, a status line)."""

    passthrough = True

    @staticmethod
    def run(argv, invoked_as):
        return run(["push", *argv], invoked_as)


PUSH = _Push()
