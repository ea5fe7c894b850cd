"""When a run's hull settles: the heave and seabed load wave period by wave period.

``.venv/bin/python tools/heave_settling.py output/<run-id> [--period T] [--every N] [--threshold A]``

Prints, for consecutive windows of one wave period T (default: the run's regular wave
period or JONSWAP peak period), the hull heave amplitude (half the peak-to-peak) and mean
(the lift above the initial draught) [m], the vertical seabed reaction's minimum and
maximum [MN] and the spudcan tip's depth below the mudline [m]; then the start of the
first window from which the heave amplitude stays at or below ``--threshold`` (default
0.05 m) to the end of the run, and from which the seabed bears without a break (V > 0 in
every sample).  From the output samples of results.nc (20 Hz by default: the heave
period is 8 s, so the amplitude is within a few mm of the true one); the exact
``last_bearing_start_s`` is in summary.json.  SI units; printed in m and MN.
"""

from __future__ import annotations

import argparse
import configparser
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from salacia.post import metrics
from salacia.io import results  # noqa: E402


def run_period(run_dir: Path) -> float:
    """The wave period [s] of the run's config.ini: ``wavePeriod`` (regular) or ``peakPeriod``."""
    cp = configparser.ConfigParser(inline_comment_prefixes=(";", "#"), interpolation=None)
    cp.optionxform = str
    cp.read(run_dir / "config.ini", encoding="utf-8")
    key = "wavePeriod" if cp.get("sea", "model", fallback="regular").strip() == "regular" else "peakPeriod"
    return float(cp.get("sea", key))


def windows(t, heave, v_seabed, penetration, period: float):
    """Rows (t_start, heave amplitude, heave mean, V min, V max, max penetration) of the
    consecutive windows [t0 + k T, t0 + (k+1) T] that end within the run."""
    rows = []
    t0 = float(t[0])
    while t0 + period <= t[-1] + 1e-9:
        m = metrics.window_mask(t, t0, t0 + period)
        rows.append((t0, metrics.window_amplitude(t, heave, t0, t0 + period),
                     metrics.window_mean(t, heave, t0, t0 + period),
                     float(v_seabed[m].min()), float(v_seabed[m].max()), float(penetration[m].max())))
        t0 += period
    return rows


def settled_from(rows, threshold: float):
    """Starts [s] of the first window from which the heave amplitude stays <= ``threshold``
    and of the first from which the seabed bears in every sample (None where never)."""
    def first_of_tail(ok):
        k = len(ok)
        while k > 0 and ok[k - 1]:
            k -= 1
        return rows[k][0] if k < len(ok) else None
    return (first_of_tail([r[1] <= threshold for r in rows]), first_of_tail([r[3] > 0.0 for r in rows]))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--period", type=float, help="window length [s] (default: the run's wave period)")
    parser.add_argument("--every", type=int, default=1, help="print every N-th window (default 1)")
    parser.add_argument("--threshold", type=float, default=0.05, help="settled heave amplitude [m] (default 0.05)")
    args = parser.parse_args(argv)
    period = args.period or run_period(args.run_dir)
    with results.open_results(args.run_dir / "results.nc") as ds:
        t = ds["time"].values
        rows = windows(t, ds["hull_translation"].values[:, 2], ds["seabed_force"].values[:, 2],
                       ds["penetration"].values, period)
    print(f"{args.run_dir.name}: windows of {period:g} s")
    print("  t_start [s]  heave amplitude [m]  heave mean [m]  V min [MN]  V max [MN]  tip depth [m]")
    for r in rows[::max(args.every, 1)]:
        print(f"  {r[0]:11.1f}  {r[1]:19.3f}  {r[2]:14.3f}  {r[3] / 1e6:10.2f}  {r[4] / 1e6:10.2f}  {r[5]:13.3f}")
    heave_from, bearing_from = settled_from(rows, args.threshold)
    fmt = lambda x: "never" if x is None else f"{x:.1f} s"  # noqa: E731
    print(f"heave amplitude <= {args.threshold:g} m from {fmt(heave_from)}; "
          f"the seabed bears in every sample from {fmt(bearing_from)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
