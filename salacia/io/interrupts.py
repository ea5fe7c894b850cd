"""Ctrl-C and SIGTERM at any moment of a run; standard library only, so that
`solver.py` can install it before the heavy imports.

`SignalGuard` handles SIGINT and SIGTERM in one of two modes:

* ``raising`` (while the model is built, or before): the first signal raises
  `Interrupted` in the main thread at once, so a build of seconds or minutes stops
  without waiting for it (nothing has been written yet).  `Interrupted` is a
  `KeyboardInterrupt`, not an `Exception`: library code that catches ``Exception`` to
  record a failure and go on (Capytaine's per-problem ``solve_all``, a study's case)
  lets it through, as it does Ctrl-C's own KeyboardInterrupt;
* not raising (while the time integration runs): the first signal only records the
  reason; `salacia.triton.Simulation.run` polls it between its compiled chunks (at most
  `salacia.triton.STOP_POLL_SPAN` of simulated time each, and at every output sample) and
  stops cleanly (results.nc flushed, summary.json says why).

A second signal, in either mode, exits at once with ``os._exit(128 + signum)`` (130 for
SIGINT, 143 for SIGTERM), without unwinding: what was flushed stays readable.  Python
runs signal handlers between bytecodes of the main thread, so a long compiled call (a
JIT-compiled kernel, a pass of its compiler) delays both by its own duration; the hull BEM,
whose influence matrices take tens of seconds each, is solved in a child process while a
raising guard is installed (`raising_guard_installed`).  Guards may nest (solver.py's and
`run_simulation`'s): the count of signals is shared, so a second Ctrl-C always exits.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading

__all__ = ["Interrupted", "SignalGuard", "exit_status", "raising_guard_installed"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_received = {"count": 0, "depth": 0}
_installed: list = []  # the installed guards, innermost (whose handler runs) last


def raising_guard_installed() -> bool:
    """True in the main thread while the innermost installed `SignalGuard` raises: a
    signal must then stop the caller at once, so a long compiled call that holds the
    interpreter (one BEM matrix: tens of seconds) is better run in a child process
    (`salacia.hull.model._solve_bem`)."""
    return (threading.current_thread() is threading.main_thread() and bool(_installed)
            and _installed[-1].raising)


def exit_status(signum: int) -> int:
    """The shell's exit status of a process stopped by ``signum``: 128 + signum."""
    return 128 + int(signum)


class Interrupted(KeyboardInterrupt):
    """A signal stopped the run before its integration started; ``signum``, ``reason``.

    A `KeyboardInterrupt` (a `BaseException`), so that no ``except Exception`` on its way
    up swallows it (module docstring)."""

    def __init__(self, reason: str, signum: int):
        super().__init__(reason)
        self.reason = reason
        self.signum = signum


class SignalGuard:
    """SIGINT/SIGTERM handler of a run (module docstring).  ``raising``: the mode;
    ``reason``/``signum``: the first signal received, None before."""

    def __init__(self, raising: bool = True, what: str = "before the run started"):
        self.raising = raising
        self.what = what
        self.reason: str | None = None
        self.signum: int | None = None
        self._old = {}

    def install(self) -> "SignalGuard":
        if threading.current_thread() is not threading.main_thread():
            return self  # signals go to the main thread only (e.g. a study's worker thread)
        try:
            for s in _SIGNALS:
                self._old[s] = signal.signal(s, self._handle)
        except ValueError:
            self._old = {}
            return self
        _received["depth"] += 1
        _installed.append(self)
        return self

    def restore(self) -> None:
        if not self._old:
            return
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old = {}
        if self in _installed:
            _installed.remove(self)
        _received["depth"] -= 1
        if _received["depth"] <= 0:
            _received["count"] = 0

    @contextlib.contextmanager
    def raising_now(self):
        """A context in which a (first) signal raises `Interrupted` whatever the mode: for a
        call that cannot poll ``reason``, e.g. one that may compile for minutes (the first
        driver call of `salacia.triton.Simulation.run` on a cold numba cache)."""
        raising = self.raising
        self.raising = True
        try:
            yield self
        finally:
            self.raising = raising

    def __enter__(self):
        return self.install()

    def __exit__(self, *exc):
        self.restore()
        return False

    def _handle(self, signum, frame):
        _received["count"] += 1
        name = signal.Signals(signum).name
        if _received["count"] >= 2:
            try:
                os.write(2, f"\n{name} again: exiting at once (status {exit_status(signum)})\n".encode())
            finally:
                os._exit(exit_status(signum))
        self.signum = signum
        self.reason = f"interrupted by {name}"
        if self.raising:
            raise Interrupted(f"{self.reason} {self.what}", signum)
