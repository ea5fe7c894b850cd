"""Studies (salacia/study/definition.py, salacia/study/runner.py, salacia/study/results.py, study.py,
salacia/study/figures.py).

Real runs use tiny cases (0.05-0.2 s simulated, vhz_closed at 2 kHz): a case costs
the model build, and each fresh worker process ~10 s of numba compilation first.
Dask runs use real processes: a LocalCluster started by study.py, and a ``dask
scheduler`` + ``dask worker`` started here on 127.0.0.1 (always terminated).
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import study as study_cli
from salacia.study import definition as st
from salacia.study.figures import build_study_figures, make_study_figures
from salacia.study.results import study_dataset, write_dataset_atomic
from salacia.study.runner import CaseOutcome, read_complete_summary, read_json_or_none

ROOT = Path(__file__).resolve().parents[1]
PY = str(ROOT / ".venv" / "bin" / "python") if (ROOT / ".venv" / "bin" / "python").exists() else sys.executable
DASK = str(Path(PY).with_name("dask"))
TINY = """
[set]
simulation.duration = {duration}
control.law = vhz_closed
control.samplingFrequency = 2000
"""


def write_study(tmp_path: Path, name: str, body: str, duration: float = 0.05) -> Path:
    path = tmp_path / f"{name}.ini"
    path.write_text(f"[study]\nbase = {ROOT / 'config.ini'}\n" + TINY.format(duration=duration) + body)
    return path


def run_cli(args, timeout=240, **kw):
    return subprocess.run([PY, str(ROOT / "study.py"), *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, **kw)


def case_dirs(study_dir: Path):
    return sorted(p.name for p in study_dir.iterdir() if p.is_dir() and not p.name.startswith((".", "figures")))


# --------------------------------------------------------------------------- validation (no runs)


@pytest.mark.parametrize("body, key", [
    ("[grid]\nsea.waveHeigt = 1.0, 2.0\n", "sea.waveHeigt"),
    ("[grid]\nsea.waveHeight = -1.0, 2.0\n", "waveHeight"),
    ("[grid]\nsea.waveHeight =\n", "sea.waveHeight"),
    ("[grid]\nsea.waveHeight = 1.0\n[criteria]\nspudcan_impact_velocity_m_s = 1.0\n", "spudcan_impact_velocity_m_s"),
    ("[grid]\nsea.waveHeight = 1.0\n[sweep]\nx = 1\n", "[sweep]"),
    ("[grid]\nsea.seed = -1, 2\n", "seed"),
    ("[one_at_a_time]\nguides.clearance =\n", "guides.clearance"),
    ("[cases]\na = control.strategy=single_inverter | control.law=dtc\n", "strategy"),
])
def test_bad_study_file_fails_before_any_case(tmp_path, capsys, body, key):
    path = write_study(tmp_path, "bad", body)
    rc = study_cli.main([str(path), "--output-dir", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and key in err, err
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written


@pytest.mark.parametrize("body, words", [
    # DTC at 1 Hz (would run to "complete": true with 6 700 A); its bound is 2025 Hz
    ("[cases]\nok = sea.waveHeight=1.0\nslow = control.law=dtc | control.samplingFrequency=1\n",
     ["case 'slow'", "[control] samplingFrequency = 1.0", "too low for DTC", "f_s >= 2025 Hz"]),
    ("[grid]\ncontrol.samplingFrequency = 2000, 500\n",
     ["case 'samplingFrequency=500'", "[control] samplingFrequency = 500.0", "too low for V/Hz"]),
    ("[cases]\nfast = simulation.legHandlingVelocity=-0.1\n",
     ["case 'fast'", "[simulation] legHandlingVelocity = -0.1", "v_max = r_p ω_n / n_g"]),
])
def test_study_case_refused_by_the_run_checks_fails_before_any_case(tmp_path, capsys, body, words):
    # Reference: salacia.geometrybuilder.check_run, which solver.py applies before a run: a study case
    # it would refuse stops the whole study up front, one line naming the case and key, rc 2
    # (load_config alone accepts these values)
    path = write_study(tmp_path, "bad", body)
    rc = study_cli.main([str(path), "--output-dir", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    for w in words:
        assert w in err, (w, err)
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written


def test_grid_skips_a_combination_the_run_checks_refuse(tmp_path):
    # dtc × 2 kHz is refused by check_run (DTC needs >= 2025 Hz) although each value runs in
    # another case: with skipInvalidCombinations it is skipped like a config refusal
    path = write_study(tmp_path, "g", "[grid]\ncontrol.law = vhz_closed, dtc\n"
                                      "control.samplingFrequency = 2000, 25000\n")
    path.write_text(path.read_text().replace("[study]\n", "[study]\nskipInvalidCombinations = true\n", 1))
    s = st.load_study(path, output_root=tmp_path)
    assert [c.name for c, _ in s.skipped] == ["law=dtc,samplingFrequency=2000"]
    assert "too low for DTC" in s.skipped[0][1]
    assert len(s.cases) == 3


def test_cli_override_of_an_axis_and_bad_set_are_refused(tmp_path, capsys):
    path = write_study(tmp_path, "s", "[grid]\nsea.waveHeight = 1.0, 2.0\n")
    assert study_cli.main([str(path), "--set", "sea.waveHeight=3", "--output-dir", str(tmp_path)]) == 2
    assert "sea.waveHeight" in capsys.readouterr().err
    assert study_cli.main([str(path), "--set", "control.samplingFrequency=0", "--output-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "samplingFrequency" in err and len(err.splitlines()) == 1


def test_shipped_studies_expand_validate_and_skip_invalid_combinations(tmp_path):
    cs = st.load_study(ROOT / "studies" / "control_strategies.ini", output_root=tmp_path)
    assert cs.dims == ("control.law", "control.strategy") and cs.shape == (3, 4)
    assert len(cs.cases) == 11 and [c.name for c, _ in cs.skipped] == ["law=dtc,strategy=single_inverter"]
    assert "V/Hz only" in cs.skipped[0][1]
    fs = {n: c.control.sampling_frequency for n, c in cs.configs.items()}
    assert fs["law=dtc,strategy=individual"] == 25000 and fs["law=vhz_open,strategy=common_leg"] == 2000
    assert all(Path(c.hull.bem_cache_dir).is_absolute() and Path(c.seabed.curves).is_absolute()
               for c in cs.configs.values())
    # the thesis' comparisons (§6.2, §6.3, the regular H x T map) keep the thesis'
    # frequency-domain hull, not the Cummins default
    assert all(c.hull.hydrodynamics == "frequency" for c in cs.configs.values())

    sens = st.load_study(ROOT / "studies" / "sensitivity.ini", output_root=tmp_path)
    assert sens.dims == ("parameter", "variation") and list(sens.coords["variation"]) == ["base", "-20%", "+20%"]
    assert len(sens.cases) == 1 + 2 * len(sens.coords["parameter"])
    cfg = sens.configs["meshStiffness=-20pct"]
    assert cfg.jacking.mesh_stiffness == pytest.approx(1.6e9) and cfg.guides.stiffness == pytest.approx(3.792e8)
    assert sens.configs["gearRatio=+20pct"].jacking.gear_ratio == pytest.approx(3900.0)
    assert all(c.hull.hydrodynamics == "frequency" for c in sens.configs.values())

    wk = st.load_study(ROOT / "studies" / "workability_regular.ini", output_root=tmp_path)
    assert wk.dims == ("sea.waveHeight", "sea.wavePeriod") and len(wk.cases) == 24
    assert all(c.hull.hydrodynamics == "frequency" for c in wk.configs.values())
    # the id carries a hash of the study, the base config and the command line
    assert st.load_study(ROOT / "studies" / "workability_regular.ini", {"simulation.duration": "10"},
                         output_root=tmp_path).study_id != wk.study_id
    # irregular seas: every JONSWAP case is valid on the Cummins hull (its peak inside the
    # component band and the BEM grid), seeds are an axis, and every default criterion is used
    wi = st.load_study(ROOT / "studies" / "workability.ini", output_root=tmp_path)
    assert wi.dims == ("sea.significantWaveHeight", "sea.peakPeriod", "sea.seed") and len(wi.cases) == 48
    assert all(c.sea.model == "jonswap" and c.hull.hydrodynamics == "cummins" for c in wi.configs.values())
    assert {c.metric for c in wi.criteria} == set(st.DEFAULT_CRITERIA)


def test_metric_units_from_suffix():
    assert [st.metric_units(k) for k in ("peak_pinion_force_N", "peak_leg_moment_roll_Nm", "max_penetration_m",
                                         "first_impact_time_s", "energy_consumed_J", "leg_speed_rms_error_m_s",
                                         "q2_max")] == ["N", "N m", "m", "s", "J", "m/s", "1"]


def _fake_summary(**values):
    base = {"complete": True, "stop_reason": "completed", "t_end_s": 1.0, "q2_max": 0.1,
            "peak_pinion_force_N": 1e6, "peak_torque_over_breakdown": 0.3, "peak_seabed_vertical_N": None,
            "rack_phase_difference_max_m": 0.01, "load_sharing_spread": 0.05, "leg_speed_rms_error_m_s": 1e-4,
            "energy_consumed_J": 1e6, "wall_time_s": 3.0}
    base.update(values)
    return base


def test_criteria_workability_and_figures_from_summaries(tmp_path):
    path = write_study(tmp_path, "wk", "[grid]\nsea.waveHeight = 1.0, 2.0, 3.0\nsea.wavePeriod = 6.0, 8.0\n")
    s = st.load_study(path, output_root=tmp_path)
    pinion = {(1.0, 6.0): 1e6, (2.0, 6.0): 7.0e6, (3.0, 6.0): 1e6,   # H = 2 fails (> 6.59 MN): H = 3 passing does not count
              (1.0, 8.0): 1e6, (2.0, 8.0): 2e6, (3.0, 8.0): 3e6}
    outcomes = {}
    for c in s.cases:
        h, t = (float(v) for _, v in c.overrides)
        outcomes[c.name] = CaseOutcome(c.name, True, "completed", _fake_summary(peak_pinion_force_N=pinion[h, t]))
    outcomes["waveHeight=3.0,wavePeriod=8.0"] = CaseOutcome.failed("waveHeight=3.0,wavePeriod=8.0", "integration failed")
    ds = study_dataset(s, outcomes)
    assert ds["pass"].sel({"sea.waveHeight": 2.0, "sea.wavePeriod": 6.0}) == 0
    assert np.isnan(ds["q2_max"].sel({"sea.waveHeight": 3.0, "sea.wavePeriod": 8.0}))  # failed: NaN
    assert ds["pass"].sel({"sea.waveHeight": 3.0, "sea.wavePeriod": 8.0}) == 0        # and fails
    assert ds["utilisation_peak_seabed_vertical_N"].sel({"sea.waveHeight": 1.0, "sea.wavePeriod": 6.0}) == 0  # no contact
    assert ds["allowable_wave_height"].sel({"sea.wavePeriod": 6.0}) == 1.0
    assert ds["allowable_wave_height"].sel({"sea.wavePeriod": 8.0}) == 2.0
    assert ds["peak_pinion_force_N"].attrs["units"] == "N" and "wall_time_s" not in ds
    assert ds.attrs["study_text"] == path.read_text()
    sd = tmp_path / s.study_id
    sd.mkdir()
    write_dataset_atomic(ds, sd / "study.nc")
    report = make_study_figures(sd)
    assert {p.name for p in report.written} == {"workability.png", "utilisation.png"}  # not a [cases] study

    # strategy comparison and tornado from the shipped studies' shapes
    cs = st.load_study(ROOT / "studies" / "control_strategies.ini", output_root=tmp_path)
    ds = study_dataset(cs, {c.name: CaseOutcome(c.name, True, "completed", _fake_summary()) for c in cs.cases})
    figs, _ = build_study_figures(ds)
    assert "strategy_comparison" in dict(figs)
    sens = st.load_study(ROOT / "studies" / "sensitivity.ini", output_root=tmp_path)
    ds = study_dataset(sens, {c.name: CaseOutcome(c.name, True, "completed", _fake_summary(
        q2_max=0.1 + 0.01 * i)) for i, c in enumerate(sens.cases)})
    figs, _ = build_study_figures(ds)
    assert "tornado_q2_max" in dict(figs)
    # a [cases] study (the four-leg strategies): one bar per case and metric, a failed case marked
    fl = st.load_study(ROOT / "studies" / "four_leg_strategies.ini", output_root=tmp_path)
    outcomes = {c.name: CaseOutcome(c.name, True, "completed", _fake_summary(
        peak_pinion_force_N=1e6 * (1 + i), leg_load_unbalance_max=0.1 * i)) for i, c in enumerate(fl.cases)}
    outcomes["individual"] = CaseOutcome.failed("individual", "integration failed")
    ds = study_dataset(fl, outcomes)
    assert ds["leg_load_unbalance_max"].sel(case="common_leg") == pytest.approx(0.1)
    figs, skipped = build_study_figures(ds)
    assert "case_comparison" in dict(figs) and ("strategy_comparison", "no control.law x control.strategy axes") in skipped


def test_second_start_refused_while_locked(tmp_path, capsys):
    path = write_study(tmp_path, "locked", "[grid]\nsea.waveHeight = 1.0\n")
    s = st.load_study(path, output_root=tmp_path)
    s.study_dir.mkdir(parents=True)
    (s.study_dir / "study.lock").write_text(json.dumps({"host": socket.gethostname(), "pid": os.getpid()}))
    assert study_cli.main([str(path), "--output-dir", str(tmp_path), "--no-progress", "--workers", "1"]) == 3
    assert "already running" in capsys.readouterr().err
    assert case_dirs(s.study_dir) == []


# --------------------------------------------------------------------------- real runs


def test_serial_and_dask_give_identical_study_nc(tmp_path):
    path = write_study(tmp_path, "pair", "[grid]\nsea.waveHeight = 2.0, 3.0\n"
                                         "control.strategy = common_chord, individual\n")
    serial = run_cli([str(path), "--workers", "1", "--output-dir", str(tmp_path / "serial"), "--no-progress"])
    assert serial.returncode == 0, serial.stderr[-2000:]
    dask = run_cli([str(path), "--workers", "2", "--output-dir", str(tmp_path / "dask"), "--no-progress"])
    assert dask.returncode == 0, dask.stderr[-2000:]
    assert "Dask dashboard" in dask.stdout
    sid = st.load_study(path).study_id
    a = xr.load_dataset(tmp_path / "serial" / sid / "study.nc")
    b = xr.load_dataset(tmp_path / "dask" / sid / "study.nc")
    xr.testing.assert_identical(a, b)
    assert a["peak_pinion_force_N"].dims == ("sea.waveHeight", "control.strategy")
    assert list(a["control.strategy"].values) == ["common_chord", "individual"]
    assert np.all(a["complete"].values == 1) and np.all(np.isfinite(a["q2_max"].values))
    for case in case_dirs(tmp_path / "dask" / sid):
        assert {"config.ini", "results.nc", "summary.json", "run.log"} <= {p.name for p in (tmp_path / "dask" / sid / case).iterdir()}
    status = json.loads((tmp_path / "dask" / sid / "status.json").read_text())
    assert len({c["worker"] for c in status["cases"].values()}) == 2  # both workers ran cases


def test_failed_case_is_recorded_and_resume_reruns_only_incomplete_cases(tmp_path, capsys):
    path = write_study(tmp_path, "faults", "[cases]\nok = control.strategy=common_chord\n"
                                           "diverges = simulation.minStep=5e-6 | simulation.rtol=1e-12 | "
                                           "simulation.atol=1e-15\n")
    out = tmp_path / "out"
    assert study_cli.main([str(path), "--workers", "1", "--output-dir", str(out), "--no-progress"]) == 1
    sd = out / st.load_study(path).study_id
    ds = xr.load_dataset(sd / "study.nc")
    assert list(ds["complete"].values) == [1.0, 0.0] and list(ds["pass"].values) == [1.0, 0.0]
    assert np.isnan(ds["q2_max"].values[1]) and "integration failed" in str(ds["stop_reason"].values[1])
    summary = json.loads((sd / "diverges" / "summary.json").read_text())
    assert summary["complete"] is False and "step size collapsed" in summary["stop_reason"]
    ok_mtime = (sd / "ok" / "summary.json").stat().st_mtime_ns
    capsys.readouterr()
    # the same study again: "ok" is kept, "diverges" moved aside (never overwritten) and re-run
    assert study_cli.main([str(path), "--workers", "1", "--output-dir", str(out), "--no-progress"]) == 1
    assert "1 finished case(s) kept, 1 to run" in capsys.readouterr().out
    assert (sd / "ok" / "summary.json").stat().st_mtime_ns == ok_mtime
    assert (sd / "diverges.failed-1" / "summary.json").is_file() and (sd / "diverges" / "summary.json").is_file()
    assert not (sd / "study.lock").exists()


def test_tripped_case_is_a_finished_failing_case_that_resume_keeps(tmp_path, capsys):
    """A case that the drives' protection stops (here: an overcurrent limit of 5 % of the rated peak,
    below the magnetising current) is a physical outcome: status "tripped", its
    metrics up to the trip in study.nc, pass 0 with governing criterion drive_trip, no failed
    case (exit 0), and a resume keeps it instead of re-running it."""
    path = write_study(tmp_path, "trips", "[cases]\nok = control.strategy=common_chord\n"
                                          "trips = protection.overcurrentRatio=0.05\n")
    out = tmp_path / "out"
    assert study_cli.main([str(path), "--workers", "1", "--output-dir", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "1 complete, 1 tripped, 0 failed" in text and "tripped trips: drive trip: overcurrent" in text
    sd = out / st.load_study(path).study_id
    ds = xr.load_dataset(sd / "study.nc")
    assert list(ds["complete"].values) == [1.0, 0.0] and list(ds["tripped"].values) == [0.0, 1.0]
    assert list(ds["pass"].values) == [1.0, 0.0]
    assert str(ds["governing_criterion"].values[1]) == "drive_trip" and np.isnan(ds["margin"].values[1])
    assert np.isfinite(ds["peak_machine_torque_Nm"].values[1])  # its peaks up to the trip
    status = json.loads((sd / "status.json").read_text())
    assert status["cases"]["trips"]["status"] == "tripped"
    mtime = (sd / "trips" / "summary.json").stat().st_mtime_ns
    assert study_cli.main([str(path), "--workers", "1", "--output-dir", str(out), "--no-progress"]) == 0
    assert "2 finished case(s) kept, 0 to run" in capsys.readouterr().out
    assert (sd / "trips" / "summary.json").stat().st_mtime_ns == mtime and not (sd / "trips.failed-1").exists()
    # the study's wall time is that of both sittings
    again = json.loads((sd / "status.json").read_text())
    assert again["sittings"] == 2 and again["wall_time_s"] > status["wall_time_s"]


def _wait(predicate, timeout, what):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _running_case(sd: Path):
    """(case, pid) of a case whose worker has started it (lock and run.log there)."""
    for lock in (sd / ".running").glob("*.lock") if (sd / ".running").is_dir() else []:
        case = lock.name[: -len(".lock")]
        held = read_json_or_none(lock)
        if held and (sd / case / "run.log").is_file():
            return case, held["pid"]
    return None


def _complete_cases(sd: Path):
    return [p.parent.name for p in sd.glob("*/summary.json") if read_complete_summary(p.parent)]


def _descendants(pid):
    import psutil

    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _stop(procs):
    import psutil

    for p in procs:
        try:
            p.terminate()
        except (psutil.NoSuchProcess, ProcessLookupError):
            pass
    for p in procs:
        try:
            p.wait(timeout=10)
        except (psutil.TimeoutExpired, subprocess.TimeoutExpired):
            p.kill()
        except psutil.NoSuchProcess:
            pass


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("cluster", ["local", "remote"])
def test_killed_worker_is_retried_and_killed_client_resumes(tmp_path, cluster):
    import psutil

    path = write_study(tmp_path, f"kill-{cluster}", "[grid]\nsea.waveHeight = 1.0, 1.5, 2.0, 2.5\n", duration=0.2)
    out = tmp_path / "out"
    sd = out / st.load_study(path).study_id
    services, extra = [], []
    env = dict(os.environ)
    try:
        if cluster == "remote":
            sched_file = tmp_path / "scheduler.json"
            port = _free_port()
            services.append(subprocess.Popen(
                [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                 "--scheduler-file", str(sched_file)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            address = _wait(lambda: sched_file.is_file() and json.loads(sched_file.read_text())["address"], 60,
                            "the scheduler")
            assert address.startswith("tcp://127.0.0.1:")
            services.append(subprocess.Popen(
                [DASK, "worker", address, "--nworkers", "2", "--nthreads", "1", "--host", "127.0.0.1",
                 "--no-dashboard"], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            args = ["--scheduler", address]
        else:
            args = ["--workers", "2"]
        client = subprocess.Popen([PY, str(ROOT / "study.py"), str(path), *args, "--output-dir", str(out),
                                   "--no-progress"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True)
        killed_case, pid = _wait(lambda: _running_case(sd), 120, "a running case")
        extra += _descendants(client.pid)
        os.kill(pid, signal.SIGKILL)  # a worker dies during its case
        _wait(lambda: _complete_cases(sd), 150, "a complete case")
        extra += _descendants(client.pid)
        client.kill()  # the client dies mid-study
        client.wait(timeout=30)
        assert client.returncode == -signal.SIGKILL
        kept = {c: (sd / c / "summary.json").stat().st_mtime_ns for c in _complete_cases(sd)}
        psutil.wait_procs(extra, timeout=15)  # a LocalCluster's workers go with their client
        resumed = run_cli([str(path), *args, "--output-dir", str(out), "--no-progress"], timeout=200)
        assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-3000:]
        m = re.search(r"resuming, (\d+) finished case\(s\) kept, (\d+) to run", resumed.stdout)
        assert m and int(m.group(1)) >= 1 and int(m.group(2)) >= 1, resumed.stdout
        ds = xr.load_dataset(sd / "study.nc")
        assert np.all(ds["complete"].values == 1) and np.all(np.isfinite(ds["peak_pinion_force_N"].values))
        for case, mtime in kept.items():  # completed cases were kept, not re-run
            assert (sd / case / "summary.json").stat().st_mtime_ns == mtime
        assert (sd / f"{killed_case}.failed-1").is_dir()  # the killed attempt, moved aside
        status = json.loads((sd / "status.json").read_text())
        assert all(c["status"] == "complete" for c in status["cases"].values())
        assert not (sd / "study.lock").exists()
    finally:
        if "client" in locals() and client.poll() is None:
            client.kill()
        _stop([p for p in extra if p.is_running()] if extra else [])
        _stop(services[::-1])
