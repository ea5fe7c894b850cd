"""Thesis reproduction (`slow`): the default config.ini on the thesis' hull
(``[hull] hydrodynamics = frequency``: added mass and damping at the wave frequency) and
seabed law (``[seabed] model = virgin``), 300 s.

Run with ``.venv/bin/python -m pytest -q -m slow tests/test_thesis_reproduction.py``
(~8 min on the 2-core development machine).  The checks are the thesis' Chapter 6
timeline: leg lowering from 1.4 m clearance at 0.6 m/min under 2.5 m, 8 s waves,
repeated spudcan impacts, settlement, the start of platform lifting.
"""

import numpy as np
import pytest

from salacia.config import load_config
from salacia.io.results import open_results
from salacia.runner import run_simulation


@pytest.fixture(scope="module")
def thesis_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("thesis")
    # the thesis' hull model (not the Cummins default) and seabed law: this reproduces the
    # thesis' Chapter 6
    cfg = load_config("config.ini", {"hull.hydrodynamics": "frequency", "seabed.model": "virgin"})
    res = run_simulation(cfg, run_id="thesis", output_dir=out, progress=False)
    ds = open_results(res.run_dir / "results.nc")
    yield res, ds
    ds.close()


@pytest.mark.slow
def test_impact_timeline_and_settlement(thesis_run):
    """First impact 20-80 s (thesis ≈ 45 s), several impacts, the spudcan settles and the
    hull's wave heave decays to < 10 % of its initial amplitude; the hull ends lifted."""
    res, ds = thesis_run
    s = res.summary
    assert res.complete
    assert 20.0 <= s["first_impact_time_s"] <= 80.0
    assert s["impact_count"] >= 3
    assert s["settlement_time_s"] is not None and s["settlement_time_s"] < 290.0
    assert s["hull_heave_final_amplitude_m"] < 0.1 * s["hull_heave_initial_amplitude_m"]
    assert s["hull_lift_m"] > 0.0


@pytest.mark.slow
def test_chord_loads_and_seabed_reaction_signs(thesis_run):
    """Chords in tension (time mean, each chord) while hanging, changing sign during
    penetration; the seabed only pushes (vertical reaction ≥ 0)."""
    res, ds = thesis_run
    t = ds.time.values
    t_hit = res.summary["first_impact_time_s"]
    chord = ds.chord_axial_force.values
    assert np.all(chord[t < t_hit].mean(axis=0) > 0.0)
    after = chord[t > t_hit]
    assert np.all(after.min(axis=0) < 0.0) and np.all(after.max(axis=0) > 0.0)
    assert np.all(ds.seabed_force.values[:, 2] >= 0.0)
    assert np.all(ds.penetration.values >= 0.0)


@pytest.mark.slow
def test_observed_moment_share(thesis_run):
    """Observed β (jacking share of the leg moment, moment-weighted over the run) in the
    issue's 0.45-0.75 (thesis 0.6).  Default guides in contact (clearance 0): measured 0.71,
    between the rigid-leg design value 0.6 and the FE-leg all-contacts-closed 0.76
    (docs/jacking.md).  With 10 mm clearance it would be ≈ 1."""
    res, _ = thesis_run
    beta = res.summary["beta_observed"]
    assert 0.45 <= beta <= 0.75
