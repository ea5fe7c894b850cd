"""solver.py end to end: run folder, outputs, Ctrl-C, bad --set."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from salacia.io.results import new_run_dir, open_results

ROOT = Path(__file__).resolve().parents[1]
FAST_CASE = ["--set", "control.law=vhz_closed", "--set", "control.samplingFrequency=2000"]


def _solver(*args, **kw):
    return subprocess.run([sys.executable, str(ROOT / "solver.py"), *args], cwd=ROOT, capture_output=True,
                          text=True, **kw)


def test_short_run_writes_every_output(tmp_path):
    """A 1 s run: config as run, run.log, results.nc with the documented variables and
    units at the output rate, summary.json with the docs/user-guide/outputs.md keys, complete."""
    res = _solver("--duration", "1.0", "--run-id", "short", "--output-dir", str(tmp_path), "--no-progress",
                  *FAST_CASE, timeout=600)
    assert res.returncode == 0, res.stderr
    run = tmp_path / "short"
    assert {"config.ini", "results.nc", "summary.json", "run.log"} <= {p.name for p in run.iterdir()}
    assert "law = vhz_closed" in (run / "config.ini").read_text()
    summary = json.loads((run / "summary.json").read_text())
    for key in ("complete", "stop_reason", "t_end_s", "wall_time_s", "simulated_per_wall", "first_impact_time_s",
                "impact_count", "settlement_time_s", "max_penetration_m", "peak_chord_tension_N", "q2_max",
                "peak_pinion_force_N", "pinion_contact_losses", "load_sharing_spread",
                "rack_phase_difference_max_m", "beta_observed", "peak_machine_torque_Nm",
                "peak_torque_over_breakdown", "leg_speed_rms_error_m_s", "energy_regenerated_J",
                "energy_consumed_J", "energy_supplied_J", "energy_chopper_J", "energy_copper_loss_J",
                "energy_airgap_J", "energy_shaft_loss_J", "energy_gear_friction_J", "energy_balance_residual_J",
                "peak_dc_link_voltage_V", "hull_heave_initial_amplitude_m", "hull_heave_final_amplitude_m",
                "hull_lift_m"):
        assert key in summary, key
    # the ideal link: the supply takes the net terminal energy, the books close
    assert summary["energy_supplied_J"] == pytest.approx(summary["energy_consumed_J"]
                                                         - summary["energy_regenerated_J"], rel=1e-9)
    assert abs(summary["energy_balance_residual_J"]) <= 1e-6 * summary["energy_moved_J"]
    assert summary["complete"] is True and summary["t_end_s"] == pytest.approx(1.0)
    assert summary["first_impact_time_s"] is None and summary["impact_count"] == 0
    with open_results(run / "results.nc") as ds:
        assert ds.attrs["complete"] == 1
        assert ds.sizes["time"] == 21  # 20 Hz output rate, both ends
        for name in ("hull_translation", "hull_rotation", "node_displacement", "pinion_force", "machine_torque",
                     "stator_current_ab", "seabed_force", "chord_axial_force", "mode_shape"):
            assert "units" in ds[name].attrs and "long_name" in ds[name].attrs
        assert ds.pinion_force.dims == ("time", "chord", "level", "side")
        assert ds.hull_translation.dims == ds.hull_rotation.dims == ("time", "xyz")
        assert (ds.hull_translation.units, ds.hull_rotation.units) == ("m", "rad")


def test_sigint_leaves_a_readable_incomplete_run(tmp_path):
    """Ctrl-C during a long run: results.nc readable up to the last flush, summary.json
    marked incomplete with the reason."""
    proc = subprocess.Popen([sys.executable, str(ROOT / "solver.py"), "--duration", "300", "--run-id", "killed",
                             "--output-dir", str(tmp_path), "--no-progress", "--set", "output.flushInterval=0.5",
                             *FAST_CASE], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    nc = tmp_path / "killed" / "results.nc"
    deadline = time.time() + 300
    try:
        while time.time() < deadline:
            time.sleep(1.0)
            if nc.exists():
                try:
                    with open_results(nc) as ds:
                        if ds.sizes["time"] >= 20:
                            break
                except Exception:  # header not yet flushed
                    pass
        else:
            pytest.fail("run did not write results in time")
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err  # 128 + SIGINT, apart from a divergence's or a trip's 3
    summary = json.loads((tmp_path / "killed" / "summary.json").read_text())
    assert summary["complete"] is False
    assert "SIGINT" in summary["stop_reason"]
    with open_results(nc) as ds:
        assert ds.attrs["complete"] == 0 and "SIGINT" in ds.attrs["stop_reason"]
        assert ds.sizes["time"] >= 20
        assert float(ds.time[-1]) == pytest.approx(summary["t_end_s"])


@pytest.mark.parametrize("setting, words", [
    ("sea.waveHeight=-1", ["[sea]", "waveHeight", "-1"]),
    ("sea.wavePeriodd=8", ["[sea]", "wavePeriodd", "unknown"]),
    ("control.law=pid", ["[control]", "law", "pid"]),
    ("noSection=3", ["--set", "section.key=value"]),
])
def test_bad_set_is_a_clear_error_and_creates_nothing(tmp_path, setting, words):
    res = _solver("--set", setting, "--output-dir", str(tmp_path / "out"), timeout=120)
    assert res.returncode == 2
    for w in words:
        assert w in res.stderr, (w, res.stderr)
    assert not (tmp_path / "out").exists()


def test_run_ids_never_collide(tmp_path):
    """Two runs started in the same second get distinct folders; an explicit existing id
    is refused."""
    a, _ = new_run_dir(tmp_path)
    b, _ = new_run_dir(tmp_path)
    assert a != b and b.startswith(a.split("-")[0])
    with pytest.raises(FileExistsError):
        new_run_dir(tmp_path, a)


def test_modes_only_prints_the_eigen_analysis():
    res = _solver("--modes-only", timeout=300)
    assert res.returncode == 0, res.stderr
    assert "mode 1:" in res.stdout and "Hz" in res.stdout and "Rayleigh" in res.stdout
