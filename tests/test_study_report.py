"""The study report (salacia/study/report.py, ``study.py report``): one self-contained HTML file.

A synthetic workability study (tests/_synthetic_run.py case folders, summaries set per case:
nothing is simulated) is reported; the HTML is parsed and checked for the definition, the
case table with the margins, the workability and scatter tables, the embedded figures and
the failed case; then Debian's headless chromium renders it and its screenshot is checked
for the table rows and the figures.  The scatter table here is illustrative test data.
"""

from __future__ import annotations

import base64
import io
import json
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import study as study_cli
from _synthetic_run import write_synthetic_run
from salacia.study import definition as st
from salacia.study.report import REPORT_NAME
from salacia.study.results import CaseOutcome, study_dataset, write_dataset_atomic
from salacia.study.runner import read_json_or_none

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
FAILED_CASE = "significantWaveHeight=1.5,peakPeriod=8.0,seed=2"
FAIL_REASON = "integration failed at t = 1.20 s: step size collapsed (synthetic)"
PINION_OVER = 7.0e6  # N, above the default drive capacity 6.59 MN (Hs 2 m at Tp 6 s)


class _Page(HTMLParser):
    """Tables (id -> rows of cell texts), img sources, links, and every tag seen."""

    def __init__(self):
        super().__init__()
        self.tables, self.imgs, self.links, self.tags = {}, [], [], set()
        self._table = None
        self._row = None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        if tag == "table":
            self._table = a.get("id") or f"table{len(self.tables)}"
            self.tables[self._table] = []
        elif tag == "tr" and self._table:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []
        elif tag == "img":
            self.imgs.append(a)
        if "href" in a:
            self.links.append(a["href"])
        if "src" in a and tag != "img":
            self.links.append(a["src"])

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append(" ".join("".join(self._cell).split()))
            self._cell = None
        elif tag == "tr" and self._row is not None and self._table:
            self.tables[self._table].append(self._row)
            self._row = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _pinion(hs: float, tp: float, seed: int) -> float:
    if hs == 2.0 and tp == 6.0:
        return PINION_OVER
    return 1.5e6 + 1.0e6 * hs + 0.05e6 * seed


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    """A workability study (Hs x Tp x seed, a scatter diagram) with synthetic case folders,
    its study.nc, and ``study.py report`` run on it: (study, ds, html text, report path)."""
    tmp = tmp_path_factory.mktemp("report")
    (tmp / "illustrative_scatter.csv").write_text(
        "# illustrative scatter diagram, test data only (not wave statistics)\n"
        "Hs_m\\Tp_s,6,8\n0.25,10,20\n0.75,20,30\n1.25,10,10\n1.75,40,20\n2.25,30,10\n")
    study_file = tmp / "wk.ini"
    study_file.write_text(
        f"[study]\nbase = {ROOT / 'config.ini'}\ndescription = synthetic report test <&>\n"
        "scatterDiagram = illustrative_scatter.csv\n"
        "[set]\nsimulation.duration = 2.0\ncontrol.law = vhz_closed\ncontrol.samplingFrequency = 2000\n"
        "sea.model = jonswap\nhull.hydrodynamics = cummins\n"
        "[grid]\nsea.significantWaveHeight = 1.0, 1.5, 2.0\nsea.peakPeriod = 6.0, 8.0\nsea.seed = 1, 2\n")
    s = st.load_study(study_file, output_root=tmp / "out")
    s.study_dir.mkdir(parents=True)
    outcomes, status = {}, {"executor": "serial", "wall_time_s": 30.0, "cases": {}}
    for c in s.cases:
        o = dict(c.overrides)
        hs, tp, seed = float(o["sea.significantWaveHeight"]), float(o["sea.peakPeriod"]), int(o["sea.seed"])
        failed = c.name == FAILED_CASE
        folder = write_synthetic_run(s.study_dir, c.name, duration=2.0, rate=10.0, stop_at=1.2 if failed else None,
                                     stop_reason=FAIL_REASON if failed else "")
        summary = read_json_or_none(folder / "summary.json")
        if not failed:
            summary["peak_pinion_force_N"] = _pinion(hs, tp, seed)
            (folder / "summary.json").write_text(json.dumps(summary))
        outcomes[c.name] = CaseOutcome(c.name, summary["complete"] is True, summary["stop_reason"], summary)
        status["cases"][c.name] = {"status": "complete" if not failed else "failed", "run_wall_time_s": 2.0 + seed}
    ds = study_dataset(s, outcomes)
    write_dataset_atomic(ds, s.study_dir / "study.nc")
    (s.study_dir / "status.json").write_text(json.dumps(status))
    rc = study_cli.main(["report", s.study_id, "--output-dir", str(tmp / "out")])
    assert rc == 0
    path = s.study_dir / REPORT_NAME
    return s, xr.load_dataset(s.study_dir / "study.nc"), path.read_text(encoding="utf-8"), path


def _page(text: str) -> _Page:
    page = _Page()
    page.feed(text)
    return page


def test_report_is_one_self_contained_file(reported):
    s, ds, text, path = reported
    page = _page(text)
    assert path == s.study_dir / "report.html"
    # nothing fetched from elsewhere: no scripts, stylesheets or frames; links only to its own anchors
    assert not ({"script", "link", "iframe", "object", "embed"} & page.tags)
    assert all(href.startswith("#") for href in page.links), page.links
    assert "url(" not in text and "@import" not in text
    # every figure of the study embedded as a PNG that decodes
    from PIL import Image

    stems = [img.get("alt") for img in page.imgs]
    assert stems == ["workability", "scatter_workability", "utilisation"]
    for img in page.imgs:
        head = "data:image/png;base64,"
        assert img["src"].startswith(head)
        png = Image.open(io.BytesIO(base64.b64decode(img["src"][len(head):])))
        assert png.format == "PNG" and png.size[0] >= 600 and png.size[1] >= 300


def test_report_holds_the_definition_cases_margins_and_failures(reported):
    s, ds, text, _ = reported
    page = _page(text)
    # the definition: the study file's text (escaped), the base config's text, the axes
    assert "synthetic report test &lt;&amp;&gt;" in text and "scatterDiagram = illustrative_scatter.csv" in text
    assert "[simulation]" in text  # the base config's text, in its <details>
    axes = {row[0]: row[1] for row in page.tables["axes-table"][1:]}
    assert axes == {"sea.significantWaveHeight": "1, 1.5, 2", "sea.peakPeriod": "6, 8", "sea.seed": "1, 2"}
    # the case table: one row per case, status, governing criterion and margin = 1 - max utilisation
    rows = page.tables["case-table"]
    head, body = rows[0], rows[1:]
    assert len(body) == len(s.cases) == 12
    col = {name: i for i, name in enumerate(head)}
    by_case = {r[0]: r for r in body}
    limit = float(ds["limit_peak_pinion_force_N"].values.flat[0])
    assert limit == pytest.approx(6.5905e6, rel=1e-4)
    over = by_case["significantWaveHeight=2.0,peakPeriod=6.0,seed=1"]
    assert over[col["status"]] == "fail" and over[col["governing criterion"]] == "peak_pinion_force_N"
    assert over[col["margin"]] == f"{100 * (1 - PINION_OVER / limit):.1f} %"
    assert over[col["pinion force"]] == f"{100 * PINION_OVER / limit:.1f} %"
    ok = by_case["significantWaveHeight=1.0,peakPeriod=8.0,seed=1"]
    u_ok = _pinion(1.0, 8.0, 1) / limit
    assert ok[col["status"]] == "pass" and ok[col["pinion force"]] == f"{100 * u_ok:.1f} %"
    u_max = float(ds["max_utilisation"].sel({"sea.significantWaveHeight": 1.0, "sea.peakPeriod": 8.0,
                                             "sea.seed": 1}))
    assert ok[col["margin"]] == f"{100 * (1 - u_max):.1f} %"
    assert by_case[FAILED_CASE][col["status"]] == "failed run"
    # the criteria: the derived pinion limit with its derivation
    crit = {r[0].split()[0]: r for r in page.tables["criteria-table"][1:]}
    assert crit["peak_pinion_force_N"][2] == "6.59 MN" and "T_lim n_g / r_p" in crit["peak_pinion_force_N"][4]
    # failed and skipped cases, with why
    problems = page.tables["problem-table"][1:]
    assert problems == [[FAILED_CASE, "failed run", FAIL_REASON.replace("  ", " ")]]
    assert "median 3.5 s per case" in text  # status.json's run wall times 3 and 4 s


def test_report_workability_and_scatter_tables(reported):
    _, ds, text, _ = reported
    page = _page(text)
    rows = page.tables["workability-table"]
    assert rows[0] == ["sea.peakPeriod", "allowable Hs", "governing criterion"]
    # Tp 6 s: Hs 2 fails on the pinion; Tp 8 s: the failed run at Hs 1.5 (seed 2) stops it at 1 m
    assert rows[1] == ["6 s", "1.5 m", "peak_pinion_force_N"]
    assert rows[2] == ["8 s", "1 m", f"failed case: {FAIL_REASON}"]
    frac = page.tables["scatter-table"]
    assert frac[0] == ["workable", "not workable", "not assessed"]
    # Reference, by hand from the illustrative table (total 200): Tp 6 s works up to the 1.0-1.5 m
    # cell (upper edge 1.5 <= 1.5: 10 + 20 + 10), Tp 8 s up to 0.5-1.0 m (20 + 30); the rest fails
    assert frac[1] == [f"{100 * 90 / 200:.1f} %", f"{100 * 110 / 200:.1f} %", "0.0 %"]
    assert float(ds["workable_fraction"]) == pytest.approx(90 / 200)


def test_report_of_a_strategy_study_lists_the_skipped_combination(tmp_path, capsys):
    cs = st.load_study(ROOT / "studies" / "control_strategies.ini", output_root=tmp_path)
    outcomes = {c.name: CaseOutcome(c.name, True, "completed", {"complete": True, "q2_max": 0.3,
                                                                "peak_pinion_force_N": 5.8e6})
                for c in cs.cases}
    outcomes["law=dtc,strategy=individual"] = CaseOutcome.failed("law=dtc,strategy=individual", "error: boom")
    cs.study_dir.mkdir(parents=True)
    write_dataset_atomic(study_dataset(cs, outcomes), cs.study_dir / "study.nc")
    assert study_cli.main(["report", str(cs.study_dir)]) == 0
    assert capsys.readouterr().out.strip().endswith("(12 case(s), 2 figure(s))")
    page = _page((cs.study_dir / "report.html").read_text())
    assert [img["alt"] for img in page.imgs] == ["strategy_comparison", "utilisation"]
    problems = {r[0]: r for r in page.tables["problem-table"][1:]}
    assert problems["law=dtc,strategy=single_inverter"][1] == "skipped"
    assert "V/Hz only" in problems["law=dtc,strategy=single_inverter"][2]
    assert problems["law=dtc,strategy=individual"][1:] == ["failed run", "error: boom"]
    assert "workability-table" not in page.tables
    # a study id with no study.nc: one line, exit status 2
    assert study_cli.main(["report", "no-such-study", "--output-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: no study.nc for 'no-such-study'") and len(err.splitlines()) == 1


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (Debian: apt-get install chromium); "
                                             "the report's HTML checks above run without it")
def test_report_renders_in_headless_chromium(reported, tmp_path):
    from PIL import Image

    _, _, _, path = reported
    shot = tmp_path / "report.png"
    common = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
              f"--user-data-dir={tmp_path / 'profile'}"]
    run = subprocess.run(common + [f"--screenshot={shot}", "--window-size=1200,7000", path.as_uri()],
                         capture_output=True, text=True, timeout=180)
    assert shot.is_file(), run.stderr[-2000:]
    rgb = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert rgb.shape[:2] == (7000, 1200)
    not_white = np.any(rgb < 245, axis=2).mean()
    assert not_white > 0.05, f"screenshot nearly blank: {not_white:.3f} of the pixels not white"

    def count(colour) -> int:
        return int(np.all(rgb == np.array(colour), axis=2).sum())

    # the case table's status cells rendered (CSS #c9ecc9 pass, #f6c3c6 fail and failed run): 9 passing
    # and 3 failing rows, each cell at least ~40 x 15 px
    assert count((0xc9, 0xec, 0xc9)) > 9 * 600, "pass rows of the case table not rendered"
    assert count((0xf6, 0xc3, 0xc6)) > 3 * 600, "fail rows of the case table not rendered"
    # the figures rendered: the workability map's and the scatter map's pass colour #7fc97f is only
    # in the embedded PNGs
    assert count((0x7f, 0xc9, 0x7f)) > 20000, "embedded figures not rendered"
    # and the DOM after rendering keeps the table rows and the images
    dom = subprocess.run(common + ["--dump-dom", path.as_uri()], capture_output=True, text=True, timeout=180).stdout
    page = _page(dom)
    assert len(page.tables["case-table"]) == 13 and len(page.imgs) == 3
    assert all(img["src"].startswith("data:image/png;base64,") for img in page.imgs)
