"""tools/study_page.py: a shipped study's results page is generated from its study.nc, and
``--check`` detects a page that no longer matches the shipped copy."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import study_page  # noqa: E402
from salacia.study import definition as st  # noqa: E402
from salacia.study.results import study_dataset, write_dataset_atomic  # noqa: E402
from salacia.study.runner import CaseOutcome  # noqa: E402
from tests.test_study import _fake_summary  # noqa: E402


@pytest.mark.parametrize("page", sorted(study_page.PAGES))
def test_shipped_pages_match_their_study(page):
    """Every page with a shipped study.nc is what the tool writes from it (no drift)."""
    if not (ROOT / "docs" / "results" / "data" / page / "study.nc").is_file():
        pytest.skip(f"{page}: no shipped study.nc yet")
    assert study_page.main([page, "--check"]) == 0


def _fake_root(tmp_path: Path) -> Path:
    root = tmp_path / "repo"
    (root / "docs" / "results").mkdir(parents=True)
    (root / "docs" / "results" / "control-strategies.md").write_text(
        "# Study\n\nintro\n\n<!-- study-control-strategies: start -->\nold\n"
        "<!-- study-control-strategies: end -->\n\ninterpretation\n")
    return root


def test_page_from_a_study_and_drift_detected(tmp_path, monkeypatch):
    cs = st.load_study(ROOT / "studies" / "control_strategies.ini", output_root=tmp_path)
    outcomes = {c.name: CaseOutcome(c.name, True, "completed", _fake_summary(peak_pinion_force_N=1e6 * (1 + i)))
                for i, c in enumerate(cs.cases)}
    ds = study_dataset(cs, outcomes)
    src = tmp_path / cs.study_id
    src.mkdir()
    write_dataset_atomic(ds, src / "study.nc")
    walls = {c.name: 100.0 + 10 * i for i, c in enumerate(cs.cases)}
    (src / "status.json").write_text(json.dumps({
        "executor": "LocalCluster of 2 worker process(es)", "wall_time_s": 900.0,
        "cases": {n: {"status": "complete", "run_wall_time_s": w} for n, w in walls.items()}}))
    root = _fake_root(tmp_path)
    monkeypatch.setattr(study_page, "ROOT", root)
    page = root / "docs" / "results" / "control-strategies.md"

    assert study_page.main(["control-strategies", "--check"]) == 2  # nothing shipped yet
    assert study_page.main(["control-strategies", "--from", str(src)]) == 0
    text = page.read_text()
    assert text.startswith("# Study\n\nintro\n") and text.endswith("interpretation\n") and "\nold\n" not in text
    assert (root / "docs" / "results" / "data" / "control-strategies" / "study.nc").is_file()
    assert (root / "docs" / "figures" / "studies" / "control-strategies" / "strategy_comparison.png").is_file()
    # the cases, their wall time, the ranking and the figure
    first, last = cs.cases[0].name, cs.cases[-1].name
    assert f"| `{first}` | " in text and f"| `{last}` | " in text
    assert f"median {sorted(walls.values())[len(walls) // 2]:.0f} s per case" in text and "15 min" in text
    assert f"peak pinion force: lowest `{first}` 1 MN, highest `{last}` {len(cs.cases):g} MN" in text
    assert "../figures/studies/control-strategies/strategy_comparison.png" in text
    assert study_page.main(["control-strategies", "--check"]) == 0

    page.write_text(text.replace("| pass |", "| fail |", 1))  # a hand edit of the generated block
    assert study_page.main(["control-strategies", "--check"]) == 1
    assert study_page.main(["control-strategies"]) == 0  # regenerated from the shipped copy
    assert page.read_text() == text
    shutil.rmtree(root)
