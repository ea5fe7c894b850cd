"""tools/readme_results.py: the README's results table is written from a run's summary.json."""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))

import readme_results  # noqa: E402
from tests._synthetic_run import write_synthetic_run  # noqa: E402


def test_table_is_the_summary_and_check_detects_drift(tmp_path):
    run_dir = write_synthetic_run(tmp_path, "synth")
    s = json.loads((run_dir / "summary.json").read_text())
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n\n{readme_results.START}\nold table\n{readme_results.END}\n\nrest\n")
    assert readme_results.main([str(run_dir), "--readme", str(readme), "--check"]) == 1
    assert readme_results.main([str(run_dir), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("intro\n\n") and text.endswith("\n\nrest\n") and "old table" not in text
    assert f"| impacts (separate contact episodes, every step) | {s['impact_count']} |" in text
    assert (f"| bearing episodes (the soil pushing, V > 0, every step) / start of the last | "
            f"{s['bearing_episode_count']} / ") in text
    assert f"{s['q2_max']:.2f}" in text and f"{s['beta_observed']:.2f}" in text
    assert readme_results.main([str(run_dir), "--readme", str(readme), "--check"]) == 0


def test_command_reproduces_the_runs_hull_model_and_a_second_marker(tmp_path):
    """The command above the table is the run's: the default (the thesis' frequency-domain
    hull, `virgin` seabed) needs no --set, a run on the Cummins hull gets ``--set
    hull.hydrodynamics=cummins``, one on the yield surface ``--set seabed.model=yield_surface``;
    ``--marker`` writes and checks another table of the same form."""
    run_dir = write_synthetic_run(tmp_path, "synth")
    readme = tmp_path / "README.md"
    other_start, other_end = "<!-- other-table: start -->", "<!-- other-table: end -->"
    readme.write_text(f"{readme_results.START}\nold\n{readme_results.END}\n\n{other_start}\nold\n{other_end}\n")
    assert readme_results.main([str(run_dir), "--readme", str(readme)]) == 0
    first = readme.read_text().split(other_start)[0]
    assert "`.venv/bin/python solver.py --run-id synth`" in first and "frequency-domain hull" in first
    config = run_dir / "config.ini"
    text = config.read_text()
    assert text.count("\nhydrodynamics = frequency ") == 1  # [hull]; the [leg] key is "none"
    config.write_text(text.replace("\nhydrodynamics = frequency ", "\nhydrodynamics = cummins "))
    args = [str(run_dir), "--readme", str(readme), "--marker", "other-table"]
    assert readme_results.main(args) == 0
    other = readme.read_text().split(other_start)[1]
    assert "`.venv/bin/python solver.py --run-id synth --set hull.hydrodynamics=cummins`" in other
    assert "readme_results.py output/synth --marker other-table`" in other and "Cummins" in other
    assert readme_results.main([*args, "--check"]) == 0
    assert readme_results.main([str(run_dir), "--readme", str(readme), "--check"]) == 1  # its hull changed
    text = config.read_text()
    assert text.count("\nmodel = virgin ") == 1  # [seabed]
    config.write_text(text.replace("\nmodel = virgin ", "\nmodel = yield_surface "))
    assert readme_results.main(args) == 0
    other = readme.read_text().split(other_start)[1]
    assert "--run-id synth --set hull.hydrodynamics=cummins --set seabed.model=yield_surface`" in other
    assert "`yield_surface` seabed" in other
