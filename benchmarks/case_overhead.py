#!/usr/bin/env python
"""Per-case overhead of a study case in a warm worker process.

    .venv/bin/python benchmarks/case_overhead.py [--config config.ini] [--cases 4]

Runs what a study worker does before a case integrates, ``--cases`` times in one process
with a different wave height each: load and check the config (`geometrybuilder.check_run`),
build the model (BEM from the cache; `build_model`), construct the `Simulation` and integrate
its first 0.01 s (the numba kernels load from the disk cache in the first case only).  Prints
the wall time of each part per case [s]; the first case is a cold worker, the others warm.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config.ini")
    parser.add_argument("--cases", type=int, default=4)
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from salacia.config import load_config
    from salacia.geometrybuilder import build_model, check_run
    from salacia.triton import Simulation

    for k in range(args.cases):
        t0 = time.perf_counter()
        cfg = load_config(ROOT / args.config, {"sea.waveHeight": str(1.0 + 0.5 * k)})
        check_run(cfg)
        t1 = time.perf_counter()
        model = build_model(cfg, bem_cache_dir=str(ROOT / cfg.hull.bem_cache_dir))
        t2 = time.perf_counter()
        Simulation(model).run(0.01, lambda t, out: None)
        t3 = time.perf_counter()
        print(f"case {k} ({'cold' if k == 0 else 'warm'} worker): load and check {t1 - t0:.2f} s, build_model "
              f"{t2 - t1:.2f} s, Simulation and its first 0.01 s {t3 - t2:.2f} s, total {t3 - t0:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
