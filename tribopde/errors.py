"""Exceptions raised by tribopde.

Every input problem is reported *before* any solve starts, as an :class:`InputError` whose message
names the parameter and the allowed range; the command line prints that one line and exits with
status 2.  A solve that diverges raises :class:`DivergenceError` after writing its last good state.
"""


class InputError(ValueError):
    """A parameter, case-file key or closure name is invalid; the message names it and its range."""


class DivergenceError(RuntimeError):
    """A solve produced a non-finite or unphysical state; the last good state is already on disk."""


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal (SIGINT: Ctrl-C, or SIGTERM); ``signum`` says which.  The command line
    exits with 128 + signum (130, 143) after writing summary.json with status "interrupted"."""

    def __init__(self, signum):
        import signal
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)


def check_range(name, value, lo=None, hi=None, lo_open=False, hi_open=False, unit=""):
    """Return ``float(value)`` if it lies in the interval, else raise :class:`InputError`.

    The message reads e.g. ``particle.d = -1 is out of range: must be > 0 [m]``.
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r} is not a number") from None
    if x != x:
        raise InputError(f"{name} is NaN: must be a finite number")
    if x in (float("inf"), float("-inf")):
        bounded = "" if lo is None and hi is None else " " + describe_range(lo, hi, lo_open, hi_open)
        raise InputError(f"{name} = {value!r} is not finite: must be a finite number{bounded}"
                         + (f" [{unit}]" if unit else ""))
    ok = True
    if lo is not None:
        ok &= x > lo if lo_open else x >= lo
    if hi is not None:
        ok &= x < hi if hi_open else x <= hi
    if not ok:
        raise InputError(f"{name} = {value!r} is out of range: must be {describe_range(lo, hi, lo_open, hi_open)}"
                         + (f" [{unit}]" if unit else ""))
    return x


def describe_range(lo=None, hi=None, lo_open=False, hi_open=False):
    """Human-readable interval, e.g. ``> 0``, ``in [0, 0.64)``, ``in (-1, 0.5)``."""
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return "any number"
