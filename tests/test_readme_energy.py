"""tools/readme_energy.py: the README's drive-energy table is written from runs' summary.json."""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))

import readme_energy  # noqa: E402
from tests._synthetic_run import write_synthetic_run  # noqa: E402


def test_energy_table_is_the_summary_and_check_detects_drift(tmp_path):
    run_dir = write_synthetic_run(tmp_path, "synth")
    path = run_dir / "summary.json"
    s = json.loads(path.read_text())
    s.update(energy_supplied_J=1.5e6, energy_chopper_J=2.25e6, energy_moved_J=4.0e6, energy_balance_residual_J=4e-4,
             peak_dc_link_voltage_V=650.4)
    path.write_text(json.dumps(s))
    readme = tmp_path / "README.md"
    start, end = f"<!-- {readme_energy.MARKER}: start -->", f"<!-- {readme_energy.MARKER}: end -->"
    readme.write_text(f"intro\n{start}\nold\n{end}\nrest\n")
    assert readme_energy.main([str(run_dir), "--readme", str(readme), "--check"]) == 1
    assert readme_energy.main([str(run_dir), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("intro\n") and text.endswith("rest\n") and "\nold\n" not in text
    assert "| energy from the supply | 1.50 MJ |" in text and "| burnt in the brake chopper | 2.25 MJ |" in text
    assert "| electrical balance residual / energy moved | 1.0e-10 |" in text
    assert "| peak DC bus voltage | 650.4 V |" in text
    assert "(dcLink ideal)" in text  # from the run's config.ini
    assert readme_energy.main([str(run_dir), "--readme", str(readme), "--check"]) == 0
    assert readme_energy.main([str(tmp_path / "nowhere"), "--readme", str(readme)]) == 2
