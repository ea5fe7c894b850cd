"""results.nc follows the CF conventions (issue 16): a real CF checker on a solver run's
file, and the attributes we set checked rule by rule.

The checker is the IOOS ``compliance-checker`` (its ``cf:1.10`` suite; a pip package of the
``test`` extra whose ``cf-units`` wheel bundles UDUNITS-2, so no system package is needed).
Its high-priority findings ("Errors" in its report) must be exactly `KNOWN_CF_ERRORS`, the
two departures stated in `salacia.results` (time units without an epoch, the mixed units of
``hull_displacement``); its lower priorities are printed, not asserted.

`check_cf` checks, per CF-1.10: the global
``Conventions``, ``title``, ``history``, ``source`` (§2.6.2); the time coordinate's
``standard_name = time`` with units convertible to its canonical unit ``s`` and
``axis = T`` (§4.4, §4.5); ``units`` on every numeric variable as a UDUNITS string from
the small grammar below (§3.1); ``long_name`` everywhere (§3.2); every ``standard_name``
from the embedded excerpt of the CF standard-name table with a unit of the same
dimension (§3.3).  The one exception, stated in salacia.results: ``hull_displacement``
mixes m and rad, which no single unit can say.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from salacia import results
from tests._synthetic_run import write_synthetic_run

ROOT = Path(__file__).resolve().parents[1]
#: the compliance checker's high-priority findings that results.nc keeps on purpose
#: (salacia.results docstring): CF §3.1/§4.4 want ``s since <epoch>`` for a time
#: coordinate; ``hull_displacement`` mixes m and rad
KNOWN_CF_ERRORS = {
    "§3.1 Units: time must be in a valid units format <unit> since <epoch> not s",
    "§4.4 Time Coordinate: time does not have correct time units",
    '§3.1 Units: units for hull_displacement, "m, rad" are not recognized by UDUNITS',
}

#: excerpt of the CF standard-name table (version 84): name -> canonical units
STANDARD_NAMES = {"time": "s"}
#: the SI symbols results.nc uses, with their dimensions (exponents of m, kg, s, A)
SYMBOLS = {"m": (1, 0, 0, 0), "kg": (0, 1, 0, 0), "s": (0, 0, 1, 0), "A": (0, 0, 0, 1), "rad": (0, 0, 0, 0),
           "Hz": (0, 0, -1, 0), "N": (1, 1, -2, 0), "Wb": (2, 1, -2, -1), "1": (0, 0, 0, 0)}
MIXED_UNITS = {"hull_displacement"}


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
    with xr.open_dataset(out / "cf" / "results.nc", decode_times=False) as ds:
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
    assert t.attrs["units"] == "s" and dimension(t.attrs["units"]) == dimension(STANDARD_NAMES["time"])
    assert np.all(np.diff(t.values) > 0)
    checked = 0
    for name, var in ds.variables.items():
        if var.dtype.kind not in "fiu":
            continue  # label coordinates (strings)
        assert var.attrs.get("long_name"), name
        if name in ds.dims and name != "time" and "units" not in var.attrs:
            continue  # index coordinates (0, 1, 2, ...) carry no physical quantity
        if name in MIXED_UNITS:
            assert var.attrs["units"] == "m, rad"
            continue
        dimension(var.attrs["units"])  # raises for a non-UDUNITS string
        checked += 1
        if "standard_name" in var.attrs:
            sn = var.attrs["standard_name"]
            assert sn in STANDARD_NAMES, sn
            assert dimension(var.attrs["units"]) == dimension(STANDARD_NAMES[sn])
    assert checked >= len(results.RUN_SERIES)  # every series and the static data
    return checked


def test_synthetic_run_file_follows_cf(dataset):
    # the solver's own results.nc is checked the same way in tests/test_reliability.py
    check_cf(dataset)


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
    assert not high - KNOWN_CF_ERRORS, sorted(high - KNOWN_CF_ERRORS)
    # a known departure that went away: drop it from KNOWN_CF_ERRORS and salacia.results
    assert not KNOWN_CF_ERRORS - high, sorted(KNOWN_CF_ERRORS - high)


@pytest.mark.parametrize("sea", [{}, {"hull.hydrodynamics": "cummins", "sea.model": "jonswap"}],
                         ids=["regular", "jonswap-cummins"])
def test_compliance_checker_finds_no_error_in_a_solver_run(tmp_path, sea):
    # Reference: IOOS compliance-checker, suite cf:1.10 (CF conventions 1.10), on the
    # results.nc of a real 0.05 s run (V/Hz at 2 kHz; the BEM from .cache/bem); the
    # irregular sea through the Cummins hull adds wave_elevation's record and the
    # radiation fit's static variables
    from salacia import runner
    from salacia.config import load_config

    cfg = load_config(ROOT / "config.ini", {"control.law": "vhz_closed", "control.samplingFrequency": "2000",
                                            "simulation.duration": "0.05", **sea})
    res = runner.run_simulation(cfg, run_id="cf", output_dir=tmp_path, progress=False)
    assert res.complete
    _assert_cf_checker_passes(tmp_path / "cf" / "results.nc")
    with xr.open_dataset(tmp_path / "cf" / "results.nc", decode_times=False) as ds:
        check_cf(ds.load())


def test_compliance_checker_finds_no_error_in_the_synthetic_run(tmp_path):
    write_synthetic_run(tmp_path, "cf", duration=1.0, rate=10.0)
    _assert_cf_checker_passes(tmp_path / "cf" / "results.nc")


def test_compliance_checker_reports_what_results_nc_fixed(tmp_path):
    # the checker is not blind: the time coordinate with a _FillValue and index coordinates
    # without long_name (results.nc before these fixes) are high-priority findings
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
        t[0:1] = 0.0
    high, _ = compliance_checker_findings(path)
    assert "§2.5.1. Missing data, valid and actual range of data: The coordinate variable 'time' must not " \
           "have the _FillValue attribute." in high
    assert "§3.3 Standard Name: Attribute long_name or/and standard_name is highly recommended for " \
           "variable node" in high
