"""Bad input a hostile user tried: each is refused before anything is built or written, with
one line on stderr naming the file, section, key and value and the allowed range (exit
status 2, no run folder) — or, for a doubtful input that runs, one ``warning:`` line.

Covers the machine data sheet (rated speed, poles, current, power, efficiency), the hull
BEM's inputs (wave period and depth against Capytaine's finite-depth Green function, the
BEM cache folder), breaking seas, the mesh-resolution warning, the integrator's minStep,
the output rate and folder, a UTF-8 byte-order mark, pinions below the keel, and a
refused config's warnings.  Each refusal comes from the config checks (`load_config`,
`check_run`) or the model's early checks (`check_model`, before the BEM), in-process
except where the one-line stderr of a real process is the point.
"""

from __future__ import annotations

import math
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import solver
from salacia import geometrybuilder
from salacia.hull import model as hull
from salacia.drives import machine
from salacia import config as config_module
from salacia.config import default_config, load_config
from salacia.errors import InputError
from salacia.geometrybuilder import check_inputs, check_run

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config.ini"
PY = str(ROOT / ".venv" / "bin" / "python") if (ROOT / ".venv" / "bin" / "python").exists() else sys.executable
CUMMINS = "hull.hydrodynamics=cummins"


def _refused(tmp_path, capsys, *sets, modes_only=False, config=CONFIG):
    """solver.py in-process with ``--set``s: rc, the stderr lines, and whether a run folder
    (or the output folder) was made."""
    out = tmp_path / "out"
    args = ["--config", str(config), "--output-dir", str(out), "--no-progress", "--duration", "0.05"]
    for item in sets:
        args += ["--set", item]
    if modes_only:
        args.append("--modes-only")
    rc = solver.main(args)
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err, out.exists()


def _assert_one_line_refusal(rc, err, made, *words):
    assert rc == 2, err
    assert len(err) == 1 and err[0].startswith("error: "), err
    for w in words:
        assert w in err[0], (w, err[0])
    assert not made


def _problems(exc_info):
    return {(s, k) for s, k, _, _ in exc_info.value.problems}


# --------------------------------------------------------------------------- machine data sheet


@pytest.mark.parametrize("modes_only", [False, True], ids=["run", "modes-only"])
@pytest.mark.parametrize("setting, words", [
    # 1480 rpm above the 750 rpm synchronous speed of 8 poles at 50 Hz
    ("machine.poles=8", ["[machine] poles (override) = 8", "synchronous speed n_s = 120 f/p = 750 rpm",
                         "allowed poles = 4"]),
    # no slip at the synchronous speed
    ("machine.ratedSpeed=1500", ["[machine] ratedSpeed (override) = 1500.0", "allowed ratedSpeed (1447, 1500) rpm"]),
    # 1480 rpm on 2 poles is a 50.7 % slip: its rotor loss alone exceeds 1 - 0.944 (a
    # ZeroDivisionError in drive_problems before)
    ("machine.poles=2", ["[machine] poles (override) = 2", "0.5067", "allowed poles = 4"]),
    # √3 V I cos φ = 0.6 W for a 55 kW shaft (ZeroDivisionError in the fit before)
    ("machine.ratedCurrent=0.001", ["[machine] ratedCurrent (override) = 0.001", "allowed ratedCurrent [93.13, 102.9] A"]),
    # 50 MW from 58 kW of input (OverflowError before)
    ("machine.ratedPower=5e7", ["[machine] ratedPower (override) = 50000000.0", "allowed ratedPower [52370, 57870] W"]),
])
def test_machine_data_sheet_errors_are_refused(tmp_path, capsys, setting, words, modes_only):
    rc, err, made = _refused(tmp_path, capsys, setting, modes_only=modes_only)
    _assert_one_line_refusal(rc, err, made, *words)


@pytest.mark.parametrize("efficiency", ["0.98", "1.0"])
def test_efficiency_no_machine_has_is_refused_with_the_range_that_fits(tmp_path, capsys, efficiency):
    # η >= 0.98 fitted R_s ≈ 1e-17 Ω silently; η = 1 then tripped on overcurrent at 0.043 s
    # blaming [protection].  Default sheet: s_n = 1 - 1480/1500, ρ = 0.02 and at least 0.1 %
    # of √3 V I of stator copper loss: η < 1/((1 + ρ)/(1 - s_n) + 0.001 √3 V I/P_n) = 0.9662;
    # and P_n/(√3 V I cos φ) = 0.9419 within ±5 %: η >= 0.9419/1.05 = 0.8971
    rc, err, made = _refused(tmp_path, capsys, f"machine.efficiency={efficiency}")
    _assert_one_line_refusal(rc, err, made, f"[machine] efficiency (override) = {float(efficiency)}",
                             "allowed efficiency [0.8971, 0.9661)")


def test_efficiency_limit_is_the_loss_balance_of_the_fit():
    # closed form against the default sheet's numbers
    s_n, rho = 1.0 - 1480.0 / 1500.0, 0.02
    c = machine.STATOR_RESISTANCE_MIN_PU * math.sqrt(3.0) * 400.0 * 98.0 / 55e3
    assert machine.efficiency_limit(s_n, rho, c) == pytest.approx(1.0 / (1.02 / (1.0 - s_n) + c), rel=1e-15)
    assert machine.efficiency_limit(s_n, rho, c) == pytest.approx(0.96617, abs=1e-5)
    assert machine.efficiency_limit(0.0, rho) == 0.0  # no slip: no machine
    # the fit itself refuses a sheet beyond it (direct API users) ...
    sheet = machine.DataSheet.from_config(default_config().machine)
    from dataclasses import replace

    with pytest.raises(machine.DataSheetError) as info:
        machine.estimate_parameters(replace(sheet, efficiency=0.98), J=1.0)
    assert info.value.field == "efficiency" and "0.9662" in info.value.message
    # ... and inside the range every fit is a physical machine: R_s >= 0.1 % of V_ph/I_n
    for eta in (0.90, 0.944, 0.96):
        est = machine.estimate_parameters(replace(sheet, efficiency=eta), J=1.0)
        z_b = 400.0 / math.sqrt(3.0) / 98.0
        assert est.params.R_s / z_b >= machine.STATOR_RESISTANCE_MIN_PU
        assert max(abs(v) for k, v in est.residuals.items() if not k.startswith("starting")) < machine.FIT_RESIDUAL_MAX


def test_a_sheet_the_fit_cannot_reproduce_names_the_key():
    # cos φ = 1 with the current of the same input power: no magnetising current is left, and
    # the fit would run to L_m -> inf (X_m ≈ 2e11 per unit)
    with pytest.raises(InputError) as info:
        check_inputs(load_config(CONFIG, {"machine.powerFactor": "1.0", "machine.ratedCurrent": str(98.0 * 0.86)}))
    assert _problems(info) == {("machine", "powerFactor")}
    assert "L_m -> inf" in str(info.value)


def test_a_study_case_with_a_bad_machine_is_refused_before_the_study_starts(tmp_path):
    from salacia.study import definition as st

    path = tmp_path / "bad.ini"
    path.write_text(f"[study]\nbase = {CONFIG}\n[cases]\nbad = machine.poles=8\n")
    with pytest.raises(st.StudyError, match=r"case 'bad'.*\[machine\] poles = 8"):
        st.load_study(path, output_root=tmp_path)


# --------------------------------------------------------------------------- hull BEM inputs


def test_wave_period_beyond_the_bem_green_function_is_refused(tmp_path, capsys):
    # ω = 2π/1000 s: K d = 0.0127 at 40 m; Capytaine's ValueError (rc 1) before
    rc, err, made = _refused(tmp_path, capsys, "sea.wavePeriod=1000")
    _assert_one_line_refusal(rc, err, made, "[sea] wavePeriod (override) = 1000.0", "K d = 0.0127",
                             "allowed (0, 84.89) s")


def test_cummins_grid_below_the_green_function_is_refused():
    with pytest.raises(InputError) as info:
        check_inputs(load_config(CONFIG, {"hull.hydrodynamics": "cummins", "hull.radiationOmegaMin": "0.05"}))
    assert _problems(info) == {("hull", "radiationOmegaMin")}
    # K d = 0.15 at 40 m: K = 0.00375 1/m, ω = √(g K tanh 0.15) = 0.074008 rad/s
    assert hull.bem_lowest_omega(40.0) == pytest.approx(0.074008, abs=1e-6)
    assert "allowed [0.07401, 1] rad/s" in str(info.value)
    check_inputs(load_config(CONFIG, {"hull.hydrodynamics": "cummins", "hull.radiationOmegaMin": "0.1"}))  # default


def test_bem_kd_limit_is_where_capytaine_finds_its_green_function():
    # salacia.hull.model.BEM_MIN_KD against Capytaine 3 itself (the Prony decomposition of the
    # finite-depth Green function, with the seed the BEM uses for every frequency)
    import capytaine as cpt

    gf = cpt.Delhommeau()
    hull._seed_capytaine_rng()
    gf.find_best_exponential_decomposition(hull.BEM_MIN_KD)  # no error at the limit
    hull._seed_capytaine_rng()
    with pytest.raises(Exception, match="cannot evaluate finite depth Green function"):
        gf.find_best_exponential_decomposition(0.12)


def test_panel_size_larger_than_the_hull_is_refused():
    with pytest.raises(InputError) as info:
        check_inputs(load_config(CONFIG, {"hull.panelSize": "10", "hull.width": "9", "vessel.legY": "0",
                                          "leg.bBay": "5", "hull.mass": "2e6"}))
    assert ("hull", "panelSize") in _problems(info)


@pytest.mark.parametrize("kind", ["file", "under_a_file"])
def test_unusable_bem_cache_dir_is_refused_before_the_bem(tmp_path, capsys, kind):
    # a file as bemCacheDir would fail the cache write after minutes of BEM, the key unnamed
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    target = a_file if kind == "file" else a_file / "bem"
    rc, err, made = _refused(tmp_path, capsys, f"hull.bemCacheDir={target}")
    _assert_one_line_refusal(rc, err, made, f"[hull] bemCacheDir (override) = '{target}'", "not a folder")


def test_read_only_bem_cache_dir_is_refused_before_the_bem(tmp_path, monkeypatch):
    # chmod has no effect for root (this CI): os.access stands in for a read-only folder
    ro = tmp_path / "ro"
    ro.mkdir()
    real_access = hull.os.access
    monkeypatch.setattr(hull.os, "access", lambda p, mode: False if Path(p) == ro else real_access(p, mode))
    cfg = load_config(CONFIG, {"hull.bemCacheDir": str(ro)})
    with pytest.raises(InputError) as info:
        check_run(cfg)
    assert _problems(info) == {("hull", "bemCacheDir")} and "not writable" in str(info.value)
    # the build's early checks (before the BEM; also --modes-only and a study's case checks)
    with pytest.raises(InputError, match=r"\[hull\] bemCacheDir .* not writable"):
        geometrybuilder.check_bem_resources(cfg, 1.0e6, cache_dir=str(ro / "sub"))


# --------------------------------------------------------------------------- breaking seas, mesh resolution


@pytest.mark.parametrize("sets, words", [
    # H = 60 m in 40 m: H/L = 0.61 (Miche limit 0.14), H/d = 1.5 (0.78)
    (["sea.waveHeight=60"], ["[sea] waveHeight (override) = 60.0", "Miche (1944) limit 0.142 tanh(K d) = 0.14",
                             "H/d = 1.5 above the depth-limited breaking 0.78", "allowed waveHeight [0, 13.84] m"]),
    # JONSWAP Hs = 30 m at Tp = 8 s: S_p = 0.30 against DNV-RP-C205's 1/15
    ([CUMMINS, "sea.model=jonswap", "sea.significantWaveHeight=30", "sea.peakPeriod=8"],
     ["[sea] significantWaveHeight (override) = 30.0", "S_p = 2π Hs/(g Tp²) = 0.3 above 1/15",
      "allowed significantWaveHeight [0, 6.661] m"]),
    # 2.5 m at 0.3 s: a 0.14 m long wave
    (["sea.wavePeriod=0.3"], ["[sea] wavePeriod (override) = 0.3", "allowed wavePeriod >= 3.359 s"]),
])
def test_breaking_seas_are_refused(tmp_path, capsys, sets, words):
    rc, err, made = _refused(tmp_path, capsys, *sets)
    _assert_one_line_refusal(rc, err, made, *words)


def test_sea_states_of_the_studies_are_not_breaking():
    # the workability grids' steepest: H 3.5 m at 6 s, Hs 2.5 m at Tp 6 s
    check_run(load_config(CONFIG, {"sea.waveHeight": "3.5", "sea.wavePeriod": "6"}))
    check_run(load_config(CONFIG, {"hull.hydrodynamics": "cummins", "sea.model": "jonswap",
                                   "sea.significantWaveHeight": "2.5", "sea.peakPeriod": "6"}))


def test_wave_shorter_than_the_panels_resolve_is_one_warning_line():
    # T = 0.3 s (λ = 0.14 m) on 1 m panels: Capytaine's λ >= 8 x panel radius (0.707 m) rule
    # was logged only into run.log; a 1 cm wave does not break
    cfg = load_config(CONFIG, {"sea.wavePeriod": "0.3", "sea.waveHeight": "0.01"})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_run(cfg)
    mesh = [w for w in caught if issubclass(w.category, config_module.InputWarning)]
    assert len(mesh) == 1
    line = warnings.formatwarning(mesh[0].message, mesh[0].category, mesh[0].filename, mesh[0].lineno)
    assert line.startswith("warning: [sea] wavePeriod = 0.3: ") and line.count("\n") == 1, line
    assert "8 x the largest panel radius 0.707 m" in line and "wavePeriod >= 1.904 s" in line
    assert hull.box_max_panel_radius(60.0, 20.0, 4.878, 1.0) == pytest.approx(math.sqrt(0.5), rel=1e-12)
    with warnings.catch_warnings():  # the default case is resolved
        warnings.simplefilter("error")
        check_run(load_config(CONFIG))


# --------------------------------------------------------------------------- integrator, output


def test_min_step_that_cannot_resolve_the_controller_is_refused(tmp_path, capsys):
    # minStep = 1 s made a run folder, then rc 3 blaming the model; 1 % of 1/25 kHz = 0.4 µs
    rc, err, made = _refused(tmp_path, capsys, "simulation.minStep=1")
    _assert_one_line_refusal(rc, err, made, "[simulation] minStep (override) = 1.0", "allowed (0, 4e-07] s")


def test_min_step_against_the_highest_retained_mode():
    over = {"control.law": "vhz_closed", "control.samplingFrequency": "1000",
            "simulation.modalCutoffFrequency": "10000"}
    check_run(load_config(CONFIG, {**over, "simulation.minStep": "1e-6"}))
    with pytest.raises(InputError, match=r"highest retained leg mode .*allowed \(0, 1e-06\] s"):
        check_run(load_config(CONFIG, {**over, "simulation.minStep": "2e-6"}))


def test_output_rate_above_the_sampling_frequency_is_refused(tmp_path, capsys):
    rc, err, made = _refused(tmp_path, capsys, "output.rate=100000")
    _assert_one_line_refusal(rc, err, made, "[output] rate (override) = 100000.0", "allowed (0, 25000] Hz")


def test_empty_output_directory_is_refused(tmp_path, capsys, monkeypatch):
    # it wrote run folders into the current folder
    monkeypatch.chdir(tmp_path)
    rc = solver.main(["--config", str(CONFIG), "--set", "output.directory=", "--no-progress", "--duration", "0.05"])
    err = capsys.readouterr().err.strip().splitlines()
    _assert_one_line_refusal(rc, err, False, "[output] directory (override) = ''", "required")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- files, jack house


def test_config_with_a_byte_order_mark_is_read(tmp_path):
    # Notepad's UTF-8 begins with EF BB BF: "File contains no section headers ... '\ufeff'"
    path = tmp_path / "bom.ini"
    path.write_bytes(b"\xef\xbb\xbf" + CONFIG.read_bytes())
    assert load_config(path) == load_config(CONFIG)
    bad = tmp_path / "bad.ini"
    bad.write_bytes(b"\xef\xbb\xbf[simulation]\nduration = 3\xff\n")
    with pytest.raises(InputError, match=r"line 2, column 13: byte 0xff is not UTF-8"):
        load_config(bad)


def test_pinions_below_the_keel_are_refused(tmp_path, capsys):
    # 20 m below the keel, outside the hull and the guides, ran to "complete"
    rc, err, made = _refused(tmp_path, capsys, "jacking.levelHeights=-20,-19,-18", modes_only=True)
    _assert_one_line_refusal(rc, err, made, "[jacking] levelHeights (override) = '-20, -19, -18'", "below the keel",
                             "allowed pinion heights above the keel [0.000, 43.555] m")
    with pytest.raises(InputError, match=r"below the lower guide \(\[guides\] lowerHeight = 10 m\)"):
        geometrybuilder.check_model(load_config(CONFIG, {"guides.lowerHeight": "10"}))


# --------------------------------------------------------------------------- one line on stderr


def test_a_refused_config_prints_its_error_line_only():
    # the JONSWAP band's SeaDiscretisationWarning came first, with its source line
    res = subprocess.run([PY, str(ROOT / "solver.py"), "--config", str(CONFIG), "--set", "sea.model=jonswap",
                          "--set", "sea.peakPeriod=100", "--set", CUMMINS], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "[sea] peakPeriod (override) = 100.0" in lines[0], \
        res.stderr


# --------------------------------------------------------------------------- no false refusals


def test_default_examples_and_studies_pass_the_checks(monkeypatch):
    check_run(load_config(CONFIG))
    check_run(default_config())
    for path in sorted((ROOT / "examples").glob("*.ini")):
        check_run(load_config(path))
    # every study case through load_config and check_run (the model checks stubbed: they
    # build every case's legs, ≈ 20 s for the shipped studies)
    from salacia.study import definition as st

    monkeypatch.setattr(geometrybuilder, "check_model", lambda cfg: None, raising=False)
    n = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the JONSWAP band notes of the workability grid
        for path in sorted((ROOT / "studies").glob("*.ini")):
            s = st.load_study(path)
            # the only combination a shipped grid skips: DTC on the single V/Hz inverter
            assert all("single_inverter feeds all machines" in why for _, why in s.skipped), (path, s.skipped)
            n += len(s.cases)
    assert n > 50
