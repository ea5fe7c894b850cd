#!/usr/bin/env python
"""The seabed's re-landing impulses of a run against an independent estimate: a mass
landing at speed v on a linear spring of stiffness k peaks at F = v sqrt(k m).

    .venv/bin/python tools/impact_estimate.py output/<run-id> [--min-force 1e6]

The spring is the crater's elastic stiffness K_V = 2 G D(w_p)/(1 - nu) (a rigid disc on an
elastic half-space, ISO 19905-1 A.9.3 / SNAME 5-5A 5.5), D(w_p) the contact diameter of the
spudcan's conical underside at the plastic penetration reached so far: D min(w_p, h_c)/h_c.
The mass is what the soil has to stop: the jacking drivetrain (pinion mesh and gearboxes in
series, ~1e10 N/m for 18 pinions) is an order stiffer than the soil (~1e8-1e9 N/m), so the
hull moves with the leg: m = m_hull + A_33 (heave added mass, A_inf for the Cummins hull) +
the leg with its spudcan and hydrodynamic added mass.  The hull's hydrostatic spring
rho g A_wp (12 MN/m for the default hull) is two orders softer and is left out.

Each bearing episode (seabed force above ``--min-force`` after a sample below it) reached at
a downward speed above ``--min-speed`` is one landing: v is the spudcan's downward speed relative to the seabed at the last sample before
it (a central difference of the sampled spudcan heave), w_p the largest penetration before
it, the peak the largest sampled vertical force in it.  Sampled values at [output] rate,
so the peaks are a lower bound (the exact peak of the run is in summary.json, printed too).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def landing_estimate(v_impact: float, k_soil: float, m_moving: float) -> float:
    """Peak force [N] of a mass ``m_moving`` [kg] landing at ``v_impact`` [m/s] on a linear
    spring ``k_soil`` [N/m], undamped: F = v sqrt(k m) (energy: m v²/2 = F²/(2k))."""
    return abs(v_impact) * math.sqrt(k_soil * m_moving)


def crater_stiffness(w_p: float, radius: float, h_cone: float, shear_modulus: float,
                     poisson_ratio: float, w_floor: float) -> float:
    """K_V [N/m] of the contact disc at plastic penetration ``w_p`` [m]: 2 G D/(1 - nu),
    D = 2 R min(max(w_p, w_floor), h_cone)/h_cone."""
    d = 2.0 * radius * min(max(w_p, w_floor), h_cone) / h_cone
    return 2.0 * shear_modulus * d / (1.0 - poisson_ratio)


def moving_mass(model) -> dict:
    """The masses the soil stops [kg]: hull, its heave added mass, the leg (steel, spudcan,
    hydrodynamic added mass when on)."""
    hull = model.hull
    m_hull = float(hull.mass_matrix[2, 2])
    a33 = float(hull.total_mass[2, 2]) - m_hull  # A_inf (cummins) or A(omega) (frequency)
    m_leg = float(model.m_leg)
    if model.M_added is not None:  # heave rows of the hydrodynamic added mass
        m_added = float(model.M_added.diagonal()[2::6].sum())
    else:
        m_added = 0.0
    return {"hull": m_hull, "hull_added_heave": a33, "leg": m_leg, "leg_added": m_added}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--min-force", type=float, default=1.0e6, help="force [N] that starts a landing")
    parser.add_argument("--min-speed", type=float, default=0.05,
                        help="downward speed [m/s] before it that makes a bearing episode a landing")
    args = parser.parse_args(argv)

    from salacia.config import load_config
    from salacia.geometrybuilder import build_model
    from salacia.io.results import open_results

    cfg = load_config(args.run_dir / "config.ini")
    model = build_model(cfg)
    sp = model.seabed_params
    ys = sp.yield_surface
    radius = float(sp.spudcan.radius)
    h_cone = float(ys.cone_height) if ys is not None else radius * math.tan(sp.spudcan.underside_angle)
    w_floor = float(ys.p_floor) if ys is not None else 0.0
    masses = moving_mass(model)
    m_total = sum(masses.values())
    with open_results(args.run_dir / "results.nc") as ds:
        t = ds["time"].values
        f_v = ds["seabed_force"].values[:, 2]
        pen = ds["penetration"].values
        z_spud = ds["spudcan_displacement"].values[:, 2]
    v_down = -np.gradient(z_spud, t)  # + downward
    w_p_run = np.maximum.accumulate(np.maximum(pen, 0.0))
    on = f_v > args.min_force
    starts = np.flatnonzero(on[1:] & ~on[:-1]) + 1
    rows = []
    for i, s in enumerate(starts):
        if v_down[s - 1] < args.min_speed:  # the settled spudcan bearing again, not a landing
            continue
        e = starts[i + 1] if i + 1 < len(starts) else len(t)
        seg = slice(s, s + int(np.argmax(~on[s:e])) if (~on[s:e]).any() else e)
        k_soil = crater_stiffness(w_p_run[s - 1], radius, h_cone, cfg.seabed.shear_modulus,
                                  cfg.seabed.poisson_ratio, w_floor)
        peak = float(f_v[seg].max())
        est = landing_estimate(v_down[s - 1], k_soil, m_total)
        rows.append((t[s], v_down[s - 1], w_p_run[s - 1], k_soil, peak, est))
    print(f"run {args.run_dir.name}: seabed model {cfg.seabed.model}; moving mass {m_total / 1e6:.2f} Mkg "
          f"({', '.join(f'{k} {v / 1e6:.2f}' for k, v in masses.items())})")
    print(f"{'t [s]':>8} {'v [m/s]':>8} {'w_p [m]':>8} {'K_V [MN/m]':>11} {'peak [MN]':>10} "
          f"{'v√(km) [MN]':>12} {'ratio':>6}")
    for t_s, v, w_p, k_soil, peak, est in rows:
        print(f"{t_s:8.2f} {v:8.3f} {w_p:8.3f} {k_soil / 1e6:11.0f} {peak / 1e6:10.1f} {est / 1e6:12.1f} "
              f"{peak / est if est > 0 else float('nan'):6.2f}")
    summary_path = args.run_dir / "summary.json"
    if summary_path.is_file() and rows:
        s = json.loads(summary_path.read_text())
        ratios = np.array([r[4] / r[5] for r in rows if r[5] > 0])
        print(f"{len(rows)} landings; peak / estimate: median {np.median(ratios):.2f}, "
              f"range {ratios.min():.2f}-{ratios.max():.2f}; the run's exact peak "
              f"{s['peak_seabed_vertical_N'] / 1e6:.1f} MN at {s['peak_seabed_vertical_N_at_s']:.1f} s, "
              f"exact peak impact velocity {s.get('peak_impact_velocity_m_s') or float('nan'):.3f} m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
