"""Signals and run names a hostile user tries on solver.py, as real processes.

Ctrl-C / SIGTERM during the hull's BEM solve, between two output samples of a run with a
low output rate, and while solver.py imports its modules; a run id longer than a file
name may be.  The contract (README): a signal stops the run promptly with exit status
128 + signum and one "stopped: ..." line (or an honest summary.json once the run folder
exists); bad input is one line on stderr, exit status 2, and no folder.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from salacia.io.results import RunFolderError, open_results

ROOT = Path(__file__).resolve().parents[1]
FAST_ARGS = ["--set", "control.law=vhz_closed", "--set", "control.samplingFrequency=2000"]

# solver.py as __main__ with its log lines on stderr (the build logs only into run.log otherwise)
_LOGGED_SOLVER = textwrap.dedent("""
    import logging, runpy, sys
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    sys.argv[0] = "solver.py"
    runpy.run_path("solver.py", run_name="__main__")
""")


class _Lines:
    """The stderr lines of a running process, read by a thread (no pipe fills up); in
    text mode a progress bar's carriage returns end lines too."""

    def __init__(self, proc):
        self.lines: list[str] = []
        self.closed = False  # the process closed its stderr (it ended)
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._read, args=(proc.stderr,), daemon=True)
        self._thread.start()

    def _read(self, stream):
        for line in stream:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self.closed = True
            self._cond.notify_all()

    def wait_for(self, words, timeout: float) -> bool:
        """True once a line containing ``words`` (or for which ``words(line)`` is true) has
        been read, False after ``timeout`` s or when the stream ends without one."""
        found = words if callable(words) else (lambda ln: words in ln)
        with self._cond:
            self._cond.wait_for(lambda: self.closed or any(found(ln) for ln in self.lines), timeout)
            return any(found(ln) for ln in self.lines)

    def text(self) -> str:
        self._thread.join(timeout=10)
        return "\n".join(self.lines)


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (Linux /proc), [] where that cannot be read."""
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return found


def _is_spawned_worker(pid: int) -> bool:
    try:
        return "spawn_main" in Path(f"/proc/{pid}/cmdline").read_text()
    except OSError:
        return False


def _signal_and_wait(proc, signum: int, timeout: float) -> float:
    """Send ``signum`` to ``proc`` and wait for it to end: the wall seconds it took [s]."""
    t_signal = time.perf_counter()
    proc.send_signal(signum)
    proc.wait(timeout=timeout)
    return time.perf_counter() - t_signal


def _kill_if_running(proc) -> None:
    """Kill ``proc`` if a failed wait left it running."""
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


# --------------------------------------------------------------------------- BEM


def test_sigint_during_the_hull_bem_stops_at_once(tmp_path):
    # Ctrl-C during the BEM solve of a new hull: Capytaine records an `Exception` of a
    # problem as a failed result and goes on, so the old `Interrupted(Exception)` was
    # swallowed (tens of seconds more solving, then "non-finite results ... use deeper
    # water", rc 1), and an in-process influence matrix holds the interpreter for its
    # whole computation.  Now: rc 130 within seconds, one "stopped:" line, no BEM worker
    # left, nothing written (the BEM cache folder stays empty).
    cache = tmp_path / "bem"
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", _LOGGED_SOLVER, "--duration", "1", "--run-id", "bem",
                             "--output-dir", str(out), "--no-progress", "--set", "hull.panelSize=0.8",
                             "--set", f"hull.bemCacheDir={cache}", *FAST_ARGS],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = _Lines(proc)
    try:
        assert lines.wait_for("hull BEM:", 600), lines.text()  # (a cold numba cache compiles first)
        # the first problem's solve (its line, where the solve runs in this process), else 8 s
        lines.wait_for("Solve ", 8.0)
        time.sleep(1.0)
        workers = [c for c in _children(proc.pid) if _is_spawned_worker(c)]
        stop_s = _signal_and_wait(proc, signal.SIGINT, 30)
    finally:
        _kill_if_running(proc)
    err = lines.text()
    assert proc.returncode == 130, err
    assert stop_s < 10.0, (stop_s, err)
    assert "Traceback" not in err and "non-finite" not in err, err
    stopped = [ln for ln in err.splitlines() if ln.startswith("stopped:")]
    assert len(stopped) == 1 and "SIGINT" in stopped[0] and "nothing was written" in stopped[0], err
    assert not out.exists()
    assert not cache.exists() or not any(cache.iterdir())
    deadline = time.time() + 10.0
    while any(_alive(w) for w in workers) and time.time() < deadline:
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers), workers


# --------------------------------------------------------------------------- run loop


def test_sigterm_between_output_samples_stops_within_a_poll_span(tmp_path):
    # Output every 100 s: the run polled its stop request only at output samples, so a
    # SIGTERM 3 s into a 40 s run was lost (it went on to "complete": true, rc 0).  Here
    # 120 s, so that even a fast machine is still integrating at the first progress line.
    # Now the run polls between driver calls of at most `triton.STOP_POLL_SPAN` simulated
    # seconds: rc 143 at once, an honest summary and a readable results.nc that ends
    # where the run stopped.
    from salacia import triton

    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, str(ROOT / "solver.py"), "--duration", "120", "--run-id", "low",
                             "--output-dir", str(out), "--set", "output.rate=0.01", *FAST_ARGS],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = _Lines(proc)
    nc = out / "low" / "results.nc"

    def integrating(line):  # the progress bar past t = 0 (a cold numba cache compiles first)
        m = re.search(r"\| *([0-9.]+)/120\.0 s simulated", line)
        return m is not None and float(m.group(1)) > 0.0

    try:
        assert lines.wait_for("s simulated", 600), lines.text()  # the model is built, the bar is up
        # (before the poll between output samples, the bar moved at output samples only: none here)
        lines.wait_for(integrating, 600)
        stop_s = _signal_and_wait(proc, signal.SIGTERM, 60)
    finally:
        _kill_if_running(proc)
    err = lines.text()
    assert proc.returncode == 143, err
    assert stop_s < 15.0, stop_s
    summary = json.loads((out / "low" / "summary.json").read_text())
    assert summary["complete"] is False and "SIGTERM" in summary["stop_reason"], summary
    assert 0.0 < summary["t_end_s"] < 120.0
    with open_results(nc) as ds:
        assert ds.attrs["complete"] == 0 and "SIGTERM" in ds.attrs["stop_reason"]
        t = ds.time.values
        # t = 0, then the stop instant (between two output samples, on the poll grid)
        assert t.size == 2 and t[0] == 0.0 and np.all(np.diff(t) > 0), t
        assert float(t[-1]) == pytest.approx(summary["t_end_s"])
        n_poll = round(triton.STOP_POLL_SPAN * 2000)
        assert round(float(t[-1]) * 2000) % n_poll == 0
        assert np.all(np.isfinite(ds.hull_translation.values))


# --------------------------------------------------------------------------- imports

# solver.py as __main__, with a signal sent to itself when it first imports ``target``
_SIGNAL_AT_IMPORT = textwrap.dedent("""
    import os, runpy, signal, sys
    target, signame = sys.argv[1], sys.argv[2]

    class SignalAtImport:
        def find_spec(self, name, path=None, module=None):
            if name == target:
                sys.meta_path.remove(self)
                os.kill(os.getpid(), getattr(signal, signame))
            return None

    sys.meta_path.insert(0, SignalAtImport())
    sys.argv = ["solver.py", *sys.argv[3:]]
    runpy.run_path("solver.py", run_name="__main__")
""")


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("target", ["argparse", "salacia.config", "numpy", "salacia.runner"])
def test_signal_while_solver_imports_is_one_line(tmp_path, target, signame):
    # Ctrl-C in solver.py's first instants printed a KeyboardInterrupt traceback of 22
    # lines (once a numpy ImportError, rc 1), and SIGTERM killed it without a word: the
    # guard was installed after the module-level imports.  Every import point now gives
    # one "stopped:" line and 128 + signum.
    res = subprocess.run([sys.executable, "-c", _SIGNAL_AT_IMPORT, target, signame, "--duration", "0.1",
                          "--output-dir", str(tmp_path / "out"), "--no-progress", *FAST_ARGS],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    signum = getattr(signal, signame)
    assert res.returncode == 128 + signum, res.stderr
    assert len(lines) == 1 and lines[0].startswith("stopped: interrupted by " + signame), res.stderr
    assert "nothing was written" in lines[0]
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- run id


def test_overlong_run_id_is_refused_before_the_build(tmp_path):
    # A 300-character --run-id passed the early checks: the model was built (seconds to
    # minutes) before "File name too long" (rc 2, the output folder created) or, into an
    # existing folder, an OSError (rc 4).  Now one line naming --run-id and the limit,
    # rc 2, before the build, and no folder.
    run_id = "r" * 300
    for out in (tmp_path / "new" / "out", tmp_path):
        before = sorted(p.name for p in tmp_path.iterdir())
        res = subprocess.run([sys.executable, str(ROOT / "solver.py"), "--duration", "0.1", "--run-id", run_id,
                              "--output-dir", str(out), "--no-progress", *FAST_ARGS],
                             cwd=ROOT, capture_output=True, text=True, timeout=300)
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert res.returncode == 2, res.stderr
        assert len(lines) == 1 and lines[0].startswith("error: --run-id"), res.stderr
        assert "300 bytes" in lines[0] and "255" in lines[0] and len(lines[0]) < 300, lines[0]
        assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing created


def test_run_path_limits_count_bytes_and_the_whole_path(tmp_path):
    # NAME_MAX counts bytes of the encoded name (a 2-byte UTF-8 letter counts twice); a
    # folder of --output-dir still to be created and the run folder's whole path count too.
    from salacia.runner import check_run_path

    limit = os.pathconf(tmp_path, "PC_NAME_MAX") if hasattr(os, "pathconf") else 255
    check_run_path(tmp_path, "r" * limit)
    check_run_path(tmp_path, None)
    with pytest.raises(RunFolderError, match=f"at most {limit} bytes"):
        check_run_path(tmp_path, "é" * (limit // 2 + 1))
    with pytest.raises(RunFolderError, match="output folder .*folder 'dddd"):
        check_run_path(tmp_path / ("d" * (limit + 1)) / "out", "run")
    with pytest.raises(RunFolderError, match="path on the file system"):
        check_run_path(tmp_path.joinpath(*["a" * 200] * 25), "run")
    assert list(tmp_path.iterdir()) == []
