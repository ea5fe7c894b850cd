#!/usr/bin/env python
"""Write a results table from a run's summary.json (so it cannot drift from the code).

    .venv/bin/python tools/readme_results.py output/<run-id> [--readme FILE] [--marker NAME] [--check]

Replaces the lines between ``<!-- results-table: start -->`` and ``<!-- results-table: end -->``
(``--marker NAME``: ``<!-- NAME: start -->`` ...) with the table of the run (Salacia's column
from ``summary.json``; the thesis column is the thesis' Chapter 6 and stays as written
here).  The file is the one that holds the block (`readme_block.BLOCK_FILES`): the README
for ``results-table`` (the thesis comparison), docs/results/extended-physics.md for
``default-results-table`` and ``cummins-virgin-results-table``; ``--readme`` names another.
The command above the table reproduces the run: every setting of `RUN_SETTINGS` in which
the run's config.ini differs from today's default gets its ``--set`` (a run on the Cummins
hull ``--set hull.hydrodynamics=cummins``, one on the yield-surface seabed ``--set
seabed.model=yield_surface``; a key absent from an older run's config.ini has the value it
had then).  ``--check`` only compares and exits 1 when the file's table differs from the
run's.
"""

from __future__ import annotations

import argparse
import configparser
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from readme_block import target  # noqa: E402

MARKER = "results-table"
START = f"<!-- {MARKER}: start -->"
END = f"<!-- {MARKER}: end -->"


def _num(x, unit="", scale=1.0, digits=2):
    """``x / scale`` with ``digits`` decimals and its unit; "–" where it did not occur (null)."""
    return "–" if x is None else f"{x / scale:.{digits}f}" + (f" {unit}" if unit else "")


def _mn(x, unit="MN", scale=1e6, digits=1):
    return _num(x, unit, scale, digits)


def _t(x, digits=1):
    return _num(x, "s", 1.0, digits)


def _at(s, key, fmt):
    """A peak and the time it occurred."""
    value, at = s.get(key), s.get(f"{key}_at_s")
    return fmt(value) + (f" at {at:.1f} s" if value is not None and at is not None else "")


def rows(s: dict) -> list[tuple[str, str, str]]:
    """(quantity, Salacia, thesis) rows of the table."""
    return [
        ("first spudcan impact", _t(s.get("first_impact_time_s")), "≈ 45 s"),
        ("impacts (separate contact episodes, every step)", str(s.get("impact_count")), "repeated impacts every wave"),
        ("settlement (start of the last, lasting contact)", _t(s.get("settlement_time_s"), 0), "≈ 220 s"),
        ("bearing episodes (the soil pushing, V > 0, every step) / start of the last",
         f"{s['bearing_episode_count']} / {_t(s.get('last_bearing_start_s'), 0)}"
         if "bearing_episode_count" in s else "– (run before the bearing count)", "–"),
        ("hull heave amplitude, first → last wave period",
         f"{_num(s.get('hull_heave_initial_amplitude_m'), 'm')} → "
         f"{_num(s.get('hull_heave_final_amplitude_m'), 'm', digits=3)}",
         "→ virtually 0"),
        ("hull lift above the initial draught at the end", _num(s.get("hull_lift_m"), "m"), "lifting from ≈ 220 s"),
        ("max penetration", _num(s.get("max_penetration_m"), "m"), "–"),
        ("peak seabed reaction vertical / horizontal",
         f"{_at(s, 'peak_seabed_vertical_N', _mn)} / {_at(s, 'peak_seabed_horizontal_N', _mn)}", "compression only"),
        ("peak chord tension / compression (q² = P/P_cr)",
         f"{_at(s, 'peak_chord_tension_N', _mn)} / {_at(s, 'peak_chord_compression_N', _mn)} "
         f"({_num(s.get('q2_max'))})", "–"),
        ("observed β (jacking share of the leg moment)", _num(s.get("beta_observed")), "0.6"),
        ("leg pitch / roll moment peak",
         f"{_at(s, 'peak_leg_moment_pitch_Nm', lambda x: _mn(x, 'MN m', digits=0))} / "
         f"{_at(s, 'peak_leg_moment_roll_Nm', lambda x: _mn(x, 'MN m', digits=0))}", "pitch the larger"),
        ("peak pinion force", _at(s, "peak_pinion_force_N", _mn), "–"),
        ("pinion contact losses (all 18, every step)", str(s.get("pinion_contact_losses")),
         "backlash traversals after ≈ 90 s"),
        ("peak machine torque / breakdown",
         f"{_at(s, 'peak_machine_torque_Nm', lambda x: _num(x, 'N m', digits=0))} / "
         f"{_num(s.get('peak_torque_over_breakdown'))}", "–"),
        ("rack phase difference (relative to the hull, sampled)",
         _num(s.get("rack_phase_difference_max_m"), "mm", 1e-3, 0), "–"),
        ("energy per 40 µs sample by sign: regenerated / consumed",
         f"{_num(s.get('energy_regenerated_J'), 'MJ', 1e6, 1)} / "
         f"{_num(s.get('energy_consumed_J'), 'MJ', 1e6, 1)}", "–"),
        ("net energy from the supply / machine losses (copper + shaft)",
         (f"{_num(s.get('energy_supplied_J'), 'MJ', 1e6, 1)} / "
          f"{_num(s['energy_copper_loss_J'] + s['energy_shaft_loss_J'], 'MJ', 1e6, 1)}")
         if s.get("energy_copper_loss_J") is not None else "– (run before the energy books)", "–"),
    ]


#: (section, key): (today's default, the value of a run whose config.ini lacks the key)
RUN_SETTINGS = {("hull", "hydrodynamics"): ("frequency", "frequency"),  # absent before the Cummins hull
                ("seabed", "model"): ("virgin", "virgin")}  # absent before the yield surface


def run_settings(run_dir: Path) -> dict:
    """The run's value of every `RUN_SETTINGS` key, from its config.ini."""
    cp = configparser.ConfigParser(inline_comment_prefixes=(";", "#"), interpolation=None)
    cp.optionxform = str
    cp.read(run_dir / "config.ini", encoding="utf-8")
    return {(sec, key): cp.get(sec, key, fallback=old).strip() for (sec, key), (_, old) in RUN_SETTINGS.items()}


def hull_hydrodynamics(run_dir: Path) -> str:
    """``[hull] hydrodynamics`` of the run's config.ini ("frequency" where the key is absent)."""
    return run_settings(run_dir)[("hull", "hydrodynamics")]


def table(run_dir: Path, marker: str = MARKER) -> str:
    s = json.loads((run_dir / "summary.json").read_text())
    if not s.get("complete"):
        raise SystemExit(f"error: {run_dir}: the run is incomplete ({s.get('stop_reason')}); use a complete run")
    settings = run_settings(run_dir)
    hydro, seabed = settings[("hull", "hydrodynamics")], settings[("seabed", "model")]
    hull = ("the thesis' frequency-domain hull" if hydro == "frequency" else "the hull through the Cummins equation")
    hull += f", `{seabed}` seabed"
    setting = "".join(f" --set {sec}.{key}={value}" for (sec, key), value in settings.items()
                      if value != RUN_SETTINGS[(sec, key)][0])
    option = "" if marker == MARKER else f" --marker {marker}"
    lines = [f"<!-- {marker}: start -->",
             f"`.venv/bin/python solver.py --run-id {run_dir.name}{setting}`, then "
             f"`.venv/bin/python tools/readme_results.py output/{run_dir.name}{option}` (this table: {hull}, "
             f"{s['t_end_s']:.0f} s simulated; peaks and counts at every integration step, with their times):", "",
             "| quantity | Salacia | thesis |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows(s)]
    lines.append(f"<!-- {marker}: end -->")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--readme", "--file", dest="readme", type=Path, default=None,
                        help="file holding the block (default: the block's file, readme_block.BLOCK_FILES)")
    parser.add_argument("--marker", default=MARKER, help=f"the table's marker name (default {MARKER})")
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 if the file differs")
    args = parser.parse_args(argv)
    args.readme = target(args.marker, args.readme)
    start, end = f"<!-- {args.marker}: start -->", f"<!-- {args.marker}: end -->"
    text = args.readme.read_text()
    if start not in text or end not in text:
        print(f"error: {args.readme}: no '{start}' ... '{end}' markers", file=sys.stderr)
        return 2
    a, b = text.index(start), text.index(end) + len(end)
    new = text[:a] + table(args.run_dir, args.marker) + text[b:]
    if args.check:
        return 0 if new == text else 1
    args.readme.write_text(new)
    print(f"{args.readme}: results table from {args.run_dir / 'summary.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
