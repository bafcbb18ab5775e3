"""Turn the signals that would kill the runner into a flag, so that it can stop its services
first (no orphaned services, whether the runner is interrupted, terminated or hung up on)."""

import signal

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class StopSignals:
    def __init__(self):
        self.received = None
        self._previous = {}

    def __enter__(self):
        for signum in STOP_SIGNALS:
            self._previous[signum] = signal.signal(signum, self._record)
        return self

    def __exit__(self, *exc):
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        return False

    def _record(self, signum, _frame):
        # The first signal decides the outcome; repeats must not cut the stop sequence short.
        if self.received is None:
            self.received = signum

    @property
    def name(self):
        return signal.Signals(self.received).name if self.received else None

    @property
    def exit_code(self):
        """The shell convention for 'ended by signal N'."""
        return 128 + self.received
