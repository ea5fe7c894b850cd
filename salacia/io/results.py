"""Run output: ``results.nc`` streamed during the run, run folders, ``summary.json``.

``results.nc`` is netCDF-3 (64-bit offset) with an unlimited ``time`` dimension: the
header's record count is rewritten at every flush, so a file of a killed run is
readable up to its last flush, and the file never holds a half-written record that
a reader would see.  Static data (reference geometry, mode shapes, the config as
run) are written once when the file is created.  Variable names, dimensions and units
are those of docs/architecture.md.

The file follows the CF conventions (``Conventions = "CF-1.10"``): global ``title``,
``history``, ``source``, ``references``; every variable has ``units`` (UDUNITS strings)
and ``long_name``, the label and index coordinates a ``long_name`` (`DIM_LONG_NAMES`);
the time coordinate (`TIME_ATTRS`) has ``standard_name = "time"``, ``axis = "T"``,
``calendar = "standard"``, no ``_FillValue`` and ``units = "s since 1970-01-01
00:00:00"`` (`TIME_UNITS`): its values are the simulated seconds from the start of the
run and the reference date is nominal (its ``comment`` says so), because CF §4.4
requires one in a time coordinate's units and a simulation has no calendar instant.
A reader with xarray's defaults would turn the seconds into 1970 dates, so results.nc
is read with ``decode_times=False``: `open_results`, the one reader.  The hull motion
is two variables with one unit each, ``hull_translation`` [m] and ``hull_rotation``
[rad]; `hull_displacement` joins them into the 6-DOF vector.  The IOOS compliance
checker (``cf:1.10``, `tests/test_results_cf.py`) reports no error.

A write that fails (disk full: ``ENOSPC``) raises `OutputWriteError` (an `OSError`)
naming the file and how many samples it holds; the writer is then closed without
another write (the netCDF library would otherwise write again when the object is
freed, and crash), so the file stays readable up to its last flush.
"""

from __future__ import annotations

import errno
import json
import logging
import math
import os
import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import netCDF4
import numpy as np
import xarray as xr

log = logging.getLogger(__name__)

__all__ = ["Series", "RUN_SERIES", "LEG_HYDRO_SERIES", "run_series", "ResultsWriter", "OutputWriteError", "RunFolderError", "new_run_dir",
           "check_run_dir", "write_json_atomic", "reserve_space", "release_space", "CF_CONVENTIONS",
           "TIME_UNITS", "open_results", "ResultsDamagedError", "hull_displacement", "RUNNING_STOP_REASON"]

#: the CF conventions version results.nc follows
CF_CONVENTIONS = "CF-1.10"
#: units of results.nc's time coordinate: simulated seconds from the start of the run,
#: against a nominal reference date (CF §4.4 requires one; read with `open_results`)
TIME_UNITS = "s since 1970-01-01 00:00:00"
#: attributes of results.nc's time coordinate
TIME_ATTRS = {"standard_name": "time", "units": TIME_UNITS, "calendar": "standard", "axis": "T",
              "long_name": "time from the start of the run",
              "comment": "simulated time from the start of the run; the reference date 1970-01-01 is nominal "
                         "(CF 4.4 requires one): read with decode_times=False or salacia.io.results.open_results"}
#: ``long_name`` of the label and index coordinates of results.nc (docs/architecture.md);
#: a dimension not listed here gets ``"<dim> index"``
DIM_LONG_NAMES = {
    "node": "leg node index ([vessel] detailLeg)",
    "xyz": "global axis (x along the hull, y across, z up)",
    "element": "leg element index ([vessel] detailLeg)",
    "end": "element end (0 first node, 1 second node)",
    "chord": "leg chord (A, B, C)",
    "level": "pinion level index (0 lowest)",
    "side": "pinion side (the two opposed pinions of a level)",
    "machine": "machine (= pinion) index m = (chord n_levels + level) 2 + side",
    "ab": "stationary-frame space-vector component (alpha, beta)",
    "guide": "leg guide (lower, upper)",
    "direction": "horizontal direction (x, y)",
    "axis": "rotation axis (roll about x, pitch about y)",
    "mode": "mode number of the leg held by the jack house (1 lowest)",
    "leg": "vessel leg index",
    "radiation_pair": "coupled pair of hull DOFs of the Cummins radiation fit",
    "radiation_quantity": "quantity a fit R² measures (kernel K(t), damping B(w))",
}
#: characters of the header kept for ``stop_reason``, so that writing the final reason at
#: `ResultsWriter.close` (or over it after a failed write, `ResultsWriter._patch_header`)
#: never moves the data
STATUS_RESERVE = 4096
#: ``stop_reason`` while the run is going: "running", padded to `STATUS_RESERVE`; a results.nc
#: whose run was killed keeps it
RUNNING_STOP_REASON = "running".ljust(STATUS_RESERVE)


class OutputWriteError(OSError):
    """results.nc (or another run file) could not be written; ``errno`` as the system's
    (ENOSPC when the disk is full)."""


class RunFolderError(ValueError):
    """The run folder cannot be created: invalid or existing run id, unusable output folder."""


def _errno_of(exc: BaseException) -> int:
    """The system error number of a failed write (netCDF raises RuntimeError with the text only)."""
    if isinstance(exc, OSError) and exc.errno:
        return exc.errno
    text = str(exc)
    for code in (errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EROFS, errno.EACCES):
        if os.strerror(code) in text:
            return code
    return errno.EIO


@dataclass(frozen=True)
class Series:
    """A time series variable: its dims after ``time``, units and long name."""

    dims: tuple[str, ...]
    units: str
    long_name: str


#: The time series of a run's results.nc (docs/architecture.md): written by the coupled
#: solver (`salacia.runner`), read by `salacia.post.neptunus`.
RUN_SERIES: dict[str, Series] = {
    "hull_translation": Series(("xyz",), "m", "hull centroid translation: surge x, sway y, heave z"),
    "hull_rotation": Series(("xyz",), "rad", "hull rotation about x (roll), y (pitch), z (yaw)"),
    "dc_link_voltage": Series((), "V", "voltage of the inverters' shared DC bus (constant for [inverter] dcLink = ideal)"),
    "wave_elevation": Series((), "m", "incident wave elevation at the hull centre (x = y = 0) above the still-water level, without the excitation ramp"),
    "node_displacement": Series(("node", "xyz"), "m", "leg node displacement from the reference geometry"),
    "element_axial_force": Series(("element",), "N", "element axial force, tension positive"),
    "chord_axial_force": Series(("chord",), "N", "chord axial force at the lowest pinion level, tension positive"),
    "spudcan_displacement": Series(("xyz",), "m", "spudcan node displacement"),
    "spudcan_rotation": Series(("axis",), "rad", "spudcan node rotation about x (roll), y (pitch)"),
    "penetration": Series((), "m", "spudcan tip penetration below the seabed (0 above)"),
    "seabed_force": Series(("xyz",), "N", "seabed reaction force on the spudcan"),
    "seabed_moment": Series(("axis",), "N m", "seabed reaction moment on the spudcan node"),
    "pinion_force": Series(("chord", "level", "side"), "N", "pinion force on the rack, +z up"),
    "pinion_in_contact": Series(("chord", "level", "side"), "1", "1 teeth in contact, 0 in the backlash"),
    "pinion_speed": Series(("chord", "level", "side"), "rad/s", "pinion speed, positive lowering"),
    "rack_displacement": Series(("chord",), "m", "rack vertical displacement at the lowest pinion level, "
                                                 "relative to the hull there (rack phase difference)"),
    "guide_force": Series(("guide", "chord", "direction"), "N", "guide force on the leg"),
    "leg_moment_jacking": Series(("axis",), "N m", "leg bending moment carried by the pinions' vertical forces"),
    "leg_moment_guides": Series(("axis",), "N m", "leg bending moment carried by the guides' horizontal forces"),
    "leg_extension": Series((), "m", "leg extension from rotor rotation, positive lowering"),
    "leg_speed_setpoint": Series((), "m/s", "leg handling velocity setpoint, positive lowering"),
    "rotor_speed": Series(("machine",), "rad/s", "rotor mechanical speed"),
    "machine_torque": Series(("machine",), "N m", "electromagnetic torque, positive drives lowering"),
    "stator_current_ab": Series(("machine", "ab"), "A", "stator current space vector (amplitude invariant)"),
    "stator_flux_ab": Series(("machine", "ab"), "Wb", "stator flux linkage space vector"),
    "slip": Series(("machine",), "1", "slip 1 - p/2 omega_m / omega_e"),
    "switching_rate": Series(("machine",), "1/s", "inverter leg transitions per second (DTC)"),
    # every leg of the vessel; the series above describe [vessel] detailLeg
    "leg_load": Series(("leg",), "N", "sum of the leg's pinion forces on its racks, +z up (the leg's weight "
                                      "while it hangs, negative while it lifts the hull)"),
    "leg_seabed_force": Series(("leg",), "N", "vertical seabed reaction on the leg's spudcan, up"),
    "leg_penetration": Series(("leg",), "m", "the leg's spudcan tip penetration below its seabed (0 above)"),
    "leg_rack_phase": Series(("leg",), "m", "the leg's rack phase difference: max - min over its chords of the "
                                            "rack displacement at the lowest pinion level relative to the hull"),
    "hull_height_at_leg": Series(("leg",), "m", "hull vertical displacement at the leg's axis (heave + roll y - "
                                                "pitch x)"),
}


#: The series added with ``[leg] hydrodynamics = morison``: the hydrodynamic load on the
#: detail leg (`salacia.plant.leg_hydro_loads`), global axes.
LEG_HYDRO_SERIES: dict[str, Series] = {
    "leg_morison_force": Series(("xyz",), "N", "total Morison force on the leg's members: relative-velocity drag "
                                               "and wave inertia (DNV-RP-C205 6.7), summed over the members"),
    "spudcan_fluid_force": Series(("xyz",), "N", "spudcan drag and wave inertia force"),
    "spudcan_added_mass_force": Series(("xyz",), "N", "spudcan force of its gap-dependent added mass near the seabed "
                                                      "(Lagrange's velocity terms of the changing mass)"),
    "spudcan_added_mass": Series(("xyz",), "kg", "spudcan added mass in surge, sway and heave at the current gap"),
}


def run_series(leg_hydrodynamics: bool) -> dict[str, Series]:
    """The time series of a run's results.nc: `RUN_SERIES`, plus `LEG_HYDRO_SERIES` when the
    leg carries hydrodynamic loads."""
    return RUN_SERIES | LEG_HYDRO_SERIES if leg_hydrodynamics else dict(RUN_SERIES)


class ResultsDamagedError(ValueError):
    """results.nc holds no valid sample: truncated before its first complete record, or not
    readable as netCDF (the message says which)."""


#: bytes per value of the netCDF classic types (NC_BYTE .. NC_UINT64)
_NC_TYPE_SIZES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 4, 6: 8, 7: 1, 8: 2, 9: 4, 10: 8, 11: 8}


def _netcdf3_layout(path: Path):
    """``(n_records_in_header, n_complete_records, fixed_end, file_bytes)`` of a netCDF-3
    file (CDF-1, CDF-2 or CDF-5) from its header: the records whose every variable lies
    within the file, the byte where its fixed-size (non-record) data ends and the file's
    size; None for another format (netCDF-4/HDF5 detects its own damage).  ValueError if
    the header itself is cut off."""
    with open(path, "rb") as f:
        file_bytes = os.fstat(f.fileno()).st_size
        head = f.read(1 << 16)
        if head[:3] != b"CDF" or len(head) < 4 or head[3] not in (1, 2, 5):
            return None
        return _parse_netcdf3_header(f, head, file_bytes)


def _parse_netcdf3_header(f, head: bytes, file_bytes: int):
    """`_netcdf3_layout` of the open file ``f`` whose first bytes are ``head``."""
    version = head[3]
    pos = 4

    def take(n: int) -> bytes:
        nonlocal pos, head
        if pos + n > len(head):  # a long header (long attributes): read on
            head += f.read(max(n, 1 << 16))
            if pos + n > len(head):
                raise ValueError(f"header cut off at {len(head)} bytes")
        pos += n
        return head[pos - n:pos]

    def count() -> int:  # NON_NEG (int64 in CDF-5)
        return int.from_bytes(take(8 if version == 5 else 4), "big", signed=version == 5)

    def name() -> str:
        n = count()
        text = take(n)
        take(-n % 4)
        return text.decode("utf-8", "replace")

    def attributes() -> None:
        tag, n = int.from_bytes(take(4), "big"), count()
        for _ in range(n if tag else 0):
            name()
            nc_type = int.from_bytes(take(4), "big")
            size = count() * _NC_TYPE_SIZES.get(nc_type, 1)
            take(size + (-size % 4))

    n_records = int.from_bytes(take(8 if version == 5 else 4), "big")
    streaming = n_records in (0xFFFFFFFF, 0xFFFFFFFFFFFFFFFF)
    dim_sizes = []
    tag, n = int.from_bytes(take(4), "big"), count()
    for _ in range(n if tag else 0):
        name()
        dim_sizes.append(count())
    attributes()
    tag, n = int.from_bytes(take(4), "big"), count()
    fixed_end, record_vars = 0, []  # record_vars: (begin, bytes per record)
    for _ in range(n if tag else 0):
        name()
        dim_ids = [count() for _ in range(count())]
        attributes()
        nc_type = int.from_bytes(take(4), "big")
        count()  # vsize (capped for huge variables: recomputed below)
        begin = int.from_bytes(take(4 if version == 1 else 8), "big")
        shape = [dim_sizes[d] for d in dim_ids]
        is_record = bool(shape) and shape[0] == 0
        n_bytes = int(np.prod(shape[1:] if is_record else shape, dtype=np.int64)) * _NC_TYPE_SIZES.get(nc_type, 1)
        if is_record:
            record_vars.append((begin, n_bytes))
        else:
            fixed_end = max(fixed_end, begin + n_bytes)
    if not record_vars:
        return 0, 0, fixed_end, file_bytes
    # one record: each variable padded to 4 bytes, except a lone record variable
    record_bytes = (record_vars[0][1] if len(record_vars) == 1
                    else sum(b + (-b % 4) for _, b in record_vars))
    record_end = max(begin + b for begin, b in record_vars)  # end of the first record's data
    n_in_file = 0 if file_bytes < record_end or record_bytes == 0 else (file_bytes - record_end) // record_bytes + 1
    if streaming:
        n_records = n_in_file
    return n_records, min(n_records, n_in_file), fixed_end, file_bytes


def _file_damage(path: Path) -> tuple[int | None, str]:
    """From the header alone: how many records a netCDF-3 file really holds (None: all it
    counts, or not netCDF-3) and why not all ("" when it is whole; a truncated file would
    read its missing data as zeros).  Raises `ResultsDamagedError` when none remain."""
    try:
        layout = _netcdf3_layout(path)
    except ValueError as exc:
        raise ResultsDamagedError(f"{path}: damaged ({exc})") from None
    if layout is None:
        return None, ""
    n_header, n_complete, fixed_end, file_bytes = layout
    if file_bytes < fixed_end:
        raise ResultsDamagedError(f"{path}: no valid sample: the file is truncated ({file_bytes} bytes, "
                                  f"before the end of its fixed data at {fixed_end} bytes)")
    if n_complete < n_header:
        return n_complete, (f"the file is truncated ({file_bytes} bytes): it holds {n_complete} of the "
                            f"{n_header} records its header counts")
    return None, ""


def _valid_time_count(ds: xr.Dataset, n_time: int) -> tuple[int, str]:
    """How many of the first ``n_time`` samples have a finite, strictly increasing time
    (records are appended in time order), and why not all ("" when they do)."""
    if not n_time or "time" not in ds.variables:
        return n_time, ""
    t = np.asarray(ds["time"].values[:n_time], dtype=float)
    bad = np.flatnonzero(~np.isfinite(t) | (np.diff(t, prepend=-np.inf) <= 0))
    if not bad.size:
        return n_time, ""
    k = int(bad[0])
    if k == 0:
        return 0, f"time is not finite at its first sample ({t[0]!r})"
    return k, f"time is not finite and increasing after sample {k} (t = {t[k - 1]:.6g} s, then {t[k]:.6g} s)"


def open_results(path: str | Path) -> xr.Dataset:
    """A results.nc, opened lazily (close it, or use it as a context manager), with its
    time in seconds from the start of the run: ``decode_times=False``, as the nominal
    epoch of `TIME_UNITS` would make dates of them.  A file written before the hull's
    series were split (one ``hull_displacement`` over ``hull_dof``, units "m, rad") gets
    ``hull_translation`` and ``hull_rotation`` in its place, so readers see one layout.

    A damaged file (truncated, copied while written, time not increasing) is read up to its
    last valid sample, with a one-line warning saying how many samples were kept and why;
    its ``attrs`` then say ``complete = 0``, and ``stop_reason`` and ``damaged`` the reason.
    `ResultsDamagedError` (a ValueError) when no valid sample remains, or when the file is
    not readable netCDF."""
    path = Path(path)
    n_valid, why = _file_damage(path)
    try:
        ds = xr.open_dataset(path, engine="netcdf4", decode_times=False)
    except (OSError, RuntimeError, ValueError) as exc:
        raise ResultsDamagedError(f"{path}: not a readable netCDF file ({exc})") from None
    n_time = ds.sizes.get("time", 0)
    try:
        n_time_ok, why_time = _valid_time_count(ds, n_time if n_valid is None else n_valid)
    except (OSError, RuntimeError, ValueError) as exc:
        ds.close()
        raise ResultsDamagedError(f"{path}: time not readable ({exc})") from None
    if why_time:
        n_valid, why = n_time_ok, (f"{why}; {why_time}" if why else why_time)
    if why:
        if n_valid == 0:
            ds.close()
            raise ResultsDamagedError(f"{path}: no valid sample: {why}")
        reason = f"results.nc damaged: {why}; kept {n_valid} of {n_time} samples"
        log.warning("%s: %s; kept the first %d of %d samples (up to t = %.6g s)", path, why, n_valid, n_time,
                    float(ds["time"].values[n_valid - 1]))
        whole = ds
        ds = ds.isel(time=slice(0, n_valid)).assign_attrs(complete=0, stop_reason=reason, damaged=reason)
        ds.set_close(whole.close)
    if "hull_displacement" not in ds.variables or "hull_translation" in ds.variables:
        return ds
    q = ds["hull_displacement"].drop_vars("hull_dof", errors="ignore")
    parts = {name: q.isel(hull_dof=part).rename({"hull_dof": "xyz"}).assign_attrs(
                 units=RUN_SERIES[name].units, long_name=RUN_SERIES[name].long_name)
             for name, part in (("hull_translation", slice(0, 3)), ("hull_rotation", slice(3, 6)))}
    split = ds.assign(parts).drop_vars(["hull_displacement", "hull_dof"], errors="ignore")
    split.set_close(ds.close)
    return split


def hull_displacement(series) -> np.ndarray:
    """The hull's 6-DOF displacement (..., 6) [m, m, m, rad, rad, rad] (surge, sway,
    heave, roll, pitch, yaw) from ``hull_translation`` and ``hull_rotation`` of a
    results Dataset or of a mapping of output samples."""
    return np.concatenate([np.asarray(series["hull_translation"], dtype=float),
                           np.asarray(series["hull_rotation"], dtype=float)], axis=-1)


class ResultsWriter:
    """Append-only writer of a run's time series.

    Parameters
    ----------
    path : results.nc to create (must not exist).
    coords : ``{dim: values}`` of every non-time dimension (labels may be strings).
    static : ``{name: (dims, array, units, long_name)}`` written once.
    series : ``{name: Series}`` of the time series.
    attrs : global attributes (the config text as run goes in ``config``).
    """

    def __init__(self, path: Path, coords: Mapping[str, np.ndarray],
                 static: Mapping[str, tuple], series: Mapping[str, Series], attrs: Mapping):
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists; a run never overwrites earlier output")
        self.series = dict(series)
        self._sizes = {dim: len(values) for dim, values in coords.items()}
        self._failed = None
        cf = {"Conventions": CF_CONVENTIONS,
              "title": f"Salacia run {attrs.get('run_id', '')}: leg lowering, spudcan impact and "
                       f"penetration of a wind turbine installation vessel".replace("run : ", "run: "),
              "history": f"{_time.strftime('%Y-%m-%dT%H:%M:%SZ', _time.gmtime())} created by "
                         f"salacia ({Path(sys.argv[0]).name if sys.argv and sys.argv[0] else 'python'})",
              "source": "Salacia coupled simulation: Capytaine BEM hull, Timoshenko FE truss leg, "
                        "rack-and-pinion jacking, induction machines, inverters and control, seabed "
                        f"(integrator {attrs.get('integrator', 'n/a')})",
              "references": "docs/architecture.md (variables and units)"}
        init = xr.Dataset(attrs={**cf, **attrs, "complete": 0, "stop_reason": RUNNING_STOP_REASON})
        for dim, values in coords.items():
            init.coords[dim] = (dim, np.asarray(values), {"long_name": DIM_LONG_NAMES.get(dim, f"{dim} index")})
        init.coords["time"] = ("time", np.zeros(0), dict(TIME_ATTRS))
        for name, (dims, values, units, long_name) in static.items():
            init[name] = (dims, np.asarray(values), {"units": units, "long_name": long_name})
        for name, s in self.series.items():
            shape = (0,) + tuple(self._sizes[d] for d in s.dims)
            init[name] = (("time",) + s.dims, np.zeros(shape),
                          {"units": s.units, "long_name": s.long_name})
        try:
            # CF §2.5.1: a coordinate variable has no _FillValue (xarray gives floats NaN)
            init.to_netcdf(self.path, format="NETCDF3_64BIT", unlimited_dims=["time"],
                           encoding={"time": {"_FillValue": None}})
            self._nc = netCDF4.Dataset(self.path, "a")
        except (OSError, RuntimeError) as exc:
            code = _errno_of(exc)
            full = " (disk full)" if code in (errno.ENOSPC, errno.EDQUOT) else ""
            raise OutputWriteError(code, f"{self.path}: {os.strerror(code)}{full} while creating it") from None
        self._nc.set_auto_mask(False)
        self.n_written = 0
        self.t_last = -math.inf
        self.n_synced, self.t_synced = 0, None  # what the file holds after its last flush

    def append(self, t: np.ndarray, data: Mapping[str, np.ndarray]) -> None:
        """Append samples at times ``t`` (k,); ``data[name]`` shaped (k, ...)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = len(t)
        if k == 0:
            return
        self._check_usable()
        i0, i1 = self.n_written, self.n_written + k
        try:
            for name in self.series:
                values = np.asarray(data[name], dtype=float)
                self._nc.variables[name][i0:i1] = values.reshape((k,) + self._nc.variables[name].shape[1:])
            # time last: a reader that sees the new record count sees complete records
            self._nc.variables["time"][i0:i1] = t
        except (OSError, RuntimeError) as exc:
            self._fail(exc, f"appending {k} samples at t = {t[0]:.6g}-{t[-1]:.6g} s")
        self.n_written = i1
        self.t_last = float(t[-1])

    def flush(self) -> None:
        self._check_usable()
        try:
            self._nc.sync()
        except (OSError, RuntimeError) as exc:
            self._fail(exc, "flushing")
        self.n_synced, self.t_synced = self.n_written, (self.t_last if self.n_written else None)

    @property
    def failed(self) -> OSError | None:
        """The `OutputWriteError` of a failed write, None while the file is writable."""
        return self._failed

    def _check_usable(self):
        if self._failed is not None:
            raise self._failed

    def _fail(self, exc: BaseException, doing: str):
        code = _errno_of(exc)
        n, t_s = self.n_synced, self.t_synced
        held = f"{n} samples up to t = {t_s:.6g} s" if t_s is not None else "no samples"
        full = " (disk full)" if code in (errno.ENOSPC, errno.EDQUOT) else ""
        self._failed = OutputWriteError(code, f"{self.path}: {os.strerror(code)}{full} while {doing}; "
                                              f"the file holds {held} (its last flush)")
        # drop the netCDF object without closing it: after a failed write its close raises, and
        # closing again when the object is freed crashes the process; freeing it closes it once
        self._nc = None
        import gc

        gc.collect()
        self._patch_header(f"output could not be written: {self._failed}")
        raise self._failed from None

    def _patch_header(self, reason: str) -> None:
        """After a failed write: set the header's record count back to the last flushed one
        (the library counted the records it failed to write) and write ``reason`` over the
        reserved ``stop_reason``, in place (no new disk space needed; netCDF-3 64-bit
        offset header: ``CDF\\x02``, then the record count as a big-endian int32)."""
        try:
            with open(self.path, "r+b") as f:
                head = f.read(1 << 16)
                if head[:4] != b"CDF\x02":
                    return
                f.seek(4)
                f.write(int(self.n_synced).to_bytes(4, "big"))
                at = head.find(RUNNING_STOP_REASON.encode("ascii"))
                if at >= 0:
                    f.seek(at)
                    f.write(reason.encode("utf-8", "replace")[:STATUS_RESERVE].ljust(STATUS_RESERVE))
                f.flush()
        except OSError as exc:
            log.warning("%s: header not restored after the failed write (%s)", self.path, exc)

    def close(self, complete: bool, stop_reason: str) -> None:
        """Write ``complete`` and ``stop_reason`` and close; after a failed write only let go
        of the file (its header keeps the last flushed record count)."""
        if self._nc is None:
            return
        self.flush()  # a failure here lets go of the file unclosed (`_fail`)
        try:
            # the header was created with room for the reason (STATUS_RESERVE): it shrinks or
            # keeps its size, so no data moves (a longer attribute would rewrite the whole file)
            self._nc.setncattr("complete", int(bool(complete)))
            self._nc.setncattr("stop_reason", str(stop_reason)[:STATUS_RESERVE])
            self._nc.close()
        except (OSError, RuntimeError) as exc:
            self._nc = None
            code = _errno_of(exc)
            self._failed = OutputWriteError(code, f"{self.path}: {os.strerror(code)} while closing")
            raise self._failed from None
        self._nc = None


def _valid_run_id(run_id: str) -> bool:
    return bool(run_id) and not any(c in run_id for c in "/\\\0") and run_id not in (".", "..")


def check_run_dir(output_dir: str | Path, run_id: str | None = None) -> None:
    """Raise `RunFolderError` now if `new_run_dir` would fail later: an invalid run id, an
    explicit run id whose folder exists, or an output folder that is not a writable
    folder (checked before the model is built, so bad input costs no build)."""
    output_dir = Path(output_dir)
    if run_id is not None:
        if not _valid_run_id(run_id):
            raise RunFolderError(f"--run-id {run_id!r}: not a folder name (no '/', '\\', '.' or '..')")
        if (output_dir / run_id).exists():
            raise RunFolderError(f"run folder {output_dir / run_id} exists; choose another --run-id "
                                 f"(a run never overwrites earlier output)")
    probe = output_dir
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise RunFolderError(f"output folder {output_dir}: {probe} is not a folder")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise RunFolderError(f"output folder {output_dir}: {probe} is not writable")


def new_run_dir(output_dir: str | Path, run_id: str | None = None) -> tuple[str, Path]:
    """Create ``output_dir/<run-id>/``; never reuse an existing folder.

    Default id: whole seconds since 1970-01-01 (thesis B.2); when that folder exists
    (two runs in the same second) a suffix ``-1``, ``-2``, … is added.  An explicit
    ``run_id`` that exists is an error.
    """
    output_dir = Path(output_dir)
    try:
        output_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFolderError(f"output folder {output_dir}: cannot create it ({exc.strerror or exc})") from None
    if run_id is not None:
        if not _valid_run_id(run_id):
            raise ValueError(f"invalid run id {run_id!r}")
        path = output_dir / run_id
        try:
            path.mkdir()
        except FileExistsError:
            raise FileExistsError(f"run folder {path} exists; choose another --run-id") from None
        except OSError as exc:
            raise RunFolderError(f"run folder {path}: cannot create it ({exc.strerror or exc})") from None
        return run_id, path
    base = str(int(_time.time()))
    for n in range(10000):
        candidate = base if n == 0 else f"{base}-{n}"
        try:
            (output_dir / candidate).mkdir()
        except FileExistsError:
            continue
        return candidate, output_dir / candidate
    raise RuntimeError(f"could not create a new run folder in {output_dir}")


def _jsonable(value):
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in value]
    return value


def write_json_atomic(path: Path, data: Mapping, reserve: Path | None = None) -> None:
    """Write JSON through a temporary file and ``os.replace`` (never a half file).

    ``reserve``: a file of `reserve_space` to give back when the disk is full, then try
    once more (so that a run stopped by a full disk can still say why).
    """
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    text = json.dumps(_jsonable(dict(data)), indent=2) + "\n"
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as exc:
        _remove_quietly(tmp)
        if reserve is None or exc.errno not in (errno.ENOSPC, errno.EDQUOT) or not Path(reserve).exists():
            raise
        release_space(reserve)
        tmp.write_text(text)
        os.replace(tmp, path)


def _remove_quietly(path: Path) -> None:
    try:
        Path(path).unlink()
    except OSError:
        pass


def reserve_space(path: Path, n_bytes: int = 65536) -> bool:
    """Hold ``n_bytes`` of disk in ``path`` (a hidden file in the run folder) for the
    summary of a run stopped by a full disk; False if even that does not fit."""
    try:
        with open(path, "wb") as f:
            f.write(b"\0" * n_bytes)
            f.flush()
            os.fsync(f.fileno())
        return True
    except OSError:
        _remove_quietly(path)
        return False


def release_space(path: Path) -> None:
    """Give back the disk held by `reserve_space`."""
    _remove_quietly(path)
