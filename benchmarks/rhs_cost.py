#!/usr/bin/env python
"""Wall time of the mechanics' right-hand side and of its parts, compiled.

    .venv/bin/python benchmarks/rhs_cost.py [--config config.ini] [--calls 20000]

Builds the case (DTC at 25 kHz, the fast path's Ritz basis), integrates 0.05 s so that the
observed rows are those of a running leg, then times in compiled loops of ``--calls``
calls: `salacia.plant.mechanics_rhs` (one Dormand-Prince stage), its leg observation
(`observed_leg_state`) against two plain matrix-vector products of the same rows, the
generalised force projection, the jack-house contacts, the seabed reaction, and the
per-accepted-step work (`updated_histories` and `extremes.track_step`).  Prints one line
per part [µs per call].
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config.ini")
    parser.add_argument("--calls", type=int, default=20000)
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    import numba as nb
    import numpy as np

    from salacia import plant, triton
    from salacia.config import load_config
    from salacia.extremes import track_step
    from salacia.geometrybuilder import build_model

    cfg = load_config(ROOT / args.config, {"control.law": "dtc", "control.samplingFrequency": "25000"})
    sim = triton.Simulation(build_model(cfg, bem_cache_dir=str(ROOT / cfg.hull.bem_cache_dir)))
    y = sim.run(0.05, lambda t, out: None)
    P, o = sim.P, sim.P.offset
    lg = P.legs[0]
    y_m = y[:o.n_mech].copy()
    tau = np.zeros(P.machines.R_s.size)
    hist = plant.initial_history(len(P.legs))
    x, xd = y_m[o.leg_x:o.leg_x + lg.n_x], y_m[o.leg_v:o.leg_v + lg.n_x]
    q, v = plant.observed_leg_state(x, xd, lg)
    qn, vn = q.reshape((lg.n_nodes, 6)), v.reshape((lg.n_nodes, 6))
    hq, hv = y_m[o.hull_q:o.hull_q + 6], y_m[o.hull_v:o.hull_v + 6]
    th_p, om_p = y_m[o.pinion_angle:o.pinion_angle + lg.n_p], y_m[o.pinion_speed:o.pinion_speed + lg.n_p]
    f_obs = np.ones(lg.T_obs.shape[0])
    ext = copy.deepcopy(sim.extremes)

    @nb.njit
    def rhs(n):
        s = 0.0
        for _ in range(n):
            s += plant.mechanics_rhs(0.05, y_m, tau, hist, P)[0]
        return s

    @nb.njit
    def observe(n):
        s = 0.0
        for _ in range(n):
            s += plant.observed_leg_state(x, xd, lg)[0][0]
        return s

    @nb.njit
    def two_products(n):
        s = 0.0
        for _ in range(n):
            s += (lg.T_obs @ x)[0] + (lg.T_obs @ xd)[0]
        return s

    @nb.njit
    def projection(n):
        s = 0.0
        for _ in range(n):
            s += (lg.T_obs_t @ f_obs)[0]
        return s

    @nb.njit
    def contacts(n):
        s = 0.0
        for _ in range(n):
            s += plant.leg_interface_forces(qn, vn, hq, hv, th_p, om_p, lg.interface)[1][0]
        return s

    @nb.njit
    def seabed(n):
        s = 0.0
        for _ in range(n):
            s += plant.spudcan_reaction(q, v, hist[0], lg)[0][0]
        return s

    @nb.njit
    def accepted_step(n, monitors, ext):
        for _ in range(n):
            track_step(0.05, y_m, plant.updated_histories(y_m, hist, P), P, monitors, ext)
        return 0.0

    print(f"leg basis {sim.basis.kind} n_x {lg.n_x}, observed rows {lg.T_obs.shape[0]}, mechanical state {o.n_mech}")
    parts = [("mechanics_rhs", rhs, ()), ("observed_leg_state", observe, ()),
             ("two T_obs matrix-vector products", two_products, ()), ("T_obsᵀ f", projection, ()),
             ("leg_interface_forces", contacts, ()), ("spudcan_reaction", seabed, ()),
             ("updated_histories + track_step (per accepted step)", accepted_step, (sim.monitors, ext))]
    for name, fn, extra in parts:
        fn(10, *extra)  # compile
        t0 = time.perf_counter()
        fn(args.calls, *extra)
        print(f"{name:55s} {(time.perf_counter() - t0) / args.calls * 1e6:8.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
