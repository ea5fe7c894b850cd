#!/usr/bin/env python
"""Wall time of the fast path's compiled electrics per controller sample.

    .venv/bin/python benchmarks/electrics_cost.py [--checkout DIR] [--windows 400] [--repeats 5]

Builds the default model (BEM from the cache) with DTC at 25 kHz and the case's machines
(18 for one leg, 72 for ``--config examples/four_leg_wtiv.ini``), integrates 0.05 s so that
the controller and the machines are in their running state, then times
`salacia.triton._window_electrics` (every machine's controller sample, exact flux step,
currents, torque, energy books, extremes and trip checks) on copies of that state:
``--windows`` windows of `triton.FAST_WINDOW` (50 samples at 25 kHz) per repeat.  Prints
the median over the repeats of the wall time per controller sample [µs], one JSON line.
``--checkout`` imports the package from another checkout (e.g. ``git worktree add``), so
two revisions can be compared with this script.
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkout", type=Path, default=HERE.parent, help="checkout whose salacia to time")
    parser.add_argument("--config", default="config.ini", help="config file, relative to the checkout")
    parser.add_argument("--windows", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    root = args.checkout.resolve()
    sys.path.insert(0, str(root))
    import numpy as np

    from salacia import triton
    from salacia.config import load_config
    from salacia.geometrybuilder import build_model

    cfg = load_config(root / args.config, {"control.law": "dtc", "control.samplingFrequency": "25000",
                                           "simulation.integrator": "fast"})
    model = build_model(cfg, bem_cache_dir=str(root / cfg.hull.bem_cache_dir))
    sim = triton.Simulation(model)
    y = np.asarray(sim.run(0.05, lambda t, out: None), dtype=float)  # the running state at 0.05 s
    P, ctl = sim.P, sim._loop_args
    o = P.offset
    n_p = int(P.machines.R_s.size)
    m = int(round(triton.FAST_WINDOW * sim.f_s))
    y_m = y[:o.n_mech].copy()
    lam_s = y[o.flux_s_ab:o.flux_s_ab + 2 * n_p].reshape((n_p, 2)).copy()
    lam_r = y[o.flux_r_ab:o.flux_r_ab + 2 * n_p].reshape((n_p, 2)).copy()
    tau0 = np.zeros(n_p)
    f0 = np.zeros(o.n_mech)
    books = np.zeros(64)  # the energy books (fewer slots are used)
    trip_rec = sim.trip_record.copy()

    def one_repeat() -> float:
        c = copy.deepcopy(ctl)
        dc = sim.dc.copy()
        ext = copy.deepcopy(sim.extremes)
        t0 = time.perf_counter()
        for w in range(args.windows):
            triton._window_electrics(y_m, lam_s, lam_r, 0.05 + w * m * sim.T_s, m, sim.T_s, f0, tau0, P, c, dc,
                                     sim.bus, np.zeros(n_p), books, False, np.zeros((n_p, 2)), np.zeros(n_p),
                                     np.zeros(n_p), np.zeros(n_p), ext, sim.trip_args, trip_rec.copy())
        return (time.perf_counter() - t0) / (args.windows * m) * 1e6

    one_repeat()  # compile or load the cache
    times = [one_repeat() for _ in range(args.repeats)]
    print(json.dumps({"checkout": str(root), "machines": n_p, "samples_per_window": m,
                      "us_per_sample": statistics.median(times), "all_us_per_sample": times}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
