#!/usr/bin/env python
"""Cost of the drives' energy books per controller sample, in compiled code.

    .venv/bin/python benchmarks/energy_books_cost.py [--samples 25000] [--repeats 3]

Times, inside one compiled loop each (no Python call per sample), `triton.book_electrics`
(`drive_energy.book_sample`: `machine.sample_energies` of every machine and the DC bus)
against `triton.electrical_sample` (the exact flux step, currents and torque) on the
default case's 18 machines, for both DC links.  The books run once per controller sample,
so at 25 kHz their share of a run is 25 000 × their time per simulated second.  Medians
of the repeats; written to benchmarks/energy_books_cost.md.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numba as nb
import numpy as np

from salacia.drives import energy as drive_energy
from salacia.config import default_config
from salacia.geometrybuilder import build_model
from salacia.triton import Simulation, book_electrics, electrical_sample

HERE = Path(__file__).resolve().parent


@nb.njit
def _loop_books(n, books, dc, bus, ls, lr, u0, omega_u, omega_m, P, ext):
    for _ in range(n):
        book_electrics(books, dc, bus, ls, lr, ls, lr, u0, omega_u, omega_m, omega_m, 4e-5, P, ext, 0.0)


@nb.njit
def _loop_electrics(n, ls, lr, u0, omega_u, omega_m, P):
    acc = 0.0
    for _ in range(n):
        _, _, _, tau = electrical_sample(ls, lr, u0, omega_u, omega_m, 4e-5, P)
        acc += tau[0]
    return acc


def measure(dc_link: str, n: int, repeats: int) -> dict:
    cfg = default_config().with_overrides({"hull.hydrodynamics": "frequency", "inverter.dcLink": dc_link})
    sim = Simulation(build_model(cfg))
    m = sim.P.machines.R_s.size
    rng = np.random.default_rng(0)
    ls = rng.normal(size=(m, 2))
    lr, u0 = 0.95 * ls, 300.0 * rng.normal(size=(m, 2))
    omega_u, omega_m = np.zeros(m), np.full(m, 90.0)
    books, dc = drive_energy.new_books(), np.array([600.0, 0.0])
    args = (books, dc, sim.bus, ls, lr, u0, omega_u, omega_m, sim.P, sim.extremes)
    _loop_books(10, *args)
    _loop_electrics(10, ls, lr, u0, omega_u, omega_m, sim.P)
    t_books, t_elec = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _loop_books(n, *args)
        t1 = time.perf_counter()
        _loop_electrics(n, ls, lr, u0, omega_u, omega_m, sim.P)
        t2 = time.perf_counter()
        t_books.append((t1 - t0) / n)
        t_elec.append((t2 - t1) / n)
    return {"dc_link": dc_link, "machines": m, "books_us": 1e6 * statistics.median(t_books),
            "electrical_step_us": 1e6 * statistics.median(t_elec)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=25000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    rows = [measure(link, args.samples, args.repeats) for link in ("ideal", "chopper")]
    lines = ["# Energy books: cost per controller sample (compiled)", "",
             f"Command: `.venv/bin/python benchmarks/energy_books_cost.py --samples {args.samples} "
             f"--repeats {args.repeats}`; median of the repeats.", "",
             "| dcLink | machines | books [µs/sample] | exact electrical step [µs/sample] | books per simulated s at 25 kHz [ms] |",
             "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['dc_link']} | {r['machines']} | {r['books_us']:.2f} | {r['electrical_step_us']:.2f} | "
                     f"{25.0 * r['books_us']:.0f} |")
    text = "\n".join(lines) + "\n"
    (HERE / "energy_books_cost.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
