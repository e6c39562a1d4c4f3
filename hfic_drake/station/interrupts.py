"""Ctrl-C (SIGINT) and SIGTERM during a command.

While a simulation is advancing (`deferred()`), a signal only records itself: the run ends at
its next chunk (a fraction of a second of wall time), keeps its log and is marked partial.
Anywhere else the signal interrupts at once, as KeyboardInterrupt. The handlers are the
command line's (`handled()`); library use keeps Python's own behaviour.
"""

import contextlib
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    deferring = 0  # depth of deferred() blocks
    received: str | None = None  # the name of the signal received while deferring


_state = _State()


def _handler(signum, frame):
    name = signal.Signals(signum).name
    if _state.deferring:
        _state.received = name
        return
    raise KeyboardInterrupt(name)


@contextlib.contextmanager
def handled():
    """Installs the handlers of SIGINT and SIGTERM for the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    reset()
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


@contextlib.contextmanager
def deferred():
    """Within the block a signal only sets `requested()`; the caller stops when it sees it."""
    _state.deferring += 1
    try:
        yield
    finally:
        _state.deferring -= 1


def requested() -> str | None:
    """The name of the signal received while deferring ("SIGINT", "SIGTERM"), or None."""
    return _state.received


def reset() -> None:
    _state.received = None
