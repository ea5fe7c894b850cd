"""Figures of one or more Salacia runs (thesis Chapter 6 figures 5.6, 6.1-6.14 and the
jacking dynamics of 6.2).

    python visualiser.py RUN_ID [RUN_ID ...] [--t0 T0] [--t1 T1] [--format png|pdf]
                         [--dpi DPI] [--output-dir output] [--figures NAME ...]

One run: ``<output-dir>/<run-id>/figures/<name>.<format>``.  Several runs: the time
series overlaid with a legend in ``<output-dir>/compare_<id1>_<id2>.../figures/`` (per-run
figures such as mode shapes get the run id in their name).  The summary metrics of the
runs, side by side, are printed to stdout as CSV and written as ``summary.csv`` next to
the figures.  Figures whose variables a run lacks are skipped with a note in the log;
a run that stopped early is drawn up to where it stopped, its note in the titles.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from salacia.post import neptunus

log = logging.getLogger("visualiser")


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_ids", nargs="+", metavar="RUN_ID", help="run id(s) under --output-dir")
    parser.add_argument("--t0", type=float, default=None, help="start of the plotted window (s)")
    parser.add_argument("--t1", type=float, default=None, help="end of the plotted window (s)")
    parser.add_argument("--format", choices=("png", "pdf"), default="png", help="figure file format")
    parser.add_argument("--dpi", type=int, default=150, help="resolution of PNG figures (10-1200)")
    parser.add_argument("--output-dir", default="output", help="folder holding the run folders")
    parser.add_argument("--figures", nargs="+", default=None, metavar="NAME",
                        help="only these figures (names: " + ", ".join(s.name for s in neptunus.FIGURES) + ")")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        loaded = [neptunus.load_run(r, args.output_dir) for r in args.run_ids]
        for run in loaded:
            if run.time.size == 0:
                why = f" ({run.note})" if run.note else ""
                raise ValueError(f"run {run.run_id!r} holds no output samples{why}: nothing to draw")
        runs = [neptunus.select_time(run, args.t0, args.t1) for run in loaded]
        if len(runs) == 1:
            out_dir = runs[0].path / "figures"
        else:
            out_dir = Path(args.output_dir) / ("compare_" + "_".join(r.run_id for r in runs)) / "figures"
        report = neptunus.make_figures(runs, out_dir, fmt=args.format, dpi=args.dpi, names=args.figures)
    except neptunus.RunNotFoundError as exc:
        print(f"visualiser: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"visualiser: error: {exc}", file=sys.stderr)
        return 2
    for run in runs:
        if run.note:
            log.warning("run %s is %s: figures show 0-%.6g s", run.run_id, run.note, run.time[-1])
    table = neptunus.summary_table(runs)
    (out_dir / "summary.csv").write_text(table)
    sys.stdout.write(table)
    log.info("%d figure(s) written to %s; %d skipped", len(report.written), out_dir, len(report.skipped))
    for name, reason in report.skipped:
        log.info("  skipped %s: %s", name, reason)
    return 0


if __name__ == "__main__":
    sys.exit(main())
