"""Scatter diagrams and the workable fraction of time (salacia/study/scatter.py, results.py,
studies/scatter_north_sea.csv, tools/scatter_north_sea.py).

The hand-made tables here are illustrative test data, not wave statistics.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from salacia.study import definition as st
from salacia.study.results import CaseOutcome, study_dataset
from salacia.study.scatter import (ScatterDiagramError, bin_edges, read_scatter_diagram,
                                   scatter_workability)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "studies" / "scatter_north_sea.csv"
PY = str(ROOT / ".venv" / "bin" / "python") if (ROOT / ".venv" / "bin" / "python").exists() else sys.executable


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_shipped_scatter_is_the_generator_output_and_follows_its_model(tmp_path):
    # Reference: tools/scatter_north_sea.py (the file must be its output byte for byte), and the
    # Haver & Nyhus (1986) model the header states, evaluated here in closed form
    out = tmp_path / "scatter.csv"
    subprocess.run([PY, str(ROOT / "tools" / "scatter_north_sea.py"), "--out", str(out)], check=True,
                   capture_output=True, timeout=120)
    assert out.read_text() == SHIPPED.read_text()
    s = read_scatter_diagram(SHIPPED)
    assert "Haver" in s.source and "Nyhus" in s.source and "WAFO" in s.source
    assert s.probability.shape == (30, 25) and s.probability.sum() == pytest.approx(1.0, abs=1e-12)
    assert s.total == pytest.approx(1.0, abs=1e-5)  # the file holds probabilities (4 significant digits)
    # P(Hs <= 3 m) of the lognormal part, Phi((ln 3 - 0.836) / sqrt(0.376)), over the model's total (the
    # lognormal part to H_c = 3.27 m plus the Weibull tail above: 0.99966, the table is normalised);
    # tolerance: the 2.8e-5 left outside the table and the 4-digit cells
    phi = lambda z: 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))  # noqa: E731
    total = phi((math.log(3.27) - 0.836) / math.sqrt(0.376)) + math.exp(-((3.27 / 2.82) ** 1.547))
    p_3m = phi((math.log(3.0) - 0.836) / math.sqrt(0.376)) / total
    assert s.probability[s.hs_edges_m[1:] <= 3.0 + 1e-9].sum() == pytest.approx(p_3m, abs=5e-5)
    # the Hs 1.5-2 m row: median Tp = exp(1.59 + 0.42 ln(Hs + 2)) at Hs ~ 1.75 m = 8.5 s, +-0.5 s (bin width 1 s)
    row = s.probability[3] / s.probability[3].sum()
    assert s.hs_m[3] == 1.75
    median = np.interp(0.5, np.cumsum(row), s.tp_edges_s[1:])
    assert median == pytest.approx(math.exp(1.59 + 0.42 * math.log(1.75 + 2.0)), abs=0.5)


@pytest.mark.parametrize("text, words", [
    ("# x\n1.0,2.0\n0.5,1\n", ["line 2", "Hs_m\\Tp_s"]),
    ("Hs_m\\Tp_s,6,8\n0.5,1,-2\n", ["line 2", "negative"]),
    ("Hs_m\\Tp_s,6,8\n0.5,1\n", ["line 2", "2 cells"]),
    ("Hs_m\\Tp_s,8,6\n0.5,1,2\n", ["line 1", "strictly increase"]),
    ("Hs_m\\Tp_s,6,8\n1.5,1,2\n0.5,1,2\n", ["strictly increase"]),
    ("Hs_m\\Tp_s,6,8\n0.5,1,x\n", ["line 2", "'x' is not a number"]),
    ("Hs_m\\Tp_s,6,8\n0.5,0,0\n", ["every occurrence is 0"]),
    ("# only a comment\n", ["no header"]),
])
def test_bad_scatter_files_name_the_file_and_line(tmp_path, text, words):
    path = _write(tmp_path / "bad.csv", text)
    with pytest.raises(ScatterDiagramError) as err:
        read_scatter_diagram(path)
    for w in words:
        assert w in str(err.value), (w, str(err.value))
    assert str(path) in str(err.value)


def test_cell_assignment_rule_on_a_hand_made_table(tmp_path):
    # Illustrative table (test data): Hs bins 0-1, 1-2, 2-3 m; Tp centres 6, 7, 7.5, 12 s
    s = read_scatter_diagram(_write(tmp_path / "t.csv", "# illustrative, test only\n"
                                    "Hs_m\\Tp_s,6,7,7.5,12\n0.5,1,1,1,1\n1.5,1,1,1,1\n2.5,1,1,1,1\n"))
    np.testing.assert_allclose(s.hs_edges_m, [0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(bin_edges([6.0, 8.0]), [5.0, 7.0, 9.0])
    heights, periods = np.array([1.0, 2.0]), np.array([6.0, 8.0])
    passed = np.array([[1.0, 1.0], [0.0, 1.0]])   # Tp 6 s: Hs 2 fails; Tp 8 s: both pass
    allowable = np.array([1.0, 2.0])
    state, frac = scatter_workability(s, heights, periods, passed, allowable)
    # Tp 6 -> 6 s: only the 0-1 m cell (upper edge 1 <= 1) works; above: a studied height failed
    # Tp 7 -> a tie between 6 and 8 s: the lower allowable Hs (6 s) is taken
    # Tp 7.5 -> 8 s: 0-1, 1-2 m work; 2-3 m lies above every (passing) studied height: not assessed
    # Tp 12 -> beyond 9 s (half a spacing past 8 s): not assessed
    expected = np.array([[1, 1, 1, np.nan], [0, 0, 1, np.nan], [0, 0, np.nan, np.nan]])
    np.testing.assert_array_equal(state, expected)
    assert frac == pytest.approx({"workable": 4 / 12, "not_workable": 4 / 12, "not_assessed": 4 / 12})
    # the lowest studied height fails: nothing works at that period; a case not run: not assessed
    state, _ = scatter_workability(s, heights, periods, np.array([[0.0, np.nan], [0.0, 1.0]]),
                                   np.array([np.nan, np.nan]))
    np.testing.assert_array_equal(state[:, 0], [0, 0, 0])
    assert np.isnan(state[:, 2]).all()


def test_study_nc_holds_the_workable_fraction(tmp_path):
    table = _write(tmp_path / "scatter.csv", "# illustrative, test only (counts)\n"
                   "Hs_m\\Tp_s,6,8\n0.25,10,30\n0.75,20,40\n1.25,0,0\n1.75,50,50\n")
    study_file = _write(tmp_path / "w.ini", f"[study]\nbase = {ROOT / 'config.ini'}\nscatterDiagram = {table.name}\n"
                        "[set]\nsimulation.duration = 0.05\ncontrol.law = vhz_closed\ncontrol.samplingFrequency = 2000\n"
                        "sea.model = jonswap\nhull.hydrodynamics = cummins\n"
                        "[grid]\nsea.significantWaveHeight = 1.0, 1.5\nsea.peakPeriod = 6.0, 8.0\nsea.seed = 1, 2\n"
                        "[criteria]\npeak_pinion_force_N = 3e6\n")
    s = st.load_study(study_file, output_root=tmp_path)
    assert s.scatter is not None and s.scatter.total == 200.0
    # Tp 6 s: Hs 1.5 fails on seed 2 only (all seeds must pass); Tp 8 s: both heights pass
    outcomes = {}
    for c in s.cases:
        o = dict(c.overrides)
        fails = o["sea.peakPeriod"] == "6.0" and o["sea.significantWaveHeight"] == "1.5" and o["sea.seed"] == "2"
        outcomes[c.name] = CaseOutcome(c.name, True, "completed", {"complete": True, "peak_pinion_force_N":
                                                                   4e6 if fails else 1e6})
    ds = study_dataset(s, outcomes)
    assert ds["allowable_wave_height"].sel({"sea.peakPeriod": 6.0}) == 1.0
    assert str(ds["allowable_wave_height_governing"].sel({"sea.peakPeriod": 6.0}).values) == "peak_pinion_force_N"
    assert "every studied height passes" in str(ds["allowable_wave_height_governing"].sel({"sea.peakPeriod": 8.0}).values)
    # Tp 6: cells 0-0.5, 0.5-1 work (30/200); 1.5-2 m fails (50); Tp 8: up to 1.5 m works (70),
    # 1.5-2 m lies above the studied 1.5 m: not assessed (50)
    assert float(ds["workable_fraction"]) == pytest.approx(100 / 200)
    assert float(ds["not_workable_fraction"]) == pytest.approx(50 / 200)
    assert float(ds["not_assessed_fraction"]) == pytest.approx(50 / 200)
    assert ds["scatter_probability"].sum() == pytest.approx(1.0)
    assert ds.attrs["scatter_file"] == "scatter.csv" and "illustrative" in ds.attrs["scatter_source"]
    # the table weighs the results only: it is not in the study's content hash
    _write(tmp_path / "scatter.csv", table.read_text().replace("10,30", "11,30"))
    assert st.load_study(study_file, output_root=tmp_path).content_hash == s.content_hash


IRREGULAR = "[set]\nsea.model = jonswap\nhull.hydrodynamics = cummins\n"


@pytest.mark.parametrize("body, words", [
    ("scatterDiagram = none.csv\n" + IRREGULAR + "[grid]\nsea.significantWaveHeight = 1.0\nsea.peakPeriod = 8.0\n",
     ["[study] scatterDiagram = none.csv", "not found"]),
    ("scatterDiagram = s.csv\n[grid]\nsea.waveHeight = 1.0\nsea.wavePeriod = 8.0\n",
     ["[study] scatterDiagram = s.csv", "sea.significantWaveHeight"]),
    ("scatterDiagram = bad.csv\n" + IRREGULAR + "[grid]\nsea.significantWaveHeight = 1.0\nsea.peakPeriod = 8.0\n",
     ["[study] scatterDiagram = bad.csv", "line 2", "negative"]),
])
def test_scatter_diagram_key_errors_name_the_key(tmp_path, body, words):
    _write(tmp_path / "s.csv", "Hs_m\\Tp_s,8\n0.5,1\n")
    _write(tmp_path / "bad.csv", "Hs_m\\Tp_s,8\n0.5,-1\n")
    path = _write(tmp_path / "study.ini", f"[study]\nbase = {ROOT / 'config.ini'}\n" + body)
    with pytest.raises(st.StudyError) as err:
        st.load_study(path, output_root=tmp_path)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_shipped_workability_study_names_the_shipped_scatter(tmp_path):
    s = st.load_study(ROOT / "studies" / "workability.ini", output_root=tmp_path)
    assert s.scatter is not None and Path(s.scatter.path) == SHIPPED.resolve()
