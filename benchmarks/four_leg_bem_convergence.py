"""BEM panel-size convergence of the four-legged WTIV's box hull (docs/four-leg-wtiv.md).

Regenerates ``benchmarks/four_leg_bem_convergence.md``.  Run from the repository root:

    .venv/bin/python benchmarks/four_leg_bem_convergence.py

(≈ 4 min on the 2-core development machine: 222 s measured, one solve at a time, one
thread each; the finest size, 0.75 m, takes 84 s and 5.4 GB).

Hull: the 132 m × 39 m × 10 m box of docs/four-leg-wtiv.md, m_hull = 18 000 t plus four
default legs (`salacia.leg.truss.leg_mass`, ≈ 726 t each incl. spudcan) → draught ≈ 3.96 m;
rotation centre = centre of gravity = hull centroid (h/2 above the keel), as
`salacia.hull.model.build_hull_model` uses.  Sea: d = 40 m, T = 8 s, ψ_h = 30°, ρ = 1025 kg/m³,
g = 9.81 m/s² (the shipped config's sea state).

Each panel size is solved in a fresh subprocess (this script with ``--worker``), so that
``resource.getrusage(RUSAGE_SELF).ru_maxrss`` is that solve's peak resident memory; the
subprocess first makes a throw-away 8 m-panel solve at another frequency, so the timed
solve carries no Capytaine start-up.  Results go through a temporary cache folder (never
``.cache/bem``), deleted afterwards.  Sizes whose predicted memory exceeds
``--max-memory-gb`` or whose predicted solve time exceeds ``--max-solve-s`` are skipped
and listed; the prediction is `salacia.hull.model.bem_resource_estimate`, and for the time also
the last measured solve scaled by (N/N_last)³ (the LU's cost), whichever is larger.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

# ----------------------------------------------------------------- the case (docs/four-leg-wtiv.md)
LENGTH = 132.0        # m, [hull] length
WIDTH = 39.0          # m, [hull] width
HEIGHT = 10.0         # m, [hull] height (moulded depth)
HULL_MASS = 1.8e7     # kg, [hull] mass (without legs)
N_LEGS = 4
WATER_DEPTH = 40.0    # m
PERIOD = 8.0          # s
HEADING_DEG = 30.0    # deg
RHO = 1025.0          # kg/m^3
G = 9.81              # m/s^2

DEFAULT_SIZES = (8.0, 6.0, 4.0, 3.0, 2.5, 2.0, 1.5, 1.25, 1.0, 0.8, 0.75)
TOLERANCE_PCT = 2.0
DOFS = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")
#: the coefficients that choose the panel size: heave, roll and pitch (leg-load and
#: touchdown dynamics are driven by the hull's vertical motions at the legs)
GOVERNING = ("A33", "A44", "A55", "B33", "B44", "B55", "|F3|", "|F4|", "|F5|")
#: reported for information only (horizontal DOFs; their restoring is the mooring)
OTHERS = ("A11", "A22", "A66", "B11", "B22", "B66", "|F1|", "|F2|", "|F6|")
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def leg_mass_default() -> float:
    """Mass of one default leg incl. spudcan [kg] (`salacia.leg.truss.leg_mass` of the default config)."""
    from salacia.config import default_config
    from salacia.leg.truss import LegParameters, leg_mass

    return leg_mass(LegParameters.from_config(default_config()))


def _vm_rss() -> int:
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


# ----------------------------------------------------------------- worker: one panel size


def worker(panel_size: float, draught: float) -> dict:
    """Solve the box at ``panel_size`` in this process; return the coefficients and costs."""
    import logging

    import numpy as np

    logging.getLogger("capytaine").setLevel(logging.WARNING)
    from salacia.hull.model import box_hydrodynamics, box_mesh

    omega = 2.0 * math.pi / PERIOD
    t_proc = time.perf_counter()
    # warm-up: Capytaine start-up (imports, Green-function tables) outside the timed solve
    box_hydrodynamics(LENGTH, WIDTH, draught, water_depth=WATER_DEPTH, omega=2.0 * math.pi / 10.0,
                      heading_deg=HEADING_DEG, rho=RHO, g=G, panel_size=8.0, height=HEIGHT, cache_dir=None)
    warm_s = time.perf_counter() - t_proc
    rss_before = _vm_rss()
    tmp = tempfile.mkdtemp(prefix="salacia-four-leg-bem-")
    try:
        t0 = time.perf_counter()
        ds = box_hydrodynamics(LENGTH, WIDTH, draught, water_depth=WATER_DEPTH, omega=omega,
                               heading_deg=HEADING_DEG, rho=RHO, g=G, panel_size=panel_size,
                               height=HEIGHT, cache_dir=tmp)
        wall = time.perf_counter() - t0
        inputs = json.loads(ds.attrs["salacia_inputs"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB
    a = np.asarray(ds["added_mass"].values)
    b = np.asarray(ds["radiation_damping"].values)
    f = np.abs(np.asarray(ds["excitation_force"].values))
    k = np.asarray(ds["hydrostatic_stiffness"].values)
    values = {}
    for i in range(6):
        values[f"A{i + 1}{i + 1}"] = float(a[i, i])
        values[f"B{i + 1}{i + 1}"] = float(b[i, i])
        values[f"|F{i + 1}|"] = float(f[i])
    for i in (2, 3, 4):
        values[f"K{i + 1}{i + 1}"] = float(k[i, i])
    return {
        "panel_size": panel_size,
        "resolution": inputs["resolution"],
        "panels": int(box_mesh(LENGTH, WIDTH, draught, panel_size).nb_faces),
        "lid_z": inputs["lid_z"],
        "solve_s": wall,
        "warmup_s": warm_s,
        "rss_before_bytes": rss_before,
        "peak_rss_bytes": int(peak),
        "values": values,
    }


# ----------------------------------------------------------------- driver


def machine_facts(threads: int) -> dict:
    facts = {"cpu_count": os.cpu_count(), "python": platform.python_version(),
             "platform": platform.platform(), "threads_per_solve": threads}
    try:
        facts["affinity"] = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        facts["affinity"] = None
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            facts["cpu_model"] = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), "?")
    except OSError:
        facts["cpu_model"] = "?"
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            mem = {ln.split(":")[0]: int(ln.split()[1]) * 1024 for ln in fh}
        facts["mem_total_gib"] = mem.get("MemTotal", 0) / 2**30
        facts["mem_available_gib"] = mem.get("MemAvailable", 0) / 2**30
    except OSError:
        pass
    try:
        facts["loadavg"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        facts["loadavg"] = "?"
    from importlib.metadata import version

    for pkg in ("capytaine", "numpy", "scipy", "xarray"):
        try:
            facts[pkg] = version(pkg)
        except Exception:  # noqa: BLE001 - report what is there
            facts[pkg] = "?"
    return facts


def run_size(size: float, draught: float, threads: int) -> dict:
    env = dict(os.environ)
    for var in THREAD_VARS:
        env[var] = str(threads)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", repr(size), "--draught", repr(draught)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=str(REPO), capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"panel size {size} m failed (rc {proc.returncode}):\n{proc.stderr[-4000:]}")
    line = next(ln for ln in reversed(proc.stdout.splitlines()) if ln.startswith("RESULT "))
    res = json.loads(line[len("RESULT "):])
    res["process_s"] = wall
    return res


def rel_pct(x: float, ref: float) -> float:
    return 100.0 * (x - ref) / abs(ref) if ref != 0.0 else math.nan


def choose(results: list, keys=GOVERNING, tol=TOLERANCE_PCT):
    """Coarsest solved size whose ``keys`` are all within ``tol`` % of the finest, and so
    are those of every finer size (no lucky crossing)."""
    ref = results[-1]["values"]
    ok = [all(abs(rel_pct(r["values"][k], ref[k])) <= tol for k in keys) for r in results]
    chosen = None
    for i in range(len(results) - 1, -1, -1):
        if all(ok[i:]):
            chosen = results[i]
        else:
            break
    return chosen


def _head(keys) -> str:
    """Table header cells; the |F| bars escaped for Markdown."""
    return " | ".join(k.replace("|", "\\|") for k in keys)


def _fmt_pct(x: float) -> str:
    return "0" if x == 0.0 else f"{x:+.2f}"


def write_markdown(path: Path, results: list, skipped: list, facts: dict, draught: float, m_leg: float,
                   total_s: float, argv: list) -> None:
    ref = results[-1]
    chosen = choose(results)
    chosen_all = choose(results, GOVERNING + OTHERS)
    cmd = ".venv/bin/python benchmarks/four_leg_bem_convergence.py" + ("" if not argv else " " + " ".join(argv))
    lines = [
        "# Four-leg WTIV hull: BEM panel-size convergence",
        "",
        f"Generated by `{cmd}` (`benchmarks/four_leg_bem_convergence.py`; do not edit by hand)",
        f"on {_dt.date.today().isoformat()}. Case and choice: `docs/four-leg-wtiv.md`.",
        "",
        "**Machine**: "
        f"{facts.get('cpu_count')} CPUs (affinity {facts.get('affinity')}), {facts.get('cpu_model')}, "
        f"{facts.get('mem_total_gib', 0):.1f} GiB RAM ({facts.get('mem_available_gib', 0):.1f} GiB available at start), "
        f"load average at start {facts.get('loadavg')}; Python {facts.get('python')}, Capytaine "
        f"{facts.get('capytaine')}, NumPy {facts.get('numpy')}, SciPy {facts.get('scipy')}, xarray "
        f"{facts.get('xarray')}; {facts.get('platform')}. One solve at a time, each in a fresh "
        f"subprocess with {facts.get('threads_per_solve')} thread(s) "
        f"({', '.join(THREAD_VARS)} = {facts.get('threads_per_solve')}).",
        "",
        f"**Case**: box {LENGTH:g} m × {WIDTH:g} m × {HEIGHT:g} m, m_hull = {HULL_MASS / 1e3:,.0f} t + "
        f"{N_LEGS} × {m_leg / 1e3:.2f} t legs → draught T = {draught:.4f} m; rotation centre = centre of "
        f"gravity = hull centroid ({HEIGHT / 2:g} m above the keel); d = {WATER_DEPTH:g} m, "
        f"T_w = {PERIOD:g} s (ω = {2 * math.pi / PERIOD:.4f} rad/s), ψ_h = {HEADING_DEG:g}°, "
        f"ρ = {RHO:g} kg/m³, g = {G:g} m/s². `salacia.hull.model.box_hydrodynamics` (Capytaine default "
        f"solver, both reflection planes), lid: "
        f"{'none' if all(r['lid_z'] is None for r in results) else 'see rows'}.",
        "",
        f"Total wall time of the study: **{total_s:.0f} s** ({total_s / 60:.1f} min) including the "
        "subprocess start-ups.",
        "",
        "## Cost",
        "",
        "| panel [m] | (n_x, n_y, n_z) | panels | est. memory [GB] | peak RSS [GB] | RSS before solve [GB] "
        "| solve [s] | est. solve [s] | process [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    from salacia.hull.model import bem_resource_estimate

    for r in results:
        e = bem_resource_estimate(LENGTH, WIDTH, draught, r["panel_size"])
        lines.append(
            f"| {r['panel_size']:g} | {', '.join(str(n) for n in r['resolution'])} | {r['panels']} "
            f"| {e.memory_bytes / 1e9:.2f} | {r['peak_rss_bytes'] / 1e9:.2f} | {r['rss_before_bytes'] / 1e9:.2f} "
            f"| {r['solve_s']:.1f} | {e.time_s:.1f} | {r['process_s']:.1f} |")
    for s, why in skipped:
        lines.append(f"| {s:g} | — | — | — | skipped: {why} | | | | |")
    lines += [
        "",
        "peak RSS = `resource.getrusage(RUSAGE_SELF).ru_maxrss` of the subprocess (imports, a warm-up "
        "8 m solve and the timed solve); RSS before solve = its resident memory just before the timed "
        "solve, so the solve's own peak is about the difference. est. = `salacia.hull.model.bem_resource_estimate` "
        "(36 N² B + 50 MB; 2.6 s × (N/2000)², fitted on the thesis barge). process = the whole subprocess "
        "(start-up, warm-up, timed solve).",
        "",
        "## Coefficients (heave, roll, pitch), T = 8 s, ψ_h = 30°",
        "",
        "Added mass A [kg, kg m²], radiation damping B [N s/m, N m s], |excitation| |F| per metre of wave "
        "amplitude [N/m, N m/m], about the hull centroid (Capytaine's `added_mass[i, i]`, "
        "`radiation_damping[i, i]`, `|excitation_force[i]|`).",
        "",
        "| panel [m] | " + _head(GOVERNING) + " |",
        "|---|" + "---|" * len(GOVERNING),
    ]
    for r in results:
        lines.append(f"| {r['panel_size']:g} | " + " | ".join(f"{r['values'][k]:.5e}" for k in GOVERNING) + " |")
    lines += [
        "",
        f"## Relative change against the finest solved size ({ref['panel_size']:g} m, {ref['panels']} panels) [%]",
        "",
        "| panel [m] | " + _head(GOVERNING) + " | worst |",
        "|---|" + "---|" * (len(GOVERNING) + 1),
    ]
    for r in results:
        rel = {k: rel_pct(r["values"][k], ref["values"][k]) for k in GOVERNING}
        worst = max(rel, key=lambda k: abs(rel[k]))
        mark = "**" if chosen is not None and r is chosen else ""
        lines.append(f"| {mark}{r['panel_size']:g}{mark} | " + " | ".join(_fmt_pct(rel[k]) for k in GOVERNING)
                     + f" | {_head([worst])} {_fmt_pct(rel[worst])} |")
    lines += [
        "",
        "Horizontal DOFs, for information (their restoring is the mooring, eq. 5.3) [%]:",
        "",
        "| panel [m] | " + _head(OTHERS) + " |",
        "|---|" + "---|" * len(OTHERS),
    ]
    for r in results:
        lines.append(f"| {r['panel_size']:g} | "
                     + " | ".join(_fmt_pct(rel_pct(r["values"][k], ref["values"][k])) for k in OTHERS) + " |")
    # hydrostatics against the exact box
    vol = LENGTH * WIDTH * draught
    z_b, z_g = draught / 2.0, HEIGHT / 2.0
    exact = {"K33": RHO * G * LENGTH * WIDTH,
             "K44": RHO * G * (LENGTH * WIDTH**3 / 12.0 + vol * (z_b - z_g)),
             "K55": RHO * G * (WIDTH * LENGTH**3 / 12.0 + vol * (z_b - z_g))}
    lines += [
        "",
        "Hydrostatic stiffness (Capytaine's panel quadrature) against the exact box, "
        f"ρg A_wp = {exact['K33']:.5e} N/m, ρg I_wp + ρgV (z_B − z_G) = {exact['K44']:.5e} / "
        f"{exact['K55']:.5e} N m/rad (roll / pitch) [%]:",
        "",
        "| panel [m] | K33 | K44 | K55 |",
        "|---|---|---|---|",
    ]
    for r in results:
        lines.append(f"| {r['panel_size']:g} | " + " | ".join(_fmt_pct(rel_pct(r["values"][k], exact[k]))
                                                             for k in ("K33", "K44", "K55")) + " |")
    lines += ["", "## Choice", ""]
    if chosen is None:
        lines.append(f"No solved size other than the finest is within {TOLERANCE_PCT:g} %: refine further.")
    else:
        rel = {k: rel_pct(chosen["values"][k], ref["values"][k]) for k in GOVERNING}
        worst = max(rel, key=lambda k: abs(rel[k]))
        lines.append(
            f"Coarsest size whose governing coefficients (heave, roll, pitch: {_head(GOVERNING).replace(' | ', ', ')}) are all "
            f"within {TOLERANCE_PCT:g} % of the {ref['panel_size']:g} m mesh, and stay so at every finer size: "
            f"**panelSize = {chosen['panel_size']:g} m** ({chosen['panels']} panels, {chosen['solve_s']:.1f} s, "
            f"peak RSS {chosen['peak_rss_bytes'] / 1e9:.2f} GB); worst {_head([worst])} {_fmt_pct(rel[worst])} %.")
        if chosen_all is not None:
            lines.append(f"With the horizontal DOFs included the same rule gives {chosen_all['panel_size']:g} m.")
    if skipped:
        lines.append("")
        lines.append("Skipped: " + "; ".join(f"{s:g} m ({why})" for s, why in skipped) + ".")
    lines.append("")
    path.write_text("\n".join(lines), encoding="utf-8")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default=",".join(f"{s:g}" for s in DEFAULT_SIZES),
                    help="comma-separated panel sizes [m], coarse to fine (default %(default)s)")
    ap.add_argument("--threads", type=int, default=1, help="threads per solve (default %(default)s)")
    ap.add_argument("--max-memory-gb", type=float, default=6.0, help="skip sizes predicted above this")
    ap.add_argument("--max-solve-s", type=float, default=480.0, help="skip sizes predicted slower than this")
    ap.add_argument("--budget-s", type=float, default=1500.0, help="stop before a size that would exceed it")
    ap.add_argument("--output", default=str(REPO / "benchmarks" / "four_leg_bem_convergence.md"))
    ap.add_argument("--worker", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--draught", type=float, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.worker is not None:
        print("RESULT " + json.dumps(worker(args.worker, args.draught)), flush=True)
        return 0

    from salacia.hull.model import available_memory, bem_resource_estimate, draught as hull_draught

    shown = list(argv if argv is not None else sys.argv[1:])
    facts = machine_facts(args.threads)
    m_leg = leg_mass_default()
    t = hull_draught(HULL_MASS, N_LEGS * m_leg, RHO, LENGTH, WIDTH)
    if not t < HEIGHT:
        raise SystemExit(f"draught {t:.3f} m >= height {HEIGHT} m")
    sizes = sorted((float(s) for s in args.sizes.split(",")), reverse=True)
    print(f"draught {t:.4f} m; sizes {sizes}; threads {args.threads}", flush=True)
    results, skipped = [], []
    t_start = time.perf_counter()
    for s in sizes:
        e = bem_resource_estimate(LENGTH, WIDTH, t, s)
        t_pred = e.time_s
        if results:
            last = results[-1]
            t_pred = max(t_pred, last["solve_s"] * (e.panels / last["panels"]) ** 3)
        mem_cap = min(args.max_memory_gb * 1e9, 0.8 * available_memory())
        elapsed = time.perf_counter() - t_start
        if e.memory_bytes > mem_cap:
            skipped.append((s, f"{e.panels} panels, predicted {e.memory_bytes / 1e9:.1f} GB > {mem_cap / 1e9:.1f} GB"))
        elif t_pred > args.max_solve_s:
            skipped.append((s, f"{e.panels} panels, predicted {t_pred:.0f} s > {args.max_solve_s:g} s"))
        elif elapsed + t_pred + 30.0 > args.budget_s:
            skipped.append((s, f"{e.panels} panels, predicted {t_pred:.0f} s would exceed the {args.budget_s:g} s budget"))
        else:
            print(f"  {s:g} m: {e.panels} panels, predicted {e.memory_bytes / 1e9:.2f} GB, {t_pred:.0f} s ...",
                  end=" ", flush=True)
            r = run_size(s, t, args.threads)
            results.append(r)
            print(f"{r['solve_s']:.1f} s, peak {r['peak_rss_bytes'] / 1e9:.2f} GB", flush=True)
        if skipped and skipped[-1][0] == s:
            print(f"  {s:g} m skipped: {skipped[-1][1]}", flush=True)
    total = time.perf_counter() - t_start
    if not results:
        raise SystemExit("no panel size solved")
    out = Path(args.output)
    write_markdown(out, results, skipped, facts, t, m_leg, total, shown)
    print(f"wrote {out} ({total:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
