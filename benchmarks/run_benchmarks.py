#!/usr/bin/env python
"""Speed and memory of the coupled simulation.

    .venv/bin/python benchmarks/run_benchmarks.py [--duration 20] [--cases dtc-fast vhz-fast ...]

Each case runs in its own process (so that its peak memory is its own): the static model
is built (BEM from the cache), the integrator is warmed up on 0.01 s (numba compiles or
loads its disk cache), then ``Simulation.run`` integrates ``duration`` simulated seconds
of the default config (waves, lowering) with the case's control law, sampling frequency,
integrator and hull model (`CASES`: dtc-fast, vhz-fast and the rk45 cases on the thesis'
frequency-domain hull, dtc-fast-cummins the default Cummins hull).  Reported: simulated seconds per wall second of the integration, the
wall time of the build, and the process' peak resident memory.  The table is printed and
written to benchmarks/results.md and results.json next to this file, and between the
``benchmarks-table`` markers of docs/results/speed.md.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: the thesis' frequency-domain hull and seabed law, pinned: these cases (and
#: compare_revisions.py against older revisions) measure the same model as before the
#: Cummins hull and the yield-surface seabed became the defaults (the 20 s cases end before
#: the first impact, but the seabed kernel runs in every right-hand side)
THESIS_SEABED = {"seabed.model": "virgin"}
FREQUENCY_HULL = {"hull.hydrodynamics": "frequency", **THESIS_SEABED}

CASES = {
    # name: (law, sampling frequency [Hz], integrator, config file[, overrides])
    "dtc-fast": ("dtc", 25000.0, "fast", "config.ini", FREQUENCY_HULL),
    "vhz-fast": ("vhz_closed", 2000.0, "fast", "config.ini", FREQUENCY_HULL),
    "dtc-rk45": ("dtc", 25000.0, "rk45", "config.ini", FREQUENCY_HULL),
    "vhz-rk45": ("vhz_closed", 2000.0, "rk45", "config.ini", FREQUENCY_HULL),
    # the four-legged WTIV: 4 legs, 72 machines (the example sets frequency)
    "dtc-fast-4legs": ("dtc", 25000.0, "fast", "examples/four_leg_wtiv.ini"),
    # the hull's radiation memory: the default case, through the Cummins equation
    "dtc-fast-cummins": ("dtc", 25000.0, "fast", "config.ini", {"hull.hydrodynamics": "cummins", **THESIS_SEABED}),
    # ... in an irregular sea: the workability study's first case (JONSWAP Hs 1 m, Tp 6 s,
    # seed 1, 200 wave components in the hull's excitation)
    "dtc-fast-jonswap": ("dtc", 25000.0, "fast", "config.ini",
                         {"hull.hydrodynamics": "cummins", "sea.model": "jonswap", "sea.significantWaveHeight": 1.0,
                          "sea.peakPeriod": 6.0, "sea.seed": 1, **THESIS_SEABED}),
    # ... with three draught-dependent BEM sets: 3 realisations' states
    "dtc-fast-cummins-draught": ("dtc", 25000.0, "fast", "config.ini",
                                 {"hull.hydrodynamics": "cummins", "hull.hydrostatics": "wetted_box",
                                  "hull.draughtSets": 3, **THESIS_SEABED}),
}


def run_case(name: str, duration: float) -> dict:
    sys.path.insert(0, str(ROOT))
    from salacia.config import load_config
    from salacia.geometrybuilder import build_model
    from salacia import triton
    from salacia.triton import Simulation
    import numpy as np

    law, f_s, integrator, config, *extra = CASES[name]
    cfg = load_config(ROOT / config, {"control.law": law, "control.samplingFrequency": str(f_s),
                                      "simulation.integrator": integrator, **(extra[0] if extra else {})})
    t0 = time.perf_counter()
    model = build_model(cfg, bem_cache_dir=str(ROOT / cfg.hull.bem_cache_dir))
    sim = Simulation(model)
    sim.run(0.01, lambda t, o: None)  # compile / load the numba cache
    t_build = time.perf_counter() - t0
    # wall time in the fast path's compiled electrics and mechanics, steps (`triton._run_windows`)
    prof = sim.profile = np.zeros(triton.N_PROF) if integrator == "fast" else np.zeros(0)
    n_out = [0]
    t1 = time.perf_counter()
    sim.run(duration, lambda t, o: n_out.__setitem__(0, n_out[0] + 1))
    wall = time.perf_counter() - t1
    return {"case": name, "law": law, "sampling_frequency_hz": f_s, "integrator": integrator,
            "legs": sim.layout.n_legs, "machines": int(sim.P.machines.R_s.size),
            "electrics_share": _slot(prof, triton.PROF_ELECTRICS) / wall,
            "mechanics_share": _slot(prof, triton.PROF_MECHANICS) / wall,
            "steps_per_ms": _slot(prof, triton.PROF_STEPS) / (duration * 1e3),
            "rejected_per_ms": _slot(prof, triton.PROF_REJECTED) / (duration * 1e3),
            "leg_basis": f"{sim.basis.kind} ({sim.basis.n_x})", "simulated_s": duration, "wall_s": wall,
            "simulated_per_wall": duration / wall, "build_wall_s": t_build,
            "peak_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "output_samples": n_out[0]}


def _slot(prof, i):
    return float(prof[i]) if prof.size else 0.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per case (default 20)")
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(run_case(args.one, args.duration)))
        return 0
    rows = []
    for name in args.cases:
        res = subprocess.run([sys.executable, __file__, "--one", name, "--duration", str(args.duration)],
                             cwd=ROOT, capture_output=True, text=True)
        if res.returncode != 0:
            print(res.stderr, file=sys.stderr)
            return 1
        row = json.loads(res.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(f"{name:10s} {row['simulated_per_wall']:8.3f} sim s/wall s  peak {row['peak_rss_MB']:7.0f} MB", flush=True)
    header = ("| case | legs | law | f_s [Hz] | integrator | leg basis | simulated [s] | wall [s] | sim s / wall s "
              "| build [s] | peak RSS [MB] | electrics | mechanics | mech. steps / ms | rejected / ms |")
    lines = [f"# Benchmarks ({time.strftime('%Y-%m-%d')}, {platform.processor() or platform.machine()}, "
             f"Python {platform.python_version()})", "",
             f"Command: `.venv/bin/python benchmarks/run_benchmarks.py --duration {args.duration:g}`", "",
             header, "|" + "---|" * 15]
    for r in rows:
        fast = r["integrator"] == "fast"
        share = (lambda v: f"{100 * v:.0f} %") if fast else (lambda v: "-")
        lines.append(f"| {r['case']} | {r['legs']} | {r['law']} | {r['sampling_frequency_hz']:.0f} | {r['integrator']} | "
                     f"{r['leg_basis']} | {r['simulated_s']:g} | {r['wall_s']:.1f} | {r['simulated_per_wall']:.3f} | "
                     f"{r['build_wall_s']:.1f} | {r['peak_rss_MB']:.0f} | {share(r['electrics_share'])} | "
                     f"{share(r['mechanics_share'])} | {r['steps_per_ms']:.2f} | {r.get('rejected_per_ms', 0.0):.2f} |"
                     if fast else
                     f"| {r['case']} | {r['legs']} | {r['law']} | {r['sampling_frequency_hz']:.0f} | {r['integrator']} | "
                     f"{r['leg_basis']} | {r['simulated_s']:g} | {r['wall_s']:.1f} | {r['simulated_per_wall']:.3f} | "
                     f"{r['build_wall_s']:.1f} | {r['peak_rss_MB']:.0f} | - | - | - | - |")
    lines += ["", "electrics: share of the integration's wall time in the fast path's compiled controller "
              "samples and exact electrical steps (`triton._window_electrics`); mechanics: in its compiled "
              "Dormand-Prince mechanics (`triton.advance_mechanics`), both timed inside the compiled window "
              "loop (`triton._run_windows`); the rest is Python (outputs at the output rate, observed rows).  mech. steps / ms: accepted mechanical steps per simulated ms "
              "(the fast path's windows are `triton.FAST_WINDOW`, 2 ms); rejected / ms: the steps its error "
              "control rejected (each costs six right-hand sides)."]
    text = "\n".join(lines) + "\n"
    print(text)
    (HERE / "results.md").write_text(text)
    (HERE / "results.json").write_text(json.dumps(rows, indent=2) + "\n")
    _write_readme_table(ROOT / "docs" / "results" / "speed.md", lines[2:])
    return 0


README_START, README_END = "<!-- benchmarks-table: start -->", "<!-- benchmarks-table: end -->"


def _write_readme_table(readme: Path, lines: list[str]) -> None:
    """The same table between its markers in the docs' speed page (numbers people read are generated)."""
    text = readme.read_text(encoding="utf-8").splitlines()
    if README_START not in text or README_END not in text:
        return
    a, b = text.index(README_START), text.index(README_END)
    readme.write_text("\n".join(text[:a + 1] + lines + text[b:]) + "\n", encoding="utf-8")


if __name__ == "__main__":
    sys.exit(main())
