#!/usr/bin/env python
"""Peak memory and wall time of the default hull's Cummins BEM sweep, solved in this
process (``workers=1``, the default) and in one worker process per CPU, each into a fresh cache.

    .venv/bin/python benchmarks/bem_sweep_memory.py [--cache-dir DIR] [--modes serial,workers]
        [--panel-size 2.0] [--frequencies 8]

The sweep is the one `salacia.hull.model.build_hull_model` solves for ``config.ini``: the
`radiation_grid` of ``[hull] radiationOmegaMin/Step/Max`` at the `excitation_headings`, the
draught of the hull with all its legs, ``[hull] panelSize`` (``--panel-size`` and
``--frequencies``, the first n of the grid, only for a quick check).  Each mode runs in a
fresh process (``--one``) with its own empty sub-folder of ``--cache-dir`` (default a new
temporary folder), so it really solves; its peak RSS is ``ru_maxrss`` of the process
(RUSAGE_SELF) and of its largest worker (RUSAGE_CHILDREN), and the sum of the process and
its live children sampled every 0.1 s from /proc.  Mode ``before`` is the serial path with
`hull._clear_capytaine_matrix_cache` disabled: the code before the worker change.  The
modes' cached files are compared (their data checksum and every value).  Prints a markdown
report (and writes it to ``--output`` if given).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MODES = ("before", "serial", "workers")


def _rss_bytes(pid="self") -> int:
    try:
        with open(f"/proc/{pid}/statm", encoding="ascii") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def _children_rss_bytes(parent: int) -> int:
    total = 0
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", encoding="ascii", errors="replace") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == parent:
            total += _rss_bytes(name)
    return total


class _PeakSampler(threading.Thread):
    """Peak of RSS(this process) + RSS(its children) [bytes], every ``period_s``."""

    def __init__(self, period_s=0.1):
        super().__init__(daemon=True)
        self.period_s, self.peak_total, self.peak_children = period_s, 0, 0
        self._done = threading.Event()

    def run(self):
        pid = os.getpid()
        while not self._done.is_set():
            children = _children_rss_bytes(pid)
            self.peak_children = max(self.peak_children, children)
            self.peak_total = max(self.peak_total, _rss_bytes() + children)
            self._done.wait(self.period_s)

    def stop(self):
        self._done.set()
        self.join()


def _default_sweep(panel_size=None, n_frequencies=None) -> dict:
    """The Cummins sweep `build_hull_model` solves for config.ini (`_cummins_terms`)."""
    from salacia.hull import model as hull
    from salacia.leg import truss as leg
    from salacia.config import InputError, default_config, load_config
    from salacia.sea.waves import SeaState

    try:
        cfg, source = load_config(str(ROOT / "config.ini")), "config.ini"
    except InputError as exc:  # a key of another section being added meanwhile: same [hull], [sea]
        print(f"config.ini not loadable ({exc}); using default_config()", file=sys.stderr)
        cfg, source = default_config(), "default_config()"
    sea, hc = SeaState.from_config(cfg), cfg.hull
    m_legs = cfg.n_legs * leg.leg_mass(leg.LegParameters.from_config(cfg))  # as geometrybuilder.build_model
    grid = hull.radiation_grid(hc.radiation_omega_min, hc.radiation_omega_step, hc.radiation_omega_max)
    if n_frequencies:
        grid = grid[:n_frequencies]
    return dict(length=hc.length, width=hc.width,
                draught=hull.draught(hc.mass, m_legs, sea.water_density, hc.length, hc.width),
                water_depth=sea.water_depth, omega=grid, heading_deg=hull.excitation_headings(cfg),
                rho=sea.water_density, g=sea.gravity,
                panel_size=hc.panel_size if panel_size is None else panel_size,
                cog_z=0.5 * hc.height, height=hc.height, config=source)


def _one(mode: str, cache_dir: Path, panel_size, n_frequencies) -> dict:
    """Solve the sweep once in this process's way ``mode``; its measurements."""
    import logging

    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)
    logging.getLogger("salacia").setLevel(logging.INFO)
    from salacia.hull import model as hull

    sweep = _default_sweep(panel_size, n_frequencies)
    if mode == "before":
        hull._clear_capytaine_matrix_cache = lambda: None  # noqa: E731 (the code before the change)
    body = hull._box_body(sweep["length"], sweep["width"], sweep["draught"], sweep["panel_size"],
                          sweep["cog_z"])
    rss_start = _rss_bytes()
    sampler = _PeakSampler()
    sampler.start()
    t0 = time.perf_counter()
    ds = hull.box_hydrodynamics(sweep["length"], sweep["width"], sweep["draught"], sweep["water_depth"],
                                sweep["omega"], sweep["heading_deg"], sweep["rho"], sweep["g"],
                                sweep["panel_size"], sweep["cog_z"], height=sweep["height"],
                                cache_dir=cache_dir, workers=1 if mode in ("serial", "before") else hull._usable_cpus())
    wall = time.perf_counter() - t0
    sampler.stop()
    kb = 1024  # ru_maxrss is in KiB on Linux
    lid = hull._lid_position(float(sweep["length"]), float(sweep["width"]), float(sweep["draught"]),
                             float(sweep["panel_size"]), float(sweep["cog_z"]), float(sweep["g"]),
                             float(sweep["omega"].max()), "auto")
    return {
        "mode": mode, "wall_s": wall, "config": sweep["config"],
        "workers": hull.bem_worker_count(len(sweep["omega"]), 1 if mode in ("serial", "before") else hull._usable_cpus()),
        "frequencies": int(len(sweep["omega"])), "headings": int(len(sweep["heading_deg"])),
        "panel_size_m": float(sweep["panel_size"]), "draught_m": float(sweep["draught"]),
        "hull_panels": int(body.mesh.nb_faces),
        "lid_panels": int(hull._box_body(sweep["length"], sweep["width"], sweep["draught"], sweep["panel_size"],
                                         sweep["cog_z"], lid).lid_mesh.nb_faces) if lid is not None else 0,
        "rss_start_MB": rss_start / 1e6,
        "parent_maxrss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * kb / 1e6,
        "children_maxrss_MB": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * kb / 1e6,
        "sampled_peak_total_MB": sampler.peak_total / 1e6,
        "sampled_peak_children_MB": sampler.peak_children / 1e6,
        "sha256": ds.attrs["salacia_data_sha256"],
        "cache_file": str(next(Path(cache_dir).glob("box_*.nc"))),
        "loadavg_end": os.getloadavg(),
    }


def _run_mode(mode, cache_dir: Path, a) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--one", mode, "--cache-dir", str(cache_dir)]
    if a.panel_size is not None:
        cmd += ["--panel-size", str(a.panel_size)]
    if a.frequencies:
        cmd += ["--frequencies", str(a.frequencies)]
    load = os.getloadavg()
    res = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True)
    if res.returncode != 0:
        raise SystemExit(f"mode {mode} failed (status {res.returncode})")
    out = json.loads(res.stdout.strip().splitlines()[-1])
    out["loadavg_start"] = load
    return out


def _same_data(path_a, path_b) -> bool:
    """Every value of the two cached datasets equal, bit for bit (NaN nowhere: cached)."""
    import numpy as np
    import xarray as xr

    with xr.open_dataset(path_a, engine="netcdf4") as a, xr.open_dataset(path_b, engine="netcdf4") as b:
        return all(np.array_equal(a[v].values, b[v].values) for v in a.data_vars) and set(a.data_vars) == set(b.data_vars)


def _report(rows, command) -> str:
    r0 = rows[0]
    lines = [f"## Measured {time.strftime('%Y-%m-%d %H:%M')}", "",
             f"Command: `{command}`", "",
             f"Machine: {os.cpu_count()} CPUs, {platform.python_implementation()} {platform.python_version()}; "
             f"sweep: {r0['frequencies']} frequencies x {r0['headings']} heading(s), {r0['panel_size_m']:g} m panels, "
             f"draught {r0['draught_m']:.3f} m, {r0['hull_panels']} hull + {r0['lid_panels']} lid panels "
             f"(from {r0['config']}).", "",
             "| mode | workers | wall [s] | parent ru_maxrss [MB] | largest child ru_maxrss [MB] | "
             "sampled peak parent + children [MB] | RSS at start [MB] | load avg (1 min) start / end |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['mode']} | {r['workers'] or 'in process'} | {r['wall_s']:.1f} | "
                     f"{r['parent_maxrss_MB']:.0f} | {r['children_maxrss_MB']:.0f} | "
                     f"{r['sampled_peak_total_MB']:.0f} | {r['rss_start_MB']:.0f} | "
                     f"{r['loadavg_start'][0]:.2f} / {r['loadavg_end'][0]:.2f} |")
    by_mode = {r["mode"]: r for r in rows}
    if "serial" in by_mode and "workers" in by_mode:
        s, w = by_mode["serial"], by_mode["workers"]
        same = s["sha256"] == w["sha256"] and _same_data(s["cache_file"], w["cache_file"])
        lines += ["", f"Serial and worker results bit-for-bit equal (data checksum and every value "
                      f"of the cached files): {'yes' if same else 'NO'}; speed-up {s['wall_s'] / w['wall_s']:.2f}x."]
    project = ROOT / ".cache" / "bem" / Path(r0["cache_file"]).name  # read only: never written here
    if project.is_file():
        same = all(r["sha256"] == rows[0]["sha256"] and _same_data(r["cache_file"], project) for r in rows)
        lines += ["", f"Equal, bit for bit, to the project's cache file `.cache/bem/{project.name}` "
                      f"(same cache key, solved before this change): {'yes' if same else 'NO'}."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cache-dir", type=Path, default=None,
                   help="fresh folder for the modes' BEM caches (default: a new temporary folder)")
    p.add_argument("--modes", default="serial,workers", help=f"comma-separated, of {', '.join(MODES)}")
    p.add_argument("--panel-size", type=float, default=None, help="m; default [hull] panelSize")
    p.add_argument("--frequencies", type=int, default=None, help="the first n of the grid; default all")
    p.add_argument("--output", type=Path, default=None, help="also write the markdown report here")
    p.add_argument("--one", choices=MODES, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.one:
        print(json.dumps(_one(a.one, a.cache_dir, a.panel_size, a.frequencies)))
        return 0
    modes = [m.strip() for m in a.modes.split(",") if m.strip()]
    if not modes or any(m not in MODES for m in modes):
        p.error(f"--modes {a.modes!r}: allowed a list of {', '.join(MODES)}")
    base = Path(tempfile.mkdtemp(prefix="bem_sweep_memory_")) if a.cache_dir is None else a.cache_dir
    rows = []
    for mode in modes:
        folder = base / mode
        if folder.exists() and any(folder.iterdir()):
            raise SystemExit(f"{folder} is not empty: the sweep would load its cache; give a fresh --cache-dir")
        folder.mkdir(parents=True, exist_ok=True)
        rows.append(_run_mode(mode, folder, a))
        r = rows[-1]
        print(f"{mode:8s} {r['wall_s']:7.1f} s  parent {r['parent_maxrss_MB']:6.0f} MB  children "
              f"{r['children_maxrss_MB']:6.0f} MB  sampled total {r['sampled_peak_total_MB']:6.0f} MB",
              file=sys.stderr, flush=True)
    command = " ".join([".venv/bin/python", "benchmarks/bem_sweep_memory.py", *(argv if argv is not None else sys.argv[1:])])
    text = _report(rows, command)
    print(text)
    if a.output is not None:
        a.output.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
