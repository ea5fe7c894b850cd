#!/usr/bin/env python
"""Write the irregular-sea table from the runs' summary.json files.

    .venv/bin/python tools/readme_irregular.py output/<run> [output/<run> ...] [--readme FILE] [--check]

The block lives in docs/results/irregular-seas.md (`readme_block.BLOCK_FILES`), the default
``--readme``.

One column per run (its sea state and hull hydrodynamics from the run's config.ini), the
rows the timeline and the peaks an engineer checks first.  Replaces the lines between
``<!-- irregular-table: start -->`` and ``<!-- irregular-table: end -->``; ``--check``
only compares and exits 1 when they differ.
"""

from __future__ import annotations

import argparse
import configparser
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from readme_block import target  # noqa: E402

START = "<!-- irregular-table: start -->"
END = "<!-- irregular-table: end -->"


def _num(x, unit="", scale=1.0, digits=2):
    return "–" if x is None else f"{x / scale:.{digits}f}" + (f" {unit}" if unit else "")


def _column_name(run: Path) -> str:
    cp = configparser.ConfigParser(inline_comment_prefixes=(";", "#"), interpolation=None)
    cp.optionxform = str
    cp.read(run / "config.ini")
    sea = cp.get("sea", "model", fallback="regular").strip()
    hydro = cp.get("hull", "hydrodynamics", fallback="frequency").strip()
    if sea == "regular":
        what = f"regular H {cp.getfloat('sea', 'waveHeight'):g} m, T {cp.getfloat('sea', 'wavePeriod'):g} s"
    elif sea == "jonswap":
        what = (f"JONSWAP Hs {cp.getfloat('sea', 'significantWaveHeight'):g} m, "
                f"Tp {cp.getfloat('sea', 'peakPeriod'):g} s, seed {cp.get('sea', 'seed').strip()}")
    else:
        what = f"spectrum {cp.get('sea', 'spectrumFile').strip()}"
    if hydro == "cummins":
        if cp.get("hull", "hydrostatics", fallback="linear").strip() == "wetted_box":
            hydro += ", wetted box"
        n_sets = cp.getint("hull", "draughtSets", fallback=1)
        if n_sets > 1:
            hydro += f", {n_sets} draught sets"
    return f"{what}; hull {hydro} (`{run.name}`)"


ROWS = [
    ("first spudcan impact", lambda s: _num(s.get("first_impact_time_s"), "s", digits=1)),
    ("impacts (every step)", lambda s: str(s.get("impact_count"))),
    ("settlement", lambda s: _num(s.get("settlement_time_s"), "s", digits=0)),
    ("hull heave amplitude, first → last period",
     lambda s: f"{_num(s.get('hull_heave_initial_amplitude_m'), 'm')} → "
               f"{_num(s.get('hull_heave_final_amplitude_m'), 'm', digits=3)}"),
    ("hull lift at the end", lambda s: _num(s.get("hull_lift_m"), "m")),
    ("max penetration", lambda s: _num(s.get("max_penetration_m"), "m")),
    ("peak seabed reaction vertical / horizontal",
     lambda s: f"{_num(s.get('peak_seabed_vertical_N'), 'MN', 1e6, 1)} / "
               f"{_num(s.get('peak_seabed_horizontal_N'), 'MN', 1e6, 1)}"),
    ("peak chord tension / compression",
     lambda s: f"{_num(s.get('peak_chord_tension_N'), 'MN', 1e6, 1)} / "
               f"{_num(s.get('peak_chord_compression_N'), 'MN', 1e6, 1)}"),
    ("peak pinion force", lambda s: _num(s.get("peak_pinion_force_N"), "MN", 1e6, 2)),
    ("pinion contact losses", lambda s: str(s.get("pinion_contact_losses"))),
    ("peak machine torque / breakdown",
     lambda s: f"{_num(s.get('peak_machine_torque_Nm'), 'N m', digits=0)} / {_num(s.get('peak_torque_over_breakdown'))}"),
    ("realised Hs at the hull centre (4σ after the ramp)",
     lambda s: _num((s.get("sea") or {}).get("realised_hs_m"), "m")),
]


def table(runs: list[Path]) -> str:
    summaries = [json.loads((r / "summary.json").read_text()) for r in runs]
    cmd = " ".join(str(r) for r in runs)
    lines = [START,
             f"`.venv/bin/python tools/readme_irregular.py {cmd}` (300 s each; peaks and counts at every "
             f"integration step):", "",
             "| quantity | " + " | ".join(_column_name(r) for r in runs) + " |",
             "|---|" + "---|" * len(runs)]
    for name, fmt in ROWS:
        lines.append(f"| {name} | " + " | ".join(fmt(s) for s in summaries) + " |")
    lines.append(END)
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--readme", "--file", dest="readme", type=Path, default=None,
                   help="file holding the block (default: docs/results/irregular-seas.md)")
    p.add_argument("--check", action="store_true")
    a = p.parse_args(argv)
    a.readme = target("irregular-table", a.readme)
    text = a.readme.read_text()
    if START not in text or END not in text:
        print(f"{a.readme}: markers {START} ... {END} not found", file=sys.stderr)
        return 2
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    new = head + table(a.runs) + tail
    if a.check:
        return 0 if new == text else 1
    a.readme.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
