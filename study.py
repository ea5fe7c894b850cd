#!/usr/bin/env python
"""Run a Salacia study: ``python study.py STUDY.ini [--duration S] [--set k=v] [--workers N]``.

Every case of the study file runs into ``output/<study-id>/<case>/`` (an ordinary run
folder); ``output/<study-id>/study.nc`` holds every summary metric over the study's
axes with the criteria and, for wave height × period axes, the workability.  Cases run
on Dask: a LocalCluster of single-threaded worker processes (``--workers N``, default
one per core), an existing scheduler (``--scheduler ADDRESS`` or
``DASK_SCHEDULER_ADDRESS``), or serially in this process (``--workers 1``).  Starting
the same command again resumes an interrupted study.  ``python study.py plot STUDY_ID``
draws its figures into ``output/<study-id>/figures/``; ``python study.py report STUDY_ID``
writes ``output/<study-id>/report.html``, one self-contained file (definition, cases with
their margins, workability, figures) that opens offline.  See docs/user-guide/studies.md.

Exit status: 0 every case complete, 1 a case failed, 2 bad study file or option,
3 the study is already running, 130 interrupted (run again to resume).
"""

from __future__ import annotations

import argparse
import os
import sys

# Each case runs single-threaded in every mode (a Dask nanny sets the same for its worker
# processes): BLAS threads split sums differently, which would change the last digits of
# a case between a serial and a parallel study.  Set before NumPy is imported.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

from solver import parse_overrides  # noqa: E402


def _run(argv: list[str]) -> int:
    from salacia.config import InputError
    from salacia.study.definition import StudyError, load_study
    from salacia.study.runner import StudyLocked, check_study_dir, run_study

    parser = argparse.ArgumentParser(prog="study.py", description=__doc__.splitlines()[0],
                                     epilog="python study.py plot STUDY_ID [--output-dir DIR] draws the figures; "
                                            "python study.py report STUDY_ID [--output-dir DIR] writes report.html")
    parser.add_argument("study_file", help="study file (INI), e.g. studies/control_strategies.ini")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time of every case [s], overrides [simulation] duration")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override a config value of every case (repeatable)")
    parser.add_argument("--workers", type=int, default=None,
                        help="LocalCluster worker processes (default: one per core); 1: serial, no Dask")
    parser.add_argument("--scheduler", default=os.environ.get("DASK_SCHEDULER_ADDRESS") or None,
                        help="address of an existing Dask scheduler (default: $DASK_SCHEDULER_ADDRESS); "
                             "its workers need the output folder at the same path")
    parser.add_argument("--output-dir", default=None,
                        help="parent of the study folder (default: the base config's [output] directory)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        if args.workers is not None and args.workers < 1:
            raise StudyError(f"--workers {args.workers}: expected an integer >= 1")
        overrides = parse_overrides(args.overrides)
        if args.duration is not None:
            overrides["simulation.duration"] = str(args.duration)
        study = load_study(args.study_file, overrides, args.output_dir)
        # before anything is created: a file in the way, a read-only folder, a full disk
        check_study_dir(study, "--output-dir" if args.output_dir is not None else "[output] directory")
    except InputError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except StudyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.scheduler and args.workers is not None:
        print("note: --workers is ignored with --scheduler (the cluster has its own workers)", file=sys.stderr)
    print(f"study {study.study_id}: {len(study.cases)} case(s) ({len(study.skipped)} skipped) "
          f"over {' x '.join(study.dims)} -> {study.study_dir}")
    try:
        report = run_study(study, workers=args.workers, scheduler=args.scheduler,
                           progress=not args.no_progress)
    except StudyLocked as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    except StudyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"study {study.study_id} interrupted ({exc or 'Ctrl-C'}); run the same command to resume",
              file=sys.stderr)
        return 130
    failed, tripped = report.failed, report.tripped
    n_complete = len(report.outcomes) - len(failed) - len(tripped)
    print(f"study {study.study_id}: {n_complete} complete, {len(tripped)} tripped, {len(failed)} failed, "
          f"{len(study.skipped)} skipped in {report.wall_time_s:.1f} s ({report.executor}); {report.dataset_path}")
    for name in tripped:
        print(f"  tripped {name}: {report.outcomes[name].stop_reason}")
    for name in failed:
        print(f"  failed {name}: {report.outcomes[name].stop_reason}")
    return 1 if failed else 0


def _plot(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="study.py plot", description="figures of a study")
    parser.add_argument("study_id", help="study id (folder under the output folder) or a study folder")
    parser.add_argument("--output-dir", default="output", help="parent of the study folder (default: output)")
    parser.add_argument("--format", default="png", choices=("png", "pdf"))
    args = parser.parse_args(argv)
    from salacia.study.figures import StudyNotFoundError, make_study_figures

    try:
        report = make_study_figures(args.study_id, args.output_dir, fmt=args.format)
    except StudyNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for path in report.written:
        print(path)
    for name, why in report.skipped:
        print(f"skipped {name}: {why}")
    return 0


def _report(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="study.py report",
                                     description="a study's report: output/<study-id>/report.html, one self-contained "
                                                 "HTML file (figures embedded) that opens offline")
    parser.add_argument("study_id", help="study id (folder under the output folder) or a study folder")
    parser.add_argument("--output-dir", default="output", help="parent of the study folder (default: output)")
    args = parser.parse_args(argv)
    from salacia.study.figures import StudyNotFoundError
    from salacia.study.report import write_report

    try:
        result = write_report(args.study_id, args.output_dir)
    except StudyNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: cannot write the report: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(f"{result.path} ({result.cases} case(s), {len(result.figures)} figure(s))")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "plot":
        return _plot(argv[1:])
    if argv and argv[0] == "report":
        return _report(argv[1:])
    return _run(argv)


if __name__ == "__main__":
    sys.exit(main())
