#!/usr/bin/env python
"""Cost of the hull's radiation states: the default case with the
frequency-domain hull against the same case through the Cummins equation, and with three
draught-dependent BEM sets (`[hull] draughtSets = 3`, wetted-box hydrostatics).

    .venv/bin/python benchmarks/cummins_cost.py [--duration 20] [--repeats 3]

Each repeat runs both cases once, in alternating order, each in a fresh process
(`run_benchmarks.py --one`; the numba cache and the BEM cache warm), so that the machine's
drift (±15 % here) falls on both alike; the medians of the repeats are compared.  Writes
benchmarks/cummins_cost.md.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
CASES = ("dtc-fast", "dtc-fast-cummins", "dtc-fast-cummins-draught")


def _run(case: str, duration: float) -> dict:
    res = subprocess.run([sys.executable, str(HERE / "run_benchmarks.py"), "--one", case, "--duration", str(duration)],
                         cwd=HERE.parent, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(res.stderr)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args(argv)
    rows = {c: [] for c in CASES}
    for k in range(a.repeats):
        for case in (CASES if k % 2 == 0 else CASES[::-1]):
            r = _run(case, a.duration)
            rows[case].append(r)
            print(f"{case:18s} {r['wall_s']:7.1f} s wall  {r['simulated_per_wall']:.3f} sim s/wall s  "
                  f"{r['steps_per_ms']:.2f} steps/ms", flush=True)
    med = {c: statistics.median(r["wall_s"] for r in rows[c]) for c in CASES}
    ratio = med["dtc-fast-cummins"] / med["dtc-fast"]
    ratio_sets = med["dtc-fast-cummins-draught"] / med["dtc-fast"]
    lines = [f"# Cost of the Cummins radiation states ({time.strftime('%Y-%m-%d')})", "",
             f"Command: `.venv/bin/python benchmarks/cummins_cost.py --duration {a.duration:g} "
             f"--repeats {a.repeats}` (interleaved, fresh process per run, medians).", "",
             "| case | wall [s] per run | median wall [s] | sim s / wall s (median) | mech. steps / ms | peak RSS [MB] |",
             "|---|---|---|---|---|---|"]
    for c in CASES:
        walls = ", ".join(f"{r['wall_s']:.1f}" for r in rows[c])
        spw = statistics.median(r["simulated_per_wall"] for r in rows[c])
        steps = statistics.median(r["steps_per_ms"] for r in rows[c])
        rss = max(r["peak_rss_MB"] for r in rows[c])
        lines.append(f"| {c} | {walls} | {med[c]:.1f} | {spw:.3f} | {steps:.2f} | {rss:.0f} |")
    lines += ["", f"Radiation states add **{100 * (ratio - 1):+.1f} %** to the wall time of the default run "
                  f"(the budget: <= 15 %); with three draught sets **{100 * (ratio_sets - 1):+.1f} %**."]
    (HERE / "cummins_cost.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
