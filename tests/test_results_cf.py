"""results.nc follows the CF conventions: a real CF checker on a solver run's
file, and the attributes we set checked rule by rule.

The checker is the IOOS ``compliance-checker`` (its ``cf:1.10`` suite; a pip package of the
``test`` extra whose ``cf-units`` wheel bundles UDUNITS-2, so no system package is needed).
It must report no high-priority finding ("Errors" in its report); its lower priorities are
printed, not asserted.

`check_cf` checks, per CF-1.10: the global ``Conventions``, ``title``, ``history``,
``source`` (§2.6.2); the time coordinate's ``standard_name = time``, ``axis = T``,
``calendar = standard``, no ``_FillValue`` and units ``<unit> since <epoch>`` whose unit
is convertible to the canonical unit ``s`` of its standard name (§2.5.1, §4.4, §4.4.1,
§4.5); ``units`` on every other numeric variable as a UDUNITS string from the small
grammar below (§3.1); ``long_name`` everywhere (§3.2); every ``standard_name`` from the
embedded excerpt of the CF standard-name table with a unit of the same dimension (§3.3).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from salacia.io import results
from tests._synthetic_run import write_synthetic_run

ROOT = Path(__file__).resolve().parents[1]

#: excerpt of the CF standard-name table (version 84): name -> canonical units
STANDARD_NAMES = {"time": "s"}
#: the SI symbols results.nc uses, with their dimensions (exponents of m, kg, s, A)
SYMBOLS = {"m": (1, 0, 0, 0), "kg": (0, 1, 0, 0), "s": (0, 0, 1, 0), "A": (0, 0, 0, 1), "rad": (0, 0, 0, 0),
           "Hz": (0, 0, -1, 0), "N": (1, 1, -2, 0), "Wb": (2, 1, -2, -1), "V": (2, 1, -3, -1), "1": (0, 0, 0, 0)}


def dimension(units: str):
    """Dimension exponents of a UDUNITS string made of `SYMBOLS`: products by spaces, powers
    by ``^n``, one ``/`` for a quotient.  Raises ValueError for anything else."""
    if units.count("/") > 1:
        raise ValueError(units)
    num, _, den = units.partition("/")
    total = np.zeros(4, dtype=int)
    for sign, part in ((1, num), (-1, den)):
        tokens = part.split()
        if sign == 1 and not tokens:
            raise ValueError(units)
        for tok in tokens:
            m = re.fullmatch(r"([A-Za-z]+|1)(?:\^(-?\d+))?", tok)
            if not m or m.group(1) not in SYMBOLS:
                raise ValueError(f"{units!r}: {tok!r}")
            total += sign * int(m.group(2) or 1) * np.array(SYMBOLS[m.group(1)])
    return tuple(total)


def test_unit_grammar_parses_and_refuses():
    assert dimension("N m") == (2, 1, -2, 0) and dimension("rad/s") == (0, 0, -1, 0)
    assert dimension("kg m^2") == (2, 1, 0, 0) and dimension("1/s") == (0, 0, -1, 0)
    for bad in ("m, rad", "-", "", "N/m/s", "furlong"):
        with pytest.raises(ValueError):
            dimension(bad)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("cf")
    write_synthetic_run(out, "cf", duration=1.0, rate=10.0)  # written by results.ResultsWriter
    with results.open_results(out / "cf" / "results.nc") as ds:
        yield ds.load()


def check_cf(ds) -> int:
    """Assert the CF rules of the module docstring on ``ds``; returns the variables checked."""
    a = ds.attrs
    assert a["Conventions"] == results.CF_CONVENTIONS == "CF-1.10"
    for key in ("title", "history", "source"):
        assert isinstance(a[key], str) and a[key].strip(), key
    assert re.match(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ created by salacia", a["history"])
    t = ds["time"]
    assert t.attrs["standard_name"] == "time" and t.attrs["axis"] == "T" and t.attrs["long_name"]
    assert t.attrs["calendar"] == "standard" and "_FillValue" not in t.attrs and "_FillValue" not in t.encoding
    assert t.attrs["units"] == results.TIME_UNITS == "s since 1970-01-01 00:00:00"
    unit, since, epoch = t.attrs["units"].partition(" since ")
    assert since and re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d", epoch)
    assert dimension(unit) == dimension(STANDARD_NAMES["time"])
    assert "nominal" in t.attrs["comment"] and "decode_times=False" in t.attrs["comment"]
    assert t.dtype.kind == "f" and np.all(np.diff(t.values) > 0)  # seconds, not decoded dates
    checked = 0
    for name, var in ds.variables.items():
        if var.dtype.kind not in "fiu":
            continue  # label coordinates (strings)
        assert var.attrs.get("long_name"), name
        if name in ds.dims and name != "time" and "units" not in var.attrs:
            continue  # index coordinates (0, 1, 2, ...) carry no physical quantity
        units = unit if name == "time" else var.attrs["units"]
        dimension(units)  # raises for a non-UDUNITS string
        checked += 1
        if "standard_name" in var.attrs:
            sn = var.attrs["standard_name"]
            assert sn in STANDARD_NAMES, sn
            assert dimension(units) == dimension(STANDARD_NAMES[sn])
    assert checked >= len(results.RUN_SERIES)  # every series and the static data
    return checked


def test_synthetic_run_file_follows_cf(dataset):
    # the solver's own results.nc is checked the same way in tests/test_reliability.py
    check_cf(dataset)


def test_hull_motion_is_a_translation_in_m_and_a_rotation_in_rad(dataset):
    # one unit per variable (CF §3.1); results.hull_displacement joins them into the 6-DOF vector
    tr, rot = dataset["hull_translation"], dataset["hull_rotation"]
    assert tr.dims == rot.dims == ("time", "xyz") and list(dataset["xyz"].values) == ["x", "y", "z"]
    assert (tr.attrs["units"], rot.attrs["units"]) == ("m", "rad")
    q = results.hull_displacement(dataset)
    assert q.shape == (dataset.sizes["time"], 6)
    np.testing.assert_array_equal(q, np.concatenate([tr.values, rot.values], axis=1))
    assert "hull_dof" not in dataset.dims and "hull_displacement" not in dataset.variables


def test_open_results_reads_a_file_of_the_earlier_layout(tmp_path, dataset):
    # a results.nc written before the split: time units "s", one hull_displacement (time,
    # hull_dof) in "m, rad"; open_results gives the layout of today's files
    q = results.hull_displacement(dataset)
    old = dataset.drop_vars(["hull_translation", "hull_rotation"]).assign_coords(
        hull_dof=("hull_dof", ["Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw"]))
    old["hull_displacement"] = (("time", "hull_dof"), q, {"units": "m, rad", "long_name": "hull centroid displacement"})
    old["time"].attrs = {"standard_name": "time", "units": "s", "axis": "T", "long_name": "time"}
    old.to_netcdf(tmp_path / "old.nc", format="NETCDF3_64BIT", unlimited_dims=["time"])
    with results.open_results(tmp_path / "old.nc") as ds:
        assert ds["time"].dtype.kind == "f" and np.array_equal(ds["time"].values, dataset["time"].values)
        assert "hull_displacement" not in ds.variables and "hull_dof" not in ds.dims
        for name in ("hull_translation", "hull_rotation"):
            assert ds[name].dims == ("time", "xyz")
            assert ds[name].attrs["units"] == results.RUN_SERIES[name].units
            assert ds[name].attrs["long_name"] == results.RUN_SERIES[name].long_name
        np.testing.assert_array_equal(results.hull_displacement(ds), q)


def compliance_checker_findings(path: Path) -> tuple[set[str], set[str]]:
    """The IOOS compliance checker's ``cf:1.10`` suite on ``path``: its high-priority
    findings and its lower-priority ones, each as ``"<section>: <message>"``.  A check that
    raised inside the checker fails the caller (it would hide findings)."""
    from compliance_checker.base import BaseCheck
    from compliance_checker.runner import CheckSuite

    suite = CheckSuite()
    suite.load_all_available_checkers()
    ds = suite.load_dataset(str(path))
    try:
        (found, crashed), = suite.run_all(ds, ["cf:1.10"], skip_checks=[]).values()
    finally:
        ds.close()
    assert not crashed, crashed
    high, lower = set(), set()
    for r in found:
        value = r.value
        failed = value[0] < value[1] if isinstance(value, tuple) else not value
        if failed:
            (high if r.weight == BaseCheck.HIGH else lower).update(f"{r.name}: {m}" for m in r.msgs)
    return high, lower


def _assert_cf_checker_passes(path: Path) -> None:
    high, lower = compliance_checker_findings(path)
    for finding in sorted(lower):
        print("cf checker (lower priority):", finding)
    assert not high, sorted(high)


@pytest.mark.parametrize("sea", [{"hull.hydrodynamics": "frequency"},
                                 {"hull.hydrodynamics": "cummins", "sea.model": "jonswap"}],
                         ids=["regular-frequency", "jonswap-cummins"])
def test_compliance_checker_finds_no_error_in_a_solver_run(tmp_path, sea):
    # Reference: IOOS compliance-checker, suite cf:1.10 (CF conventions 1.10), on the
    # results.nc of a real 0.05 s run (V/Hz at 2 kHz; the BEM from .cache/bem); both hull
    # models: the thesis' frequency-domain hull in its regular wave (no radiation
    # variables), and the irregular sea through the Cummins hull (the default), which adds
    # wave_elevation's record and the radiation fit's static variables
    from salacia import runner
    from salacia.config import load_config

    cfg = load_config(ROOT / "config.ini", {"control.law": "vhz_closed", "control.samplingFrequency": "2000",
                                            "simulation.duration": "0.05", **sea})
    res = runner.run_simulation(cfg, run_id="cf", output_dir=tmp_path, progress=False)
    assert res.complete
    _assert_cf_checker_passes(tmp_path / "cf" / "results.nc")
    with results.open_results(tmp_path / "cf" / "results.nc") as ds:
        check_cf(ds.load())
        # the hull's rest position is the model's (post reads it, never re-derives it)
        from salacia.hull.model import z_hull
        from salacia.leg.truss import LegParameters, leg_mass
        h = cfg.hull
        expected = z_hull(cfg.sea.water_depth, h.height, h.mass, leg_mass(LegParameters.from_config(cfg)),
                          cfg.sea.water_density, h.length, h.width)
        np.testing.assert_allclose(ds["hull_reference_position"].values, [0.0, 0.0, expected], rtol=1e-12)


def test_compliance_checker_finds_no_error_in_the_synthetic_run(tmp_path):
    write_synthetic_run(tmp_path, "cf", duration=1.0, rate=10.0)
    _assert_cf_checker_passes(tmp_path / "cf" / "results.nc")


def test_compliance_checker_reports_what_results_nc_fixed(tmp_path):
    # the checker is not blind: the time coordinate with a _FillValue and units without an
    # epoch, index coordinates without long_name and a variable in "m, rad" (results.nc
    # before these fixes) are high-priority findings
    import netCDF4

    path = tmp_path / "bad.nc"
    with netCDF4.Dataset(path, "w", format="NETCDF3_64BIT") as nc:
        nc.Conventions = "CF-1.10"
        nc.createDimension("time", None)
        nc.createDimension("node", 2)
        t = nc.createVariable("time", "f8", ("time",), fill_value=np.nan)
        t.setncatts({"standard_name": "time", "units": "s", "axis": "T", "long_name": "time"})
        nc.createVariable("node", "i4", ("node",))[:] = [0, 1]
        x = nc.createVariable("x", "f8", ("time", "node"))
        x.setncatts({"units": "m", "long_name": "x"})
        nc.createVariable("q", "f8", ("time",)).setncatts({"units": "m, rad", "long_name": "mixed units"})
        t[0:1] = 0.0
    high, _ = compliance_checker_findings(path)
    assert "§2.5.1. Missing data, valid and actual range of data: The coordinate variable 'time' must not " \
           "have the _FillValue attribute." in high
    assert "§3.3 Standard Name: Attribute long_name or/and standard_name is highly recommended for " \
           "variable node" in high
    assert "§3.1 Units: time must be in a valid units format <unit> since <epoch> not s" in high
    assert "§4.4 Time Coordinate: time does not have correct time units" in high
    assert '§3.1 Units: units for q, "m, rad" are not recognized by UDUNITS' in high
