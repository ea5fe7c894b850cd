"""Bad output folders and damaged results, and studies on a hand-started Dask cluster.

Each test reproduces a fault a hostile user found and checks the README's contract: bad
input gives one line on stderr naming what is wrong and exit status 2, with nothing
written; a damaged results.nc is read up to its last valid sample with a one-line
warning, and is never reported complete.  Truncated files come from the synthetic run
(tests/_synthetic_run.py); a full disk and a read-only file system are simulated in the
process (the writer, or the system calls, raise the system's error).
"""

from __future__ import annotations

import errno
import json
import logging
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import netCDF4
import numpy as np
import pytest

import study as study_cli
from salacia import geometrybuilder
from salacia.post import neptunus
from salacia.io import results
from salacia.study import runner as study_runner
from salacia.post import vtk_export
from salacia.config import InputError, load_config
from tests._synthetic_run import write_synthetic_run

ROOT = Path(__file__).resolve().parents[1]
PY = str(ROOT / ".venv" / "bin" / "python") if (ROOT / ".venv" / "bin" / "python").exists() else sys.executable
DASK = str(Path(PY).with_name("dask"))
#: bytes the hostile user cut results.nc to: the header, the static data and a few of the
#: 81 records of the synthetic run (duration 4 s at 20 Hz)
TRUNCATED_BYTES = 60000
TINY = """[study]
base = {base}
[set]
simulation.duration = {duration}
control.law = vhz_closed
control.samplingFrequency = 2000
"""


def write_study(folder: Path, body: str, duration: float = 0.05, name: str = "s") -> Path:
    path = folder / f"{name}.ini"
    path.write_text(TINY.format(base=ROOT / "config.ini", duration=duration) + body)
    return path


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


# --------------------------------------------------------------------------- a damaged results.nc


def record_layout(whole: Path) -> tuple[int, int]:
    """``(first record's offset, record size)`` [bytes] of a whole netCDF-3 results.nc: its
    records are the file's last bytes, each the time series variables' values of one time
    (float64, a multiple of 4 bytes: no padding)."""
    with netCDF4.Dataset(whole) as nc:
        series = [v for v in nc.variables.values() if v.dimensions[:1] == ("time",)]
        record = sum(int(np.prod(v.shape[1:])) * v.dtype.itemsize for v in series)
        n_records = len(nc.dimensions["time"])
    return whole.stat().st_size - n_records * record, record


def records_within(whole: Path, n_bytes: int) -> int:
    """How many records of the whole results.nc ``whole`` lie wholly in its first ``n_bytes``."""
    start, record = record_layout(whole)
    return max(0, (n_bytes - start) // record)


@pytest.fixture
def truncated(tmp_path):
    """``(output folder, whole run id, truncated run id, records kept)``: the same synthetic
    run, whole and cut to `TRUNCATED_BYTES` (its summary.json still says complete)."""
    whole = write_synthetic_run(tmp_path, "whole", duration=4.0, rate=20.0)
    cut = tmp_path / "cut"
    shutil.copytree(whole, cut)
    os.truncate(cut / "results.nc", TRUNCATED_BYTES)
    n_kept = records_within(whole / "results.nc", TRUNCATED_BYTES)
    assert 1 <= n_kept < 81  # the config text in the header moves the cut
    return tmp_path, "whole", "cut", n_kept


def test_truncated_results_are_read_up_to_the_last_complete_record(truncated, caplog):
    # Reference: netCDF-3 64-bit offset layout (header record count, record size, variable
    # offsets); the whole file's first samples.  Before: time read [0, .05, .1, .15, 0, ...]
    # with the missing data as zeros, silently
    out, whole_id, cut_id, n_kept = truncated
    with results.open_results(out / whole_id / "results.nc") as ds:
        whole = ds.load()
    with caplog.at_level(logging.WARNING, logger="salacia.io.results"):
        with results.open_results(out / cut_id / "results.nc") as ds:
            cut = ds.load()
    n = cut.sizes["time"]
    assert n == n_kept and whole.sizes["time"] == 81
    np.testing.assert_array_equal(cut["time"].values, whole["time"].values[:n])
    for name in results.RUN_SERIES:  # every kept record whole, none zero-filled
        np.testing.assert_array_equal(cut[name].values, whole[name].values[:n], err_msg=name)
    assert int(cut.attrs["complete"]) == 0 and "truncated" in cut.attrs["damaged"]
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "\n" not in warnings[0]
    assert "truncated" in warnings[0] and f"kept the first {n_kept} of 81 samples" in warnings[0]


def test_every_cut_keeps_exactly_the_complete_records(tmp_path):
    # any truncation point: the records kept are those wholly in the file, equal to the original
    path = write_synthetic_run(tmp_path, "r", duration=1.0, rate=20.0) / "results.nc"
    with results.open_results(path) as ds:
        whole = ds.load()
    size = path.stat().st_size
    fixed_end, record = record_layout(path)
    logging.disable(logging.WARNING)
    try:
        for cut_at in (size - 1, fixed_end + 2 * record + 1, fixed_end + record - 1):
            cut = tmp_path / "cut.nc"
            shutil.copy(path, cut)
            os.truncate(cut, cut_at)
            expected = records_within(path, cut_at)
            if expected == 0:
                with pytest.raises(results.ResultsDamagedError, match="no valid sample"):
                    results.open_results(cut)
                continue
            with results.open_results(cut) as ds:
                assert ds.sizes["time"] == expected
                np.testing.assert_array_equal(ds["node_displacement"].values,
                                              whole["node_displacement"].values[:expected])
    finally:
        logging.disable(logging.NOTSET)


def test_time_going_back_is_cut_there_and_the_run_is_incomplete(tmp_path):
    # a whole file whose time goes back to 0 after sample 10 (as a copy taken while written)
    write_synthetic_run(tmp_path, "back", duration=4.0, rate=20.0)
    with netCDF4.Dataset(tmp_path / "back" / "results.nc", "a") as nc:
        nc["time"][10:] = 0.0
    run = neptunus.load_run("back", tmp_path)
    assert run.time.size == 10 and np.all(np.diff(run.time) > 0)
    assert not run.complete and run.summary["complete"] is False
    assert "time is not finite and increasing after sample 10" in run.note


def test_visualiser_on_a_truncated_run_warns_and_never_says_complete(truncated):
    out, _, cut_id, n_kept = truncated
    proc = subprocess.run([PY, str(ROOT / "visualiser.py"), cut_id, "--output-dir", str(out),
                           "--figures", "hull_heave", "--dpi", "40"], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    warned = [line for line in proc.stderr.splitlines() if "salacia.io.results" in line]
    assert len(warned) == 1 and f"kept the first {n_kept} of 81 samples" in warned[0], proc.stderr
    rows = dict(line.split(",", 1) for line in (out / cut_id / "figures" / "summary.csv").read_text().splitlines())
    assert rows["complete"] == "false" and "truncated" in rows["stop_reason"]
    assert "incomplete" in proc.stderr


def test_vtk_export_writes_only_the_valid_samples_and_refuses_a_file_with_none(truncated, capsys):
    out, whole_id, cut_id, n_kept = truncated
    assert vtk_export.main([cut_id, "--output-dir", str(out)]) == 0
    assert f"({n_kept} frames)" in capsys.readouterr().out
    # cut before the first record: nothing valid remains, one line, rc 2, nothing written
    none = out / "none"
    shutil.copytree(out / whole_id, none)
    os.truncate(none / "results.nc", 40000)
    assert vtk_export.main(["none", "--output-dir", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no valid sample" in err and "truncated" in err, err
    assert not (none / "vtk").exists()


# --------------------------------------------------------------------------- study output folder


def _read_only_filesystem(monkeypatch, folder: Path):
    """Every creation under ``folder`` fails with EROFS, as on a read-only mount (a chmod
    does not stop root, who runs CI containers)."""
    real_mkdir, real_open = os.mkdir, os.open
    inside = lambda p: str(os.path.abspath(os.fspath(p))).startswith(str(folder))  # noqa: E731

    def mkdir(path, *args, **kwargs):
        if inside(path):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), os.fspath(path))
        return real_mkdir(path, *args, **kwargs)

    def open_(path, flags, *args, **kwargs):
        if inside(path) and flags & (os.O_CREAT | os.O_WRONLY | os.O_RDWR):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), os.fspath(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "mkdir", mkdir)
    monkeypatch.setattr(os, "open", open_)


@pytest.mark.parametrize("where", ["file", "below a file", "read-only file system", "full disk at the probe"])
def test_unusable_output_dir_is_refused_before_anything_is_created(tmp_path, capsys, monkeypatch, where):
    path = write_study(tmp_path, "[grid]\nsea.waveHeight = 1.0, 2.0\n")
    (tmp_path / "afile").write_text("not a folder")
    out = {"file": tmp_path / "afile", "below a file": tmp_path / "afile" / "sub"}.get(where, tmp_path / "ro")
    words = {"file": "is not a folder", "below a file": "is not a folder",
             "read-only file system": "Read-only file system", "full disk at the probe": "disk full"}[where]
    if where == "read-only file system":
        out.mkdir()
        _read_only_filesystem(monkeypatch, out)
    elif where == "full disk at the probe":
        out.mkdir()

        def fsync(fd):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        monkeypatch.setattr(os, "fsync", fsync)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    rc = study_cli.main([str(path), "--output-dir", str(out), "--workers", "1", "--no-progress"])
    captured = capsys.readouterr()
    line = one_error_line(captured.err)
    assert rc == 2 and "--output-dir" in line and words in line, line
    assert captured.out == ""  # refused before the study is announced
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing created


def test_full_disk_during_the_study_leaves_no_empty_study_folder(tmp_path, capsys, monkeypatch):
    # the disk fills at the first write of study.nc (after the folder, study.ini, study.json
    # and the lock were created): rc 2, one line, and what this study created is removed
    path = write_study(tmp_path, "[grid]\nsea.waveHeight = 1.0, 2.0\n")

    def full(ds, target):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(study_runner, "write_dataset_atomic", full)
    out = tmp_path / "out" / "deeper"
    rc = study_cli.main([str(path), "--output-dir", str(out), "--workers", "1", "--no-progress"])
    line = one_error_line(capsys.readouterr().err)
    assert rc == 2 and "study.nc" in line and "disk full" in line and "nothing was kept" in line, line
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- geometrybuilder modes


@pytest.mark.parametrize("n_modes", ["-1", "0", "100000"])
def test_modes_out_of_range_are_refused_with_the_allowed_range(capsys, n_modes):
    # Reference: eigsh finds at most n_dof - 1 modes; the default leg has 49 nodes x 6 = 294 DOFs
    rc = geometrybuilder.main(["modes", "--config", str(ROOT / "config.ini"), "--n-modes", n_modes])
    line = one_error_line(capsys.readouterr().err)
    assert rc == 2 and f"--n-modes {n_modes}" in line and "allowed 1 .. 293" in line, line


# --------------------------------------------------------------------------- every case checked first


def test_study_case_the_model_checks_refuse_stops_the_study_before_any_case(tmp_path, capsys):
    # the README's soil comparison: soft_clay's curves were generated with G = 2.5 MPa,
    # the base config says 20 MPa; before, the sand case ran first and soft_clay failed, rc 1
    path = write_study(tmp_path, "[grid]\nseabed.curves = seabed_curves/medium_dense_sand, "
                                 "seabed_curves/soft_clay\n")
    out = tmp_path / "out"
    rc = study_cli.main([str(path), "--output-dir", str(out), "--workers", "1", "--no-progress"])
    line = one_error_line(capsys.readouterr().err)
    assert rc == 2, line
    for words in ("case 'curves=seabed_curves_soft_clay'", "[seabed] shearModulus = 20000000.0",
                  "soil_shear_modulus=2500000.0"):
        assert words in line, (words, line)
    assert not out.exists()


def test_check_model_refuses_what_build_model_refuses_before_the_bem():
    cfg = load_config(ROOT / "config.ini", {"seabed.curves": "seabed_curves/soft_clay"})
    with pytest.raises(InputError, match="shearModulus"):
        geometrybuilder.check_model(cfg)
    geometrybuilder.check_model(load_config(ROOT / "config.ini"))  # the shipped config passes


# --------------------------------------------------------------------------- cluster


def test_long_compiled_loops_release_the_gil():
    # a Dask worker's event loop runs beside the case: the compiled loops called from Python
    # must not hold the GIL (numba nogil)
    from salacia import triton
    from salacia.drives.control import kernels as control_kernels

    if not hasattr(triton._run_windows, "targetoptions"):
        pytest.skip("numba disabled")
    for dispatcher in (triton._run_windows, triton.advance_mechanics,
                       *control_kernels.compiled_sample_kernels().values()):
        assert dispatcher.targetoptions.get("nogil") is True, dispatcher


def test_serial_study_status_says_running_with_worker_and_start_time(tmp_path, monkeypatch):
    path = write_study(tmp_path, "[grid]\nsea.waveHeight = 1.0, 2.0\n")
    seen = {}

    def fake_case(task):
        status = json.loads((Path(task.study_dir) / "status.json").read_text())
        seen[task.case] = status["cases"]
        return study_runner.CaseOutcome(task.case, True, "completed", {}, 0.0, "here")
    monkeypatch.setattr(study_runner, "execute_case", fake_case)
    t0 = time.time()
    assert study_cli.main([str(path), "--output-dir", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 0
    first, second = seen["waveHeight=1.0"], seen["waveHeight=2.0"]
    assert first["waveHeight=1.0"]["status"] == "running" and first["waveHeight=2.0"]["status"] == "pending"
    assert second["waveHeight=1.0"]["status"] == "complete" and second["waveHeight=2.0"]["status"] == "running"
    entry = first["waveHeight=1.0"]
    assert entry["worker"] == f"{socket.gethostname()}:{os.getpid()}" and t0 <= entry["started"] <= time.time()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(predicate, timeout_s: float, what: str):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def test_case_on_a_hand_started_cluster_shows_running_and_no_false_dashboard(tmp_path):
    # `dask scheduler --no-dashboard` + `dask worker` started here on 127.0.0.1 (always
    # stopped): status.json says running, with the worker's address and the start time,
    # while the case runs; study.py prints no dashboard address the scheduler does not
    # serve.  The client is stopped once the case runs (SIGTERM: a clean stop, rc 130), so
    # that a cold numba cache in the fresh worker costs no time here
    path = write_study(tmp_path, "[grid]\nsea.waveHeight = 1.0\n")
    out = tmp_path / "out"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    procs = []
    try:
        sched_file = tmp_path / "scheduler.json"
        procs.append(subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(_free_port()),
                                       "--no-dashboard", "--scheduler-file", str(sched_file)], cwd=ROOT, env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        address = _wait_for(lambda: sched_file.is_file() and json.loads(sched_file.read_text())["address"], 60,
                            "the scheduler")
        procs.append(subprocess.Popen([DASK, "worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                                       "--no-dashboard"], cwd=ROOT, env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        t_submitted = time.time()
        client = subprocess.Popen([PY, str(ROOT / "study.py"), str(path), "--scheduler", address, "--output-dir",
                                   str(out), "--no-progress"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        procs.append(client)

        def running():
            for status_path in out.glob("*/status.json"):
                entry = (study_runner.read_json_or_none(status_path) or {}).get("cases", {}).get("waveHeight=1.0", {})
                if entry.get("status") == "running":
                    return entry
            return None
        entry = _wait_for(running, 120, "status.json to say running")
        assert entry["worker"].startswith("tcp://127.0.0.1:") and entry["host"] == socket.gethostname()
        assert t_submitted <= entry["started"] <= time.time() and entry["started_utc"].endswith("Z")
        client.terminate()
        stdout, stderr = client.communicate(timeout=60)
        assert client.returncode == 130, stdout + stderr
        assert "on the Dask scheduler" in stdout and "Dask dashboard" not in stdout, stdout
    finally:
        for proc in procs[::-1]:
            if proc.poll() is None:
                proc.terminate()
        for proc in procs[::-1]:
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)
