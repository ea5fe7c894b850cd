"""config.ini parsing and validation."""

from pathlib import Path

import pytest

from salacia.config import InputError, default_config, default_ini_text, load_config
from salacia.geometrybuilder import check_inputs

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_INI = ROOT / "config.ini"


def write_ini(tmp_path, text):
    path = tmp_path / "config.ini"
    path.write_text(text)
    return path


def edited(old: str, new: str) -> str:
    text = DEFAULT_INI.read_text()
    assert old in text, old
    return text.replace(old, new, 1)


def problems_of(exc_info):
    return {(section, key) for section, key, _, _ in exc_info.value.problems}


def test_default_file_loads_and_equals_schema_defaults():
    cfg = load_config(DEFAULT_INI)
    assert cfg == default_config()
    # thesis base case (Tables 5.1-5.5)
    assert cfg.sea.water_depth == 40.0 and cfg.sea.wave_height == 2.5 and cfg.sea.wave_period == 8.0
    assert cfg.sea.wave_direction == 30.0
    assert cfg.hull.mass == 5.0e6 and (cfg.hull.length, cfg.hull.width, cfg.hull.height) == (60, 20, 8)
    assert cfg.leg.n_bay == 15 and cfg.leg.h_bay == 5.0 and cfg.leg.b_bay == 9.0
    assert cfg.leg.chord_outer_radius == 0.300 and cfg.leg.brace_inner_radius == 0.115
    assert cfg.control.law == "dtc" and cfg.control.strategy == "common_chord"
    assert cfg.control.sampling_frequency == 25000.0 and cfg.simulation.duration == 300.0
    # the thesis model: frequency-domain hull (one BEM frequency), virgin seabed, and every
    # extension that changes the thesis' answer off (the extensions are in examples/)
    assert cfg.hull.hydrodynamics == "frequency" and cfg.sea.model == "regular"
    assert cfg.seabed.model == "virgin" and cfg.leg.hydrodynamics == "none"
    assert cfg.leg.geometric_stiffness == "none" and cfg.leg.buoyancy == "none"
    assert cfg.jacking.gear_efficiency == 1.0 and cfg.inverter.dc_link == "ideal"
    assert cfg.hull.draught_sets == 1 and cfg.hull.hydrostatics == "linear"


def test_shipped_file_is_the_generated_file():
    """config.ini is generated from the schema, so units and ranges in it cannot drift."""
    assert DEFAULT_INI.read_text() == default_ini_text()


def test_round_trip_through_ini_text(tmp_path):
    cfg = default_config().with_overrides({"output.fullRateWindows": "100-101, 200-200.5",
                                           "jacking.levelHeights": "9, 10, 12"})
    again = load_config(write_ini(tmp_path, cfg.to_ini()))
    assert again == cfg
    assert again.output.full_rate_windows == ((100.0, 101.0), (200.0, 200.5))


@pytest.mark.parametrize("old, new, section, key", [
    ("mass = 5000000.0", "mass = -1", "hull", "mass"),                                  # negative mass
    ("waveHeight = 2.5", "waveHeight = high", "sea", "waveHeight"),                     # wrong type
    ("nBay = 15", "nBay = 15.5", "leg", "nBay"),                                        # int expected
    ("allowShear = true", "allowShear = maybe", "simulation", "allowShear"),            # bool expected
    ("\nclearance = 0.0 ", "\nclearance = -0.001 ", "guides", "clearance"),              # clearance < 0
    ("law = dtc", "law = fuzzy", "control", "law"),                                     # not a choice
    ("chordInnerRadius = 0.225", "chordInnerRadius = 0.35", "leg", "chordInnerRadius"),  # r2 >= r1
    ("levelHeights = 9.0, 10.5, 12.0", "levelHeights = 9.0, 12.0, 10.5", "jacking", "levelHeights"),
    ("strategy = common_chord", "strategy = single_inverter", "control", "strategy"),   # DTC not allowed
])
def test_bad_value_names_section_and_key(tmp_path, old, new, section, key):
    with pytest.raises(InputError) as exc_info:
        load_config(write_ini(tmp_path, edited(old, new)))
    assert (section, key) in problems_of(exc_info)
    message = str(exc_info.value)
    assert f"[{section}] {key}" in message


def test_out_of_range_message_states_allowed_range(tmp_path):
    with pytest.raises(InputError) as exc_info:
        load_config(write_ini(tmp_path, edited("poissonRatio = 0.3", "poissonRatio = 0.7")))
    assert "allowed [0, 0.5)" in str(exc_info.value)
    assert "'0.7'" in str(exc_info.value)


def test_unknown_key_is_rejected_with_hint(tmp_path):
    with pytest.raises(InputError) as exc_info:
        load_config(write_ini(tmp_path, edited("waveHeight = 2.5", "waveHeight = 2.5\nwaveheigth = 3")))
    assert ("sea", "waveheigth") in problems_of(exc_info)
    with pytest.raises(InputError) as exc_info:
        load_config(write_ini(tmp_path, edited("waveHeight = 2.5", "waveHeight = 2.5\nwaveheight = 3")))
    assert "did you mean waveHeight" in str(exc_info.value)


def test_unknown_section_and_missing_key_are_errors(tmp_path):
    text = edited("[sea]", "[waves]\nheight = 2\n\n[sea]")
    text = text.replace("wavePeriod = 8.0", "", 1)
    with pytest.raises(InputError) as exc_info:
        load_config(write_ini(tmp_path, text))
    found = problems_of(exc_info)
    assert ("waves", "") in found
    assert ("sea", "wavePeriod") in found


def test_all_problems_are_collected(tmp_path):
    text = edited("mass = 5000000.0", "mass = -5")
    text = text.replace("waveHeight = 2.5", "waveHeight = x", 1).replace("nBay = 15", "nBay = 0", 1)
    with pytest.raises(InputError) as exc_info:
        load_config(write_ini(tmp_path, text))
    assert {("hull", "mass"), ("sea", "waveHeight"), ("leg", "nBay")} <= problems_of(exc_info)


def test_programmatic_overrides_validate_like_the_file():
    cfg = default_config().with_overrides({"sea.wave_height": 3.0, "control.law": "vhz_closed"})
    assert cfg.sea.wave_height == 3.0 and cfg.control.law == "vhz_closed"
    assert default_config().sea.wave_height == 2.5  # frozen: the original is untouched
    with pytest.raises(InputError) as exc_info:
        default_config().with_overrides({"sea.waveHeight": -1.0, "nosuch.key": 1})
    assert {("sea", "waveHeight"), ("nosuch", "key")} <= problems_of(exc_info)
    cfg = load_config(DEFAULT_INI, overrides={"simulation.duration": "10"})
    assert cfg.simulation.duration == 10.0


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_config(tmp_path / "nope.ini")


def test_hull_that_sinks_is_rejected():
    with pytest.raises(InputError) as exc_info:
        check_inputs(default_config().with_overrides({"hull.mass": 1e8}))
    assert ("hull", "mass") in problems_of(exc_info)


# --------------------------------------------------------------------------- hostile input


@pytest.mark.parametrize("key, text", [
    ("jacking.levelHeights", "nan, 10.5, 12"),
    ("jacking.levelHeights", "9, inf, 12"),
    ("output.fullRateWindows", "nan-inf"),
    ("output.fullRateWindows", "1-2, 3-inf"),
])
def test_nan_and_inf_in_lists_and_windows_are_refused(key, text):
    # Reference: a NaN level height ('nan, 10.5, 12') would reach the leg's eigenproblem (ARPACK)
    # and 'nan-inf' is no time window.  Every list element and window end must be finite.
    section, camel = key.split(".")
    with pytest.raises(InputError) as exc_info:
        load_config(DEFAULT_INI, {key: text})
    assert (section, camel) in problems_of(exc_info)
    message = str(exc_info.value)
    assert "not finite" in message and len(message.splitlines()) == 1
    # the inf height is refused as such, not blamed on [guides] upperHeight
    assert "upperHeight" not in message


def test_one_problem_is_one_line_naming_file_key_value_and_the_override():
    # Reference: one clear line naming file, section, key and value; a --set
    # value is marked as an override, not blamed on config.ini alone
    with pytest.raises(InputError) as exc_info:
        load_config(DEFAULT_INI, {"sea.waveHeight": "-1"})
    message = str(exc_info.value)
    assert len(message.splitlines()) == 1
    assert message.startswith(f"{DEFAULT_INI} with overrides: [sea] waveHeight (override) = '-1': out of range")


def test_non_utf8_byte_names_file_line_and_byte(tmp_path):
    # Reference: a non-UTF-8 byte is an InputError naming file, line and byte, not a UnicodeDecodeError
    text = edited("waveHeight = 2.5", "waveHeight = 2.5 ; cafX").encode("utf-8").replace(b"cafX", b"caf\xe9")
    path = tmp_path / "config.ini"
    path.write_bytes(text)  # é in Latin-1: one byte 0xe9, not UTF-8
    line = text[:text.index(b"\xe9")].count(b"\n") + 1
    with pytest.raises(InputError) as exc_info:
        load_config(path)
    message = str(exc_info.value)
    assert str(path) in message and f"line {line}" in message and "0xe9" in message


@pytest.mark.parametrize("law, f_s, ok", [
    ("dtc", 1.0, False),        # DTC at 1 Hz would run to "complete" with 6 700 A
    ("dtc", 100.0, False),      # 13.7 x breakdown, 2 700 A
    ("dtc", 1000.0, False),     # measured 351 A = 2.5 x the rated peak in the first second
    ("dtc", 2100.0, True),
    ("dtc", 25000.0, True),     # the default
    ("vhz_closed", 999.0, False),
    ("vhz_closed", 1000.0, True),  # 20 x 50 Hz
    ("vhz_open", 2000.0, True),
])
def test_sampling_frequency_too_low_for_the_machine_is_refused(law, f_s, ok):
    # Reference: salacia.drives.checks.drive_problems — DTC: f_s >= (2/3 v_DC) / (σ L_s √2 I_n) = 2025 Hz for
    # the default machine (one sample of an active vector moves the current by at most the
    # rated peak); V/Hz: f_s >= 20 x ratedFrequency = 1000 Hz
    from salacia.geometrybuilder import check_run

    cfg = load_config(DEFAULT_INI, {"control.law": law, "control.samplingFrequency": str(f_s)})
    if ok:
        check_run(cfg)
        return
    with pytest.raises(InputError) as exc_info:
        check_run(cfg)
    assert ("control", "samplingFrequency") in problems_of(exc_info)
    message = str(exc_info.value)
    assert (">= 2025 Hz" if law == "dtc" else "= 1000 Hz") in message
    check_run(cfg, controlled=False)  # a braked run has no controller: nothing to refuse


def test_leg_speed_beyond_the_drive_is_refused():
    # Reference: v_max = r_p ω_n / n_g = 0.35 m × (1480 rpm = 154.99 rad/s) / 3250 = 0.016691 m/s;
    # -0.1 m/s (inside the key's range) would saturate the drive at ≈ 0.017 m/s
    from salacia.geometrybuilder import check_run

    check_run(load_config(DEFAULT_INI, {"simulation.legHandlingVelocity": "-0.0166"}))
    with pytest.raises(InputError) as exc_info:
        check_run(load_config(DEFAULT_INI, {"simulation.legHandlingVelocity": "-0.1"}))
    assert ("simulation", "legHandlingVelocity") in problems_of(exc_info)
    assert "0.01669 m/s" in str(exc_info.value)


def test_empty_seabed_curves_is_refused():
    with pytest.raises(InputError) as exc_info:
        load_config(DEFAULT_INI, {"seabed.curves": ""})
    assert ("seabed", "curves") in problems_of(exc_info)


def test_protection_defaults_are_data_sheet_ratios():
    # Reference: salacia.drives.protection docstring (overcurrent 5 × √2 I_n, overspeed 1.5 ×
    # synchronous, overtorque 1.2 × breakdown; jack-house check on)
    pc = default_config().protection
    assert (pc.overcurrent_ratio, pc.overspeed_ratio, pc.overtorque_ratio, pc.jack_house_check) == (5.0, 1.5, 1.2, True)
