#!/usr/bin/env python
"""What each leg-physics option (`VARIANTS`) changes in the default run (docs/results/extended-physics.md,
"Leg and spudcan hydrodynamics"): first impact, impact velocity, peak seabed force, peak chord load, the
first two leg frequencies and the integration's cost, with and without each option.

    .venv/bin/python benchmarks/leg_hydro_effects.py [--duration 100] [--variants NAME ...]
    .venv/bin/python benchmarks/leg_hydro_effects.py --speed [--duration 20] [--repeats 3]

Every variant is the default config (`config.ini`: DTC 25 kHz, fast path, waves) on the
thesis' frequency-domain hull (`THESIS_HULL`, as the docs' table was measured) with the
overrides below, run for ``--duration`` simulated seconds (100 s: the first impact is at
≈ 54 s; a 300 s run per variant costs ≈ 4-5 min on this 2-core machine) with outputs at
``--rate`` (100 Hz).  From the outputs: first impact = first sample with penetration > 0;
impact velocity = the spudcan's vertical velocity (exact, from the state) interpolated to
the instant its tip reaches the seabed; peaks over the samples.  Frequencies: the first two
distinct ones of the held leg (`Model.modes`, the surge/sway pair counted once).  Wall time
of the integration after the numba warm-up.  Writes the Markdown table to stdout and
benchmarks/leg_hydro_effects.md / .json.

``--speed``: the cost of Morison alone: the thesis case and ``hydrodynamics = morison``
interleaved ``--repeats`` times for ``--duration`` s each (each in its own process), median
wall times and their ratio (the issue's target: ≤ 1.3).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

M = {"leg.hydrodynamics": "morison"}
#: the thesis' hull (added mass and damping at the wave frequency), not the Cummins default:
#: the variants add the leg's hydrodynamics and geometric stiffness to the thesis model
THESIS_HULL = {"hull.hydrodynamics": "frequency"}
VARIANTS = {
    "thesis (all off)": {},
    "Morison members only": {**M, "leg.spudcanHydrodynamics": "none"},
    "+ spudcan, far-field added mass": {**M, "leg.spudcanHydrodynamics": "far_field"},
    "+ spudcan, near-seabed added mass": {**M, "leg.spudcanHydrodynamics": "seabed"},
    "pendulum restoring (hull)": {"leg.geometricStiffness": "pendulum"},
    "P-delta K_G + hull lever": {"leg.geometricStiffness": "axial_preload"},
    "no rigid-body Rayleigh damping": {"leg.rigidBodyRayleighDamping": "false"},
    "all on": {**M, "leg.geometricStiffness": "axial_preload", "leg.rigidBodyRayleighDamping": "false"},
}


def run_variant(name: str, duration: float, rate: float) -> dict:
    sys.path.insert(0, str(ROOT))
    from salacia.leg import truss as leg
    from salacia.config import load_config
    from salacia.geometrybuilder import build_model
    from salacia.triton import Simulation

    over = {**THESIS_HULL, **VARIANTS[name], "output.rate": str(rate)}
    cfg = load_config(ROOT / "config.ini", over)
    t0 = time.perf_counter()
    model = build_model(cfg, bem_cache_dir=str(ROOT / cfg.hull.bem_cache_dir))
    sim = Simulation(model)
    sim.run(0.01, lambda t, o: None)
    t_build = time.perf_counter() - t0
    g = model.geometry
    row = sim.basis.T[6 * g.spudcan_node + 2]
    vb = sim.layout.blocks["leg_v"]
    z_tip0 = model.seabed_params.z_tip_reference
    rec = {k: [] for k in ("t", "gap", "w", "pen", "fz", "chord")}

    def on_output(t, o):
        rec["t"].append(t)
        rec["gap"].append(z_tip0 + o["spudcan_displacement"][2])
        rec["w"].append(float(row @ o["_state"][vb]))
        rec["pen"].append(float(o["penetration"]))
        rec["fz"].append(float(o["seabed_force"][2]))
        rec["chord"].append(np.asarray(o["chord_axial_force"], dtype=float).copy())

    t1 = time.perf_counter()
    sim.run(duration, on_output)
    wall = time.perf_counter() - t1
    t = np.array(rec["t"])
    gap, w, pen = np.array(rec["gap"]), np.array(rec["w"]), np.array(rec["pen"])
    chord = np.array(rec["chord"])
    hit = np.flatnonzero(pen > 0.0)
    first = impact_v = None
    if hit.size:
        i = int(hit[0])
        first = float(t[i])
        j = max(i - 1, 0)
        # the instant the tip reaches the seabed (gap = 0) between samples j and i
        s = gap[j] / (gap[j] - gap[i]) if gap[j] != gap[i] else 1.0
        impact_v = float(w[j] + s * (w[i] - w[j]))
    f_hz = leg.first_two_distinct_frequencies(model.modes.omega)
    return {"variant": name, "overrides": VARIANTS[name], "duration_s": duration,
            "first_impact_s": first, "impact_velocity_m_s": impact_v,
            "peak_seabed_force_N": float(np.max(rec["fz"])) if hit.size else None,
            "peak_chord_tension_N": float(np.max(chord)), "peak_chord_compression_N": float(max(-np.min(chord), 0.0)),
            "f1_hz": f_hz[0] / (2 * math.pi), "f2_hz": f_hz[1] / (2 * math.pi),
            "wall_s": wall, "build_s": t_build}


def _fmt(v, scale=1.0, digits=3):
    return "–" if v is None else f"{v / scale:.{digits}g}"


def table(rows) -> str:
    base = rows[0]["wall_s"] if rows else 1.0
    lines = ["| variant | first impact [s] | impact velocity [m/s] | peak seabed force [MN] | "
             "peak chord tension / compression [MN] | f1, f2 [Hz] | wall [s] (× thesis) |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['variant']} | {_fmt(r['first_impact_s'], digits=4)} | {_fmt(r['impact_velocity_m_s'])} | "
                     f"{_fmt(r['peak_seabed_force_N'], 1e6)} | {_fmt(r['peak_chord_tension_N'], 1e6)} / "
                     f"{_fmt(r['peak_chord_compression_N'], 1e6)} | {r['f1_hz']:.3f}, {r['f2_hz']:.3f} | "
                     f"{r['wall_s']:.0f} ({r['wall_s'] / base:.2f}) |")
    return "\n".join(lines)


def _speed_case(morison: bool, duration: float) -> float:
    sys.path.insert(0, str(ROOT))
    from salacia.config import load_config
    from salacia.geometrybuilder import build_model
    from salacia.triton import Simulation

    cfg = load_config(ROOT / "config.ini", {**THESIS_HULL, **(M if morison else {})})
    model = build_model(cfg, bem_cache_dir=str(ROOT / cfg.hull.bem_cache_dir))
    sim = Simulation(model)
    sim.run(0.01, lambda t, o: None)
    t1 = time.perf_counter()
    sim.run(duration, lambda t, o: None)
    return time.perf_counter() - t1


def _child(args) -> dict:
    cmd = [sys.executable, __file__, "--child", json.dumps(args)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    ap.add_argument("--speed", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        job = json.loads(args.child)
        if job["kind"] == "speed":
            print(json.dumps({"wall_s": _speed_case(job["morison"], job["duration"])}))
        else:
            print(json.dumps(run_variant(job["name"], job["duration"], job["rate"])))
        return 0
    if args.speed:
        duration = args.duration or 20.0
        walls = {False: [], True: []}
        for _ in range(args.repeats):
            for morison in (False, True):
                walls[morison].append(_child({"kind": "speed", "morison": morison, "duration": duration})["wall_s"])
        med = {k: float(np.median(v)) for k, v in walls.items()}
        res = {"duration_s": duration, "repeats": args.repeats, "wall_s_thesis": walls[False],
               "wall_s_morison": walls[True], "median_thesis": med[False], "median_morison": med[True],
               "ratio": med[True] / med[False]}
        print(json.dumps(res, indent=1))
        (HERE / "leg_hydro_speed.json").write_text(json.dumps(res, indent=1) + "\n")
        return 0
    duration = args.duration or 100.0
    rows = []
    for name in args.variants:
        rows.append(_child({"kind": "variant", "name": name, "duration": duration, "rate": args.rate}))
        print(f"{name}: {rows[-1]}", file=sys.stderr, flush=True)
    text = (f"Measured with `.venv/bin/python benchmarks/leg_hydro_effects.py --duration {duration:g}` "
            f"({duration:g} s runs of the default case, outputs at {args.rate:g} Hz):\n\n" + table(rows))
    print(text)
    (HERE / "leg_hydro_effects.md").write_text(text + "\n")
    (HERE / "leg_hydro_effects.json").write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
