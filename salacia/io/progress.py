"""What a run tells its user while it works: one-line notes and progress bars on stderr.

The slow steps of a first run are the hull's BEM sweep (minutes, then cached) and the
compilation of the model's kernels (minutes, once per version of the sources).  Each says
so in one line, once, and a bar with an ETA counts what can be counted (the BEM's
frequencies, the simulated seconds).  Notes and bars appear only inside
`console_progress` (``solver.py`` and `salacia.runner.run_simulation` with progress on);
the notes always go to the log as well.  In a log file (stderr not a terminal) a bar
writes a line every `LOG_INTERVAL` wall seconds, not one per update.
"""

from __future__ import annotations

import contextlib
import logging
import sys

__all__ = ["LOG_INTERVAL", "console_progress", "enabled", "note", "bar", "mininterval"]

LOG = logging.getLogger(__name__)

#: wall seconds between progress lines when stderr is not a terminal (a log file)
LOG_INTERVAL = 5.0

_state = {"depth": 0, "said": set()}


@contextlib.contextmanager
def console_progress(on: bool = True):
    """Show notes and bars on stderr inside this context (``on``); nests."""
    if not on:
        yield
        return
    _state["depth"] += 1
    try:
        yield
    finally:
        _state["depth"] -= 1


def enabled() -> bool:
    """True inside `console_progress`."""
    return _state["depth"] > 0


def note(text: str, *, key: str | None = None, show: bool | None = None) -> None:
    """Log ``text``; inside `console_progress` (or ``show``) also print it on stderr, once
    per process for the same ``key`` (default: the text)."""
    LOG.info("%s", text)
    key = text if key is None else key
    if (enabled() if show is None else show) and key not in _state["said"]:
        _state["said"].add(key)
        print(text, file=sys.stderr, flush=True)


def mininterval(stream=None) -> float:
    """tqdm's ``mininterval`` [s]: 0.1 s on a terminal, `LOG_INTERVAL` in a log file."""
    stream = sys.stderr if stream is None else stream
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):
        tty = False
    return 0.1 if tty else LOG_INTERVAL


def bar(total: float, desc: str, unit: str, *, show: bool | None = None, **kwargs):
    """A tqdm bar on stderr inside `console_progress` (or ``show``), else None."""
    if not (enabled() if show is None else show):
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, mininterval=mininterval(), file=sys.stderr, **kwargs)
