"""Where a full-length run spends its integration: steps, rejections and wall time per phase.

    .venv/bin/python benchmarks/phase_cost.py [--duration 300] [--every 5] [--set section.key=value ...]

The 20 s cases of `run_benchmarks.py` see only the hanging leg.  This runs the default
config (the thesis case) for the whole duration with the fast path's profile on
(`salacia.triton.PROF_*`) and prints, every ``--every`` simulated seconds: the wall time,
the simulated seconds per wall second, the accepted and rejected mechanical steps per
simulated ms, the wall time inside the compiled electrics and mechanics, and the stiffness
of the mechanics there: the spectral radius ρ of the Jacobian of `salacia.plant.mechanics_rhs`
(finite differences at the output sample's state), the step 3.3/ρ at which Dormand–Prince
5(4) reaches its stability boundary, the state coordinate that the fastest mode lives in
(`salacia.plant.StateLayout.blocks`; a leg coordinate with its free frequency), its
eigenvalue λ (an imaginary part: a stiffness; none: a damping) and ρ again with a 100×
larger difference step (much smaller: a kink of the right-hand side, not a stiffness).  The
markdown adds the means over ``--span`` simulated seconds.  benchmarks/phase_cost.md is a
measured run with what it shows.  Step counts
do not depend on the machine's load; wall times do (run it on a quiet machine, and compare
revisions interleaved, as `compare_revisions.py`).  ``--markdown FILE`` also writes the
table with the command and the date.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=300.0, help="simulated time [s]")
    parser.add_argument("--every", type=float, default=5.0, help="row interval [simulated s]")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE")
    parser.add_argument("--span", type=float, default=60.0, help="span of the means in the markdown [simulated s]")
    parser.add_argument("--markdown", default=None, help="also write the table to this file")
    args = parser.parse_args(argv)
    from salacia import plant, triton
    from salacia.config import load_config
    from salacia.geometrybuilder import build_model

    overrides = dict(item.split("=", 1) for item in args.overrides)
    cfg = load_config(ROOT / "config.ini", overrides)
    model = build_model(cfg, bem_cache_dir=str(ROOT / cfg.hull.bem_cache_dir))
    sim = triton.Simulation(model)
    sim.run(0.01, lambda t, o: None)  # compile / load the kernels
    prof = sim.profile = np.zeros(triton.N_PROF)
    rows = []
    n_mech = sim.P.offset.n_mech
    blocks = sorted(((sl.start, sl.stop, name) for name, sl in sim.layout.blocks.items()
                     if isinstance(sl, slice) and sl.stop <= n_mech), key=lambda b: b[0])

    def jacobian(t, y_m, history, rel):
        tau = np.zeros(sim.P.machines.R_s.size)
        f0 = plant.mechanics_rhs(t, y_m, tau, history, sim.P)
        jac = np.empty((n_mech, n_mech))
        for j in range(n_mech):
            dy = rel * max(1.0, abs(y_m[j]))
            y1 = y_m.copy()
            y1[j] += dy
            jac[:, j] = (plant.mechanics_rhs(t, y1, tau, history, sim.P) - f0) / dy
        return jac

    def stiffness(t, out):
        """(ρ [1/s], a description of the fastest mode) at the sample's state: the state
        coordinate it lives in, its eigenvalue's real and imaginary parts (oscillatory: a
        stiffness; real: a damping), and ρ again with a 100× larger difference step (much
        smaller: the first step straddled a kink of the right-hand side, not a stiffness)."""
        y_m, history = out["_state"][:n_mech], out["_history"]
        lam, vec = np.linalg.eig(jacobian(t, y_m, history, 1e-7))
        rho_coarse = float(np.max(np.abs(np.linalg.eigvals(jacobian(t, y_m, history, 1e-5)))))
        i = int(np.argmax(np.abs(lam)))
        k = int(np.argmax(np.abs(vec[:, i])))
        where = next(((name, k - a) for a, b, name in blocks if a <= k < b), ("?", 0))
        name, j = where
        label = f"{name}[{j}]"
        if name.startswith("leg") and j < sim.bases[0].n_x:  # leg 0's coordinate: its free frequency
            label += f" {np.sqrt(max(sim.bases[0].omega2[j], 0.0)) / (2 * np.pi):.0f} Hz"
        label += f", λ = {lam[i].real:.0f} {lam[i].imag:+.0f}i, ρ(100 dy) {rho_coarse:.0f}"
        return float(abs(lam[i])), label
    last = {"t": 0.0, "wall": time.perf_counter(), "prof": prof.copy()}

    def on_output(t, _out):
        if t < last["t"] + args.every - 1e-9:
            return
        now = time.perf_counter()
        d, span, wall = prof - last["prof"], t - last["t"], now - last["wall"]
        rho, where = stiffness(t, _out)
        row = (t, wall, span / wall, d[triton.PROF_STEPS] / (span * 1e3), d[triton.PROF_REJECTED] / (span * 1e3),
               d[triton.PROF_ELECTRICS], d[triton.PROF_MECHANICS], rho, 3.3e3 / rho, where)
        rows.append(row)
        print("t {:6.1f} s  wall {:6.1f} s  {:5.2f} sim s/wall s  steps/ms {:5.2f}  rejected/ms {:5.2f}  "
              "electrics {:5.1f} s  mechanics {:5.1f} s  rho {:8.0f} 1/s  3.3/rho {:5.3f} ms  in {}".format(*row),
              flush=True)
        last.update(t=t, prof=prof.copy())
        last["wall"] = time.perf_counter()  # the stiffness analysis is not the run's time

    sim.run(args.duration, on_output)
    if args.markdown:
        cmd = "  ".join(["`.venv/bin/python benchmarks/phase_cost.py", *sys.argv[1:]]) + "`"
        lines = [f"Command: {cmd} ({date.today().isoformat()}, {platform.machine()}, Python "
                 f"{platform.python_version()})", "",
                 "| t [s] | wall [s] | sim s / wall s | steps / ms | rejected / ms | electrics [s] | mechanics [s] "
                 "| ρ [1/s] | 3.3/ρ [ms] | fastest mode in |",
                 "|---|---|---|---|---|---|---|---|---|---|"]
        lines += ["| {:.0f} | {:.1f} | {:.2f} | {:.2f} | {:.2f} | {:.1f} | {:.1f} | {:.0f} | {:.3f} | {} |".format(*r)
                  for r in rows]
        lines += ["", f"Means over {args.span:g} s spans (steps and rejections per simulated ms; a try is one "
                  "Dormand–Prince step, accepted or not, of 6 right-hand sides):", "",
                  "| span [s] | steps / ms | rejected / ms | tries / ms | largest ρ [1/s] |", "|---|---|---|---|---|"]
        edges = np.arange(0.0, args.duration + 1e-9, args.span)
        for a, b in zip(edges[:-1], np.append(edges[1:-1], args.duration)):
            part = [r for r in rows if a < r[0] <= b + 1e-9]
            if part:
                st, rj = np.mean([r[3] for r in part]), np.mean([r[4] for r in part])
                lines.append(f"| {a:.0f}–{b:.0f} | {st:.2f} | {rj:.2f} | {st + rj:.2f} | {max(r[7] for r in part):.0f} |")
        st, rj = np.mean([r[3] for r in rows]), np.mean([r[4] for r in rows])
        lines.append(f"| all | {st:.2f} | {rj:.2f} | {st + rj:.2f} | {max(r[7] for r in rows):.0f} |")
        Path(args.markdown).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
