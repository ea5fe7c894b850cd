"""Figures of a study (``python study.py plot STUDY_ID``): from ``output/<study-id>/study.nc``.

* `strategy_comparison`: each metric by control law × strategy, grouped bars (thesis
  §6.2's comparison of jacking control strategies);
* `tornado`: per metric, the change for the low and high variation of each parameter
  of a one-at-a-time study around its base case (thesis §6.3's sensitivity);
* `workability_map`: wave height × period cells coloured pass/fail with the largest
  utilisation and its criterion, and the allowable wave height per period;
* `scatter_map`: a study's scatter diagram and its cells workable / not workable / not
  assessed, with the workable fraction of time (``[study] scatterDiagram``);
* `utilisation_overview`: every case's utilisation of every criterion (any study).

As in `salacia.post.neptunus`: `matplotlib.figure.Figure` objects on the Agg canvas (no
pyplot state), 6.3 in wide, SI units with prefixes (kN, MN, MJ, mm) in the labels.
`make_study_figures` draws those that apply to a study and writes them to
``output/<study-id>/figures/``.
"""

from __future__ import annotations

import json
import logging
import math
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import xarray as xr
from matplotlib import colors, rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from salacia.study.definition import metric_units
from salacia.study.results import TRIP_CRITERION, is_tripped, sea_state_axes

log = logging.getLogger(__name__)

__all__ = ["StudyNotFoundError", "load_study_dataset", "metric_label", "COMPARISON_METRICS",
           "TORNADO_METRICS", "strategy_comparison", "tornado", "workability_map",
           "utilisation_overview", "case_comparison", "scatter_map", "build_study_figures", "make_study_figures",
           "StudyFigureReport"]

WIDTH_IN = 6.3
STYLE = {"font.size": 8, "axes.labelsize": 8, "axes.titlesize": 8, "legend.fontsize": 7,
         "xtick.labelsize": 7, "ytick.labelsize": 7, "axes.grid": True, "grid.alpha": 0.3,
         "figure.titlesize": 9}
LAW_KEY, STRATEGY_KEY = "control.law", "control.strategy"

#: readable names of the summary metrics (units come from `salacia.study.definition.metric_units`)
LABELS = {
    "peak_pinion_force_N": "peak pinion force", "load_sharing_spread": "load-sharing spread",
    "rack_phase_difference_max_m": "rack phase difference", "peak_torque_over_breakdown":
    "peak torque / breakdown torque", "leg_speed_rms_error_m_s": "leg speed rms error",
    "energy_consumed_J": "energy consumed (per sample, by sign)",
    "energy_regenerated_J": "energy regenerated (per sample, by sign)",
    "energy_supplied_J": "energy from the supply (net)", "energy_chopper_J": "energy burnt in the chopper",
    "energy_copper_loss_J": "machine copper losses", "energy_shaft_loss_J": "machine shaft losses",
    "energy_gear_friction_J": "gear friction", "peak_dc_link_voltage_V": "peak DC bus voltage",
    "peak_impact_velocity_m_s": "peak spudcan impact velocity",
    "peak_seabed_vertical_N": "peak seabed vertical force", "peak_seabed_horizontal_N":
    "peak seabed horizontal force", "q2_max": "chord q² = P/P_cr (max)", "beta_observed": "observed β",
    "first_impact_time_s": "first impact", "impact_count": "impacts", "settlement_time_s": "settlement",
    "bearing_episode_count": "bearing episodes", "last_bearing_start_s": "last bearing start",
    "max_penetration_m": "max penetration", "peak_chord_tension_N": "peak chord tension",
    "peak_chord_compression_N": "peak chord compression", "peak_machine_torque_Nm": "peak machine torque",
    "pinion_contact_losses": "pinion contact losses", "peak_leg_moment_pitch_Nm": "peak leg pitch moment",
    "peak_leg_moment_roll_Nm": "peak leg roll moment", "hull_lift_m": "hull lift",
    "hull_heave_final_amplitude_m": "final hull heave amplitude",
    "leg_load_unbalance_max": "leg-load unbalance (max)", "hull_inclination_max_rad": "hull inclination (max)",
}
COMPARISON_METRICS = ("peak_pinion_force_N", "load_sharing_spread", "rack_phase_difference_max_m",
                      "peak_torque_over_breakdown", "leg_speed_rms_error_m_s", "energy_supplied_J",
                      "energy_copper_loss_J", "peak_seabed_vertical_N", "q2_max")
#: metrics of the `case_comparison` bars ([cases] studies); the vessel ones where present
CASE_METRICS = ("peak_pinion_force_N", "rack_phase_difference_max_m", "peak_machine_torque_Nm",
                "leg_load_unbalance_max", "max_penetration_m", "q2_max", "first_impact_time_s",
                "hull_inclination_max_rad")
TORNADO_METRICS = ("peak_pinion_force_N", "q2_max", "peak_seabed_vertical_N", "rack_phase_difference_max_m",
                   "peak_torque_over_breakdown", "load_sharing_spread")
_PASS, _FAIL, _NONE = "#7fc97f", "#f0727a", "#d9d9d9"


class StudyNotFoundError(FileNotFoundError):
    """No ``study.nc`` for the given study id or folder."""


def load_study_dataset(study: str | Path, output_dir: str | Path = "output") -> tuple[xr.Dataset, Path]:
    """``study.nc`` of a study id (under ``output_dir``) or of a study folder, loaded."""
    candidates = [Path(study), Path(output_dir) / str(study)]
    for d in candidates:
        path = d / "study.nc"
        if path.is_file():
            with xr.open_dataset(path, engine="netcdf4") as ds:
                return ds.load(), d
    raise StudyNotFoundError(f"no study.nc for {study!r} in {output_dir}/ (run study.py STUDY.ini first)")


def metric_label(name: str) -> str:
    """Readable name of a summary metric (without unit)."""
    if name in LABELS:
        return LABELS[name]
    base = name
    for suffix in ("_m_s", "_Nm", "_N", "_J", "_m", "_s"):
        if base.endswith(suffix):
            base = base[: -len(suffix)]
            break
    return base.replace("_", " ")


def _scale(values, unit: str) -> tuple[float, str]:
    """Factor and prefixed unit so that tick labels stay short (N → kN/MN, J → kJ/MJ, m → mm)."""
    vals = np.asarray(values, dtype=float)
    peak = float(np.nanmax(np.abs(vals))) if vals.size and np.isfinite(vals).any() else 0.0
    if unit in ("N", "N m", "J"):
        if peak >= 1e6:
            return 1e-6, "M" + unit
        if peak >= 1e3:
            return 1e-3, "k" + unit
    if unit in ("m", "m/s", "rad") and 0 < peak < 0.1:
        return 1e3, "m" + unit
    return 1.0, ("-" if unit == "1" else unit)


def _axis_label(name: str, values) -> tuple[float, str]:
    factor, unit = _scale(values, metric_units(name))
    return factor, f"{metric_label(name)} [{unit}]"


def _short(key: str) -> str:
    return key.split(".")[-1]


def _new_figure(height: float) -> Figure:
    fig = Figure(figsize=(WIDTH_IN, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _limit_text(ds: xr.Dataset, metric: str, criterion: dict) -> str:
    """`` (limit ≤ 6.59 MN)`` for a panel title: the cases' own limits (``limit_<metric>``,
    derived per case) where study.nc has them, their range when they differ."""
    sense = "≤" if criterion.get("sense") == "<=" else "≥"
    values = np.asarray(ds[f"limit_{metric}"].values, dtype=float) if f"limit_{metric}" in ds else \
        np.array([criterion.get("limit", math.nan)], dtype=float)
    values = values[np.isfinite(values)]
    if not values.size:
        return ""
    lf, lu = _scale(values, metric_units(metric))
    unit = "" if lu == "-" else f" {lu}"
    lo, hi = values.min() * lf, values.max() * lf
    if np.isclose(lo, hi, rtol=1e-9, atol=0.0):
        return f" (limit {sense} {lo:.3g}{unit})"
    return f" (limit {sense} {lo:.3g}-{hi:.3g}{unit} per case)"


def _criterion_limits(ds: xr.Dataset) -> dict:
    try:
        return {c["metric"]: c for c in json.loads(ds.attrs.get("criteria", "[]"))}
    except ValueError:
        return {}


# =========================================================================== strategy comparison


def _law_strategy_table(ds: xr.Dataset, metric: str):
    """(laws, strategies, values (n_law, n_strategy), reasons) of ``metric``; None if absent."""
    if LAW_KEY in ds.dims and STRATEGY_KEY in ds.dims:
        other = [d for d in ds[metric].dims if d not in (LAW_KEY, STRATEGY_KEY)]
        if any(ds.sizes[d] > 1 for d in other):
            return None
        da = ds[metric].isel({d: 0 for d in other}).transpose(LAW_KEY, STRATEGY_KEY)
        rs = ds["stop_reason"].isel({d: 0 for d in other}).transpose(LAW_KEY, STRATEGY_KEY)
        cp = ds["complete"].isel({d: 0 for d in other}).transpose(LAW_KEY, STRATEGY_KEY)
        reasons = np.where(cp.values == 1.0, "complete", rs.values.astype(str))
        return ([str(v) for v in ds[LAW_KEY].values], [str(v) for v in ds[STRATEGY_KEY].values],
                da.values.astype(float), reasons)
    if LAW_KEY in ds.coords and STRATEGY_KEY in ds.coords and ds[LAW_KEY].dims == ds[metric].dims:
        laws = list(dict.fromkeys(str(v) for v in ds[LAW_KEY].values.ravel()))
        strategies = list(dict.fromkeys(str(v) for v in ds[STRATEGY_KEY].values.ravel()))
        values = np.full((len(laws), len(strategies)), np.nan)
        reasons = np.full(values.shape, "not in the study", dtype=object)
        for law, strat, v, r, c in zip(ds[LAW_KEY].values.ravel(), ds[STRATEGY_KEY].values.ravel(),
                                       ds[metric].values.ravel(), ds["stop_reason"].values.ravel(),
                                       ds["complete"].values.ravel()):
            values[laws.index(str(law)), strategies.index(str(strat))] = v
            reasons[laws.index(str(law)), strategies.index(str(strat))] = "complete" if c == 1.0 else str(r)
        return laws, strategies, values, reasons.astype(str)
    return None


def strategy_comparison(ds: xr.Dataset, metrics: Sequence[str] = COMPARISON_METRICS) -> Figure | None:
    """Grouped bars: each metric by strategy (groups) and control law (bars).

    A skipped combination (e.g. dtc × single_inverter) is marked "n/a", a failed case
    "failed", a quantity that did not occur in a complete case (e.g. no seabed contact)
    "none"; a criterion's limit is named in the panel title.  None when the study has
    no control law × strategy axes.
    """
    metrics = [m for m in metrics if m in ds]
    if not metrics or _law_strategy_table(ds, metrics[0]) is None:
        return None
    limits = _criterion_limits(ds)
    n_cols = 2
    n_rows = math.ceil(len(metrics) / n_cols)
    fig = _new_figure(1.0 + 1.75 * n_rows)
    axes = fig.subplots(n_rows, n_cols, squeeze=False).ravel()
    cmap = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3")
    for ax, metric in zip(axes, metrics):
        laws, strategies, values, reasons = _law_strategy_table(ds, metric)
        factor, ylabel = _axis_label(metric, values)
        width = 0.8 / len(laws)
        x = np.arange(len(strategies))
        top = np.nanmax(values * factor) if np.isfinite(values).any() else 1.0
        for i, law in enumerate(laws):
            pos = x - 0.4 + width * (i + 0.5)
            v = values[i] * factor
            ax.bar(pos, np.nan_to_num(v, nan=0.0), width * 0.92, color=cmap[i % len(cmap)], label=law)
            for p, vv, why in zip(pos, v, reasons[i]):
                if not np.isfinite(vv):
                    text = ("n/a" if why.startswith("skipped") else "none" if why == "complete"
                            else "not run" if why == "not run" else "tripped" if is_tripped(why) else "failed")
                    ax.text(p, 0.02 * top, text, rotation=90, ha="center", va="bottom", fontsize=6, color="0.35")
        if not np.isfinite(values).any():
            ax.set_ylim(0.0, 1.0)
            ax.set_yticks([])
            if (reasons == "complete").any():
                ax.text(0.5, 0.6, "did not occur in any case", transform=ax.transAxes, ha="center", fontsize=7)
        ax.set_xticks(x, [s.replace("_", "\n") for s in strategies])
        # the panel's title names the metric; its y axis the unit only, so that a label
        # never runs into the panel on its left or above it
        ax.set_ylabel(ylabel.rsplit("[", 1)[-1].rstrip("]"))
        title = metric_label(metric)
        if metric in limits:
            title += _limit_text(ds, metric, limits[metric])
        ax.set_title(textwrap.fill(title, 46))
        ax.grid(axis="x", visible=False)
    for ax in axes[len(metrics):]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, [f"control law {lab}" for lab in labels], loc="outside lower center", ncols=len(labels),
               frameon=False)
    duration = _duration(ds)
    fig.suptitle(f"Control strategies: {ds.attrs.get('study_id', '')}" + (f", {duration:g} s simulated" if duration else ""))
    return fig


def case_comparison(ds: xr.Dataset, metrics: Sequence[str] = CASE_METRICS) -> Figure | None:
    """Horizontal bars: each metric over the cases of a ``[cases]`` study (dim ``case``),
    one panel per metric; a failed or not-run case is marked, a quantity that did not
    occur "none".  None when the study has no ``case`` dim."""
    if "case" not in ds.dims:
        return None
    metrics = [m for m in metrics if m in ds]
    if not metrics:
        return None
    cases = [str(c) for c in ds["case"].values]
    reasons = ds["stop_reason"].values.astype(str) if "stop_reason" in ds else np.full(len(cases), "")
    n_cols = 2
    n_rows = math.ceil(len(metrics) / n_cols)
    fig = _new_figure(0.8 + (0.35 + 0.2 * len(cases)) * n_rows)
    axes = fig.subplots(n_rows, n_cols, squeeze=False).ravel()
    y = np.arange(len(cases))
    for ax, metric in zip(axes, metrics):
        values = np.asarray(ds[metric].values, dtype=float)
        factor, xlabel = _axis_label(metric, values)
        v = values * factor
        ax.barh(y, np.nan_to_num(v, nan=0.0), 0.7, color=[f"C{i % 10}" for i in range(len(cases))])
        for yy, vv, why in zip(y, v, reasons):
            if not np.isfinite(vv):
                ax.text(0.0, yy, " none" if why == "completed" or why == "complete" else f" {why[:20]}",
                        va="center", fontsize=6, color="0.35")
        ax.set_yticks(y, cases)
        ax.invert_yaxis()
        ax.set_xlabel(xlabel)
        ax.set_title(metric_label(metric))
        ax.grid(axis="y", visible=False)
    for ax in axes[len(metrics):]:
        ax.set_visible(False)
    duration = _duration(ds)
    fig.suptitle(f"Cases: {ds.attrs.get('study_id', '')}" + (f", {duration:g} s simulated" if duration else "")
                 + ("\n(leg peaks: [vessel] detailLeg; unbalance and inclination: the vessel)"
                    if "leg_load_unbalance_max" in metrics else ""))
    return fig


def _duration(ds: xr.Dataset) -> float | None:
    if "t_end_s" in ds and np.isfinite(ds["t_end_s"].values).any():
        return float(np.nanmax(ds["t_end_s"].values))
    return None


# =========================================================================== tornado


def tornado(ds: xr.Dataset, metric: str) -> Figure | None:
    """Tornado chart of one metric for a one-at-a-time study (dims parameter × variation).

    One row per parameter, sorted by the span of the metric; bars from the base value to
    the metric at each variation (blue: below the base value of the parameter, red:
    above), labelled with the relative change of the metric in %.
    """
    if ds.attrs.get("kind") != "one_at_a_time" or metric not in ds:
        return None
    da = ds[metric].transpose("parameter", "variation")
    base = float(da.sel(variation="base").values[0]) if "base" in ds["variation"].values else math.nan
    if not math.isfinite(base):
        return None
    rel = ds["relative_change"].transpose("parameter", "variation").values
    params = [str(p) for p in ds["parameter"].values]
    values = da.values.astype(float)
    span = np.nanmax(np.abs(values - base), axis=1)
    order = np.argsort(np.nan_to_num(span, nan=-1.0))  # largest at the top
    factor, xlabel = _axis_label(metric, np.append(values.ravel(), base))
    fig = _new_figure(1.2 + 0.4 * len(params))
    ax = fig.subplots()
    var_labels = [str(v) for v in ds["variation"].values]
    n_var = sum(1 for lab in var_labels if lab != "base")
    h = 0.8 / max(n_var, 1)
    for row, p in enumerate(order):
        k = 0
        for j, lab in enumerate(var_labels):
            if lab == "base":
                continue
            y = row + 0.4 - h * (k + 0.5)  # one thin bar per variation, first on top
            k += 1
            v = values[p, j]
            if not np.isfinite(v):
                ax.text(base * factor, y, f"  {lab}: failed", va="center", fontsize=6, color="0.3")
                continue
            low = np.isfinite(rel[p, j]) and rel[p, j] < 0
            ax.barh(y, (v - base) * factor, left=base * factor, height=0.9 * h,
                    color="#4c72b0" if low else "#c44e52", alpha=0.85)
            change = 100.0 * (v - base) / abs(base) if base != 0 else math.nan
            ax.text(v * factor, y, f" {change:+.1f} % " if math.isfinite(change) else "",
                    va="center", ha="left" if v >= base else "right", fontsize=6)
    ax.axvline(base * factor, color="k", lw=0.8)
    ax.set_yticks(range(len(order)), [params[p] for p in order])
    ax.set_xlabel(xlabel)
    ax.grid(axis="y", visible=False)
    var_text = ", ".join(v for v in var_labels if v != "base")
    fig.legend(handles=[Patch(color="#4c72b0", label="parameter decreased"),
                        Patch(color="#c44e52", label="parameter increased")], loc="outside lower center",
               ncols=2, frameon=False)
    lo, hi = ax.get_xlim()
    pad = 0.12 * (hi - lo)
    ax.set_xlim(lo - pad, hi + pad)
    fig.suptitle(f"Sensitivity of the {metric_label(metric)} ({var_text}; base "
                 f"{base * factor:.4g} {xlabel.rsplit('[', 1)[-1].rstrip(']')})")
    return fig


# =========================================================================== workability


def workability_map(ds: xr.Dataset) -> Figure | None:
    """Wave height × period cells coloured pass / fail / not run, with the largest
    utilisation (%) and its criterion, and the allowable wave height per period (line).

    One panel per value of any further sea-state axis (e.g. heading); seeds are reduced
    as in `salacia.study.results.workability` (all seeds must pass).
    """
    axes_keys = sea_state_axes(ds.dims)
    if axes_keys is None or "pass" not in ds:
        return None
    SEA_HEIGHT_KEY, SEA_PERIOD_KEY = axes_keys
    irregular = SEA_HEIGHT_KEY != "sea.waveHeight"
    seeds = [d for d in ds["pass"].dims if d.split(".")[-1] == "seed"]
    p = ds["pass"].min(seeds, skipna=False) if seeds else ds["pass"]
    u = ds["max_utilisation"].max(seeds, skipna=False) if seeds else ds["max_utilisation"]
    gov = ds["governing_criterion"]
    trip = gov == TRIP_CRITERION
    if seeds:
        gov = gov.isel({d: 0 for d in seeds})
        trip = trip.any(seeds)
    others = [d for d in p.dims if d not in (SEA_HEIGHT_KEY, SEA_PERIOD_KEY)]
    combos = list(np.ndindex(*[ds.sizes[d] for d in others])) if others else [()]
    n = len(combos)
    n_cols = 1 if n == 1 else 2
    n_rows = math.ceil(n / n_cols)
    fig = _new_figure(0.8 + 3.6 * n_rows)
    axes = fig.subplots(n_rows, n_cols, squeeze=False).ravel()
    cmap = colors.ListedColormap([_FAIL, _PASS])
    for ax, combo in zip(axes, combos):
        sel = {d: i for d, i in zip(others, combo)}
        pp = p.isel(sel).sortby(SEA_HEIGHT_KEY).sortby(SEA_PERIOD_KEY).transpose(SEA_HEIGHT_KEY, SEA_PERIOD_KEY)
        uu = u.isel(sel).sortby(SEA_HEIGHT_KEY).sortby(SEA_PERIOD_KEY).transpose(SEA_HEIGHT_KEY, SEA_PERIOD_KEY)
        gg = gov.isel(sel).sortby(SEA_HEIGHT_KEY).sortby(SEA_PERIOD_KEY).transpose(SEA_HEIGHT_KEY, SEA_PERIOD_KEY)
        tt = trip.isel(sel).sortby(SEA_HEIGHT_KEY).sortby(SEA_PERIOD_KEY).transpose(SEA_HEIGHT_KEY, SEA_PERIOD_KEY)
        heights = pp[SEA_HEIGHT_KEY].values.astype(float)
        periods = pp[SEA_PERIOD_KEY].values.astype(float)
        ax.set_facecolor(_NONE)
        ax.pcolormesh(_edges(periods), _edges(heights), np.ma.masked_invalid(pp.values), cmap=cmap,
                      vmin=0, vmax=1, edgecolors="white", linewidth=0.8)
        for i, h in enumerate(heights):
            for j, t in enumerate(periods):
                if np.isfinite(uu.values[i, j]):
                    label = f"{100 * uu.values[i, j]:.0f} %\n{_criterion_short(str(gg.values[i, j]))}"
                elif bool(tt.values[i, j]):
                    label = "drive\ntrip"
                elif pp.values[i, j] == 0:
                    label = "failed\nrun"
                else:
                    label = "not run"
                ax.text(t, h, label, ha="center", va="center", fontsize=6)
        if "allowable_wave_height" in ds:
            allow = ds["allowable_wave_height"].isel({d: i for d, i in sel.items()
                                                      if d in ds["allowable_wave_height"].dims})
            allow = allow.sortby(SEA_PERIOD_KEY).values.astype(float)
            dh = np.diff(heights).min() if len(heights) > 1 else 1.0
            ax.step(_edges(periods), np.append(allow, allow[-1]) + 0.5 * dh, where="post", color="k", lw=1.5,
                    label="allowable wave height")
            top = ax.secondary_xaxis("top")
            top.set_xticks(periods, [("none" if not np.isfinite(a) else
                                      (f"≥ {a:g} m" if a >= heights.max() else f"{a:g} m")) for a in allow])
            top.set_xlabel("allowable wave height")
            top.tick_params(labelsize=7)
        ax.set_xlabel("peak period Tp [s]" if irregular else "wave period T [s]")
        ax.set_ylabel("significant wave height Hs [m]" if irregular else "wave height H [m]")
        ax.set_xticks(periods)
        ax.set_yticks(heights)
        ax.grid(False)
        ax.set_title(", ".join(f"{_short(d)} = {ds[d].values[i]:g}" if np.issubdtype(ds[d].dtype, np.number)
                               else f"{_short(d)} = {ds[d].values[i]}" for d, i in sel.items())
                     or ("irregular sea" if irregular else "regular waves"))
    for ax in axes[n:]:
        ax.set_visible(False)
    handles = [Patch(color=_PASS, label="pass"), Patch(color=_FAIL, label="fail"),
               Patch(color=_NONE, label="not run")]
    handles += [axes[0].lines[0]] if axes[0].lines else []
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False)
    fig.suptitle("Workability: cell text = largest utilisation and its criterion"
                 + (" (all seeds)" if seeds else ""))
    return fig


def _criterion_short(metric: str) -> str:
    return {"q2_max": "q²", "peak_pinion_force_N": "pinion", "peak_torque_over_breakdown": "torque",
            "peak_seabed_vertical_N": "seabed", "rack_phase_difference_max_m": "RPD",
            "peak_impact_velocity_m_s": "impact v"}.get(metric, metric[:8])


def _edges(centres: np.ndarray) -> np.ndarray:
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate(([c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]))


# =========================================================================== scatter diagram


def scatter_map(ds: xr.Dataset) -> Figure | None:
    """The scatter diagram (probability per Hs × Tp cell, ‰) and, per value of any further
    sea-state axis, its cells workable / not workable / not assessed with the fractions of
    time (`salacia.study.results.scatter_dataset`).  None without a scatter diagram."""
    if "scatter_probability" not in ds or "scatter_cell_state" not in ds:
        return None
    prob = ds["scatter_probability"].transpose("scatter_hs", "scatter_tp").values.astype(float)
    hs = ds["scatter_hs"].values.astype(float)
    tp = ds["scatter_tp"].values.astype(float)
    state = ds["scatter_cell_state"]
    others = [d for d in state.dims if d not in ("scatter_hs", "scatter_tp")]
    combos = list(np.ndindex(*[ds.sizes[d] for d in others])) if others else [()]
    # show the heights that hold 99.99 % of the time
    keep = int(np.searchsorted(np.cumsum(prob.sum(axis=1)), 0.9999)) + 1
    keep = min(max(keep, 1), len(hs))
    hs_e, tp_e = _edges(hs)[: keep + 1], _edges(tp)
    hs_e[0] = max(hs_e[0], 0.0)
    tp_e[0] = max(tp_e[0], 0.0)
    n = 1 + len(combos)
    n_rows = math.ceil(n / 2)
    fig = _new_figure(0.9 + 3.1 * n_rows)
    axes = fig.subplots(n_rows, 2, squeeze=False).ravel()
    ax = axes[0]
    shown = np.ma.masked_less_equal(1000.0 * prob[:keep], 0.0)
    vmax = float(shown.max()) if shown.count() else 1.0
    im = ax.pcolormesh(tp_e, hs_e, shown, cmap="Blues", norm=colors.LogNorm(vmin=max(vmax * 1e-4, 1e-6), vmax=vmax))
    fig.colorbar(im, ax=ax, label="occurrence [‰]", shrink=0.9)
    ax.set_title(f"scatter diagram {ds.attrs.get('scatter_file', '')}")
    cmap = colors.ListedColormap([_FAIL, _PASS])
    for ax, combo in zip(axes[1:], combos):
        sel = {d: i for d, i in zip(others, combo)}
        st = state.isel(sel).transpose("scatter_hs", "scatter_tp").values.astype(float)[:keep]
        ax.set_facecolor(_NONE)
        ax.pcolormesh(tp_e, hs_e, np.ma.masked_invalid(st), cmap=cmap, vmin=0, vmax=1, edgecolors="white",
                      linewidth=0.3)
        frac = {k: float(ds[f"{k}_fraction"].isel({d: i for d, i in sel.items()}).values)
                for k in ("workable", "not_workable", "not_assessed")}
        where = ", ".join(f"{_short(d)} = {ds[d].values[i]}" for d, i in sel.items())
        ax.set_title((where + ": " if where else "") + f"workable {100 * frac['workable']:.1f} % of the time\n"
                     f"not workable {100 * frac['not_workable']:.1f} %, not assessed "
                     f"{100 * frac['not_assessed']:.1f} %", fontsize=7)
    for ax in axes[:n]:
        ax.set_xlabel("peak period Tp [s]")
        ax.set_ylabel("significant wave height Hs [m]")
        ax.grid(False)
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.legend(handles=[Patch(color=_PASS, label="workable"), Patch(color=_FAIL, label="not workable"),
                        Patch(color=_NONE, label="not assessed")], loc="outside lower center", ncols=3,
               frameon=False)
    fig.suptitle("Workable fraction of time: each cell at its upper Hs edge\nagainst the allowable Hs of "
                 "the nearest studied Tp")
    return fig


# =========================================================================== overview


def utilisation_overview(ds: xr.Dataset) -> Figure | None:
    """Every case (rows) × criterion (columns): utilisation in %, coloured (any study)."""
    cols = [v for v in ds.data_vars if v.startswith("utilisation_")]
    if not cols:
        return None
    stacked = ds[cols + ["stop_reason"]].stack(_case=list(ds["pass"].dims))
    names = [str(n) for n in stacked["case_name"].values]
    keep = [i for i, n in enumerate(names) if n]
    u = np.array([stacked[c].values[keep] for c in cols]).T
    names = [names[i] for i in keep]
    reasons = [str(stacked["stop_reason"].values[i]) for i in keep]
    fig = _new_figure(1.4 + 0.22 * len(names))
    ax = fig.subplots()
    u_max = float(np.nanmax(u)) if np.isfinite(u).any() else 2.0
    norm = colors.TwoSlopeNorm(vmin=0.0, vcenter=100.0, vmax=100.0 * max(2.0, u_max))
    im = ax.imshow(np.ma.masked_invalid(100.0 * u), cmap="RdYlGn_r", norm=norm, aspect="auto")
    for i in range(len(names)):
        for j in range(len(cols)):
            text = f"{100 * u[i, j]:.0f}" if np.isfinite(u[i, j]) else (
                "skipped" if reasons[i].startswith("skipped") else "–" if reasons[i] == "not run"
                else "tripped" if is_tripped(reasons[i]) else "failed")
            ax.text(j, i, text, ha="center", va="center", fontsize=6)
    ax.set_xticks(range(len(cols)), [metric_label(c[len("utilisation_"):]) for c in cols], rotation=20, ha="right")
    ax.set_yticks(range(len(names)), names)
    ax.grid(False)
    fig.colorbar(im, ax=ax, label="metric / limit [%]", shrink=0.8)
    fig.suptitle(f"Criteria of {ds.attrs.get('study_id', 'the study')}: utilisation [%] (≤ 100 passes)")
    return fig


# =========================================================================== writing


@dataclass(frozen=True)
class StudyFigureReport:
    """What `make_study_figures` wrote and skipped."""

    written: tuple[Path, ...]
    skipped: tuple[tuple[str, str], ...]


def build_study_figures(ds: xr.Dataset) -> tuple[list[tuple[str, Figure]], list[tuple[str, str]]]:
    """Every figure that applies to ``ds``: ``[(stem, Figure)]`` and ``[(name, why not)]``."""
    figures, skipped = [], []
    fig = strategy_comparison(ds)
    (figures.append(("strategy_comparison", fig)) if fig is not None
     else skipped.append(("strategy_comparison", "no control.law x control.strategy axes")))
    if ds.attrs.get("kind") == "one_at_a_time":
        for metric in TORNADO_METRICS:
            fig = tornado(ds, metric)
            (figures.append((f"tornado_{metric}", fig)) if fig is not None
             else skipped.append((f"tornado_{metric}", "base case missing or failed")))
    else:
        skipped.append(("tornado", "not a one_at_a_time study"))
    fig = case_comparison(ds)
    (figures.append(("case_comparison", fig)) if fig is not None
     else skipped.append(("case_comparison", "not a [cases] study")))
    fig = workability_map(ds)
    (figures.append(("workability", fig)) if fig is not None
     else skipped.append(("workability", "no sea.waveHeight x sea.wavePeriod axes")))
    if "scatter_probability" in ds:
        fig = scatter_map(ds)
        (figures.append(("scatter_workability", fig)) if fig is not None
         else skipped.append(("scatter_workability", "no scatter cell states")))
    fig = utilisation_overview(ds)
    (figures.append(("utilisation", fig)) if fig is not None else skipped.append(("utilisation", "no criteria")))
    return figures, skipped


def make_study_figures(study: str | Path, output_dir: str | Path = "output", fmt: str = "png",
                       dpi: int = 150) -> StudyFigureReport:
    """Draw a study's figures into ``<study folder>/figures/<stem>.<fmt>``."""
    if fmt not in ("png", "pdf"):
        raise ValueError(f"format {fmt!r} not supported; allowed: png, pdf")
    ds, study_dir = load_study_dataset(study, output_dir)
    out = study_dir / "figures"
    out.mkdir(exist_ok=True)
    with rc_context(STYLE):
        figures, skipped = build_study_figures(ds)
        written = []
        for stem, fig in figures:
            path = out / f"{stem}.{fmt}"
            fig.savefig(path, format=fmt, dpi=dpi)
            written.append(path)
    return StudyFigureReport(tuple(written), tuple(skipped))
