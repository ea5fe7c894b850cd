"""Study results: ``output/<study-id>/study.nc`` from the outcomes of a study's cases.

This module's one job is the study's results dataset: `study_dataset` puts every numeric
``summary.json`` metric of the cases over the study's dims, `evaluate_criteria` adds the
utilisation of each criterion (`salacia.study.definition.Criterion`) and pass/fail, `workability`
the allowable wave height of a sea-state study, and `write_dataset_atomic` writes it.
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
    "CaseOutcome", "study_dataset", "evaluate_criteria", "workability", "write_dataset_atomic",
    "SEA_HEIGHT_KEY", "SEA_PERIOD_KEY", "SEA_STATE_AXES", "sea_state_axes",
]

SEA_HEIGHT_KEY = "sea.waveHeight"
SEA_PERIOD_KEY = "sea.wavePeriod"
#: (height, period) axes of a sea-state study: regular waves, and irregular seas (JONSWAP)
SEA_STATE_AXES = ((SEA_HEIGHT_KEY, SEA_PERIOD_KEY), ("sea.significantWaveHeight", "sea.peakPeriod"))


# =========================================================================== study.nc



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


def study_dataset(study: Study, outcomes: Mapping[str, CaseOutcome]):
    """The study's results as an `xarray.Dataset` (written as ``study.nc``).

    Every numeric ``summary.json`` metric (`summary_metric_names`, timings left out) over
    the study's dims, NaN where a case failed, was skipped or has not run, or where the
    quantity did not occur; ``complete`` (1, 0, NaN not run), ``case_name`` and
    ``stop_reason`` per position; criteria (`evaluate_criteria`) and, with wave height
    and period axes, ``allowable_wave_height`` (`workability`).  attrs: the study file
    text, id, criteria and skipped combinations.
    """
    import xarray as xr

    shape = study.shape
    names = list(summary_metric_names())
    for o in outcomes.values():
        if o.complete:
            for k, v in o.summary.items():
                if (k not in names and k not in TIMING_KEYS and k not in ("complete", "stop_reason")
                        and isinstance(v, (int, float)) and not isinstance(v, bool)):
                    names.append(k)
    data = {k: np.full(shape, np.nan) for k in names}
    complete = np.full(shape, np.nan)
    case_name = np.full(shape, "", dtype=object)
    reason = np.full(shape, "not run", dtype=object)
    for case in study.cases:
        o = outcomes.get(case.name)
        for pos in case.positions:
            case_name[pos] = case.name
            if o is None:
                continue
            complete[pos] = 1.0 if o.complete else 0.0
            reason[pos] = o.stop_reason
            if o.complete:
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
    ds["stop_reason"] = (dims, reason.astype(str), {"long_name": "why the case stopped"})
    ds = evaluate_criteria(ds, study.criteria)
    allow = workability(ds)
    if allow is not None:
        ds["allowable_wave_height"] = allow
    ds.attrs.update(
        study_id=study.study_id, study_file=study.path.name, study_text=study.text,
        description=study.description, kind=study.kind, base_config=study.base_config.name,
        common_overrides=json.dumps(study.common_overrides, sort_keys=True),
        criteria=json.dumps([c.__dict__ for c in study.criteria]),
        skipped_cases=json.dumps({c.name: why for c, why in study.skipped}),
        metric_nan="NaN: the case failed, was skipped or has not run, or the quantity did not occur (null in summary.json)",
        timings="wall_time_s and simulated_per_wall of each case are in status.json, not here",
    )
    return ds


def evaluate_criteria(ds, criteria: Sequence[Criterion]):
    """Add ``utilisation_<metric>`` per criterion, ``max_utilisation``, ``margin`` (1 −
    max utilisation), ``governing_criterion`` and ``pass`` (1, 0, NaN not run) to ``ds``."""
    complete = ds["complete"].values
    dims = ds["complete"].dims
    utils = []
    for c in criteria:
        values = ds[c.metric].values
        u = np.vectorize(c.utilisation, otypes=[float])(values)
        u = np.where(complete == 1.0, u, np.nan)
        ds[f"utilisation_{c.metric}"] = (dims, u, {"units": "1", "long_name": f"{c.metric} {c.sense} {c.limit:g} "
                                                   f"{metric_units(c.metric)}: utilisation", "limit": c.limit,
                                                   "sense": c.sense, "source": c.source})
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
    governing = np.where(complete == 1.0, governing, "")
    passed = np.where(complete == 1.0, (u_max <= 1.0).astype(float), np.where(complete == 0.0, 0.0, np.nan))
    ds["max_utilisation"] = (dims, u_max, {"units": "1", "long_name": "largest utilisation over the criteria"})
    ds["margin"] = (dims, 1.0 - u_max, {"units": "1", "long_name": "1 - max_utilisation (> 0 passes)"})
    ds["governing_criterion"] = (dims, governing.astype(str), {"long_name": "criterion of the largest utilisation"})
    ds["pass"] = (dims, passed, {"units": "1", "long_name": "1: complete and every criterion met, "
                                 "0: failed case or a criterion exceeded, NaN: not run or skipped"})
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
    seeds = [d for d in p.dims if d.split(".")[-1] == "seed"]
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
