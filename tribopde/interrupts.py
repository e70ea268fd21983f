"""Stopping a run cleanly on SIGINT (Ctrl-C) and SIGTERM.

Inside :func:`handled` both signals raise :class:`~tribopde.errors.Interrupted` (a KeyboardInterrupt) in the
main thread, so the time loops' ``finally`` blocks close fields.h5 and the run layer writes summary.json with
status "interrupted".  A block that must not be cut in the middle (an HDF5 append, a chain of numba DEM
kernels) runs inside :func:`deferred`: a signal there is only recorded and raised at the end of the block.
"""
import signal
import threading
from contextlib import contextmanager

from .errors import Interrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_state = {"depth": 0, "pending": None}


def _handler(signum, frame):
    if _state["depth"]:
        _state["pending"] = signum
        return
    raise Interrupted(signum)


@contextmanager
def handled():
    """SIGINT and SIGTERM raise :class:`Interrupted` inside the block (main thread only; elsewhere a no-op);
    the previous handlers come back afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextmanager
def deferred():
    """A signal arriving inside the block is raised as :class:`Interrupted` only when the block ends."""
    _state["depth"] += 1
    try:
        yield
    finally:
        _state["depth"] -= 1
        if not _state["depth"]:
            check()


def check():
    """Raise :class:`Interrupted` if a signal was recorded inside a :func:`deferred` block."""
    signum, _state["pending"] = _state["pending"], None
    if signum is not None:
        raise Interrupted(signum)
