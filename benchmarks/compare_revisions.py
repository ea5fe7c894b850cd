#!/usr/bin/env python
"""Speed of this checkout against another, measured interleaved in one session.

    .venv/bin/python benchmarks/compare_revisions.py --baseline ../old-checkout \
        [--cases dtc-fast vhz-fast] [--repeats 3] [--duration 20]

Single runs on this machine vary by about ±15 %, so the two checkouts run alternately
(baseline, this, baseline, this, ...), each case in its own process through
``benchmarks/run_benchmarks.py --one`` of its own checkout, and the table reports the
median of the repeats and the ratio this / baseline.  The baseline checkout is any
folder with the project at another commit (``git worktree add ../old <commit>``); it
runs with this interpreter.  Written to benchmarks/comparison.md (``--out`` names another file).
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
ROOT = HERE.parent


def run_one(checkout: Path, case: str, duration: float) -> dict:
    """One case in its own process in ``checkout`` (its own run_benchmarks.py)."""
    res = subprocess.run([sys.executable, str(checkout / "benchmarks" / "run_benchmarks.py"), "--one", case,
                          "--duration", str(duration)], cwd=checkout, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"{checkout}: case {case} failed:\n{res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, type=Path, help="checkout of the revision to compare with")
    parser.add_argument("--cases", nargs="+", default=["dtc-fast", "vhz-fast"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per case (default 20)")
    parser.add_argument("--out", type=Path, default=HERE / "comparison.md", help="the table's file")
    args = parser.parse_args(argv)
    baseline = args.baseline.resolve()
    if not (baseline / "benchmarks" / "run_benchmarks.py").is_file():
        print(f"error: --baseline {baseline}: no benchmarks/run_benchmarks.py there", file=sys.stderr)
        return 2
    revision = {}
    for name, path in (("baseline", baseline), ("this", ROOT)):
        out = subprocess.run(["git", "-C", str(path), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
        revision[name] = out.stdout.strip() or "?"
    rows = {(c, v): [] for c in args.cases for v in ("baseline", "this")}
    for rep in range(args.repeats):
        for case in args.cases:
            for version, path in (("baseline", baseline), ("this", ROOT)):
                r = run_one(path, case, args.duration)
                rows[(case, version)].append(r)
                print(f"repeat {rep + 1}: {case:9s} {version:8s} {r['simulated_per_wall']:7.3f} sim s/wall s, "
                      f"peak {r['peak_rss_MB']:5.0f} MB", flush=True)
    lines = [f"# This checkout ({revision['this']}) against {revision['baseline']} ({time.strftime('%Y-%m-%d')})", "",
             f"Command: `.venv/bin/python benchmarks/compare_revisions.py --baseline <checkout of "
             f"{revision['baseline']}> --cases {' '.join(args.cases)} --repeats {args.repeats} "
             f"--duration {args.duration:g} --out {args.out.name}`", "",
             "Interleaved runs, each case in its own process; median of the repeats (all values listed).", "",
             "| case | revision | sim s / wall s (median) | all repeats | peak RSS [MB] (median) | this / baseline |",
             "|---|---|---|---|---|---|"]
    for case in args.cases:
        med = {}
        for version in ("baseline", "this"):
            speeds = [r["simulated_per_wall"] for r in rows[(case, version)]]
            med[version] = statistics.median(speeds)
            rss = statistics.median(r["peak_rss_MB"] for r in rows[(case, version)])
            ratio = f"{med['this'] / med['baseline']:.3f}" if version == "this" else ""
            lines.append(f"| {case} | {revision[version]} | {med[version]:.3f} | "
                         f"{', '.join(f'{s:.3f}' for s in speeds)} | {rss:.0f} | {ratio} |")
    text = "\n".join(lines) + "\n"
    print(text)
    args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
