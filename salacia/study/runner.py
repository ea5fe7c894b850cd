"""Running a study: its cases, serially or on Dask, with locks and resume (``study.py``).

This module's one job is execution: `run_study` runs the pending cases of a
`salacia.study.definition.Study` serially in-process, on a `distributed.LocalCluster` or on an
existing Dask scheduler, each with `execute_case` into an ordinary run folder
``output/<study-id>/<case>/`` (`salacia.runner.run_simulation`), and rewrites
``output/<study-id>/study.nc`` (`salacia.study.results.study_dataset`) and
``status.json`` as cases finish.  Dask pickles `execute_case`, `CaseTask` and
`CaseOutcome` (`salacia.study.results`) by reference: workers import them from their modules.

Faults and resume
-----------------
A case that diverges or raises is a failed case (its ``summary.json`` says
``"complete": false`` and ``stop_reason``); the study goes on.  A case that the drives'
protection stops (``stop_reason`` "drive trip: ...") is ``tripped``: a physical outcome that
fails the case (governing criterion ``drive_trip``), kept as finished like a complete one.
A worker that dies
during a case is replaced and the case re-attempted up to ``retries`` times (Dask
``allowed-failures`` for the LocalCluster; ``client.submit(retries=...)`` for errors
outside the run).  Starting the same study again resumes it: case folders whose
``summary.json`` is complete or tripped are kept; any other case folder is moved aside to
``<case>.failed-<n>`` (never overwritten, never deleted) and the case re-run.  The
study folder holds ``study.lock`` (host, PID) while a client runs it: a second start
refuses (`StudyLocked`); a lock whose process is gone is taken over.  Each running
case holds ``.running/<case>.lock`` (host, PID, worker) so that a case still running
on a cluster after its client was killed is waited for, not run twice.

``status.json`` gives every case as ``pending``, ``running`` (from its case lock: the
worker's address, else host:pid, and the start time), ``complete``, ``tripped``,
``failed`` or ``skipped``, and ``wall_time_s``, the study's wall time over all its sittings
(``sittings``: the first run and each resume).  An output folder that cannot be created or
written is refused before anything is created (`check_study_dir`); a write that fails later (disk full) raises
`StudyOutputError` after removing what the study created, unless a case has run there.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import os
import re
import signal
import socket
import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

from salacia.study.definition import Study, StudyError
from salacia.study.results import CaseOutcome, is_tripped, study_dataset, write_dataset_atomic

log = logging.getLogger(__name__)

__all__ = [
    "StudyLocked", "StudyOutputError", "check_study_dir", "StudyLock", "CaseLock", "CaseTask", "CaseOutcome",
    "StudyReport", "execute_case", "run_study", "read_complete_summary", "read_json_or_none", "move_aside",
]


class StudyLocked(RuntimeError):
    """Another live process runs this study (``study.lock``)."""


class StudyOutputError(StudyError):
    """The study folder cannot be created or written (not a folder, read-only, disk full)."""


#: bytes written (and synced) by `check_study_dir`'s probe: a full disk refuses them
PROBE_BYTES = 65536


def _missing_folders(folder: Path) -> list[Path]:
    """``folder`` and its ancestors that do not exist yet, deepest first."""
    missing = []
    while not folder.exists() and folder.parent != folder:
        missing.append(folder)
        folder = folder.parent
    return missing


def check_study_dir(study: Study, where: str = "--output-dir") -> None:
    """Raise `StudyOutputError` now, before anything is created, when the study folder
    cannot be created and written: a path through a file, a read-only folder or file
    system, a full disk (a small probe file is written, synced and removed).  ``where``:
    how the user gave the folder (``--output-dir`` or the base config's ``[output]
    directory``), for the message."""
    root, d = study.output_root, study.study_dir
    shown = f"{where} {root}"
    missing = _missing_folders(d)
    existing = missing[-1].parent if missing else d
    if not existing.is_dir():
        raise StudyOutputError(f"{shown}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise StudyOutputError(f"{shown}: {existing} is not writable (permission denied)")
    probe = existing / f".salacia-probe-{os.getpid()}"
    try:
        fd = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        try:
            os.write(fd, b"\0" * PROBE_BYTES)
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as exc:
        raise StudyOutputError(f"{shown}: cannot write in {existing} ({_why(exc)})") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(probe)


def _why(exc: BaseException) -> str:
    """A write error as a few words: its system message, "disk full" when it is."""
    import errno

    code = getattr(exc, "errno", None)
    text = os.strerror(code) if code else " ".join(str(exc).split())
    return f"{text}: disk full" if code in (errno.ENOSPC, errno.EDQUOT) else text


# =========================================================================== locks


def _host() -> str:
    return socket.gethostname()


def _pid_alive(pid: int) -> bool:
    try:
        import psutil

        try:
            return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False
    except ImportError:  # pragma: no cover - psutil comes with distributed
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True


def read_json_or_none(path: Path):
    """The JSON in ``path``, or None when it is missing, unreadable or half written."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _create_exclusive(path: Path, data: Mapping) -> bool:
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        return False
    with os.fdopen(fd, "w") as fh:
        json.dump(dict(data), fh)
    return True


class StudyLock:
    """``study.lock``: host and PID of the client that runs the study (context manager)."""

    def __init__(self, study_dir: Path):
        self.path = Path(study_dir) / "study.lock"

    def __enter__(self):
        me = {"host": _host(), "pid": os.getpid(), "started": _time.time()}
        for _ in range(3):
            if _create_exclusive(self.path, me):
                return self
            held = read_json_or_none(self.path) or {}
            if held.get("host") == me["host"] and isinstance(held.get("pid"), int) and not _pid_alive(held["pid"]):
                log.warning("taking over the stale lock %s of process %s (gone)", self.path, held["pid"])
                with contextlib.suppress(FileNotFoundError):
                    self.path.unlink()
                continue
            if not held:  # being written right now, or unreadable
                _time.sleep(0.2)
                continue
            raise StudyLocked(f"study {self.path.parent.name} is already running (pid {held.get('pid')} on "
                              f"{held.get('host')}; lock {self.path}): wait for it, or remove the lock "
                              "if that process is gone")
        raise StudyLocked(f"could not take the lock {self.path}")

    def __exit__(self, *exc):
        held = read_json_or_none(self.path) or {}
        if held.get("pid") == os.getpid() and held.get("host") == _host():
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()


def _dask_worker_address() -> str | None:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return None


def _worker_alive(address: str) -> bool | None:
    """Whether the Dask worker ``address`` is still known to our scheduler (None: cannot tell)."""
    try:
        from distributed import get_client

        return address in get_client().scheduler_info().get("workers", {})
    except Exception:  # noqa: BLE001 - not in a worker, no scheduler: cannot tell
        return None


class CaseLock:
    """``.running/<case>.lock`` while a case runs: host, PID and Dask worker of its process.

    Taken before the case folder is touched.  A held lock whose process is gone (same
    host and dead PID, or a Dask worker the scheduler no longer has) is stale and taken
    over; a live one is waited for: it is a case whose study client was killed while the
    case went on running on a cluster.
    """

    def __init__(self, study_dir: Path, case: str, poll_s: float = 0.5):
        self.dir = Path(study_dir) / ".running"
        self.path = self.dir / f"{case}.lock"
        self.poll_s = poll_s
        self.waited_for = None

    def __enter__(self):
        self.dir.mkdir(parents=True, exist_ok=True)
        me = {"host": _host(), "pid": os.getpid(), "worker": _dask_worker_address(), "started": _time.time()}
        while True:
            if _create_exclusive(self.path, me):
                return self
            held = read_json_or_none(self.path)
            if held is None:
                _time.sleep(self.poll_s)
                continue
            stale = False
            if held.get("host") == me["host"] and isinstance(held.get("pid"), int) and not _pid_alive(held["pid"]):
                stale = True
            elif held.get("worker") and held.get("host") != me["host"] and _worker_alive(held["worker"]) is False:
                stale = True
            if stale:
                with contextlib.suppress(FileNotFoundError):
                    self.path.unlink()
                continue
            if self.waited_for is None:
                self.waited_for = held
                log.warning("case lock %s held by live process %s on %s: waiting", self.path,
                            held.get("pid"), held.get("host"))
            _time.sleep(self.poll_s)

    def __exit__(self, *exc):
        held = read_json_or_none(self.path) or {}
        if held.get("pid") == os.getpid() and held.get("host") == _host():
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()


# =========================================================================== one case


@dataclass(frozen=True)
class CaseTask:
    """What a worker needs to run one case: the study folder, the case name, its config."""

    study_dir: str
    case: str
    config: object = field(repr=False)


def read_complete_summary(case_dir: Path) -> dict | None:
    """``summary.json`` of a case folder when the case is finished, else None: complete, or
    stopped by a drive trip (`salacia.study.results.is_tripped`, a physical outcome that a
    re-run would repeat)."""
    summary = read_json_or_none(Path(case_dir) / "summary.json")
    if not isinstance(summary, dict):
        return None
    if summary.get("complete") is True or is_tripped(summary.get("stop_reason", "")):
        return summary
    return None


def _kept_outcome(case: str, summary: dict, worker: str, case_dir: Path) -> CaseOutcome:
    """The outcome of a case already finished in ``case_dir`` (`read_complete_summary`'s
    ``summary``): kept, not run again."""
    return CaseOutcome(case, summary.get("complete") is True, summary.get("stop_reason", "completed"), summary,
                       0.0, worker, _attempts_before(case_dir) + 1, kept=True)


def move_aside(case_dir: Path) -> Path:
    """Rename an incomplete case folder to ``<case>.failed-<n>`` (n = 1, 2, … the first free)."""
    case_dir = Path(case_dir)
    for n in itertools.count(1):
        target = case_dir.with_name(f"{case_dir.name}.failed-{n}")
        if not target.exists():
            os.rename(case_dir, target)
            return target
    raise AssertionError("unreachable")


def _attempts_before(case_dir: Path) -> int:
    return sum(1 for p in case_dir.parent.glob(f"{case_dir.name}.failed-*")
               if re.fullmatch(re.escape(case_dir.name) + r"\.failed-\d+", p.name))


def execute_case(task: CaseTask) -> CaseOutcome:
    """Run one case into ``<study_dir>/<case>/`` (on a worker, or in-process when serial).

    Holds `CaseLock`; keeps a complete folder (returns it as ``kept``), moves an
    incomplete one aside, then `salacia.runner.run_simulation` (``progress=False``).  A
    case that diverges or raises returns a failed outcome with the run's own diagnosis;
    it never raises (a killed worker is Dask's to retry).
    """
    from salacia.runner import run_simulation

    study_dir = Path(task.study_dir)
    case_dir = study_dir / task.case
    me = f"{_host()}:{os.getpid()}"
    with CaseLock(study_dir, task.case):
        done = read_complete_summary(case_dir)
        if done is not None:
            return _kept_outcome(task.case, done, me, case_dir)
        if case_dir.exists():
            moved = move_aside(case_dir)
            log.warning("case %s: incomplete folder moved aside to %s", task.case, moved.name)
        attempt = _attempts_before(case_dir) + 1
        t0 = _time.perf_counter()
        try:
            result = run_simulation(task.config, run_id=task.case, output_dir=study_dir, progress=False)
            reason = result.stop_reason
        except Exception as exc:  # noqa: BLE001 - recorded as the case's diagnosis
            reason = f"error: {type(exc).__name__}: {' '.join(str(exc).split())}"
            log.error("case %s failed: %s", task.case, reason)
        wall = _time.perf_counter() - t0
        summary = read_json_or_none(case_dir / "summary.json") or {}
        complete = summary.get("complete") is True
        return CaseOutcome(task.case, complete, summary.get("stop_reason", reason), summary, wall, me, attempt)


# =========================================================================== running a study


@dataclass(frozen=True)
class StudyReport:
    """What `run_study` returns: the study, every case's outcome, how it ran."""

    study: Study
    outcomes: dict
    executor: str
    wall_time_s: float
    kept: tuple[str, ...]

    @property
    def failed(self) -> tuple[str, ...]:
        return tuple(n for n, o in self.outcomes.items() if not o.finished)

    @property
    def tripped(self) -> tuple[str, ...]:
        return tuple(n for n, o in self.outcomes.items() if o.tripped)

    @property
    def dataset_path(self) -> Path:
        return self.study.study_dir / "study.nc"


def _prepare_dir(study: Study) -> None:
    """Create the study folder, or check that an existing one holds this very study."""
    d = study.study_dir
    d.mkdir(parents=True, exist_ok=True)
    meta_path = d / "study.json"
    meta = read_json_or_none(meta_path)
    if meta is not None and meta.get("content_hash") != study.content_hash:
        raise StudyError(f"{d} holds another study (content hash {meta.get('content_hash')}, this one "
                         f"{study.content_hash}): change [study] id, or remove that folder")
    if meta is None:
        from salacia.io.results import write_json_atomic

        (d / "study.ini").write_text(study.text, encoding="utf-8")
        write_json_atomic(meta_path, {
            "study_id": study.study_id, "content_hash": study.content_hash, "study_file": str(study.path),
            "base_config": str(study.base_config), "common_overrides": study.common_overrides,
            "dims": list(study.dims), "cases": {c.name: dict(c.overrides) for c in study.cases},
            "skipped": {c.name: why for c, why in study.skipped}})


def _running_count(study_dir: Path) -> int:
    return sum(1 for _ in (study_dir / ".running").glob("*.lock")) if (study_dir / ".running").is_dir() else 0


def _bokeh_available() -> bool:
    import importlib.util
    return importlib.util.find_spec("bokeh") is not None


def _served_dashboard(client, timeout_s: float = 3.0) -> str | None:
    """The dashboard address the scheduler reports (its ``dashboard`` service: host of its
    address, that port), when the dashboard is served there; None otherwise.  A scheduler
    started with ``--no-dashboard`` still serves HTTP (health, metrics) on that port, but
    not the dashboard's ``/status`` page: the page is asked for."""
    import urllib.error
    import urllib.request

    try:
        info = client.scheduler_info(n_workers=0)
        port = (info.get("services") or {}).get("dashboard")
        address = str(info.get("address") or client.scheduler.address)
    except Exception:  # noqa: BLE001 - no answer: no dashboard line
        return None
    if not port or "://" not in address or address.startswith("inproc"):
        return None
    host = address.split("://", 1)[1].rsplit(":", 1)[0]
    link = f"http://{host}:{port}/status"
    try:
        with urllib.request.urlopen(link, timeout=timeout_s) as response:
            return link if response.status == 200 else None
    except (urllib.error.URLError, OSError, ValueError):
        return None


def run_study(study: Study, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, echo: Callable[[str], None] = print) -> StudyReport:
    """Run a study's pending cases and keep ``study.nc`` up to date.

    Parameters
    ----------
    study : from `load_study`.
    workers : ``1``: serially in this process (no Dask); else a `distributed.LocalCluster`
        of this many single-threaded worker processes (default ``os.cpu_count()``).
    scheduler : address of an existing Dask scheduler (``tcp://host:port``) instead of a
        LocalCluster; its workers need this output folder at the same path.
    progress : tqdm bar over cases (done / running / failed, ETA).
    echo : where the dashboard address and notes go.

    Raises
    ------
    StudyLocked
        Another live client runs this study.
    KeyboardInterrupt
        Ctrl-C / SIGTERM: study.nc and status.json are written first; run again to resume.
    StudyOutputError
        The study folder could not be created or written (a file in its path, read-only,
        disk full): what this call created is removed unless a case has run there.
    """
    created = _missing_folders(study.study_dir)
    try:
        return _run_study(study, workers, scheduler, progress, echo)
    except StudyOutputError as exc:
        raise StudyOutputError(f"{exc}; {_clean_up(study.study_dir, created)}") from None


@contextlib.contextmanager
def _writing(d: Path, what: str, netcdf: bool = False):
    """A failed write of ``what`` in the study folder ``d`` as `StudyOutputError` (netCDF
    reports a failed write as RuntimeError)."""
    errors = (OSError, RuntimeError) if netcdf else OSError
    try:
        yield
    except errors as exc:
        raise StudyOutputError(f"cannot write {what} in {d} ({_why(exc)})") from None


def _clean_up(d: Path, created: Sequence[Path]) -> str:
    """After a failed write: remove the folders this study created (``created``, deepest
    first) unless a case has started in the study folder; what was done, as a few words."""
    if not created:
        return f"{d} existed before and is kept"
    with contextlib.suppress(OSError):
        cases = [p.name for p in d.iterdir() if p.is_dir() and p.name not in (".running", "figures")]
        if cases:
            return f"{d} is kept with {len(cases)} case folder(s): run the same command again to resume"
    import shutil

    shutil.rmtree(d, ignore_errors=True)
    for folder in created[1:]:
        with contextlib.suppress(OSError):
            folder.rmdir()  # only if empty
    return "nothing was kept" if not d.exists() else f"{d} could not be removed"


def _process_gone(held: Mapping) -> bool:
    """Whether the process of a `CaseLock` content is known to be gone (dead on this host)."""
    return held.get("host") == _host() and isinstance(held.get("pid"), int) and not _pid_alive(held["pid"])


def _running_cases(d: Path) -> dict:
    """``{case: lock}`` of the cases running now (their `CaseLock`; a lock of a process gone
    on this host is stale, not running)."""
    running = {}
    folder = d / ".running"
    for lock in sorted(folder.glob("*.lock")) if folder.is_dir() else []:
        held = read_json_or_none(lock)
        if isinstance(held, dict) and not _process_gone(held):
            running[lock.name[: -len(".lock")]] = held
    return running


def _run_study(study: Study, workers: int | None, scheduler: str | None, progress: bool,
               echo: Callable[[str], None]) -> StudyReport:
    t0 = _time.perf_counter()
    d = study.study_dir
    with _writing(d, "the study folder"):
        _prepare_dir(study)
    lock = StudyLock(d)
    with _writing(d, "study.lock"):
        lock.__enter__()
    try:
        outcomes: dict[str, CaseOutcome] = {}
        for case in study.cases:
            summary = read_complete_summary(d / case.name)
            if summary is not None:
                outcomes[case.name] = _kept_outcome(case.name, summary, "", d / case.name)
        kept = tuple(outcomes)
        pending = [c for c in study.cases if c.name not in outcomes]
        if kept:
            echo(f"study {study.study_id}: resuming, {len(kept)} finished case(s) kept, {len(pending)} to run")
        for case, why in study.skipped:
            echo(f"study {study.study_id}: case {case.name} skipped: {why}")
        mode = "serial" if (scheduler is None and workers == 1) else (
            f"scheduler {scheduler}" if scheduler else f"LocalCluster, {workers or os.cpu_count()} workers")
        status = {"executor": mode, "started": _time.time(), "cases": {}}
        # a resumed study's wall time is that of every sitting: the earlier ones' from status.json
        before = read_json_or_none(d / "status.json")
        earlier_s = float(before.get("wall_time_s", 0.0)) if isinstance(before, dict) and isinstance(
            before.get("wall_time_s"), (int, float)) else 0.0
        sittings = (int(before.get("sittings", 1)) if isinstance(before, dict) else 0) + 1
        running: dict = {}  # {case: lock} as last written to status.json

        def save() -> None:
            ds = study_dataset(study, outcomes)
            with _writing(d, "study.nc", netcdf=True):
                write_dataset_atomic(ds, d / "study.nc")
            with _writing(d, "status.json"):
                _write_status(study, outcomes, status, running)

        def record(o: CaseOutcome) -> None:
            outcomes[o.case] = o
            running.pop(o.case, None)
            save()

        def refresh_running(now: dict | None = None) -> None:
            """status.json again when the running cases changed (`CaseLock` files, or ``now``);
            a case whose lock is gone stays running until its outcome is recorded, unless its
            process is gone (a dead worker: Dask runs it again)."""
            if now is None:
                now = _running_cases(d)
                for case, held in running.items():
                    if case not in now and not _process_gone(held):
                        now[case] = held  # finished, its outcome on the way
            now = {k: v for k, v in now.items() if k not in outcomes}
            if {k: v.get("started") for k, v in now.items()} != {k: v.get("started") for k, v in running.items()}:
                running.clear()
                running.update(now)
                with _writing(d, "status.json"):
                    _write_status(study, outcomes, status, running)

        save()
        bar = None
        if progress:
            from tqdm import tqdm

            from salacia.io.progress import mininterval

            # in a log file (not a TTY): one update every few wall seconds, not one per tick
            bar = tqdm(total=len(study.cases), initial=len(kept), unit="case", desc=f"study {study.study_id}",
                       file=sys.stderr, dynamic_ncols=True, mininterval=mininterval(sys.stderr))

        def tick(o: CaseOutcome | None = None, n_running: int | None = None) -> None:
            if n_running is None:  # a Dask study: the cases' locks tell which run
                refresh_running()
            if bar is None:
                return
            if o is not None:
                bar.update(1)
            n_failed = sum(1 for x in outcomes.values() if not x.finished)
            r = _running_count(d) if n_running is None else n_running
            bar.set_postfix_str(f"running {r}, failed {n_failed}", refresh=False)

        tasks = [CaseTask(str(d), c.name, study.configs[c.name]) for c in pending]
        finished = False
        try:
            if pending and mode == "serial":
                for task in tasks:
                    refresh_running({task.case: {"host": _host(), "pid": os.getpid(), "worker": None,
                                                 "started": _time.time()}})
                    tick(n_running=1)
                    o = execute_case(task)
                    record(o)
                    tick(o, n_running=0)
                    if not o.complete and o.stop_reason.startswith("interrupted by SIG"):
                        raise KeyboardInterrupt(o.stop_reason)
            elif pending:
                _run_dask(study, tasks, workers or os.cpu_count() or 1, scheduler, record, tick, echo)
            finished = True
        finally:
            if bar is not None:
                bar.close()
            status["wall_time_s"] = earlier_s + _time.perf_counter() - t0
            status["sittings"] = sittings
            running.clear()
            # after a failed write (disk full) the first error is the one to report
            with contextlib.nullcontext() if finished else contextlib.suppress(StudyOutputError):
                save()
    finally:
        lock.__exit__(None, None, None)
    return StudyReport(study, outcomes, mode, _time.perf_counter() - t0, kept)


def _running_entry(held: Mapping) -> dict:
    """status.json's entry of a running case from its `CaseLock` content: the worker (its
    Dask address, else host:pid), host, pid and start time (s since 1970, and UTC)."""
    started = held.get("started")
    worker = held.get("worker") or f"{held.get('host')}:{held.get('pid')}"
    entry = {"status": "running", "worker": worker, "host": held.get("host"), "pid": held.get("pid"),
             "started": started}
    if isinstance(started, (int, float)):
        entry["started_utc"] = _time.strftime("%Y-%m-%dT%H:%M:%SZ", _time.gmtime(started))
    return entry


def _write_status(study: Study, outcomes: Mapping[str, CaseOutcome], status: dict,
                  running: Mapping[str, Mapping] | None = None) -> None:
    """status.json: every case pending, running (`_running_entry`), complete, failed or skipped."""
    from salacia.io.results import write_json_atomic

    running = running or {}
    cases = {}
    for c in study.cases:
        o = outcomes.get(c.name)
        if o is None:
            cases[c.name] = _running_entry(running[c.name]) if c.name in running else {"status": "pending"}
            continue
        cases[c.name] = {
            "status": "complete" if o.complete else "tripped" if o.tripped else "failed",
            "stop_reason": o.stop_reason,
            "kept": o.kept, "attempt": o.attempt, "worker": o.worker, "wall_time_s": o.wall_time_s,
            "run_wall_time_s": o.summary.get("wall_time_s"), "simulated_per_wall": o.summary.get("simulated_per_wall")}
    for c, why in study.skipped:
        cases[c.name] = {"status": "skipped", "stop_reason": why}
    status["cases"] = cases
    write_json_atomic(study.study_dir / "status.json", status)


def _run_dask(study: Study, tasks: Sequence[CaseTask], n_workers: int, scheduler: str | None,
              record: Callable[[CaseOutcome], None], tick: Callable, echo: Callable[[str], None]) -> None:
    """Submit every task, record outcomes as they finish; cancel and close on interrupt."""
    import uuid

    import dask
    from distributed import Client, LocalCluster, wait
    from distributed.scheduler import KilledWorker

    cluster = None
    old_term = None
    if scheduler:
        client = Client(scheduler, timeout="30s")
        echo(f"study {study.study_id}: {len(tasks)} case(s) on the Dask scheduler {scheduler}")
    else:
        with dask.config.set({"distributed.scheduler.allowed-failures": study.retries}):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address="127.0.0.1:0" if _bokeh_available() else None,
                                   silence_logs=logging.ERROR)
        client = Client(cluster)
        echo(f"study {study.study_id}: {len(tasks)} case(s) on a LocalCluster of {n_workers} "
             "single-threaded worker process(es)")
    if scheduler:
        link = _served_dashboard(client)
        if link:  # a scheduler without a dashboard (dask scheduler --no-dashboard): no line
            echo(f"Dask dashboard: {link}")
    else:
        link = client.dashboard_link if _bokeh_available() else None
        echo(f"Dask dashboard: {link}" if link else "Dask dashboard: not served (pip install 'bokeh>=3.1' to get it)")
    if in_main_thread():
        def on_term(signum, frame):
            raise KeyboardInterrupt(f"interrupted by {signal.Signals(signum).name}")
        old_term = signal.signal(signal.SIGTERM, on_term)
    futures = {}
    try:
        for task in tasks:
            key = f"salacia-case-{study.study_id}-{task.case}-{uuid.uuid4().hex[:8]}"
            futures[client.submit(execute_case, task, key=key, retries=study.retries, pure=False)] = task.case
        remaining = set(futures)
        while remaining:
            try:
                done, remaining = wait(remaining, timeout=1.0, return_when="FIRST_COMPLETED")
            except TimeoutError:
                tick()
                continue
            for fut in done:
                case = futures[fut]
                try:
                    o = fut.result()
                except KilledWorker as exc:
                    o = CaseOutcome.failed(case, f"worker died during the case {study.retries + 1} time(s) "
                                                 f"(Dask KilledWorker): {' '.join(str(exc).split())}")
                except Exception as exc:  # noqa: BLE001 - the study goes on
                    o = CaseOutcome.failed(case, f"error: {type(exc).__name__}: {' '.join(str(exc).split())}")
                record(o)
                tick(o)
    except BaseException:
        with contextlib.suppress(Exception):
            client.cancel(list(futures))
        raise
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        with contextlib.suppress(Exception):
            client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=20)


def in_main_thread() -> bool:
    """Whether this is the main thread (where a SIGTERM handler can be installed)."""
    import threading

    return threading.current_thread() is threading.main_thread()
