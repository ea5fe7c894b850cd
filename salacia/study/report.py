"""A study's report (``python study.py report STUDY_ID``): one self-contained HTML file.

This module's one job is ``output/<study-id>/report.html``, written from the study's
``study.nc`` (and ``status.json`` when there): a single file that opens offline and can be
mailed, its figures embedded as base64 PNG, its style inline, nothing fetched from
elsewhere.  It holds, in order:

1. the study's definition: its description, axes and their values, the base config and
   the ``[set]`` / ``--set`` overrides, the study file's text and the base config's text;
2. the criteria: each limit (the cases' own, derived per case, with their range when
   they differ), its sense and its source;
3. every case: its axis values, status, pass/fail, governing criterion, margin
   (1 − largest utilisation) and the utilisation of each criterion;
4. the workability of a sea-state study: the allowable wave height per period with the
   criterion that limits it, and the workable fraction of time over the scatter diagram;
5. each figure of `salacia.study.figures.build_study_figures` (the figures of
   ``study.py plot``);
6. the cases that failed, were skipped or have not run, with why.

`build_report` returns the HTML text; `write_report` writes it next to study.nc.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from salacia.study.definition import metric_units
from salacia.study.figures import STYLE, build_study_figures, load_study_dataset, metric_label
from salacia.study.results import sea_state_axes, seed_dims

__all__ = ["build_report", "write_report", "ReportResult", "REPORT_NAME"]

REPORT_NAME = "report.html"
FIGURE_DPI = 110
#: a case's status in the tables, in the order they are counted (`_case_rows`)
STATUSES = ("pass", "fail", "tripped", "failed run", "skipped", "not run")
#: short headings of the case table's utilisation columns
_SHORT = {"q2_max": "q² chord", "peak_pinion_force_N": "pinion force", "peak_torque_over_breakdown":
          "torque / breakdown", "peak_seabed_vertical_N": "seabed force", "rack_phase_difference_max_m": "RPD",
          "peak_impact_velocity_m_s": "impact velocity"}

_CSS = """
body { font-family: "DejaVu Sans", Arial, Helvetica, sans-serif; font-size: 14px; color: #222;
       margin: 24px auto; max-width: 1180px; padding: 0 16px; line-height: 1.4; }
h1 { font-size: 24px; margin-bottom: 4px; } h2 { font-size: 19px; margin-top: 30px;
     border-bottom: 2px solid #4c72b0; padding-bottom: 3px; } h3 { font-size: 15px; }
.lead { color: #444; margin-top: 0; }
.summary span { display: inline-block; margin: 2px 10px 2px 0; padding: 2px 8px; border-radius: 4px;
                background: #eef1f6; }
table { border-collapse: collapse; margin: 8px 0 14px 0; font-size: 12.5px; }
th, td { border: 1px solid #c8ccd4; padding: 3px 7px; text-align: left; vertical-align: top; }
th { background: #e4e8f0; } td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.wide { overflow-x: auto; max-width: 100%; }
td.case { min-width: 14em; max-width: 26em; }
tr.pass td.status { background: #c9ecc9; } tr.fail td.status { background: #f6c3c6; }
tr.skipped td.status, tr.notrun td.status { background: #e2e2e2; }
td.over { background: #f6c3c6; } td.under { background: #e4f5e4; }
pre { background: #f6f7f9; border: 1px solid #dde0e6; padding: 8px; overflow-x: auto; font-size: 12px; }
figure { margin: 16px 0; } figure img { max-width: 100%; border: 1px solid #dde0e6; }
figcaption { color: #555; font-size: 12.5px; }
details summary { cursor: pointer; color: #345; }
.note { color: #555; font-size: 12.5px; }
"""


@dataclass(frozen=True)
class ReportResult:
    """What `write_report` wrote: the file, its figures and the cases tabled."""

    path: Path
    figures: tuple[str, ...]
    cases: int


def _e(value) -> str:
    return html.escape(str(value), quote=True)


def _pct(value) -> str:
    v = float(value) if value is not None else math.nan
    return f"{100.0 * v:.1f} %" if math.isfinite(v) else "–"


def _with_unit(value: float, unit: str) -> str:
    """``6.59 MN``: SI prefixes for N, N m, J, Pa; else the value and the unit."""
    if not math.isfinite(value):
        return "–"
    if unit in ("N", "N m", "J", "Pa"):
        for factor, prefix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
            if abs(value) >= factor:
                return f"{value / factor:.4g} {prefix}{unit}"
    if unit in ("m", "m/s") and 0 < abs(value) < 0.1:
        return f"{value * 1e3:.4g} m{unit}"
    return f"{value:.4g}" + ("" if unit == "1" else f" {unit}")


def _coord_text(ds: xr.Dataset, dim: str, i: int) -> str:
    v = ds[dim].values[i]
    return f"{v:g}" if isinstance(v, (float, np.floating)) else str(v)


def _criteria(ds: xr.Dataset) -> list[dict]:
    try:
        return list(json.loads(ds.attrs.get("criteria", "[]")))
    except ValueError:
        return []


# --------------------------------------------------------------------------- sections


def _definition(ds: xr.Dataset, study_dir: Path) -> str:
    dims = list(ds["pass"].dims) if "pass" in ds else list(ds["complete"].dims)
    rows = "".join(f"<tr><th>{_e(d)}</th><td>{_e(', '.join(_coord_text(ds, d, i) for i in range(ds.sizes[d])))}"
                   f"</td><td class='num'>{ds.sizes[d]}</td></tr>" for d in dims)
    try:
        overrides = json.loads(ds.attrs.get("common_overrides", "{}"))
    except ValueError:
        overrides = {}
    over = ", ".join(f"{k} = {v}" for k, v in sorted(overrides.items())) or "none"
    try:
        meta = json.loads((study_dir / "study.json").read_text())
    except (OSError, ValueError):  # optional: a study.nc copied without its folder
        meta = {}
    base_path = meta.get("base_config") or ds.attrs.get("base_config", "")
    parts = [
        "<h2 id='definition'>Definition</h2>",
        f"<p>Study kind <b>{_e(ds.attrs.get('kind', ''))}</b>, file <code>{_e(ds.attrs.get('study_file', ''))}</code>"
        f" on the base config <code>{_e(base_path)}</code>; every case also has: {_e(over)}.</p>",
        "<table id='axes-table'><tr><th>axis (config key)</th><th>values</th><th>n</th></tr>" + rows + "</table>",
    ]
    parts.append("<h3>Study file</h3><pre>" + _e(ds.attrs.get("study_text", "")) + "</pre>")
    base_text = ds.attrs.get("base_config_text", "")
    if base_text:
        parts.append(f"<details><summary>Base config <code>{_e(Path(str(base_path)).name)}</code> "
                     f"({len(base_text.splitlines())} lines)</summary><pre>{_e(base_text)}</pre></details>")
    return "\n".join(parts)


def _criteria_section(ds: xr.Dataset) -> str:
    crit = _criteria(ds)
    if not crit:
        return "<h2 id='criteria'>Criteria</h2><p>The study has no criteria.</p>"
    rows = []
    for c in crit:
        metric, unit = c["metric"], metric_units(c["metric"])
        sense = "≤" if c.get("sense") == "<=" else "≥"
        lim = ds[f"limit_{metric}"].values.astype(float) if f"limit_{metric}" in ds else np.array([c["limit"]])
        lim = lim[np.isfinite(lim)]
        if lim.size and not np.allclose(lim, lim.min(), rtol=1e-12, atol=0.0):
            shown = f"{_with_unit(lim.min(), unit)} – {_with_unit(lim.max(), unit)} (per case)"
        else:
            shown = _with_unit(float(lim.min()) if lim.size else float(c.get("limit", math.nan)), unit)
        kind = "derived per case" if c.get("derivation") else ("study file" if c.get("source") == "study file"
                                                              else "default")
        rows.append(f"<tr><td><code>{_e(metric)}</code> <br>{_e(metric_label(metric))}</td><td>{sense}</td>"
                    f"<td class='num'>{_e(shown)}</td><td>{_e(kind)}</td><td>{_e(c.get('source', ''))}</td></tr>")
    return ("<h2 id='criteria'>Criteria</h2><p>A case passes when it completed and every utilisation "
            "(metric / its limit) is ≤ 1; the margin is 1 − the largest utilisation.  A quantity that did not "
            "occur (e.g. no seabed contact) has utilisation 0.</p>"
            "<table id='criteria-table'><tr><th>metric</th><th></th><th>limit</th><th>kind</th><th>source</th></tr>"
            + "".join(rows) + "</table>")


def _case_rows(ds: xr.Dataset) -> list[dict]:
    """One entry per case (the first position it fills), in the study's order."""
    dims = list(ds["complete"].dims)
    names = ds["case_name"].values
    out, seen = [], set()
    for idx in np.ndindex(*[ds.sizes[d] for d in dims]):
        name = str(names[idx])
        if not name or name in seen:
            continue
        seen.add(name)
        complete = float(ds["complete"].values[idx])
        passed = float(ds["pass"].values[idx]) if "pass" in ds else math.nan
        reason = str(ds["stop_reason"].values[idx])
        if reason.startswith("skipped"):
            status = "skipped"
        elif not math.isfinite(complete):
            status = "not run"
        elif complete == 1.0:
            status = "pass" if passed == 1.0 else "fail"
        elif "tripped" in ds and float(ds["tripped"].values[idx]) == 1.0:
            status = "tripped"
        else:
            status = "failed run"
        axes = []
        for d, i in zip(dims, idx):
            if ds.attrs.get("kind") == "one_at_a_time" and name == "base" and d == "parameter":
                axes.append("(all)")
            else:
                axes.append(_coord_text(ds, d, i))
        out.append({"name": name, "idx": idx, "axes": axes, "status": status, "reason": reason})
    return out


def _cases_section(ds: xr.Dataset, rows: list[dict]) -> str:
    dims = list(ds["complete"].dims)
    crit = [c["metric"] for c in _criteria(ds) if f"utilisation_{c['metric']}" in ds]
    extra = []
    if ds.attrs.get("kind") == "one_at_a_time" and "value" in ds.coords:
        extra = ["value"]
    head = ("<tr><th>case</th>" + "".join(f"<th title='{_e(d)}'>{_e(d.split('.')[-1])}</th>" for d in dims + extra)
            + "<th>status</th><th>governing criterion</th><th>max utilisation</th><th>margin</th>"
            + "".join(f"<th title='{_e(m)}'>{_e(_SHORT.get(m, metric_label(m)))}</th>" for m in crit)
            + "</tr>")
    body = []
    for r in rows:
        idx = r["idx"]
        cls = {"pass": "pass", "fail": "fail", "tripped": "fail", "failed run": "fail",
               "skipped": "skipped"}.get(r["status"], "notrun")
        name = ",<wbr>".join(_e(part) for part in r["name"].split(","))  # break lines after the commas
        cells = [f"<td class='case'><code>{name}</code></td>"] + [f"<td>{_e(a)}</td>" for a in r["axes"]]
        if extra:
            cells.append(f"<td>{_e(ds['value'].values[idx])}</td>")
        u_max = float(ds["max_utilisation"].values[idx]) if "max_utilisation" in ds else math.nan
        margin = float(ds["margin"].values[idx]) if "margin" in ds else math.nan
        gov = str(ds["governing_criterion"].values[idx]) if "governing_criterion" in ds else ""
        cells += [f"<td class='status'>{_e(r['status'])}</td>", f"<td>{_e(gov or '–')}</td>",
                  f"<td class='num'>{_pct(u_max)}</td>", f"<td class='num'>{_pct(margin)}</td>"]
        for m in crit:
            u = float(ds[f"utilisation_{m}"].values[idx])
            klass = "" if not math.isfinite(u) else (" over" if u > 1.0 else " under")
            cells.append(f"<td class='num{klass}'>{_pct(u)}</td>")
        body.append(f"<tr class='{cls}'>" + "".join(cells) + "</tr>")
    counts = {s: sum(1 for r in rows if r["status"] == s) for s in STATUSES}
    summary = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    return (f"<h2 id='cases'>Cases</h2><p>{len(rows)} cases: {_e(summary)}.  Status: <i>pass</i> / <i>fail</i> "
            "(completed, criteria met / exceeded), <i>tripped</i> (the drives' protection stopped the run: the "
            "case fails; its utilisations are those of its peaks up to the trip), <i>failed run</i> (the run did "
            "not complete), <i>skipped</i>, "
            "<i>not run</i>.  Utilisation columns: metric / the case's limit (criteria above).</p>"
            "<div class='wide'><table id='case-table'>" + head + "".join(body) + "</table></div>")


def _workability_section(ds: xr.Dataset) -> str:
    if "allowable_wave_height" not in ds:
        return ""
    height_key, period_key = sea_state_axes(ds.dims)
    allow = ds["allowable_wave_height"]
    gov = ds["allowable_wave_height_governing"] if "allowable_wave_height_governing" in ds else None
    others = [d for d in allow.dims if d != period_key]
    heights = np.sort(ds[height_key].values.astype(float))
    rows = []
    for combo in np.ndindex(*[ds.sizes[d] for d in others]) if others else [()]:
        sel = dict(zip(others, combo))
        a = allow.isel(sel).sortby(period_key)
        g = gov.isel(sel).sortby(period_key) if gov is not None else None
        for j, t in enumerate(a[period_key].values):
            v = float(a.values[j])
            text = ("none (the lowest height fails or has not run)" if not math.isfinite(v) else
                    f"≥ {v:g} m (every studied height passes)" if v >= heights.max() else f"{v:g} m")
            where = "".join(f"<td>{_e(_coord_text(ds, d, i))}</td>" for d, i in sel.items())
            rows.append(f"<tr>{where}<td class='num'>{float(t):g} s</td><td>{_e(text)}</td>"
                        f"<td>{_e(g.values[j]) if g is not None else '–'}</td></tr>")
    seeds = seed_dims(ds["pass"].dims)
    label = "Hs" if height_key != "sea.waveHeight" else "H"
    parts = [f"<h2 id='workability'>Workability</h2><p>Allowable {label} per period: the largest studied "
             f"height at which it and every lower height pass{' (every seed)' if seeds else ''}; the governing "
             "criterion is that of the first failing height.</p>",
             "<table id='workability-table'><tr>" + "".join(f"<th>{_e(d)}</th>" for d in others)
             + f"<th>{_e(period_key)}</th><th>allowable {label}</th><th>governing criterion</th></tr>"
             + "".join(rows) + "</table>"]
    if "workable_fraction" in ds:
        frac_rows = []
        rest = [d for d in ds["workable_fraction"].dims]
        for combo in np.ndindex(*[ds.sizes[d] for d in rest]) if rest else [()]:
            sel = dict(zip(rest, combo))
            vals = [float(ds[f"{k}_fraction"].isel(sel).values) for k in ("workable", "not_workable", "not_assessed")]
            where = "".join(f"<td>{_e(_coord_text(ds, d, i))}</td>" for d, i in sel.items())
            frac_rows.append(f"<tr>{where}" + "".join(f"<td class='num'>{_pct(v)}</td>" for v in vals) + "</tr>")
        parts.append(
            f"<h3>Fraction of time over the scatter diagram <code>{_e(ds.attrs.get('scatter_file', ''))}</code></h3>"
            "<p>Each scatter cell counts at its upper Hs edge against the allowable Hs of the nearest studied "
            "peak period; cells beyond the studied periods (half a spacing), above the studied heights with "
            "every one passing, or of cases not run are <i>not assessed</i> (docs/user-guide/studies.md, "
            "\"Scatter diagram\").</p><table id='scatter-table'><tr>" + "".join(f"<th>{_e(d)}</th>" for d in rest)
            + "<th>workable</th><th>not workable</th><th>not assessed</th></tr>" + "".join(frac_rows) + "</table>"
            f"<details><summary>Source of the scatter diagram</summary><pre>{_e(ds.attrs.get('scatter_source', ''))}"
            "</pre></details>")
    return "\n".join(parts)


def _figures_section(ds: xr.Dataset) -> tuple[str, list[str]]:
    from matplotlib import rc_context

    parts, names = ["<h2 id='figures'>Figures</h2>"], []
    with rc_context(STYLE):
        figures, skipped = build_study_figures(ds)
        for stem, fig in figures:
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=FIGURE_DPI, metadata={"Software": None})
            data = base64.b64encode(buf.getvalue()).decode("ascii")
            parts.append(f"<figure id='figure-{_e(stem)}'><img alt='{_e(stem)}' "
                         f"src='data:image/png;base64,{data}'><figcaption>{_e(stem)} "
                         f"(study.py plot writes it as figures/{_e(stem)}.png)</figcaption></figure>")
            names.append(stem)
    if not figures:
        parts.append("<p>No figure applies to this study.</p>")
    if skipped:
        parts.append("<p class='note'>Not drawn: " + _e("; ".join(f"{n} ({why})" for n, why in skipped)) + ".</p>")
    return "\n".join(parts), names


def _problems_section(rows: list[dict]) -> str:
    bad = [r for r in rows if r["status"] in ("tripped", "failed run", "skipped", "not run")]
    body = "".join(f"<tr><td><code>{_e(r['name'])}</code></td><td>{_e(r['status'])}</td><td>{_e(r['reason'])}</td></tr>"
                   for r in bad)
    if not bad:
        return ("<h2 id='problems'>Tripped, failed and skipped cases</h2><p>None: every case of the study ran "
                "to completion.</p>")
    return ("<h2 id='problems'>Tripped, failed and skipped cases</h2><table id='problem-table'><tr><th>case</th>"
            "<th>status"
            "</th><th>why</th></tr>" + body + "</table>")


def _timing(study_dir: Path) -> str:
    path = study_dir / "status.json"
    try:
        status = json.loads(path.read_text())
    except (OSError, ValueError):
        return ""
    walls = [c.get("run_wall_time_s") for c in status.get("cases", {}).values()
             if isinstance(c, dict) and isinstance(c.get("run_wall_time_s"), (int, float))]
    if not walls:
        return ""
    total = status.get("wall_time_s")
    return (f"<p class='note'>Wall time (status.json): median {np.median(walls):.1f} s per case over {len(walls)} "
            f"case(s), {_e(status.get('executor', ''))}" + (f", study total {total:.0f} s" if
                                                            isinstance(total, (int, float)) else "") + ".</p>")


# --------------------------------------------------------------------------- the file


def build_report(ds: xr.Dataset, study_dir: str | Path = ".") -> tuple[str, list[str], int]:
    """The report of the study in ``ds`` (its study.nc, loaded) as HTML text; also the
    names of the figures embedded and the number of cases tabled.  ``study_dir``: where
    status.json and study.json are read from (optional files)."""
    study_dir = Path(study_dir)
    rows = _case_rows(ds)
    figures_html, names = _figures_section(ds)
    counts = {s: sum(1 for r in rows if r["status"] == s) for s in STATUSES}
    chips = "".join(f"<span>{_e(s)}: <b>{n}</b></span>" for s, n in counts.items())
    if "workable_fraction" in ds and ds["workable_fraction"].size == 1:
        chips += f"<span>workable: <b>{_pct(float(ds['workable_fraction'].values))}</b> of the time</span>"
    title = f"Study {ds.attrs.get('study_id', study_dir.name)}"
    doc = [
        "<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        f"<p class='lead'>{_e(ds.attrs.get('description', '') or '(no description)')}</p>",
        f"<p class='summary'>{chips}</p>",
        _timing(study_dir),
        "<p class='note'>Contents: <a href='#definition'>definition</a> · <a href='#criteria'>criteria</a> · "
        "<a href='#cases'>cases</a> · " + ("<a href='#workability'>workability</a> · " if "allowable_wave_height"
                                            in ds else "")
        + "<a href='#figures'>figures</a> · <a href='#problems'>tripped, failed and skipped cases</a></p>",
        _definition(ds, study_dir),
        _criteria_section(ds),
        _cases_section(ds, rows),
        _workability_section(ds),
        figures_html,
        _problems_section(rows),
        f"<hr><p class='note'>Written by <code>python study.py report</code> (Salacia) from "
        f"<code>{_e(study_dir.name)}/study.nc</code> on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.  "
        f"{_e(ds.attrs.get('metric_nan', ''))}.</p>",
        "</body></html>",
    ]
    return "\n".join(part for part in doc if part) + "\n", names, len(rows)


def write_report(study: str | Path, output_dir: str | Path = "output") -> ReportResult:
    """Write ``<study folder>/report.html`` for a study id (under ``output_dir``) or a study
    folder; raises `salacia.study.figures.StudyNotFoundError` when it has no study.nc."""
    ds, study_dir = load_study_dataset(study, output_dir)
    text, names, n_cases = build_report(ds, study_dir)
    path = Path(study_dir) / REPORT_NAME
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return ReportResult(path, tuple(names), n_cases)
