"""Criteria derived from the model (salacia/study/definition.py ``DERIVATIONS``, results.py).

The pinion capacity, the chord's buckling load and the seabed's bearing capacity are
computed from each case's own config; the references below are computed here from the
config's numbers and the curve files directly (no simulation).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from salacia.config import default_config
from salacia.study import definition as st
from salacia.study.results import CaseOutcome, study_dataset

ROOT = Path(__file__).resolve().parents[1]
TINY = "[set]\nsimulation.duration = 0.05\ncontrol.law = vhz_closed\ncontrol.samplingFrequency = 2000\n"


def _study(tmp_path: Path, body: str) -> st.Study:
    path = tmp_path / "s.ini"
    path.write_text(f"[study]\nbase = {ROOT / 'config.ini'}\n" + TINY + body)
    return st.load_study(path, output_root=tmp_path)


def _curve(folder: str) -> tuple[np.ndarray, np.ndarray]:
    """penetration [m], V [N] of a shipped seabed curve, read with numpy (not the loader)."""
    lines = (ROOT / "seabed_curves" / folder / "seabedVertical.csv").read_text().splitlines()
    rows = [line.split(",") for line in lines if line and not line.startswith("#")][1:]  # after the units header
    data = np.array(rows, dtype=float)
    return data[:, 0], data[:, 1]


def test_pinion_capacity_is_the_drive_torque_limit_through_the_gear():
    # Reference: T_n = P_n / (2 pi n_n / 60), F_p = torqueLimitRatio T_n n_g / r_p from the config's
    # own numbers; the default config: 2 x 354.87 N m x 3250 / 0.35 m = 6.5905 MN
    cfg = default_config()
    t_n = cfg.machine.rated_power / (2.0 * math.pi * cfg.machine.rated_speed / 60.0)
    expected = cfg.control.torque_limit_ratio * t_n * cfg.jacking.gear_ratio / cfg.jacking.pitch_radius
    crit = st.DEFAULT_CRITERIA["peak_pinion_force_N"]
    assert math.isnan(crit.limit) and crit.derivation == "pinion_drive_capacity"
    got = crit.for_config(cfg)
    assert got.limit == pytest.approx(expected, rel=1e-12)
    assert got.limit == pytest.approx(6.5905e6, rel=1e-4)
    assert "torqueLimitRatio" in got.source and "no brake holding torque" in got.source
    # each factor moves it: gear ratio and torque limit linearly, the pitch radius inversely
    for key, value, factor in (("jacking.gearRatio", 3900.0, 3900.0 / 3250.0),
                               ("control.torqueLimitRatio", 1.5, 0.75),
                               ("jacking.pitchRadius", 0.42, 0.35 / 0.42)):
        moved = crit.for_config(cfg.with_overrides({key: value}))
        assert moved.limit == pytest.approx(expected * factor, rel=1e-9), key
    # a current limit below it governs (DTC's own clamp) and the source says so
    low = crit.for_config(cfg.with_overrides({"control.currentLimitRatio": 0.8}))
    assert low.limit < 0.9 * expected and "currentLimitRatio" in low.source
    with pytest.raises(ValueError, match="not derived"):  # unresolved: no silent NaN utilisation
        crit.utilisation(1e6)


def test_chord_and_seabed_limits_from_the_section_and_the_curves():
    cfg = default_config()
    q2 = st.DEFAULT_CRITERIA["q2_max"].for_config(cfg)
    # Reference: P_cr = pi^2 E I / (2 h_bay)^2, I = pi/4 (r1^4 - r2^4): the thesis' 90.1e6 N
    i_tube = math.pi / 4.0 * (0.300 ** 4 - 0.225 ** 4)
    p_cr = math.pi ** 2 * 210e9 * i_tube / (2.0 * 5.0) ** 2
    assert p_cr == pytest.approx(90.1e6, rel=1e-3)
    assert q2.limit == 1.0 and f"{p_cr / 1e6:.1f} MN" in q2.source
    # seabed: the first local maximum of V(p), or the deepest value where V only rises
    crit = st.DEFAULT_CRITERIA["peak_seabed_vertical_N"]
    for folder in ("medium_dense_sand", "sand_over_soft_clay", "soft_clay"):
        p, v = _curve(folder)
        falls = np.flatnonzero(np.diff(v) < 0.0)
        i = falls[0] if falls.size else len(v) - 1
        got = crit.for_config(cfg.with_overrides({"seabed.curves": f"seabed_curves/{folder}"}))
        assert got.limit == pytest.approx(v[i], rel=1e-12), folder
        assert f"p = {p[i]:g} m" in got.source
    # the punch-through profile: the peak in the sand layer (seabed_curves/README.md: 19.5 % drop after it)
    clay = crit.for_config(cfg.with_overrides({"seabed.curves": "seabed_curves/sand_over_soft_clay"}))
    assert clay.limit == pytest.approx(36.54e6, rel=1e-3) and "first peak at p = 3.45 m" in clay.source
    soft = crit.for_config(cfg.with_overrides({"seabed.curves": "seabed_curves/soft_clay"}))
    assert "deepest value at p = 20 m" in soft.source


def test_each_case_is_held_to_its_own_derived_limit_and_numbers_override(tmp_path):
    soils = "seabed_curves/medium_dense_sand | seabed_curves/sand_over_soft_clay"
    s = _study(tmp_path, f"[grid]\njacking.gearRatio = 3250, 3900\nseabed.curves = {soils}\n"
                         "[linked]\n"  # the soil's elastic constants follow its curves (seabed_curves/README.md)
                         "seabed.shearModulus[seabed.curves] = seabed_curves/medium_dense_sand: 20e6 | "
                         "seabed_curves/sand_over_soft_clay: 10e6\n"
                         "seabed.poissonRatio[seabed.curves] = seabed_curves/medium_dense_sand: 0.3 | "
                         "seabed_curves/sand_over_soft_clay: 0.35\n"
                         "[criteria]\npeak_pinion_force_N = default\npeak_seabed_vertical_N = default\nq2_max = 0.5\n")
    base = {c.metric: c.limit for c in s.criteria}
    assert base["peak_pinion_force_N"] == pytest.approx(6.5905e6, rel=1e-4)
    assert base["q2_max"] == 0.5  # a number overrides the derived default
    outcomes = {}
    for c in s.cases:
        outcomes[c.name] = CaseOutcome(c.name, True, "completed", {
            "complete": True, "stop_reason": "completed", "q2_max": 0.3, "peak_pinion_force_N": 7.0e6,
            "peak_seabed_vertical_N": 40e6, "peak_torque_over_breakdown": 0.5})
    ds = study_dataset(s, outcomes)
    lim = ds["limit_peak_pinion_force_N"].transpose("jacking.gearRatio", "seabed.curves").values
    assert lim[1, 0] / lim[0, 0] == pytest.approx(3900.0 / 3250.0, rel=1e-12)
    u = ds["utilisation_peak_pinion_force_N"].transpose("jacking.gearRatio", "seabed.curves").values
    np.testing.assert_allclose(u, 7.0e6 / lim, rtol=1e-12)
    # 7 MN exceeds the 3250 gear's 6.59 MN, not the 3900 gear's 7.91 MN
    seabed = ds["limit_peak_seabed_vertical_N"].transpose("jacking.gearRatio", "seabed.curves").values
    assert seabed[0, 1] == pytest.approx(36.54e6, rel=1e-3) and seabed[0, 0] > 1e9
    passed = ds["pass"].transpose("jacking.gearRatio", "seabed.curves").values
    gov = ds["governing_criterion"].transpose("jacking.gearRatio", "seabed.curves").values
    assert passed.tolist() == [[0.0, 0.0], [1.0, 0.0]]
    assert gov[0, 0] == "peak_pinion_force_N" and gov[1, 1] == "peak_seabed_vertical_N"  # 40 MN > 36.5 MN
    np.testing.assert_allclose(ds["margin"].values, 1.0 - ds["max_utilisation"].values)
    assert np.all(ds["limit_q2_max"].values == 0.5)
    assert "derived" in ds["limit_peak_pinion_force_N"].attrs["source"]


def test_default_criteria_keep_working_and_bad_curves_name_the_key(tmp_path):
    s = _study(tmp_path, "[grid]\nsea.waveHeight = 1.0\n")  # no [criteria]: every default
    assert {c.metric for c in s.criteria} == set(st.DEFAULT_CRITERIA)
    assert all(math.isfinite(c.limit) for c in s.criteria)
    with pytest.raises(st.StudyError, match=r"\[seabed\] curves"):
        st.seabed_bearing_capacity(default_config().with_overrides({"seabed.curves": str(tmp_path / "none")}))
