"""Study results: ``output/<study-id>/study.nc`` from the outcomes of a study's cases.

This module's one job is the study's results dataset: `study_dataset` puts every numeric
``summary.json`` metric of the cases over the study's dims, `evaluate_criteria` adds each
case's limit and utilisation of each criterion (`salacia.study.definition.Criterion`) and
pass/fail, `workability` the allowable wave height of a sea-state study (and
`workability_governing` the criterion that limits it), `scatter_dataset` the workable
fraction of time over a scatter diagram (`salacia.study.scatter`), and
`write_dataset_atomic` writes it.
Nothing here runs a case: the outcomes come from `salacia.study.runner`, the study from
`salacia.study.definition.load_study`; `salacia.study.figures` draws the dataset.

Workability takes the characteristic value over every axis named ``*.seed``: the
maximum over seeds of each metric, i.e. all seeds must pass.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from salacia.study.definition import TIMING_KEYS, Criterion, Study, metric_units, summary_metric_names

__all__ = [
    "CaseOutcome", "TRIP_PREFIX", "TRIP_CRITERION", "is_tripped", "study_dataset", "evaluate_criteria",
    "workability", "workability_governing",
    "scatter_dataset", "write_dataset_atomic", "SEA_HEIGHT_KEY", "SEA_PERIOD_KEY", "SEA_STATE_AXES",
    "sea_state_axes", "seed_dims",
]

SEA_HEIGHT_KEY = "sea.waveHeight"
SEA_PERIOD_KEY = "sea.wavePeriod"
#: (height, period) axes of a sea-state study: regular waves, and irregular seas (JONSWAP)
SEA_STATE_AXES = ((SEA_HEIGHT_KEY, SEA_PERIOD_KEY), ("sea.significantWaveHeight", "sea.peakPeriod"))


# =========================================================================== study.nc



#: ``stop_reason`` of a run that the drives' protection stopped (`salacia.runner`): a physical
#: outcome of the case (an overtorque, overcurrent, overspeed or DC-link trip), not a failure
#: of the simulation.  The study keeps such a case as finished, ``tripped``.
TRIP_PREFIX = "drive trip: "
#: the governing criterion of a tripped case
TRIP_CRITERION = "drive_trip"


def is_tripped(stop_reason: str) -> bool:
    """Whether a case's ``stop_reason`` is a drive trip (`TRIP_PREFIX`)."""
    return str(stop_reason).startswith(TRIP_PREFIX)


@dataclass(frozen=True)
class CaseOutcome:
    """How a case ended.

    Attributes
    ----------
    case : its name; complete / stop_reason : from its ``summary.json``.
    summary : ``summary.json`` as read back (empty when none was written).
    wall_time_s : wall time of the attempt [s] (0 for a kept case).
    worker : ``host:pid`` that ran it; attempt : 1 + folders moved aside before it ran.
    kept : the case was already complete (resume, or finished by an earlier client's task).
    """

    case: str
    complete: bool
    stop_reason: str
    summary: dict = field(default_factory=dict, repr=False)
    wall_time_s: float = 0.0
    worker: str = ""
    attempt: int = 1
    kept: bool = False

    @classmethod
    def failed(cls, case: str, reason: str) -> "CaseOutcome":
        return cls(case=case, complete=False, stop_reason=reason)

    @property
    def tripped(self) -> bool:
        """The drives' protection stopped the run (`is_tripped`): finished, and failing."""
        return not self.complete and is_tripped(self.stop_reason)

    @property
    def finished(self) -> bool:
        """Complete or tripped: the case has its answer (a resume keeps it)."""
        return self.complete or self.tripped


def study_dataset(study: Study, outcomes: Mapping[str, CaseOutcome]):
    """The study's results as an `xarray.Dataset` (written as ``study.nc``).

    Every numeric ``summary.json`` metric (`summary_metric_names`, timings left out) over
    the study's dims, NaN where a case failed, was skipped or has not run, or where the
    quantity did not occur; ``complete`` (1, 0, NaN not run), ``case_name`` and
    ``stop_reason`` per position; criteria (`evaluate_criteria`, each case held to its
    own limits, ``study.case_criteria``) and, with wave height and period axes,
    ``allowable_wave_height`` (`workability`) with ``allowable_wave_height_governing``
    (`workability_governing`) and, with a scatter diagram, the workable fraction of time
    (`scatter_dataset`).  attrs: the study file text, the base config's text, id,
    criteria (derived limits for the base config) and skipped combinations.
    """
    import xarray as xr

    shape = study.shape
    names = list(summary_metric_names())
    for o in outcomes.values():
        if o.finished:
            for k, v in o.summary.items():
                if (k not in names and k not in TIMING_KEYS and k not in ("complete", "stop_reason")
                        and isinstance(v, (int, float)) and not isinstance(v, bool)):
                    names.append(k)
    data = {k: np.full(shape, np.nan) for k in names}
    complete = np.full(shape, np.nan)
    tripped = np.full(shape, np.nan)
    case_name = np.full(shape, "", dtype=object)
    reason = np.full(shape, "not run", dtype=object)
    for case in study.cases:
        o = outcomes.get(case.name)
        for pos in case.positions:
            case_name[pos] = case.name
            if o is None:
                continue
            complete[pos] = 1.0 if o.complete else 0.0
            tripped[pos] = 1.0 if o.tripped else 0.0
            reason[pos] = o.stop_reason
            if o.finished:  # a tripped case: its peaks up to the trip
                for k in names:
                    v = o.summary.get(k)
                    if isinstance(v, (int, float)) and not isinstance(v, bool):
                        data[k][pos] = float(v)
    for case, why in study.skipped:
        for pos in case.positions:
            case_name[pos] = case.name
            reason[pos] = f"skipped: {why}"
    dims = study.dims
    ds = xr.Dataset(coords={d: (d, study.coords[d]) for d in dims})
    for name, (cdims, values) in study.extra_coords.items():
        ds.coords[name] = (cdims, values)
    ds.coords["case_name"] = (dims, case_name.astype(str))
    for k in names:
        ds[k] = (dims, data[k], {"units": metric_units(k), "long_name": f"summary.json {k}"})
    ds["complete"] = (dims, complete, {"units": "1", "long_name": "1: case complete, 0: failed, NaN: not run or skipped"})
    ds["tripped"] = (dims, tripped, {"units": "1", "long_name": "1: the drives' protection stopped the case (its "
                                     "metrics are the peaks up to the trip), 0: not, NaN: not run or skipped"})
    ds["stop_reason"] = (dims, reason.astype(str), {"long_name": "why the case stopped"})
    ds = evaluate_criteria(ds, study.criteria, _case_limits(study, shape))
    allow = workability(ds)
    if allow is not None:
        ds["allowable_wave_height"] = allow
        ds["allowable_wave_height_governing"] = workability_governing(ds)
        if study.scatter is not None:
            ds = scatter_dataset(ds, study.scatter)
    ds.attrs.update(
        study_id=study.study_id, study_file=study.path.name, study_text=study.text,
        description=study.description, kind=study.kind, base_config=study.base_config.name,
        base_config_text=study.base_text,
        common_overrides=json.dumps(study.common_overrides, sort_keys=True),
        criteria=json.dumps([c.__dict__ for c in study.criteria]),
        skipped_cases=json.dumps({c.name: why for c, why in study.skipped}),
        metric_nan="NaN: the case failed, was skipped or has not run, or the quantity did not occur (null in summary.json)",
        timings="wall_time_s and simulated_per_wall of each case are in status.json, not here",
    )
    return ds


def _case_limits(study: Study, shape: tuple[int, ...]) -> dict:
    """``{metric: limit array over the study's dims}``: each case's own limit
    (``study.case_criteria``), NaN where a position holds no case (skipped)."""
    limits = {c.metric: np.full(shape, np.nan) for c in study.criteria}
    for case in study.cases:
        own = {c.metric: c.limit for c in study.case_criteria.get(case.name, study.criteria)}
        for pos in case.positions:
            for metric, arr in limits.items():
                arr[pos] = own.get(metric, math.nan)
    return limits


def evaluate_criteria(ds, criteria: Sequence[Criterion], limits: Mapping[str, np.ndarray] | None = None):
    """Add ``limit_<metric>`` and ``utilisation_<metric>`` per criterion, ``max_utilisation``,
    ``margin`` (1 − max utilisation), ``governing_criterion`` and ``pass`` (1, 0, NaN not
    run) to ``ds``.  A tripped case (``ds["tripped"]``) fails with the governing criterion
    `TRIP_CRITERION`; its utilisations are those of its peaks up to the trip, and it has no
    margin.

    ``limits``: ``{metric: array over ds's dims}``, each case's own limit (derived limits,
    `salacia.study.definition.Criterion.for_config`); default: the criterion's ``limit``
    at every position.
    """
    complete = ds["complete"].values
    dims = ds["complete"].dims
    tripped = ds["tripped"].values == 1.0 if "tripped" in ds else np.zeros(complete.shape, dtype=bool)
    utils = []
    for c in criteria:
        values = ds[c.metric].values
        lim = np.broadcast_to(np.asarray(limits[c.metric] if limits and c.metric in limits else c.limit,
                                         dtype=float), values.shape)
        u = np.full(values.shape, np.nan)
        done = (complete == 1.0) | tripped  # a tripped case: utilisation of its peaks up to the trip
        for idx in zip(*np.nonzero(done)):
            u[idx] = c.utilisation(float(values[idx]), float(lim[idx]))
        unit = metric_units(c.metric)
        finite = lim[np.isfinite(lim)]
        shown = (f"{finite.min():g}" if finite.size and np.allclose(finite, finite.min(), rtol=1e-12, atol=0.0)
                 else f"{finite.min():g}-{finite.max():g} (per case)" if finite.size else "n/a")
        ds[f"limit_{c.metric}"] = (dims, np.array(lim, dtype=float), {
            "units": unit, "long_name": f"{c.metric} limit each case is held to ({c.sense})",
            "sense": c.sense, "source": c.source, "derivation": c.derivation})
        ds[f"utilisation_{c.metric}"] = (dims, u, {"units": "1", "long_name": f"{c.metric} {c.sense} {shown} "
                                                   f"{unit}: utilisation (metric / limit_{c.metric})",
                                                   "limit": c.limit, "sense": c.sense, "source": c.source})
        utils.append(u)
    if utils:
        stack = np.stack(utils)
        with np.errstate(invalid="ignore"):
            u_max = np.where(complete == 1.0, np.max(np.nan_to_num(stack, nan=0.0), axis=0), np.nan)
        gov_idx = np.argmax(np.nan_to_num(stack, nan=-1.0), axis=0)
        governing = np.array([criteria[i].metric for i in gov_idx.ravel()], dtype=object).reshape(gov_idx.shape)
    else:
        u_max = np.where(complete == 1.0, 0.0, np.nan)
        governing = np.full(complete.shape, "", dtype=object)
    governing = np.where(complete == 1.0, governing, np.where(tripped, TRIP_CRITERION, ""))
    passed = np.where(complete == 1.0, (u_max <= 1.0).astype(float), np.where(complete == 0.0, 0.0, np.nan))
    ds["max_utilisation"] = (dims, u_max, {"units": "1", "long_name": "largest utilisation over the criteria"})
    ds["margin"] = (dims, 1.0 - u_max, {"units": "1", "long_name": "1 - max_utilisation (>= 0 passes); per "
                                        "criterion: 1 - utilisation_<metric>"})
    ds["governing_criterion"] = (dims, governing.astype(str), {"long_name": "criterion of the largest utilisation"})
    ds["pass"] = (dims, passed, {"units": "1", "long_name": "1: complete and every criterion met, "
                                 "0: failed or tripped case or a criterion exceeded, NaN: not run or skipped"})
    return ds


def sea_state_axes(dims) -> tuple[str, str] | None:
    """The (height, period) dims of a sea-state study (`SEA_STATE_AXES`), or None."""
    for h, t in SEA_STATE_AXES:
        if h in dims and t in dims:
            return h, t
    return None


def workability(ds):
    """Allowable wave height per period (and any other sea-state axis) [m], or None.

    Needs ``sea.waveHeight`` and ``sea.wavePeriod`` dims (or ``sea.significantWaveHeight``
    and ``sea.peakPeriod`` for irregular seas).  The characteristic pass over
    seeds (dims named ``*.seed``) is their minimum: every seed must pass (the maximum
    over seeds of each metric).  Along the height, ascending: the largest height such
    that it and every lower height pass; NaN when the lowest height fails, or a case
    up to the first failure has not run.
    """
    import xarray as xr

    axes = sea_state_axes(ds.dims)
    if axes is None:
        return None
    height_key = axes[0]
    p = ds["pass"]
    seeds = seed_dims(p.dims)
    if seeds:
        p = p.min(seeds, skipna=False)
    p = p.sortby(height_key).transpose(height_key, ...)
    heights = p[height_key].values.astype(float)
    vals = p.values.reshape(len(heights), -1)
    out = np.full(vals.shape[1], np.nan)
    for j in range(vals.shape[1]):
        allowed = math.nan
        for i, h in enumerate(heights):
            v = vals[i, j]
            if v == 1.0:
                allowed = h
            elif v == 0.0:
                break
            else:  # not run: the limit is not known yet
                allowed = math.nan
                break
        out[j] = allowed
    rest = p.isel({height_key: 0}, drop=True)
    return xr.DataArray(out.reshape(rest.shape), coords=rest.coords, dims=rest.dims,
                        attrs={"units": "m", "long_name": "allowable wave height: the largest height at which "
                               "it and every lower height pass" + (" (all seeds)" if seeds else "")})


def seed_dims(dims) -> list[str]:
    """The dims named ``*.seed`` (seeds of irregular seas, reduced by the workability)."""
    return [d for d in dims if d.split(".")[-1] == "seed"]


def workability_governing(ds):
    """Per period (and any other sea-state axis): what limits the allowable wave height.

    The governing criterion of the first failing height along the ascending heights (of
    the seed with the largest utilisation there), `TRIP_CRITERION` when a seed there tripped the
    drives, ``"failed case: <reason>"`` when that case did not complete, ``"none (every studied height passes)"`` when none fails, and
    ``"not run"`` when a case up to the first failure has not run.  None without sea-state axes.
    """
    import xarray as xr

    axes = sea_state_axes(ds.dims)
    if axes is None:
        return None
    height_key = axes[0]
    seeds = seed_dims(ds["pass"].dims)
    order = [height_key, *seeds]
    p = ds["pass"].sortby(height_key).transpose(*order, ...)
    u = ds["max_utilisation"].sortby(height_key).transpose(*order, ...)
    gov = ds["governing_criterion"].sortby(height_key).transpose(*order, ...)
    why = ds["stop_reason"].sortby(height_key).transpose(*order, ...)
    n_h = p.sizes[height_key]
    n_s = int(np.prod([p.sizes[d] for d in seeds])) if seeds else 1
    pv = p.values.reshape(n_h, n_s, -1)
    uv = u.values.reshape(n_h, n_s, -1)
    gv = gov.values.astype(str).reshape(n_h, n_s, -1)
    wv = why.values.astype(str).reshape(n_h, n_s, -1)
    out = np.full(pv.shape[2], "none (every studied height passes)", dtype=object)
    for j in range(pv.shape[2]):
        for i in range(n_h):
            cell = pv[i, :, j]
            if np.any(np.isnan(cell)):
                out[j] = "not run"
                break
            if np.all(cell == 1.0):
                continue
            failed = [k for k in range(n_s) if cell[k] == 0.0 and not np.isfinite(uv[i, k, j])
                      and gv[i, k, j] != TRIP_CRITERION]
            if failed:
                out[j] = f"failed case: {wv[i, failed[0], j]}"
            elif any(gv[i, k, j] == TRIP_CRITERION for k in range(n_s)):
                out[j] = TRIP_CRITERION
            else:
                k = int(np.nanargmax(uv[i, :, j]))
                out[j] = str(gv[i, k, j])
            break
    rest = p.isel({d: 0 for d in order}, drop=True)
    return xr.DataArray(out.reshape(rest.shape).astype(str), coords=rest.coords, dims=rest.dims,
                        attrs={"long_name": "criterion that limits the allowable wave height: the governing "
                               "criterion of the first failing height" + (" (worst seed)" if seeds else "")})


def scatter_dataset(ds, scatter):
    """Add the scatter diagram and the workable fraction of time to a sea-state study's ``ds``.

    Variables: ``scatter_probability`` (scatter_hs × scatter_tp, normalised occurrence),
    ``scatter_cell_state`` (1 workable, 0 not workable, NaN not assessed; also over any
    further sea-state axis), ``workable_fraction``, ``not_workable_fraction`` and
    ``not_assessed_fraction`` [-] (`salacia.study.scatter.scatter_workability`: the cell
    assignment rule); attrs ``scatter_file`` and ``scatter_source``.
    """
    from salacia.study.scatter import scatter_workability

    height_key, period_key = sea_state_axes(ds.dims)
    seeds = seed_dims(ds["pass"].dims)
    p = ds["pass"].min(seeds, skipna=False) if seeds else ds["pass"]
    p = p.sortby(height_key).sortby(period_key).transpose(height_key, period_key, ...)
    allow = ds["allowable_wave_height"].sortby(period_key).transpose(period_key, ...)
    heights = p[height_key].values.astype(float)
    periods = p[period_key].values.astype(float)
    pv = p.values.reshape(len(heights), len(periods), -1)
    av = allow.values.reshape(len(periods), -1)
    n_rest = pv.shape[2]
    states = np.full((n_rest,) + scatter.probability.shape, np.nan)
    fractions = {k: np.full(n_rest, np.nan) for k in ("workable", "not_workable", "not_assessed")}
    for r in range(n_rest):
        states[r], f = scatter_workability(scatter, heights, periods, pv[:, :, r], av[:, r])
        for k, v in f.items():
            fractions[k][r] = v
    rest = p.isel({height_key: 0, period_key: 0}, drop=True)
    rest_dims = list(rest.dims)
    cell_dims = ("scatter_hs", "scatter_tp")
    ds = ds.assign_coords(scatter_hs=("scatter_hs", scatter.hs_m, {"units": "m", "long_name": "Hs bin centre"}),
                          scatter_tp=("scatter_tp", scatter.tp_s, {"units": "s", "long_name": "Tp bin centre"}))
    ds.coords["scatter_hs_upper"] = ("scatter_hs", scatter.hs_edges_m[1:],
                                     {"units": "m", "long_name": "upper edge of the Hs bin (the height checked)"})
    ds["scatter_probability"] = (cell_dims, scatter.probability, {
        "units": "1", "long_name": "probability of occurrence of the cell (scatter diagram, normalised to sum 1)"})
    ds["scatter_cell_state"] = (tuple(rest_dims) + cell_dims, states.reshape(rest.shape + scatter.probability.shape),
                                {"units": "1", "long_name": "1: workable, 0: not workable, NaN: not assessed "
                                 "(salacia.study.scatter)"})
    for key, text in (("workable", "fraction of time workable: occurrence of the workable cells"),
                      ("not_workable", "fraction of time not workable (a studied height failed)"),
                      ("not_assessed", "fraction of time outside the study (heights or periods not studied, "
                                       "or cases not run)")):
        ds[f"{key}_fraction"] = (tuple(rest_dims), fractions[key].reshape(rest.shape),
                                 {"units": "1", "long_name": text})
    ds.attrs.update(scatter_file=Path(scatter.path).name, scatter_source=scatter.source,
                    scatter_total=float(scatter.total))
    return ds


def write_dataset_atomic(ds, path: Path) -> None:
    """``ds`` → netCDF through a temporary file in the same folder and ``os.replace``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.stem + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise
