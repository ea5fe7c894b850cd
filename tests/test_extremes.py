"""Exact extremes: summary peaks and counts tracked at every accepted step.

Reference: the same run written at every controller sample (``fullRateWindows`` over the
whole run) and at the default output rate.  A 2.5 s run with the spudcan tip 0.1 m above
the seabed and the wave phase turned by 180° so that the hull heaves down first (impacts
within 2 s), V/Hz at 2 kHz so that the full-rate file stays small.  Chord forces are the same
linear map of the leg coordinates evaluated in two orders (the tracker's matrix, the
outputs' full displacements), so they compare to 1e-9 relative.
"""

import json

import numpy as np
import pytest

from salacia import runner
from salacia.io import results
from salacia.config import load_config
from salacia.geometrybuilder import build_model

BASE = {"control.law": "vhz_closed", "control.samplingFrequency": "2000", "leg.spudcanClearance": "0.1", "sea.wavePhase": "180",
        "simulation.duration": "2.5"}
PEAKS = {  # summary key: (results.nc variable, reduction of one sample)
    "max_penetration_m": ("penetration", lambda a: a),
    "peak_seabed_vertical_N": ("seabed_force", lambda a: a[..., 2]),
    "peak_seabed_horizontal_N": ("seabed_force", lambda a: np.hypot(a[..., 0], a[..., 1])),
    "peak_seabed_moment_Nm": ("seabed_moment", lambda a: np.hypot(a[..., 0], a[..., 1])),
    "peak_pinion_force_N": ("pinion_force", lambda a: np.abs(a).reshape(a.shape[0], -1).max(axis=1)),
    "peak_machine_torque_Nm": ("machine_torque", lambda a: np.abs(a).max(axis=1)),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("extremes")
    cfg_full = load_config("config.ini", {**BASE, "output.fullRateWindows": "0-2.5"})
    model = build_model(cfg_full, bem_cache_dir=".cache/bem")
    res = {}
    for name, cfg in (("full", cfg_full), ("default", load_config("config.ini", BASE))):
        r = runner.run_simulation(cfg, run_id=name, output_dir=out, progress=False, model=model)
        assert r.complete, r.stop_reason
        res[name] = (json.loads((out / name / "summary.json").read_text()), results.open_results(out / name / "results.nc"))
    yield res
    for _, ds in res.values():
        ds.close()


def _chord_extremes(ds):
    n = ds["element_axial_force"].values[:, ds["element_type"].values == 0]
    return n.max(), -n.min()


def test_summary_peaks_equal_the_full_rate_maxima_to_the_step(runs):
    """Written at every controller sample, the series' maxima are the tracked peaks up to
    what happens between samples (the mechanics takes 1-3 steps per 0.5 ms sample): the
    peak is never below the sampled maximum and at most 1 % above it; the machine torque,
    tracked at the samples themselves, equals it; the peak times are sample times of the
    maximum's neighbourhood (within 2 samples)."""
    s, ds = runs["full"]
    assert s["impact_count"] >= 1, "the test needs seabed contact"
    t = ds["time"].values
    for key, (var, reduce) in PEAKS.items():
        series = reduce(ds[var].values)
        sampled = float(series.max())
        assert s[key] >= sampled - 1e-9 * abs(sampled), key
        assert s[key] <= sampled + 0.01 * abs(sampled), (key, s[key], sampled)
        assert abs(s[f"{key}_at_s"] - t[int(np.argmax(series))]) <= 2 / 2000 + 1e-9 or s[key] > sampled, key
    assert s["peak_machine_torque_Nm"] == pytest.approx(float(np.abs(ds["machine_torque"].values).max()), rel=1e-12)
    tension, compression = _chord_extremes(ds)
    assert (1 - 1e-9) * tension <= s["peak_chord_tension_N"] <= 1.01 * tension
    assert (1 - 1e-9) * compression <= s["peak_chord_compression_N"] <= 1.01 * compression
    # counts: every transition between samples is seen by the tracker too
    cs = ds["pinion_in_contact"].values.reshape(len(t), -1)
    sampled_losses = int(np.sum((cs[:-1] == 1) & (cs[1:] == 0)))
    assert s["pinion_contact_losses"] >= sampled_losses
    touching = ds["penetration"].values > 0
    sampled_impacts = int(np.sum(touching[1:] & ~touching[:-1]) + touching[0])
    assert s["impact_count"] >= sampled_impacts >= 1


def test_summary_peaks_bound_the_default_rate_samples(runs):
    """At the default output rate (20 Hz) the sampled maxima are lower bounds of the peaks,
    and the exact peaks of the two runs (same physics, only the output differs) agree."""
    s, ds = runs["default"]
    s_full, _ = runs["full"]
    for key, (var, reduce) in PEAKS.items():
        sampled = float(reduce(ds[var].values).max())
        assert s[key] >= sampled - 1e-9 * abs(sampled), key
    tension, compression = _chord_extremes(ds)
    assert s["peak_chord_tension_N"] >= (1 - 1e-9) * tension
    assert s["peak_chord_compression_N"] >= (1 - 1e-9) * compression
    # full-rate windows shorten the mechanical windows, so the runs agree to the tolerances
    for key in PEAKS:
        assert s[key] == pytest.approx(s_full[key], rel=0.02), key


def test_impact_velocity_is_the_spudcan_speed_at_touchdown(runs):
    """The tracked impact velocity (the spudcan node's -dz/dt at the first accepted step of
    each contact episode) against the full-rate output: the backward difference of the
    spudcan's vertical displacement over the 0.5 ms sample interval that ends at the first
    touching sample.  Tolerance 2 % + 2 mm/s: the difference is the mean velocity over the
    interval and the tracker's the velocity at the first touching step (<= 0.5 ms apart),
    under accelerations of a few m/s^2 (hull heave, the first soil resistance)."""
    s, ds = runs["full"]
    assert s["impact_count"] >= 1
    t = ds["time"].values
    z = ds["spudcan_displacement"].values[:, 2]
    touching = ds["penetration"].values > 0
    starts = np.flatnonzero(touching[1:] & ~touching[:-1]) + 1
    assert len(starts) >= 1
    v_down = -(z[starts] - z[starts - 1]) / (t[starts] - t[starts - 1])
    assert np.all(v_down > 0), "each episode starts moving down"
    v_peak = s["peak_impact_velocity_m_s"]
    assert v_peak == pytest.approx(v_down.max(), rel=0.02, abs=2e-3), (v_peak, v_down)
    # its time is one of the episodes' starts, within one sample
    assert np.min(np.abs(t[starts] - s["peak_impact_velocity_m_s_at_s"])) <= 1 / 2000 + 1e-9
    # the default output rate sees the same physics: same peak
    assert runs["default"][0]["peak_impact_velocity_m_s"] == pytest.approx(v_peak, rel=0.02)


def test_bearing_episodes_are_counted_at_every_step(runs):
    """Bearing episodes (the soil pushing, V > 0, while the tip is below the mudline) are
    counted at every accepted step, apart from the contact episodes: the tracker sees
    every episode the full-rate samples see, and the latest one starts at or after the
    latest sampled start (at most one sample before it).  Here every contact episode is a
    touchdown on soil not yet penetrated there, which bears at once: bearing >= impacts
    (a spudcan that falls through its crater can have more contact than bearing)."""
    s, ds = runs["full"]
    t = ds["time"].values
    bearing = (ds["penetration"].values > 0) & (ds["seabed_force"].values[:, 2] > 0)
    starts = np.flatnonzero(bearing[1:] & ~bearing[:-1]) + 1
    sampled = len(starts) + int(bearing[0])
    assert s["bearing_episode_count"] >= sampled >= 1
    assert s["bearing_episode_count"] >= s["impact_count"]
    assert s["last_bearing_start_s"] >= t[starts[-1]] - 1 / 2000 - 1e-9
    assert s["last_bearing_start_s"] >= s["first_impact_time_s"]
