"""visualiser.py and salacia.post.neptunus on runs in the results format (tests/_synthetic_run.py).

Figures are checked as files (valid PNG/PDF of the thesis size); derived quantities
against closed forms of the synthetic run.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from PIL import Image

import visualiser
from salacia.post import metrics
from salacia.post import neptunus
from salacia.io import results
from tests._synthetic_run import write_synthetic_run

DPI = 60  # small PNGs keep the test fast; size checks scale with it

#: every figure of a one-leg regular-wave run with the frequency-domain hull (the synthetic
#: run: DTC control, all variables); vessel_legs is drawn for several legs only, the sea and
#: hull response spectra for irregular seas, radiation_fit for the Cummins hull
#: (test_irregular_sea_figures), dc_link for [inverter] dcLink = chopper (tests/test_dclink.py)
IRREGULAR_ONLY = {"sea_spectrum", "hull_response_spectra", "radiation_fit"}
EXPECTED = {spec.name for spec in neptunus.FIGURES} - {"vessel_legs", "dc_link"} - IRREGULAR_ONLY


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("output")
    write_synthetic_run(out, "full", duration=3.0, rate=10.0)
    write_synthetic_run(out, "big_wave", duration=3.0, rate=10.0, heave_amplitude=0.8)
    write_synthetic_run(out, "killed", duration=3.0, rate=10.0, stop_at=1.55, include_modes=False)
    write_synthetic_run(out, "hard_kill", duration=3.0, rate=10.0, stop_at=1.0, write_summary=False)
    return out


def _check_png(path, dpi=DPI):
    with Image.open(path) as im:
        im.verify()  # raises on a truncated or corrupt file
    with Image.open(path) as im:
        w, h = im.size
    # saved at full size: 6.3 in wide (thesis text width), 2.6 in up to the A4 text height (9.6 in)
    assert w == round(neptunus.THESIS_WIDTH_IN * dpi), (path.name, w)
    assert 2.5 * dpi <= h <= 9.6 * dpi, (path.name, h)


def test_single_run_writes_every_figure_as_valid_image(runs, capsys):
    rc = visualiser.main(["full", "--output-dir", str(runs), "--dpi", str(DPI)])
    assert rc == 0
    folder = runs / "full" / "figures"
    names = {p.stem for p in folder.glob("*.png")}
    assert names == EXPECTED
    for path in folder.glob("*.png"):
        _check_png(path)
    table = (folder / "summary.csv").read_text()
    assert table == capsys.readouterr().out  # the table is printed as written
    rows = dict(line.split(",", 1) for line in table.strip().splitlines())
    assert rows["metric"] == "full"
    assert rows["beta_observed"] == "0.6"
    assert rows["complete"] == "true"


def test_pdf_format(runs):
    rc = visualiser.main(["full", "--output-dir", str(runs), "--format", "pdf",
                          "--figures", "hull_heave", "mode_shapes"])
    assert rc == 0
    for name in ("hull_heave", "mode_shapes"):
        data = (runs / "full" / "figures" / f"{name}.pdf").read_bytes()
        assert data.startswith(b"%PDF") and b"%%EOF" in data[-1024:]


def test_several_runs_overlay_with_legend_and_side_by_side_table(runs, capsys):
    rc = visualiser.main(["full", "big_wave", "--output-dir", str(runs), "--dpi", str(DPI),
                          "--figures", "hull_heave", "mode_shapes", "leg_extension"])
    assert rc == 0
    folder = runs / "compare_full_big_wave" / "figures"
    assert {p.stem for p in folder.glob("*.png")} == {
        "hull_heave", "leg_extension", "mode_shapes_full", "mode_shapes_big_wave"}
    rows = dict(line.split(",", 1) for line in capsys.readouterr().out.strip().splitlines())
    assert rows["metric"] == "full,big_wave"
    assert rows["hull_heave_initial_amplitude_m"] == "0.5,0.8"
    # the overlaid figure holds one line per run, labelled by run id
    runs_loaded = [neptunus.load_run(r, runs) for r in ("full", "big_wave")]
    figs, _ = neptunus.build_figures(runs_loaded, ["hull_heave"])
    (stem, fig), = figs
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert labels == ["full", "big_wave"]
    peaks = [np.abs(line.get_ydata()).max() for line in fig.axes[0].get_lines()]
    # heave amplitudes 0.5 and 0.8 m sampled at 10 Hz with a 2 s period: peak within 5 %
    assert peaks == pytest.approx([0.5, 0.8], rel=0.05)


def test_unknown_run_id_is_a_clear_error(runs, capsys):
    rc = visualiser.main(["no_such_run", "--output-dir", str(runs)])
    assert rc == 2
    err = capsys.readouterr().err
    assert "unknown run id 'no_such_run'" in err
    assert "full" in err  # lists the runs that are there


def test_incomplete_run_draws_what_exists_with_a_note(runs, caplog):
    caplog.set_level(logging.INFO)
    rc = visualiser.main(["killed", "--output-dir", str(runs), "--dpi", str(DPI)])
    assert rc == 0
    folder = runs / "killed" / "figures"
    names = {p.stem for p in folder.glob("*.png")}
    assert names == EXPECTED - {"mode_shapes"}  # the run left no mode shapes: skipped, not a crash
    assert "mode_shapes" in caplog.text
    run = neptunus.load_run("killed", runs)
    assert not run.complete and run.time[-1] == pytest.approx(1.5)
    figs, skipped = neptunus.build_figures([run], ["hull_heave"])
    assert "incomplete: killed (SIGTERM) at t = 1.50 s" in figs[0][1].get_suptitle()


def test_hard_killed_run_without_summary_is_marked_incomplete(runs):
    run = neptunus.load_run("hard_kill", runs)
    assert not run.complete
    assert "stopped without closing its results" in run.stop_reason
    assert run.time[-1] == pytest.approx(1.0)


def test_time_window(runs):
    run = neptunus.select_time(neptunus.load_run("full", runs), 1.0, 2.0)
    assert run.time[0] == pytest.approx(1.0) and run.time[-1] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="no output between"):
        neptunus.select_time(run, 5.0, 6.0)
    assert visualiser.main(["full", "--output-dir", str(runs), "--t0", "2", "--t1", "1"]) == 2


def test_clarke_inverse_of_balanced_set():
    # amplitude-invariant Clarke (eq. 4.2): αβ = (cos θ, sin θ) is the balanced set cos(θ - k 2π/3)
    theta = np.linspace(0.0, 2.0 * math.pi, 17)
    abc = neptunus.clarke_to_abc(np.stack([np.cos(theta), np.sin(theta)], axis=-1))
    ref = np.stack([np.cos(theta - k * 2.0 * math.pi / 3.0) for k in range(3)], axis=-1)
    np.testing.assert_allclose(abc, ref, atol=1e-14)  # exact up to round-off


def test_beta_observed_of_proportional_split():
    # jacking carries 60 % of every moment vector: β is exactly 0.6
    m = np.random.default_rng(1).normal(size=(50, 2)) * 1e7
    assert metrics.beta_observed(0.6 * m, 0.4 * m) == pytest.approx(0.6, rel=1e-12)


def test_rack_phase_difference_zero_for_rigid_leg_heave(runs):
    # a rigid vertical translation moves all chords alike: zero phase difference (round-off only)
    run = neptunus.load_run("full", runs)
    w = np.array([0.0, -0.3, -1.0, 0.2])[:, None] + np.zeros((4, 3))  # (time, chord) rack displacement
    spread = metrics.rack_phase_difference(w)
    np.testing.assert_allclose(spread, 0.0, atol=1e-12)
    # the figure draws the same function of the run's rack_displacement
    np.testing.assert_allclose(metrics.rack_phase_difference(run.ds["rack_displacement"].values), 0.0,
                               atol=1e-12)


def _zero_sample_run(out, name):
    """A run folder whose results.nc holds no sample (stopped before its first output)."""
    folder = write_synthetic_run(out, name, duration=1.0, rate=10.0, write_summary=False)
    with results.open_results(folder / "results.nc") as ds:
        empty = ds.isel(time=slice(0, 0)).load()
    empty.attrs.update(complete=0, stop_reason="interrupted by SIGINT")
    (folder / "results.nc").unlink()
    empty.to_netcdf(folder / "results.nc", format="NETCDF3_64BIT", unlimited_dims=["time"])
    return folder


def test_run_with_zero_samples_is_a_clear_error(tmp_path, capsys):
    # Reference: a run with zero samples is one line on stderr and exit status 2, not an IndexError
    _zero_sample_run(tmp_path, "empty")
    assert visualiser.main(["empty", "--output-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "holds no output samples" in err and "interrupted by SIGINT" in err and len(err.splitlines()) == 1
