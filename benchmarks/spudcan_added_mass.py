"""Spudcan added mass in infinite fluid and above the seabed, by Capytaine (BEM).

The source of the tables in `salacia.leg.hydro` (``SPUDCAN_FAR_FIELD``,
``SPUDCAN_SEABED_TABLE``); writes ``benchmarks/spudcan_added_mass.json`` and prints the
tables.  Run (≈ 15 min on two cores):

    .venv/bin/python benchmarks/spudcan_added_mass.py [--out benchmarks/spudcan_added_mass.json]

Body: a closed circular cylinder (the thesis' spudcan, radius r, height h), axis vertical,
in unbounded ideal fluid (no free surface: at the spudcan's depth, ≈ 37 m below the
still-water level for the default case, the free surface changes these values by < 1 %,
see ``free_surface_check`` in the output).  Everything is scale-free: r = 1, ρ = 1, so
heave and surge added masses come out in units of ρ r³ and the roll added inertia (about
the body's centre) in ρ r⁵.

Far field: one body, for a range of thickness ratios h/(2r).  Checks: the thin-disc limits
(8/3) ρ r³ in heave and (16/45) ρ r⁵ in rotation (Lamb 1932 §108; DNV-RP-C205 (2010)
Table A-2, circular disc, C_A = 2/π on V_R = 4/3 π r³), and DNV-RP-C205 Table A-2's
vertical cylinder moving across its axis, C_A = 0.62 on V_R = π r² h at h/(2r) = 1.2.

Seabed: the seabed is a rigid plane wall; the flow of a body moving near a wall equals
that of the body and its mirror image moving mirror-symmetrically in unbounded fluid (the
method of images), and the pair's added mass is twice the body's.  Capytaine only
reflects about vertical planes, so the problem is solved turned on its side: wall = the
plane x = 0, spudcan axis along x.  Normal motion (heave): the image moves opposite;
tangential (surge) the same way; rotation about an axis parallel to the wall (roll/pitch):
the mirrored rotation field.  Gap = distance of the spudcan's lower face from the wall.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from pathlib import Path

import numpy as np

logging.getLogger("capytaine").setLevel(logging.WARNING)

#: the default spudcan: radius 8 m, height 2.5 m (thesis Table 5.4)
THICKNESS = 2.5 / 8.0  # h / r
#: gaps / r of the seabed table (0.005 r = 4 cm for the default spudcan)
GAPS = (0.005, 0.01, 0.02, 0.035, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
#: thickness ratios h/(2r) of the far-field table (1.2: DNV-RP-C205 Table A-2 check)
FAR_RATIOS = (0.02, 0.05, 0.1, 0.15625, 0.2, 0.3, 0.5, 1.0, 1.2)


def _cylinder(h, resolution):
    import capytaine as cpt

    return cpt.mesh_vertical_cylinder(length=h, radius=1.0, center=(0.0, 0.0, 0.0), resolution=resolution)


def far_field(h_over_r: float, resolution=(24, 72)) -> dict:
    """Heave, surge [ρ r³] and roll [ρ r⁵] added masses of one cylinder in unbounded fluid
    (side panels as high as the near-wall table's: 16 per r, 2 to 24)."""
    import capytaine as cpt

    nz = min(24, max(2, int(round(16.0 * h_over_r))))
    body = cpt.FloatingBody(mesh=_cylinder(h_over_r, (resolution[0], resolution[1], nz)),
                            dofs=cpt.rigid_body_dofs(rotation_center=(0.0, 0.0, 0.0)))
    solver = cpt.BEMSolver()
    out = {}
    for dof in ("Heave", "Surge", "Roll"):
        res = solver.solve(cpt.RadiationProblem(body=body, radiating_dof=dof, omega=np.inf, free_surface=np.inf,
                                                rho=1.0))
        out[dof.lower()] = float(res.added_mass[dof])
    return out


def near_wall(gap: float, h_over_r: float = THICKNESS, resolution=(24, 72, 5)) -> dict:
    """Heave, surge [ρ r³], roll [ρ r⁵] and the surge-roll coupling [ρ r⁴] of a cylinder whose
    lower face is ``gap`` (× r) above a plane wall (method of images, module docstring)."""
    import capytaine as cpt

    xc = gap + 0.5 * h_over_r  # centre's distance from the wall
    half = _cylinder(h_over_r, resolution).rotated_y(math.pi / 2.0).translated_x(xc)
    mesh = cpt.ReflectionSymmetricMesh(half=half, plane="yOz")
    c = np.asarray(mesh.faces_centers)
    body_side = c[:, 0] > 0.0
    sign = np.where(body_side, 1.0, -1.0)
    n = mesh.nb_faces
    normal = np.zeros((n, 3))
    normal[:, 0] = sign                      # along the wall normal: image opposite
    tangential = np.zeros((n, 3))
    tangential[:, 2] = 1.0                   # parallel to the wall: image the same way
    # rotation about the y axis through the body's centre, ŷ × (p − c) = (d_z, 0, −d_x); the
    # image's field is the mirror of the body's: u_img(−x, y, z) = (−u_x, u_y, u_z)(x, y, z)
    p = c.copy()
    p[:, 0] = np.abs(p[:, 0])
    d = p - np.array([xc, 0.0, 0.0])
    rot = np.column_stack((d[:, 2], np.zeros(n), -d[:, 0]))
    rot[:, 0] *= sign
    body = cpt.FloatingBody(mesh=mesh, dofs={"normal": normal, "tangential": tangential, "rotation": rot})
    solver = cpt.BEMSolver()
    out = {}
    for dof in ("normal", "tangential", "rotation"):
        res = solver.solve(cpt.RadiationProblem(body=body, radiating_dof=dof, omega=np.inf, free_surface=np.inf,
                                                rho=1.0))
        out[dof] = {k: float(v) / 2.0 for k, v in res.added_mass.items()}  # the pair is twice one body
    return {"heave": out["normal"]["normal"], "surge": out["tangential"]["tangential"],
            "roll": out["rotation"]["rotation"], "surge_roll": out["tangential"]["rotation"]}


def free_surface_check(depth_below_surface: float = 37.35, water_depth: float = 40.0, radius: float = 8.0,
                       height: float = 2.5, gap: float = 1.4, omega: float = 2 * math.pi / 8.0) -> dict:
    """Heave added mass [ρ r³] of the default spudcan at its initial gap in the 40 m deep sea,
    with the free surface, at the wave frequency and at ω = ∞ (Capytaine's finite-depth
    Green function, the seabed included), against the wall-only value."""
    import capytaine as cpt

    zc = -water_depth + gap + 0.5 * height
    mesh = cpt.mesh_vertical_cylinder(length=height, radius=radius, center=(0.0, 0.0, zc), resolution=(24, 72, 5))
    body = cpt.FloatingBody(mesh=mesh, dofs=cpt.rigid_body_dofs(rotation_center=(0.0, 0.0, zc)))
    solver = cpt.BEMSolver()
    out = {}
    for name, w in (("wave_frequency", omega), ("infinite_frequency", np.inf)):
        res = solver.solve(cpt.RadiationProblem(body=body, radiating_dof="Heave", omega=w, water_depth=water_depth,
                                                rho=1.0))
        out[name] = float(res.added_mass["Heave"]) / radius**3
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).with_name("spudcan_added_mass.json")))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    far = {f"{q:g}": far_field(2.0 * q) for q in FAR_RATIOS}
    print("far field (h/2r: heave/ρr³, surge/ρr³, roll/ρr⁵):")
    for k, v in far.items():
        print(f"  {k:>8}: {v['heave']:.5f} {v['surge']:.5f} {v['roll']:.5f}")
    print(f"  thin-disc limits: heave 8/3 = {8 / 3:.5f}, rotation 16/45 = {16 / 45:.5f}; "
          f"DNV Table A-2 surge at h/2r = 1.2: 0.62 π 2.4 = {0.62 * math.pi * 2.4:.4f}")
    wall = {}
    for g in GAPS:
        wall[f"{g:g}"] = near_wall(g)
        v = wall[f"{g:g}"]
        print(f"  gap/r {g:6g}: heave {v['heave']:.5f} surge {v['surge']:.5f} roll {v['roll']:.5f} "
              f"surge-roll {v['surge_roll']:+.5f}  ({time.perf_counter() - t0:.0f} s)", flush=True)
    fine = near_wall(GAPS[0], resolution=(32, 96, 6))
    conv = {k: fine[k] / wall[f"{GAPS[0]:g}"][k] - 1.0 for k in ("heave", "surge", "roll")}
    print("  mesh convergence at the smallest gap (32x96x6 / 24x72x5 - 1):", conv)
    fs = free_surface_check()
    fs["wall_only"] = near_wall(1.4 / 8.0)["heave"]
    print("  free surface check (heave/ρr³ at gap 1.4 m, 40 m depth):", fs)
    data = {"thickness_h_over_r": THICKNESS, "far_field": far, "seabed": wall, "convergence_smallest_gap": conv,
            "free_surface_check": fs, "capytaine": __import__("capytaine").__version__,
            "wall_time_s": time.perf_counter() - t0}
    Path(args.out).write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {args.out} in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
