"""Reliability under bad input and faults: build-time input errors, drive trips,
interrupts during the build, a full disk, and the exit status of solver.py.

Each test names the failure it guards against.  Runs use the V/Hz drive at 2 kHz
(the law does not matter here) and short durations; the model is built once per module
(BEM from the cache in .cache/bem).
"""

from __future__ import annotations

import errno
import gc
import json
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from salacia import runner, triton
from salacia.drives import protection
from salacia.io import progress, results
from salacia.config import InputError, load_config
from salacia.geometrybuilder import build_model
from salacia.plant import RunOptions
from tests.test_results_cf import check_cf

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config.ini"
CURVES = ROOT / "seabed_curves" / "medium_dense_sand"
FAST = {"control.law": "vhz_closed", "control.samplingFrequency": "2000"}
FAST_ARGS = ["--set", "control.law=vhz_closed", "--set", "control.samplingFrequency=2000"]


def _solver(*args, timeout=300):
    return subprocess.run([sys.executable, str(ROOT / "solver.py"), *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def model():
    return build_model(load_config(CONFIG, FAST), bem_cache_dir=str(ROOT / ".cache" / "bem"))


def _truncated_curves(tmp_path):
    folder = tmp_path / "curves"
    shutil.copytree(CURVES, folder)
    path = folder / "seabedVertical.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    path.write_text("\n".join(lines[:7 + 89]) + "\n", encoding="utf-8")  # 7 header lines, 89 of 401 rows
    return folder


# --------------------------------------------------------------------------- bad input at build


@pytest.mark.parametrize("key, value, words", [
    ("leg.spudcanRadius", "7", ["[leg] spudcanRadius", "spudcan_radius_m=8.0"]),
    ("seabed.shearModulus", "3e7", ["[seabed] shearModulus", "soil_shear_modulus"]),
    ("seabed.curves", "{tmp}/missing", ["[seabed] curves", "folder not found"]),
    ("seabed.curves", "{truncated}", ["[seabed] curves", "seabedVertical.csv, line 96", "truncated: 89 data rows"]),
    ("jacking.levelHeights", "-40,-39,-38", ["[jacking] levelHeights", "below the lowest chord node"]),
    ("guides.upperHeight", "60", ["[guides] upperHeight", "above the highest chord node"]),
    ("hull.panelSize", "0.05", ["[hull] panelSize = 0.05", "would not fit this machine", "finest panelSize"]),
])
def test_build_time_input_error_is_one_line_and_leaves_no_folder(tmp_path, key, value, words):
    # Reference: each is one InputError line, found while the model is built and before any
    # run folder exists: no traceback, no orphan folder (and panelSize 0.05 is refused
    # before it meshes a 12 TB BEM for minutes)
    value = value.format(tmp=tmp_path, truncated=_truncated_curves(tmp_path) if "truncated" in value else "")
    cfg = load_config(CONFIG, {**FAST, key: value})
    out = tmp_path / "out"
    t0 = time.perf_counter()
    with pytest.raises(InputError) as info:
        runner.run_simulation(cfg, output_dir=out, progress=False)
    message = str(info.value)
    assert len(message.splitlines()) == 1, message
    for w in words:
        assert w in message, (w, message)
    assert not out.exists()
    assert time.perf_counter() - t0 < 30.0  # found before the BEM and the eigen-analysis


def test_solver_build_error_is_one_line_rc2_and_no_folder(tmp_path):
    res = _solver("--duration", "0.05", "--output-dir", str(tmp_path / "out"), "--no-progress", *FAST_ARGS,
                  "--set", "jacking.levelHeights=-40,-39,-38")
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: config.ini with overrides: [jacking] levelHeights "
                                                   "(override) = '-40, -39, -38'"), res.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("setting, words", [
    ("control.samplingFrequency=1", ["[control] samplingFrequency (override) = 1.0", "f_s >= 2025 Hz"]),
    ("simulation.legHandlingVelocity=-0.1", ["legHandlingVelocity", "v_max = r_p ω_n / n_g"]),
])
def test_solver_refuses_a_drive_that_cannot_work(tmp_path, setting, words):
    # Reference: DTC at 1 Hz would run to "complete": true with rotor -46 000 rad/s, 6 700 A;
    # -0.1 m/s would saturate the drive at 0.017 m/s without a word
    args = ["--set", setting] if "samplingFrequency" in setting else [*FAST_ARGS, "--set", setting]
    res = _solver("--duration", "0.05", "--output-dir", str(tmp_path / "out"), *args)
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    for w in words:
        assert w in res.stderr, (w, res.stderr)
    assert not (tmp_path / "out").exists()


def test_refused_run_id_and_unusable_output_folder_are_one_line(tmp_path):
    # Reference: a refused run id and an unusable output folder are one line each, no traceback
    (tmp_path / "out" / "taken").mkdir(parents=True)
    res = _solver("--run-id", "taken", "--output-dir", str(tmp_path / "out"), *FAST_ARGS)
    assert res.returncode == 2 and "Traceback" not in res.stderr and "exists" in res.stderr, res.stderr
    assert list((tmp_path / "out").iterdir()) == [tmp_path / "out" / "taken"]
    (tmp_path / "a_file").write_text("x")
    res = _solver("--output-dir", str(tmp_path / "a_file" / "runs"), *FAST_ARGS)
    assert res.returncode == 2 and "Traceback" not in res.stderr and "is not a folder" in res.stderr, res.stderr
    res = _solver("--run-id", "../escape", "--output-dir", str(tmp_path / "out"), *FAST_ARGS)
    assert res.returncode == 2 and "not a folder name" in res.stderr, res.stderr


# --------------------------------------------------------------------------- drive protection


def test_default_trip_limits_are_the_data_sheet_ratios(model):
    # Reference: salacia.drives.protection — 5 × √2 × 98 A = 693.0 A, between the current at breakdown
    # slip (machine.steady_state: 517.8 A peak) and at locked rotor (764.9 A); 1.5 × 4π 50/4 =
    # 235.62 rad/s; 1.2 × breakdown 1001.9 N m (machine.breakdown at 400 V, 50 Hz) = 1202.3 N m.
    # Exact peaks of 300 s default-case runs (measured): DTC 234 A, 164 rad/s, 0.62 × breakdown;
    # vhz_closed 438 A, 0.93 × breakdown; vhz_open 421 A, 0.85 ×: none may trip (margin >= 1.25).
    from salacia.drives import machine

    sim = triton.Simulation(model.for_run(load_config(CONFIG, FAST)), RunOptions())
    lim = protection.limits_from_config(sim.cfg, model, sim.layout)
    assert lim.current_peak == pytest.approx(5.0 * np.sqrt(2.0) * 98.0, rel=1e-12)
    assert lim.speed == pytest.approx(1.5 * 4.0 * np.pi * 50.0 / 4.0, rel=1e-12)
    assert lim.torque == pytest.approx(1.2 * 1001.89, rel=1e-4)
    s_bd, tau_bd = machine.breakdown(model.machine, 400.0, 50.0)
    i_bd = float(machine.steady_state(model.machine, 400.0, 50.0, s_bd).stator_current) * np.sqrt(2.0)
    i_lr = float(machine.steady_state(model.machine, 400.0, 50.0, 1.0).stator_current) * np.sqrt(2.0)
    assert i_bd < lim.current_peak < i_lr
    for peak, limit in ((234.0, lim.current_peak), (438.0, lim.current_peak), (164.0, lim.speed),
                        (0.93 * tau_bd, lim.torque)):
        assert peak < 0.8 * limit


def _out(n_p=18, i=50.0, tau=100.0, w=90.0):
    out = {"stator_current_ab": np.tile([i, 0.0], (n_p, 1)), "machine_torque": np.full(n_p, tau),
           "rotor_speed": np.full(n_p, w)}
    return out


def test_check_output_names_the_machine_what_and_when():
    lim = protection.ProtectionLimits(693.0, 235.6, 1202.0, "i", "w", "tau", n_levels=3)
    assert protection.check_output(1.0, _out(), lim) is None
    out = _out()
    out["stator_current_ab"][7] = [600.0, -450.0]  # |i| = 750 A
    trip = protection.check_output(2.5, out, lim)
    assert (trip.kind, trip.machine, trip.t) == ("overcurrent", 7, 2.5)
    assert trip.value == pytest.approx(750.0)
    assert "machine 7 (chord B, level 0, side 1)" in trip.message and "t = 2.500000 s" in trip.message
    out = _out(tau=-1300.0)
    assert protection.check_output(0.0, out, lim).kind == "overtorque"
    out = _out(w=-240.0)
    assert protection.check_output(0.0, out, lim).kind == "overspeed"
    out = _out()
    out["rotor_speed"][3] = np.nan  # non-finite: the integrator's own diagnosis, not a trip
    assert protection.check_output(0.0, out, lim) is None


def test_forced_overcurrent_trips_the_run(model, tmp_path):
    # Reference: a drive past its current limit stops the run: complete false, which machine,
    # what, when.  Forced: the limit at 1.0 × the rated peak (138.6 A), which the V/Hz start
    # exceeds within 0.5 s (measured: at 0.25 s).
    cfg = load_config(CONFIG, {**FAST, "protection.overcurrentRatio": "1.0", "simulation.duration": "0.5"})
    res = runner.run_simulation(cfg, run_id="oc", output_dir=tmp_path, progress=False, model=model)
    assert not res.complete and res.outcome == "tripped" and res.exit_code == 3
    summary = json.loads((tmp_path / "oc" / "summary.json").read_text())
    assert summary["complete"] is False and summary["stop_reason"].startswith("drive trip: overcurrent trip")
    trip = summary["trip"]
    assert trip["kind"] == "overcurrent" and 0 <= trip["machine"] < 18 and 0.0 <= trip["t_s"] < 0.5
    assert trip["value"] > trip["limit"] == pytest.approx(np.sqrt(2.0) * 98.0)
    with results.open_results(tmp_path / "oc" / "results.nc") as ds:
        assert ds.attrs["complete"] == 0 and "overcurrent" in ds.attrs["stop_reason"]
        assert float(ds.time[-1]) == pytest.approx(trip["t_s"])  # the tripping sample is written
        i_peak = np.hypot(ds.stator_current_ab[-1, :, 0], ds.stator_current_ab[-1, :, 1])
        assert float(i_peak.max()) == pytest.approx(trip["value"])
    with results.open_results(tmp_path / "oc" / "results.nc") as ds:
        check_cf(ds.load())  # the solver's results.nc follows CF-1.10 (tests/test_results_cf.py)


def test_trip_is_at_the_controller_sample_of_the_first_exceedance(model, tmp_path):
    # Reference: salacia.extremes — the exact peak of the stator current over every controller
    # sample, with its time.  A first run (no trip) gives the peak P at t_P over 2 s (the V/Hz
    # start's current peak, 438 A at 1.38 s, measured); a second,
    # identical up to its trip, has the overcurrent limit at P (1 − 1e-9): only the peak sample
    # exceeds it, so its first exceedance is t_P.  The trip is checked at every controller
    # sample (protection.trip_at_sample): it is at t_P (at most one sample, 0.5 ms, off), not at
    # the next output sample (up to 1/20 s later), and that sample is the last in results.nc.
    base = {**FAST, "simulation.duration": "2.0"}
    ref = runner.run_simulation(load_config(CONFIG, base), run_id="ref", output_dir=tmp_path, progress=False,
                                model=model)
    assert ref.complete
    peaks = json.loads((tmp_path / "ref" / "summary.json").read_text())
    i_peak, t_peak = peaks["peak_stator_current_A"], peaks["peak_stator_current_A_at_s"]
    assert 0.1 < t_peak < 1.9  # inside the run: the trip is not at its end
    ratio = float(i_peak * (1.0 - 1e-9) / (np.sqrt(2.0) * 98.0))
    cfg = load_config(CONFIG, {**base, "protection.overcurrentRatio": repr(ratio)})
    res = runner.run_simulation(cfg, run_id="trip", output_dir=tmp_path, progress=False, model=model)
    assert res.outcome == "tripped"
    trip = json.loads((tmp_path / "trip" / "summary.json").read_text())["trip"]
    T_s = 1.0 / 2000.0
    assert trip["kind"] == "overcurrent" and abs(trip["t_s"] - t_peak) <= T_s, (trip, t_peak)
    assert trip["value"] == pytest.approx(i_peak, rel=1e-9)
    print(f"first exceedance t_P = {t_peak:.6f} s, trip at {trip['t_s']:.6f} s, {i_peak:.2f} A; next output "
          f"sample {0.05 * np.ceil(t_peak / 0.05 - 1e-9):.2f} s")
    with results.open_results(tmp_path / "trip" / "results.nc") as ds:
        assert float(ds.time[-1]) == pytest.approx(trip["t_s"], abs=1e-12)
        i_last = np.hypot(ds.stator_current_ab[-1, :, 0], ds.stator_current_ab[-1, :, 1])
        assert float(i_last.max()) == pytest.approx(trip["value"], rel=1e-9)


def test_trip_record_names_the_first_sample_and_worst_machine():
    # protection.trip_at_sample / trip_at_step on hand-made samples (the compiled kernels
    # called from Python): the first exceedance is kept, later ones do not overwrite it
    from types import SimpleNamespace

    house = SimpleNamespace(pinion_z0=np.array([1.0, 2.0]), guide_z0=np.array([1.5]),
                            pinion_chord=np.array([0, 1]), guide_chord=np.array([2]))
    jp = SimpleNamespace(r_pinion=0.5)
    chord_node_z = np.tile(np.linspace(0.0, 3.0, 4), (3, 1))
    lim = protection.ProtectionLimits(693.0, 235.6, 1202.0, "i", "w", "tau", n_levels=1,
                                      jack_houses=((slice(6, 8), house, jp, chord_node_z),))
    args = protection.trip_args(lim, rotor_speed_at=10, pinion_angle_at=6, n_p=2)
    rec = protection.new_trip_record()
    i_s = np.array([[100.0, 0.0], [0.0, 100.0]])
    assert not protection.trip_at_sample(0.1, i_s, np.array([10.0, 10.0]), args, rec)
    i_s[1] = [600.0, 450.0]  # 750 A
    assert protection.trip_at_sample(0.2, i_s, np.array([2000.0, 10.0]), args, rec)
    assert protection.trip_at_sample(0.3, i_s * 2, np.array([10.0, 10.0]), args, rec)  # kept: the first
    trip = protection.trip_from_record(rec, lim)
    assert (trip.kind, trip.t, trip.machine) == ("overcurrent", 0.2, 1) and trip.value == pytest.approx(750.0)
    assert trip.message.startswith("overcurrent trip at t = 0.200000 s: machine 1 (chord A, level 0, side 1)")
    # the rack end at an accepted step: pinion 1 at s = 2 + 0.5 θ beyond the chord's top node 3 m
    y = np.zeros(12)
    y[6:8] = [0.0, 2.5]  # s = 1.0, 3.25 m; guide point at 1.5 + 0.5 × 1.25
    rec = protection.new_trip_record()
    assert protection.trip_at_step(0.7, y, args, rec)
    trip = protection.trip_from_record(rec, lim)
    assert (trip.kind, trip.t, trip.value) == ("jack_house", 0.7, pytest.approx(0.25))
    assert "pinion 1 (chord B) meshes material coordinate s=3.2500 m" in trip.message
    y[6:8], y[10] = 0.0, -300.0  # inside the chords; rotor 0 over 235.6 rad/s
    rec = protection.new_trip_record()
    assert protection.trip_at_step(0.8, y, args, rec)
    assert protection.trip_from_record(rec, lim).kind == "overspeed"
    y[6] = y[10] = np.nan  # non-finite: the integrator's own diagnosis, not a trip
    assert not protection.trip_at_step(0.9, y, args, protection.new_trip_record())


def test_leg_driven_past_the_rack_end_stops(tmp_path):
    # Reference: a leg driven past the end of its rack stops the run; checked at build only, it
    # would travel 65 m past the end in 20 s with pinion_in_contact 18/18.  Here the top
    # pinion level sits 15 mm below the chords' end (43.54 m above the keel at 35.345 m: the
    # chords end at 78.9 m); at 0.015 m/s it reaches the end after ≈ 1 s; the check at every
    # accepted mechanics step (protection.trip_at_step) gives the trip time, and the run stops
    # at the end of that step's mechanical window (triton.FAST_WINDOW = 2 ms).
    res = _solver("--duration", "3", "--run-id", "rack", "--output-dir", str(tmp_path), "--no-progress",
                  *FAST_ARGS, "--set", "jacking.levelHeights=9,10.5,43.54", "--set",
                  "simulation.legHandlingVelocity=0.015", "--set", "simulation.setpointRampTime=0")
    assert res.returncode == 3, res.stderr
    assert "Traceback" not in res.stderr
    summary = json.loads((tmp_path / "rack" / "summary.json").read_text())
    assert summary["complete"] is False and summary["trip"]["kind"] == "jack_house"
    assert "rack end reached" in summary["stop_reason"] and "outside the chord's nodes" in summary["stop_reason"]
    t_trip = summary["trip"]["t_s"]
    assert 0.3 < t_trip < 2.0
    with results.open_results(tmp_path / "rack" / "results.nc") as ds:
        # the last sample: the end of the tripping step's window, at most FAST_WINDOW after it
        assert 0.0 <= float(ds.time[-1]) - t_trip <= triton.FAST_WINDOW + 1e-12
        # the leg went at most one window past the end: 15 mm + 0.015 m/s × 1 ms + slack
        assert float(ds.leg_extension[-1]) < 0.015 + 0.015 * triton.FAST_WINDOW + 0.01


# --------------------------------------------------------------------------- divergence diagnosis


@pytest.fixture(scope="module")
def sim(model):
    return triton.Simulation(model.for_run(load_config(CONFIG, FAST)), RunOptions())


@pytest.mark.parametrize("block, entry, value, words", [
    ("hull_v", 2, 1.0e3, ["hull_v[2]", "× its scale: √(g L_hull)", "likely cause: hull motion"]),
    ("flux_s_ab", 10, 50.0, ["flux_s_ab[10] (machine 5: chord A, level 2, side 1;", "rated flux 1.04 Wb",
                             "likely cause: machine electrics"]),
    ("pinion_speed", 3, 5.0, ["pinion_speed[3] (machine 3: chord A, level 1, side 1;",
                              "likely cause: rack-pinion mesh"]),
])
def test_diagnosis_blames_the_absurd_block_not_the_turning_rotor(sim, block, entry, value, words):
    # Reference: the largest |state| is usually a rotor angle, which grows without bound in
    # normal operation, so the diagnosis must not blame it.  At t = 1000 s the rotors have
    # turned 9.3e4 rad (93 rad/s, the lowering speed: normal); one entry is absurd (hull heave
    # speed 1 km/s, a stator flux of 50 Wb, a pinion at 5 rad/s = 100 × its synchronous speed):
    # the largest |state| is still the rotor angle, the diagnosis names the absurd entry
    t = 1000.0
    y = sim.y0.copy()
    b = sim.layout.blocks
    y[b["rotor_angle"]] += 93.0 * t
    y[b[block].start + entry] = value
    assert sim.layout.locate(int(np.argmax(np.abs(y))))[0] == "rotor_angle"  # what the old rule blamed
    message = sim.diagnose(t, y)
    assert message.startswith(f"largest state at t = 1000.000000 s in {block}[{entry}] ("), message
    for w in words:
        assert w in message, (w, message)


def test_diagnosis_of_a_sane_state_stays_within_its_scales(sim):
    # the initial state at t = 0 and the rotors turned at the lowering speed after 1000 s: every
    # entry within a few times its scale (the largest: the V/Hz boost's stator flux at
    # standstill, 2.2 × rated); a non-finite entry is named as such
    for t, turned in ((0.0, 0.0), (1000.0, 93.0 * 1000.0)):
        y = sim.y0.copy()
        y[sim.layout.blocks["rotor_angle"]] += turned
        ref, scale, _ = sim.state_scales(t)
        assert np.max(np.abs(y - ref) / scale) < 3.0
        assert "rotor_angle" not in sim.diagnose(t, y)
    y = sim.y0.copy()
    y[sim.layout.blocks["leg_v"].start + 4] = np.nan
    assert sim.diagnose(0.5, y).startswith("non-finite state at t = 0.500000 s in leg_v[4]; likely cause: "
                                           "leg structure")


# --------------------------------------------------------------------------- interrupts


def test_sigint_during_the_build_stops_at_once_without_traceback(tmp_path):
    # Reference: Ctrl-C does not wait for the 10-12 s build.  SIGINT ≈ 2 s after
    # the start (imports or the build): exit status 130, no traceback, and no orphan folder
    # (or, if the build was already done, a folder with an honest summary).
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, str(ROOT / "solver.py"), "--duration", "300", "--run-id", "int",
                             "--output-dir", str(out), "--no-progress", *FAST_ARGS], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(2.0)
        t_sig = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        stop_s = time.perf_counter() - t_sig
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "SIGINT" in err, err
    assert stop_s < 120.0  # at once in Python code; a compiled call (numba, BEM) delays it by its length
    if (out / "int").exists():
        summary = json.loads((out / "int" / "summary.json").read_text())
        assert summary["complete"] is False and "SIGINT" in summary["stop_reason"]
    else:
        assert "nothing was written" in err


def test_second_signal_exits_at_once():
    # Reference: a second Ctrl-C forces an exit.  The guard of a
    # running integration only records the first signal; the second exits with 128 + 2.
    code = textwrap.dedent("""
        import os, signal, sys, time
        from salacia.io.interrupts import SignalGuard
        g = SignalGuard(raising=False).install()
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        print("first:", g.reason, flush=True)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5.0)
        print("still running", flush=True)
    """)
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 130, res.stderr
    assert "first: interrupted by SIGINT" in res.stdout and "still running" not in res.stdout
    assert time.perf_counter() - t0 < 4.0


# --------------------------------------------------------------------------- disk full


def test_disk_full_stops_cleanly_with_a_summary(model, tmp_path, monkeypatch):
    # Reference: a full disk must not crash the run (chained tracebacks, a segfault with rc
    # 139, no summary.json).  A flush that fails with ENOSPC stops the run: the
    # summary says why, results.nc stays readable, exit status 4.
    real_flush = results.ResultsWriter.flush
    calls = {"n": 0}

    def flush(self):
        calls["n"] += 1
        if calls["n"] >= 3:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.path))
        real_flush(self)

    monkeypatch.setattr(results.ResultsWriter, "flush", flush)
    cfg = load_config(CONFIG, {**FAST, "simulation.duration": "1.0", "output.flushInterval": "0.2"})
    res = runner.run_simulation(cfg, run_id="full", output_dir=tmp_path, progress=False, model=model)
    gc.collect()
    assert not res.complete and res.outcome == "output_failed" and res.exit_code == 4
    summary = json.loads((tmp_path / "full" / "summary.json").read_text())
    assert summary["complete"] is False
    assert "output could not be written" in summary["stop_reason"] and "No space left" in summary["stop_reason"]
    assert summary["t_end_s"] < 1.0
    assert not (tmp_path / "full" / runner._RESERVE_NAME).exists()
    monkeypatch.setattr(results.ResultsWriter, "flush", real_flush)
    with results.open_results(tmp_path / "full" / "results.nc") as ds:
        assert ds.sizes["time"] >= 1 and np.all(np.diff(ds.time.values) > 0)


class _FullDisk:
    """A netCDF dataset whose sync fails as netCDF-C does on a full disk."""

    def __init__(self, nc):
        self._nc = nc

    def sync(self):
        raise RuntimeError("No space left on device")

    def __getattr__(self, name):
        return getattr(self._nc, name)


def test_failed_netcdf_write_keeps_the_file_readable_to_its_last_flush(tmp_path):
    # Reference: results.ResultsWriter — netCDF raises RuntimeError("No space
    # left on device"); the writer raises OutputWriteError(ENOSPC), lets go of the file without a
    # second close (which would crash), and sets the header's record count back to the last flush.
    series = {"x": results.Series(("n",), "m", "test")}
    w = results.ResultsWriter(tmp_path / "r.nc", {"n": np.arange(3)}, {}, series, {"run_id": "t"})
    w.append(np.array([0.0, 0.1]), {"x": np.ones((2, 3))})
    w.flush()
    w._nc = _FullDisk(w._nc)
    w.append(np.array([0.2, 0.3]), {"x": np.ones((2, 3))})
    with pytest.raises(results.OutputWriteError) as info:
        w.flush()
    assert info.value.errno == errno.ENOSPC and "holds 2 samples up to t = 0.1 s" in str(info.value)
    gc.collect()
    with pytest.raises(results.OutputWriteError):
        w.append(np.array([0.4]), {"x": np.ones((1, 3))})
    w.close(False, "never written")  # no-op after the failure, no crash
    with results.open_results(tmp_path / "r.nc") as ds:
        assert ds.sizes["time"] == 2 and list(ds.time.values) == [0.0, 0.1]
        assert ds.attrs["stop_reason"].strip().startswith("output could not be written")


# --------------------------------------------------------------------------- small pieces


def test_bem_estimate_and_the_finest_panel_that_fits():
    # Reference: hull.bem_resource_estimate — N = n_x n_y + 2 n_z (n_x + n_y) (1 m: 60 × 20 × 5 →
    # 2000 panels), memory 36 N² B + 50 MB (fitted: +181 MB at 2000, +651 MB at 4204, +2266 MB at
    # 8000 panels measured), time 2.6 s (N/2000)²
    from salacia.hull import model as hull

    est = hull.bem_resource_estimate(60.0, 20.0, 4.878, 1.0)
    assert est.panels == 2000 and est.resolution == (60, 20, 5)
    assert est.memory_bytes == pytest.approx(36.0 * 2000 ** 2 + 50e6)
    assert est.time_s == pytest.approx(2.6)
    assert hull.bem_resource_estimate(60.0, 20.0, 4.878, 0.5).memory_bytes == pytest.approx(36.0 * 8000 ** 2 + 50e6)
    budget = 2.5e9
    finest = hull.finest_panel_size(60.0, 20.0, 4.878, budget)
    assert hull.bem_resource_estimate(60.0, 20.0, 4.878, finest).memory_bytes <= budget
    assert hull.bem_resource_estimate(60.0, 20.0, 4.878, 0.9 * finest).memory_bytes > budget
    assert hull.finest_panel_size(60.0, 20.0, 4.878, 1e3) is None


def test_progress_in_a_log_file_is_throttled(tmp_path):
    # in a non-TTY log a bar writing a line per update would flood it: one line per 5 s
    with open(tmp_path / "log", "w") as f:
        assert progress.mininterval(f) == progress.LOG_INTERVAL == 5.0

    class Tty:
        def isatty(self):
            return True

    assert progress.mininterval(Tty()) == 0.1
