#!/usr/bin/env python
"""Run a Salacia simulation: ``python solver.py [--config config.ini] [--run-id NAME]``.

Writes ``output/<run-id>/``: ``config.ini`` (as run), ``results.nc`` (streamed),
``summary.json`` and ``run.log``.  See README.md and docs/architecture.md.

Exit status: 0 the run completed; 2 bad input (config, --set, curve files, geometry, BEM
size, run folder: one line on stderr, nothing written); 3 the integration diverged or a
drive protection tripped (summary.json says why); 4 the output could not be written
(disk full); 130 / 143 stopped by SIGINT / SIGTERM (a second signal exits at once).
"""

from __future__ import annotations

import os
import signal
import sys


def _stop_at_once(signum, frame):
    """SIGINT/SIGTERM while solver.py imports its modules, before `main` installs its
    `salacia.io.interrupts.SignalGuard`: nothing has started, so one line and exit now (an
    exception raised inside an import can come out as another error, or a traceback)."""
    os.write(2, f"stopped: interrupted by {signal.Signals(signum).name} before the run started; "
                "nothing was written\n".encode())
    os._exit(128 + signum)


if __name__ == "__main__":  # first, before any import that may take a while (numpy)
    for _signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_signum, _stop_at_once)

import argparse  # noqa: E402

from salacia.config import load_config, overridden_keys  # noqa: E402
from salacia.errors import InputError  # noqa: E402
from salacia.geometrybuilder import check_inputs, check_run  # noqa: E402
from salacia.io.interrupts import Interrupted, SignalGuard, exit_status  # noqa: E402

EXIT_BAD_INPUT, EXIT_OUTPUT = 2, 4


def parse_overrides(items: list[str]) -> dict[str, str]:
    overrides = {}
    for item in items:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise InputError([("--set", "", item, "expected section.key=value, e.g. sea.waveHeight=3.0")],
                              "command line")
        key, value = item.split("=", 1)
        overrides[key.strip()] = value.strip()
    return overrides


def _source(args, overrides) -> str:
    return f"{args.config} with overrides" if overrides else str(args.config)


def _error(text) -> int:
    print("error: " + " ".join(str(text).split("\n ")).replace("\n", "; "), file=sys.stderr)
    return EXIT_BAD_INPUT


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", default="config.ini", help="configuration file (default: config.ini)")
    parser.add_argument("--run-id", default=None, help="name of the run folder (default: seconds since 1970)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time [s], overrides [simulation] duration")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override a config value (repeatable), e.g. --set control.law=vhz_closed")
    parser.add_argument("--output-dir", default=None, help="parent folder of run folders (default: [output] directory)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--modes-only", action="store_true",
                        help="build the static model, print the eigen-analysis and stop (no time integration)")
    args = parser.parse_args(argv)

    # Ctrl-C / SIGTERM from the start: before the run exists they stop at once (no traceback)
    with SignalGuard(raising=True, what="before the run started; nothing was written") as guard:
        try:
            return _run(args)
        except Interrupted as exc:
            print(f"stopped: {exc}", file=sys.stderr)
            return exit_status(exc.signum)
        except KeyboardInterrupt:  # a signal before the guard was installed (not expected)
            print("stopped: interrupted; nothing was written", file=sys.stderr)
            return exit_status(2)
    return exit_status(guard.signum or 2)  # pragma: no cover


def _run(args) -> int:
    try:
        overrides = parse_overrides(args.overrides)
        if args.duration is not None:
            overrides["simulation.duration"] = str(args.duration)
        cfg = load_config(args.config, overrides)
        check = check_inputs if args.modes_only else check_run
        check(cfg, source=_source(args, overrides), overridden=overridden_keys(overrides))
    except InputError as exc:
        return _error(exc)

    if args.modes_only:
        from salacia.geometrybuilder import build_model
        from salacia.io.progress import console_progress
        try:
            with console_progress(not args.no_progress):
                model = build_model(cfg)
        except InputError as exc:
            return _error(InputError(exc.problems, _source(args, overrides), overridden_keys(overrides)))
        print(model.describe())
        return 0

    from salacia.runner import RunFolderError, run_simulation
    try:
        result = run_simulation(cfg, run_id=args.run_id, output_dir=args.output_dir,
                                progress=not args.no_progress)
    except InputError as exc:  # found while building the model: still bad input, nothing written
        return _error(InputError(exc.problems, _source(args, overrides), overridden_keys(overrides)))
    except RunFolderError as exc:
        return _error(exc)
    except OSError as exc:  # the run folder could not be written at all (disk full)
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_OUTPUT
    print(f"run {result.run_id}: {result.stop_reason}; output in {result.run_dir}",
          file=sys.stdout if result.complete else sys.stderr)
    return result.exit_code


if __name__ == "__main__":
    status = main()
    # the run has said how it ended: a signal from here (interpreter shutdown) only ends the process
    for _signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_signum, signal.SIG_DFL)
    sys.exit(status)
