#!/usr/bin/env python
"""Write the shipped example configs of ``examples/`` from the schema's defaults (the thesis
model, ``config.ini``) and each example's few changed keys, so an example never drifts
from the schema.

    .venv/bin/python tools/make_examples.py          # writes examples/*.ini
    .venv/bin/python tools/make_examples.py --check  # exit 1 when a shipped file differs

Every example is a complete config (every key, with unit and range) whose header says what
it changes against the thesis model and why.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from salacia.config import default_config, default_ini_text  # noqa: E402


@dataclass(frozen=True)
class Example:
    """One shipped example: its file name, header lines and the keys it changes."""
    file_name: str
    header: tuple[str, ...]
    overrides: dict


EXAMPLES = (
    Example(
        "extended_physics.ini",
        ("Salacia example: the thesis case with the richer physics the model has beyond the thesis.",
         "Changed against config.ini (the thesis model):",
         "  [hull] hydrodynamics = cummins: A-infinity and the radiation memory of the BEM damping",
         "    (Cummins 1962) instead of added mass and damping at the wave frequency; one BEM sweep",
         "    of 39 frequencies on the first run (cached in bemCacheDir);",
         "  [seabed] model = yield_surface: combined V-H-M strain-hardening plasticity (Martin &",
         "    Houlsby 2001, Cassidy et al. 2002), the crater remembered between impacts;",
         "  [leg] hydrodynamics = morison: relative-velocity Morison drag and inertia on the members",
         "    (DNV-RP-C205 6.7), the spudcan's added mass growing near the seabed (spudcanHydrodynamics",
         "    = seabed) with its drag; results.nc then holds the leg's hydrodynamic loads;",
         "  [leg] geometricStiffness = axial_preload: P-delta stiffness of the hanging leg's axial forces;",
         "  [jacking] gearEfficiency = 0.9: gearbox tooth friction of a multi-stage planetary jacking",
         "    gearbox (0.85-0.95), beside the machines' shaft loss of config.ini;",
         "  [inverter] dcLink = chopper: diode front end, capacitor bank and brake chopper on the",
         "    shared DC bus instead of the ideal source.",
         "Run: .venv/bin/python solver.py --config examples/extended_physics.ini"),
        {"hull.hydrodynamics": "cummins", "seabed.model": "yield_surface",
         "leg.hydrodynamics": "morison", "leg.spudcanHydrodynamics": "seabed",
         "leg.geometricStiffness": "axial_preload", "jacking.gearEfficiency": 0.9,
         "inverter.dcLink": "chopper"},
    ),
    Example(
        "jonswap.ini",
        ("Salacia example: the thesis case in an irregular sea.",
         "Changed against config.ini (the thesis model):",
         "  [sea] model = jonswap, Hs 1.5 m, Tp 8 s (DNV-RP-C205 3.5.5; gamma from its Tp/sqrt(Hs)",
         "    rule), long-crested from 30 deg, 200 components, seed 1: the thesis' 8 s wave as the peak",
         "    of a sea state in which such a vessel still goes on location;",
         "  [hull] hydrodynamics = cummins: an irregular sea needs the radiation memory (one BEM",
         "    sweep of 39 frequencies on the first run, cached).",
         "Run: .venv/bin/python solver.py --config examples/jonswap.ini"),
        {"sea.model": "jonswap", "sea.significantWaveHeight": 1.5, "sea.peakPeriod": 8.0,
         "hull.hydrodynamics": "cummins"},
    ),
    Example(
        "four_leg_wtiv.ini",
        ("Salacia example: a four-legged wind turbine installation vessel going on location.",
         "Hull: box of the Sea Installer / Sea Challenger class, 132 m x 39 m x 10 m, 18 000 t",
         "without legs (displacement 20 904 t with the four legs, draught 3.96 m); legs 90 m x 23 m",
         "apart; each leg is the model's triangular truss leg (726 t with spudcan), one speed loop",
         "per leg (common_leg). Sources and the hand calculations: docs/four-leg-wtiv.md; BEM panel",
         "convergence (panelSize 2.0 m, heave/roll/pitch within 1.4 % of 0.75 m panels):",
         "benchmarks/four_leg_bem_convergence.md. radiationOmegaMax = 1.5 rad/s: at 2 m panels the",
         "big hull's heave radiation fit to 2.0 rad/s misses R2 0.995 (hydrodynamics = cummins).",
         "Run: .venv/bin/python solver.py --config examples/four_leg_wtiv.ini"),
        {"hull.mass": 18.0e6, "hull.length": 132.0, "hull.width": 39.0, "hull.height": 10.0,
         "hull.panelSize": 2.0, "hull.radiationOmegaMax": 1.5, "hull.minimumDraught": 1.0,
         "control.strategy": "common_leg",
         "vessel.legX": "45.0, 45.0, -45.0, -45.0", "vessel.legY": "11.5, -11.5, 11.5, -11.5"},
    ),
)


def example_text(example: Example) -> str:
    """The complete config file of ``example``: its header, then the schema's text of its values."""
    cfg = default_config().with_overrides(example.overrides)
    body = default_ini_text(cfg).split("\n")
    first_section = next(i for i, line in enumerate(body) if line.startswith("["))
    header = [f"; {line}" if line else ";" for line in example.header]
    return "\n".join(header + ["", ""] + body[first_section:])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "examples")
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 when a file differs")
    args = parser.parse_args(argv)
    stale = []
    for example in EXAMPLES:
        path, text = args.out / example.file_name, example_text(example)
        if args.check:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                stale.append(path)
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        print(f"wrote {path}")
    for path in stale:
        print(f"{path}: differs from tools/make_examples.py; run it to regenerate", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
