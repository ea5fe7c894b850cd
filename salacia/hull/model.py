"""Rigid barge hull: statics (eqs. 5.1-5.3) and hydrodynamics by Capytaine 3 BEM.

Thesis 3.5.3, 5.2.2 and C.3; docs/theory/hull.md; the BEM study is in docs/hull-bem.md.

Frames
------
Global (docs/architecture.md): origin on the seabed under the hull centroid, z up,
still-water level at z = d.  The hull node sits at ``(0, 0, z_hull)`` (eq. 5.2) and
carries 6 DOF (Surge, Sway, Heave, Roll, Pitch, Yaw) about its rotation centre.
Capytaine's frame has z = 0 at the still-water level and the keel at z = -draught;
rotation centre and centre of gravity are both put at ``cog_z`` above the keel
(default ``h/2``: the hull centroid, the thesis' node), so the
``-m g (z_G - z_c)`` term of the roll and pitch restoring vanishes there.

Matrices are ``[i, j]`` = force in DOF i (``influenced_dof``) per unit motion of
DOF j (``radiating_dof``), Capytaine's layout.

Phase conventions
-----------------
Capytaine: ``x(t) = Re(X e^{-i w t})`` for the incident wave
``eta = Re(e^{i(K (x cos b + y sin b) - w t)})``, i.e. ``eta = cos(w t - K x.e_b)``
of unit amplitude.  The thesis' wave (eq. 3.9, `salacia.sea.waves`) has
``eta = A sin(w t - K x.e_psi + alpha_h)``.  Salacia writes the excitation as::

    f_h(t) = Re( f_hat * H/2 * e^{i (w t + alpha_h)} )        (docs/theory/hull.md)

with ``f_hat`` in the +i w t convention of the thesis.  Matching both waves gives
``f_hat = -i * conj(X_capytaine)``: the complex conjugate for the opposite sign of the
time exponent, and ``-i`` because the thesis' potential puts a zero up-crossing, not a
crest, at the origin at t = 0.  ``|f_hat| = |X|``.  The test
``test_excitation_convention_matches_time_domain_pressure_integration`` integrates
the pressure of `salacia.sea.waves` over the hull and checks this sign and phase.

The datasets of `box_hydrodynamics` keep Capytaine's convention (as WAMIT comparisons
expect, after conjugation); `HullModel.f_hat` is in Salacia's.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from salacia.checks import check_range
from salacia.errors import InputError
from salacia.hull.dofs import DOF_NAMES
from salacia.jit import jitable as _jitable
from salacia.sea.waves import SeaState, group_velocity, wave_number

__all__ = [
    "DOF_NAMES",
    "hull_mass_matrix",
    "draught",
    "z_hull",
    "mooring_stiffness",
    "box_resolution",
    "box_mesh",
    "BemEstimate",
    "bem_resource_estimate",
    "available_memory",
    "bem_worker_count",
    "finest_panel_size",
    "BEM_MIN_KD",
    "BEM_WAVELENGTH_PER_PANEL_RADIUS",
    "bem_kd",
    "bem_lowest_omega",
    "bem_shallowest_depth",
    "box_max_panel_radius",
    "bem_cache_dir_problem",
    "box_hydrostatic_stiffness",
    "box_hydrodynamics",
    "box_frequency_sweep",
    "box_added_mass_infinity",
    "thesis_excitation",
    "haskind_damping",
    "HullModel",
    "DraughtSet",
    "draught_set_draughts",
    "draught_interval",
    "radiation_memory_force",
    "interpolated_inertia",
    "ExcitationTable",
    "wetted_box_restoring",
    "WATERPLANE_TAPER_DRAUGHT",
    "build_hull_model",
    "hull_excitation_kernel",
    "hull_excitation_at",
    "hull_excitation_sets_at",
    "EXCITATION_PIECE_PHASE",
    "excitation_window",
    "excitation_at_knots",
    "hull_acceleration_kernel",
    "hanging_leg_restoring",
    "HullMotionCheck",
    "hull_time_domain_check",
    "hull_alone_rhs",
    "radiation_grid",
    "excitation_headings",
    "frequency_domain_response",
]

LOG = logging.getLogger(__name__)

CACHE_FORMAT = 1          # bump when the cached content or its meaning changes
PRONY_SEED = 0            # capytaine.tools.prony_decomposition.RNG seed (docs/theory/hull.md)
DEFAULT_PANEL_SIZE = 1.0  # m; docs/hull-bem.md: within 1 % of 0.5 m panels
#: the lid sits where its own irregular frequencies start at this x the highest frequency
#: solved: Capytaine's lowest position puts the first one right at it (docs/hull-bem.md:
#: A33 -> 0 and B33 < 0 at 2.0 rad/s with the lid for 2.0 rad/s; clean with 1.5x)
LID_FREQUENCY_MARGIN = 1.5
#: R² of every radiation pair's K(t) and B(ω) (the issue asks >= 0.99; 0.995 brings the
#: regular-wave RAO through the memory within 1.5 % of the frequency domain, 0.99 3.7 %)
RADIATION_R2_MIN = 0.995
_BEM_VARIABLES = ("added_mass", "radiation_damping", "hydrostatic_stiffness",
                  "excitation_force", "Froude_Krylov_force", "diffraction_force")


def _check_positive(name, value, unit, allow_zero=False):
    check_range(name, value, 0.0, lo_open=not allow_zero, unit=unit)


# --------------------------------------------------------------------------- statics


def hull_mass_matrix(m, l, b, h):
    """Lumped 6x6 mass matrix M_s [kg, kg m^2] of a uniform box about its centroid (eq. 5.1).

    Parameters: mass ``m`` [kg], length ``l`` (x), width ``b`` (y), height ``h`` [m].
    """
    for name, value in (("m", m), ("l", l), ("b", b), ("h", h)):
        _check_positive(name, value, "kg" if name == "m" else "m")
    return m * np.diag([1.0, 1.0, 1.0, (b * b + h * h) / 12.0, (h * h + l * l) / 12.0,
                        (l * l + b * b) / 12.0])


def draught(m_hull, m_leg, rho, l, b):
    """Equilibrium draught (m_hull + m_leg) / (rho l b) [m] (third term of eq. 5.2)."""
    _check_positive("m_hull", m_hull, "kg")
    _check_positive("m_leg", m_leg, "kg", allow_zero=True)
    for name, value, unit in (("rho", rho, "kg/m^3"), ("l", l, "m"), ("b", b, "m")):
        _check_positive(name, value, unit)
    return (m_hull + m_leg) / (rho * l * b)


def z_hull(d, h, m_hull, m_leg, rho, l, b):
    """Height of the hull centroid above the seabed [m] at hydrostatic equilibrium (eq. 5.2).

    z_hull = d + h/2 - draught: the keel is ``draught`` below the still-water level
    z = d, the centroid ``h/2`` above the keel.  Raises ValueError if the hull would
    sink (draught >= h) or touch the seabed (draught >= d).
    """
    _check_positive("d", d, "m")
    _check_positive("h", h, "m")
    t = draught(m_hull, m_leg, rho, l, b)
    if t >= h:
        raise ValueError(f"draught = {t:.4g} m >= hull height h = {h} m: the hull sinks "
                         f"(m_hull + m_leg = {m_hull + m_leg:.4g} kg)")
    if t >= d:
        raise ValueError(f"draught = {t:.4g} m >= water depth d = {d} m: allowed draught < d")
    return d + 0.5 * h - t


def mooring_stiffness(m, l, b, t_moor):
    """Horizontal mooring stiffness K_moor [N/m, N m/rad] from the mooring period (eq. 5.3).

    m (2 pi / T_moor)^2 diag(1, 1, 0, 0, 0, (l^2 + b^2)/12): surge, sway and yaw of
    the dry hull oscillate with period ``t_moor`` [s].
    """
    _check_positive("m", m, "kg")
    _check_positive("t_moor", t_moor, "s")
    return m * (2.0 * math.pi / t_moor) ** 2 * np.diag([1.0, 1.0, 0.0, 0.0, 0.0, (l * l + b * b) / 12.0])


# --------------------------------------------------------------------------- mesh


def box_resolution(length, width, draught, panel_size):
    """Panels (n_x, n_y, n_z) of the immersed box: about ``panel_size`` [m] squares,
    n_x and n_y even (two reflection symmetries), at least 2 panels across the draught."""
    _check_positive("panel_size", panel_size, "m")
    n_x = 2 * max(1, math.ceil(length / panel_size / 2.0 - 1e-9))
    n_y = 2 * max(1, math.ceil(width / panel_size / 2.0 - 1e-9))
    n_z = max(2, math.ceil(draught / panel_size - 1e-9))
    return n_x, n_y, n_z


#: Peak memory of one Capytaine 3.0 solve of the box: ``BEM_BYTES_PER_PANEL2 · N² +
#: BEM_MEMORY_BASE`` bytes for N panels.  The dense BEM holds two N × N complex matrices
#: (single- and double-layer influence, 2 × 16 N² B = 32 N² B; the two reflection planes do
#: not lower the peak in Capytaine 3.0, the full matrices are built) plus its LU and
#: workspace.  Fitted to the peak resident memory measured here (2-core machine): +181 MB at
#: 2000 panels (1 m), +651 MB at 4204 (0.7 m) → 36 N² B + 43 MB.
BEM_BYTES_PER_PANEL2 = 36.0
BEM_MEMORY_BASE = 50.0e6
#: Solve time ≈ BEM_SECONDS_2000 · (N/2000)² (Green-function assembly dominates up to 8000
#: panels: 2.6 s, 14.6 s, 40.5 s at 2000, 4204, 8000 panels, one core, docs/hull-bem.md)
BEM_SECONDS_2000 = 2.6
#: fraction of the available memory a solve may take
BEM_MEMORY_FRACTION = 0.8


@dataclass(frozen=True)
class BemEstimate:
    """Size and cost of the BEM of the box before meshing it (`bem_resource_estimate`)."""

    resolution: tuple
    panels: int
    memory_bytes: float
    time_s: float


def bem_resource_estimate(length, width, draught, panel_size) -> BemEstimate:
    """Panels, peak memory and solve time of the box's BEM at ``panel_size`` [m], from the
    mesh counts alone (`box_resolution`: N = n_x n_y + 2 n_z (n_x + n_y), sides and bottom),
    memory ``BEM_BYTES_PER_PANEL2 N² + BEM_MEMORY_BASE`` and time
    ``BEM_SECONDS_2000 (N/2000)²`` (one frequency; each more frequency repeats it)."""
    res = box_resolution(length, width, draught, panel_size)
    n_x, n_y, n_z = res
    n = n_x * n_y + 2 * n_z * (n_x + n_y)
    return BemEstimate(res, int(n), BEM_BYTES_PER_PANEL2 * float(n) ** 2 + BEM_MEMORY_BASE,
                       BEM_SECONDS_2000 * (n / 2000.0) ** 2)


#: lowest K d (K the wave number, d the water depth) at which the BEM is solved in finite
#: depth: Capytaine 3's Delhommeau Green function needs a Prony decomposition of its
#: finite-depth part, which it refuses below K d = 0.1 and fails to find below K d ≈ 0.138
#: (measured with the seeded RNG of `_seed_capytaine_rng`; the solve is then skipped and
#: filled with NaN); 0.15 keeps a margin
BEM_MIN_KD = 0.15
#: Capytaine's mesh-resolution rule: the wavelength must be at least this × the largest
#: panel radius (capytaine.bodies.FloatingBody.minimal_computable_wavelength; it warns
#: otherwise, capytaine.bem.problems_checks)
BEM_WAVELENGTH_PER_PANEL_RADIUS = 8.0


def bem_kd(omega: float, water_depth: float, g: float = 9.81) -> float:
    """K d [-] of the linear wave of ``omega`` [rad/s] in ``water_depth`` [m] (ω² = g K tanh K d)."""
    return float(wave_number(omega, water_depth, g)) * water_depth


def bem_lowest_omega(water_depth: float, g: float = 9.81) -> float:
    """Lowest frequency [rad/s] the finite-depth BEM solves in ``water_depth`` [m]: K d =
    `BEM_MIN_KD`, ω = √(g K tanh K d)."""
    k = BEM_MIN_KD / water_depth
    return math.sqrt(g * k * math.tanh(BEM_MIN_KD))


def bem_shallowest_depth(omega: float, g: float = 9.81) -> float:
    """Smallest water depth [m] in which the BEM solves ``omega`` [rad/s] (K d >= `BEM_MIN_KD`;
    K d grows with d at a fixed ω)."""
    lo, hi = 1e-6, 1.0
    while bem_kd(omega, hi, g) < BEM_MIN_KD:
        lo, hi = hi, 2.0 * hi
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if bem_kd(omega, mid, g) < BEM_MIN_KD else (lo, mid)
    return hi


def box_max_panel_radius(length, width, draught, panel_size) -> float:
    """Largest panel radius [m] (centre to corner, Capytaine's ``faces_radiuses``) of the
    `box_mesh` of the immersed box: half the diagonal of its largest rectangle."""
    n_x, n_y, n_z = box_resolution(length, width, draught, panel_size)
    a, b, c = length / n_x, width / n_y, draught / n_z
    return 0.5 * max(math.hypot(a, b), math.hypot(a, c), math.hypot(b, c))


def bem_cache_dir_problem(cache_dir) -> str | None:
    """Why ``cache_dir`` cannot take the BEM cache files (`_write_cache`), or None: an
    existing folder must be writable, a missing one creatable (its nearest existing parent
    a writable folder).  Checked before a BEM is solved, so that its result is not lost."""
    text = str(cache_dir)
    if not text.strip():
        return "empty: the folder of the cached BEM results is required (e.g. .cache/bem)"
    path = Path(text)  # as `_cache_path` takes it (relative to the working directory)
    probe = path
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        where = "is a file" if probe == path else f"lies under {str(probe)!r}, a file"
        return f"{where}, not a folder: the BEM results are cached there"
    if not os.access(probe, os.W_OK | os.X_OK):
        where = "is not writable" if probe == path else f"cannot be created: {str(probe)!r} is not writable"
        return f"{where}: the BEM results are cached there (a BEM takes minutes); use a writable folder"
    return None


def available_memory() -> float:
    """Memory available to a new allocation [bytes]: ``MemAvailable`` of /proc/meminfo,
    else the physical memory."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def finest_panel_size(length, width, draught, budget_bytes: float, hi: float = 10.0) -> float | None:
    """The smallest panel size [m] (2 significant digits, rounded up) whose BEM fits in
    ``budget_bytes``; None if not even ``hi`` fits."""
    def fits(s):
        return bem_resource_estimate(length, width, draught, s).memory_bytes <= budget_bytes
    if not fits(hi):
        return None
    lo = 1e-3
    if fits(lo):
        return lo
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    digits = 1 - math.floor(math.log10(hi))
    value = math.ceil(hi * 10 ** digits) / 10 ** digits
    while not fits(value):  # rounding may land just on the wrong side of a count step
        value = round(value + 10 ** -digits, digits)
    return value


def box_mesh(length, width, draught, panel_size=DEFAULT_PANEL_SIZE):
    """Capytaine mesh of the wetted surface of a box (sides and bottom, no lid).

    The keel is at z = -draught, the waterline at z = 0, so the mesh is exactly the
    immersed part and panels meet the waterline; xOz and yOz reflection symmetry
    quarter the BEM cost.
    """
    import capytaine as cpt

    res = box_resolution(length, width, draught, panel_size)
    return cpt.mesh_parallelepiped(size=(length, width, draught), center=(0.0, 0.0, -0.5 * draught),
                                   resolution=res, missing_sides={"top"}, reflection_symmetry=True,
                                   name="hull")


@functools.lru_cache(maxsize=64)
def _lid_position(length, width, draught, panel_size, cog_z, g, omega_max, lid):
    """z of the irregular-frequency lid of `box_hydrodynamics` (None: no lid): for ``lid =
    "auto"`` one when omega_max > 0.8 x the body's first irregular frequency, at Capytaine's
    ``lowest_lid_position`` for `LID_FREQUENCY_MARGIN` x omega_max.  Geometry only, so it is
    kept per box (the mesh work is most of a cached model build)."""
    body = _box_body(length, width, draught, panel_size, cog_z)
    use_lid = (omega_max > 0.8 * body.first_irregular_frequency_estimate(g=g)) if lid == "auto" else bool(lid)
    return float(body.mesh.lowest_lid_position(LID_FREQUENCY_MARGIN * omega_max, g=g)) if use_lid else None


def _box_body(length, width, draught, panel_size, cog_z, lid_z=None):
    import capytaine as cpt

    mesh = box_mesh(length, width, draught, panel_size)
    lid = None
    if lid_z is not None:
        lid = mesh.generate_lid(z=lid_z, faces_max_radius=panel_size / math.sqrt(2.0))
    centre = (0.0, 0.0, cog_z - draught)
    # mass=None: Capytaine takes the displaced mass, the equilibrium of the floating system
    return cpt.FloatingBody(mesh=mesh, lid_mesh=lid, dofs=cpt.rigid_body_dofs(rotation_center=centre),
                            center_of_mass=centre, name="hull")


def box_hydrostatic_stiffness(length, width, draught, rho=1025.0, g=9.81, cog_z=None, *, height=None,
                              panel_size=DEFAULT_PANEL_SIZE):
    """Hydrostatic stiffness K_h [N/m, N, N m/rad] of the box about (0, 0, cog_z), no BEM solve.

    ``cog_z`` [m]: centre of gravity = rotation centre above the keel; default the box
    centroid ``height/2`` if ``height`` is given, else ``draught/2``.  Mass = displaced
    mass.  Returns Capytaine's DataArray (influenced_dof, radiating_dof).
    """
    cog = 0.5 * (draught if height is None else height) if cog_z is None else cog_z
    body = _box_body(length, width, draught, panel_size, cog)
    k = body.compute_hydrostatic_stiffness(rho=rho, g=g)
    return k.transpose("influenced_dof", "radiating_dof")


# --------------------------------------------------------------------------- BEM


def _seed_capytaine_rng():
    import capytaine.tools.prony_decomposition as prony

    prony.RNG = np.random.default_rng(PRONY_SEED)


#: Frequencies one BEM worker process solves (one task) before a fresh process replaces it
#: (``max_tasks_per_child = 1``): whatever a solve leaves behind in a process is freed with
#: it, so a sweep's memory stays that of a few frequencies (benchmarks/bem_sweep_memory.md).
#: Each new process costs a few seconds of start-up (imports, Green-function tables).
BEM_FREQUENCIES_PER_WORKER = 8
#: resident memory of a BEM worker process before its solves [bytes] (imports, Green-function
#: tables: 220-240 MB measured here); a worker's peak adds `bem_resource_estimate`'s
BEM_WORKER_MEMORY_BASE = 250.0e6
#: seconds between a worker's checks that its parent still lives (an orphan exits)
_BEM_PARENT_POLL_S = 1.0


def _clear_capytaine_matrix_cache():
    """Drop the influence matrices Capytaine 3.0 keeps after a solve.

    ``NestedBlockCirculantMatrix.to_BlockCirculantMatrix`` (the two reflection planes'
    matrices) is a ``functools.lru_cache`` on the method: one class-wide cache of 128 entries
    that holds each S and K matrix and its conversion, i.e. two of each per frequency, alive
    for good (RSS grew by their size at every frequency of a serial sweep)."""
    from capytaine.tools import block_circulant_matrices as bcm

    convert = getattr(getattr(bcm, "NestedBlockCirculantMatrix", None), "to_BlockCirculantMatrix", None)
    if hasattr(convert, "cache_clear"):
        convert.cache_clear()


def _solve_frequencies(body, omegas, directions, water_depth, rho, g, show_progress=False):
    """Capytaine's datasets, one per frequency of ``omegas`` [rad/s], solved in this process.

    One ``fill_dataset`` per frequency, each after reseeding the Prony RNG, so that a
    frequency's result does not depend on which other frequencies were solved with it or
    in which process (the finite-depth Green function fits draw random numbers); the
    matrices it leaves behind are dropped (`_clear_capytaine_matrix_cache`).
    ``show_progress``: a bar of the frequencies solved, with its ETA, on this process's stderr.
    """
    import capytaine as cpt

    from salacia.io import progress as feedback

    solver = cpt.BEMSolver()
    parts = []
    omegas = np.asarray(omegas, dtype=float)
    bar = feedback.bar(omegas.size, "hull BEM", "frequency", show=show_progress) if omegas.size > 1 else None
    for omega in omegas:
        _seed_capytaine_rng()
        test_matrix = xr.Dataset(coords={
            "omega": [omega],
            "wave_direction": np.asarray(directions, dtype=float),
            "radiating_dof": list(body.dofs),
            "water_depth": [water_depth],
            "rho": [rho],
            "g": [g],
        })
        parts.append(solver.fill_dataset(test_matrix, body, hydrostatics=False, progress_bar=False))
        _clear_capytaine_matrix_cache()
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return parts


def _usable_cpus() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def bem_worker_count(n_frequencies: int, workers: int | None = None, n_panels: int = 0) -> int:
    """Worker processes of a BEM sweep of ``n_frequencies``; 0: solve in this process.

    ``workers``: None (the default) solves in this process: measured on the default hull
    (benchmarks/bem_sweep_memory.md) the Green function's OpenMP threads and the LU's BLAS
    already use both CPUs, so two workers were only 1.13x faster for 2.3x the memory, and
    spawned workers need a script's ``if __name__ == "__main__":`` guard.  An integer asks
    for that many (for machines with more cores than one solve uses); never more than the
    frequencies, nor than fit in
    `BEM_MEMORY_FRACTION` of the available memory with ``n_panels`` (hull and lid; each
    worker `BEM_WORKER_MEMORY_BASE` + ``BEM_BYTES_PER_PANEL2 N² + BEM_MEMORY_BASE``).  1 (or
    one frequency, or a daemonic process such as a Dask worker, which may not start
    processes) solves in this process."""
    import multiprocessing

    if workers is not None and (int(workers) != workers or workers < 1):
        raise ValueError(f"workers = {workers!r}: allowed None or an integer >= 1")
    n = 1 if workers is None else int(workers)
    n = min(n, n_frequencies)
    if n_panels:
        per_worker = BEM_WORKER_MEMORY_BASE + BEM_BYTES_PER_PANEL2 * float(n_panels) ** 2 + BEM_MEMORY_BASE
        n = min(n, int(BEM_MEMORY_FRACTION * available_memory() // per_worker))
    if n <= 1 or multiprocessing.current_process().daemon:
        return 0
    return n


def _frequency_blocks(n_frequencies: int, n_workers: int) -> list:
    """Index arrays of the frequencies of each worker task: contiguous, at most
    `BEM_FREQUENCIES_PER_WORKER` long, of sizes within one, and (as far as there are
    frequencies) a multiple of ``n_workers`` of them, so that the workers finish together."""
    rounds = math.ceil(n_frequencies / (n_workers * BEM_FREQUENCIES_PER_WORKER))
    n_blocks = min(n_frequencies, n_workers * rounds)
    return np.array_split(np.arange(n_frequencies), n_blocks)


def _watch_parent(parent_pid):
    while os.getppid() == parent_pid:
        time.sleep(_BEM_PARENT_POLL_S)
    os._exit(1)  # orphaned (the parent exited at once, e.g. a second Ctrl-C): stop solving


def _init_bem_worker(parent_pid, n_omp_threads):
    """Start of a BEM worker process: the parent alone handles Ctrl-C (it terminates the
    workers, `salacia.io.interrupts`); an orphan exits.  Unless the caller chose the threads,
    the Green function's OpenMP threads share the CPUs with the other workers (each matrix
    entry is computed alone: its bits do not depend on them), while the LU's OpenBLAS keeps
    the parent's default of one thread per CPU (its blocking, and so the last bits, depend on
    the thread count; OpenBLAS would otherwise follow OMP_NUM_THREADS)."""
    import signal
    import sys
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    threads_set = any(name in os.environ for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                       "GOTO_NUM_THREADS"))
    if not threads_set and "capytaine" not in sys.modules:  # read when the libraries load
        os.environ["OPENBLAS_NUM_THREADS"] = str(_usable_cpus())
        os.environ["OMP_NUM_THREADS"] = str(n_omp_threads)


def _stop_workers(pool):
    """Terminate ``pool``'s processes now (SIGTERM, SIGKILL after 5 s) and shut it down.

    The pool then finds its processes dead: it fails the pending futures and terminates
    a replacement it may have started meanwhile (concurrent.futures' broken-pool path);
    ``shutdown(wait=True)`` waits for that, a ``wait=False`` would race with it."""
    if hasattr(pool, "terminate_workers"):  # Python >= 3.14
        pool.terminate_workers()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())  # no public API before 3.14
    for p in processes:
        p.terminate()
    for p in processes:
        p.join(timeout=5.0)
        if p.is_alive():
            p.kill()
            p.join()
    pool.shutdown(wait=True, cancel_futures=True)


def _solve_in_workers(body, omegas, directions, water_depth, rho, g, n_workers, show_progress=False):
    """`_solve_frequencies` over blocks of ``omegas`` in ``n_workers`` spawned processes,
    each replaced after one block (`BEM_FREQUENCIES_PER_WORKER`); the datasets in the order
    of ``omegas``, or None when no process could be started.

    A block's exception is re-raised here with the frequencies it solved noted; a worker that
    dies (killed, e.g. out of memory, or crashed) raises RuntimeError.  Any exception here,
    Ctrl-C's `Interrupted`/KeyboardInterrupt included (both BaseExceptions: the wait below
    lets them through), terminates the workers first."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    blocks = _frequency_blocks(len(omegas), n_workers)
    n_threads = max(1, _usable_cpus() // n_workers)
    pool = ProcessPoolExecutor(n_workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_bem_worker, initargs=(os.getpid(), n_threads),
                               max_tasks_per_child=1)
    try:
        try:
            # one worker shows its own bar (its stderr is ours); several would draw over each other
            futures = [pool.submit(_solve_frequencies, body, omegas[b], directions, water_depth, rho, g,
                                   show_progress and len(blocks) == 1) for b in blocks]
        except OSError as exc:  # no process could start (limits, memory): the caller solves here
            LOG.warning("BEM worker processes unavailable (%s: %s); solving in this process",
                        type(exc).__name__, exc)
            _stop_workers(pool)
            return None
        done = _wait_for_blocks(futures, [len(b) for b in blocks], show_progress and len(blocks) > 1)
        for block, future in zip(blocks, futures):
            exc = future.exception() if future in done else None
            if exc is None:
                continue
            at = f"omega = {np.round(omegas[block], 6).tolist()} rad/s"
            if isinstance(exc, BrokenProcessPool):
                raise RuntimeError(f"a BEM worker process ended abruptly while solving {at}: killed "
                                   "(out of memory?), crashed, or it could not start (a script that "
                                   "starts the BEM needs an `if __name__ == '__main__':` guard, the "
                                   "rule of multiprocessing's spawn; its error is printed above); "
                                   "workers=1 solves in this process") from exc
            exc.add_note(f"in a BEM worker process solving {at}")
            raise exc
        parts = [ds for future in futures for ds in future.result()]
    except BaseException:
        _stop_workers(pool)
        raise
    pool.shutdown(wait=True)
    return parts


def _wait_for_blocks(futures, block_sizes, show_progress):
    """Wait for every block's future, or the first to fail; with ``show_progress`` a bar of
    the frequencies of the finished blocks (one worker's own bar covers a single block).
    Returns the finished futures."""
    from concurrent.futures import FIRST_COMPLETED, FIRST_EXCEPTION, wait

    from salacia.io import progress as feedback

    if not show_progress:
        return wait(futures, return_when=FIRST_EXCEPTION)[0]
    bar = feedback.bar(sum(block_sizes), "hull BEM", "frequency", show=True)
    size = dict(zip(futures, block_sizes))
    done, pending = set(), set(futures)
    try:
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            done |= finished
            bar.update(sum(size[f] for f in finished))
            if any(f.exception() is not None for f in finished):
                break
    finally:
        bar.close()
    return done


def _solve_bem(body, omegas, directions, water_depth, rho, g, *, workers=None, show_progress=False):
    """Capytaine radiation + diffraction at ``omegas`` [rad/s] and ``directions`` [rad].

    A sweep is solved in this process, or with ``workers`` > 1 in worker processes
    (`bem_worker_count`, as memory allows; blocks of `BEM_FREQUENCIES_PER_WORKER`
    frequencies, a fresh process per block); the results are the same
    (`_solve_frequencies`: per-frequency solver state and RNG seed).  Module-level so tests
    can count calls (cache tests).  Returns Capytaine's dataset.

    With the default ``workers`` (None) and a raising `salacia.io.interrupts.SignalGuard`
    installed (solver.py, `salacia.runner.run_simulation` while the model is built), the
    sweep runs in one worker process instead: one influence matrix holds this process's
    interpreter for its whole computation (≈ 40 s at 0.6 m panels on the default hull),
    during which no signal handler can run, whereas the parent's wait for a worker stops
    at once and terminates it.  Should that worker fail to start or die, the sweep is
    solved here (a signal then waits for the current matrix).
    """
    import multiprocessing

    from salacia.io.interrupts import raising_guard_installed

    omegas = np.asarray(omegas, dtype=float)
    t0 = time.perf_counter()
    lid = getattr(body, "lid_mesh", None)
    n_workers = bem_worker_count(omegas.size, workers, body.mesh.nb_faces + (0 if lid is None else lid.nb_faces))
    isolated = (workers is None and n_workers == 0 and raising_guard_installed()
                and not multiprocessing.current_process().daemon)  # a daemon may not start processes
    if isolated:
        n_workers = 1
    parts = None
    if n_workers:
        try:
            parts = _solve_in_workers(body, omegas, directions, water_depth, rho, g, n_workers, show_progress)
        except RuntimeError as exc:
            from concurrent.futures.process import BrokenProcessPool

            if not (isolated and isinstance(exc.__cause__, BrokenProcessPool)):  # not an abrupt end
                raise
            LOG.warning("BEM worker process failed (%s); solving in this process", exc)
    if parts is None:
        n_workers = 0
        parts = _solve_frequencies(body, omegas, directions, water_depth, rho, g, show_progress)
    ds = parts[0] if len(parts) == 1 else xr.concat(parts, dim="omega", data_vars="different",
                                                     coords="different", compat="equals")
    LOG.info("Capytaine BEM: %d panels, %d frequencies, %d headings in %.1f s (%s)",
             body.mesh.nb_faces, len(omegas), len(directions), time.perf_counter() - t0,
             f"{n_workers} worker process{'es' if n_workers > 1 else ''}" if n_workers else "in this process")
    return ds


def _data_checksum(ds):
    h = hashlib.sha256()
    for name in _BEM_VARIABLES + ("omega", "wave_direction"):
        values = ds[name].values
        values = values.astype(complex if np.iscomplexobj(values) else float)
        h.update(name.encode())
        h.update(np.ascontiguousarray(values).tobytes())
    h.update(",".join(ds["influenced_dof"].values.astype(str)).encode())
    h.update(",".join(ds["radiating_dof"].values.astype(str)).encode())
    return h.hexdigest()


def _json_float(x):
    return "inf" if math.isinf(x) else float(x)


def _cache_inputs(length, width, draught, water_depth, omegas, directions, rho, g, resolution, cog_z, lid_z):
    import capytaine as cpt

    return {
        "format": CACHE_FORMAT,
        "capytaine": cpt.__version__,
        "solver": "BEMSolver() defaults: Delhommeau, indirect, lu_decomposition",
        "prony_seed": PRONY_SEED,
        "length": float(length), "width": float(width), "draught": float(draught),
        "water_depth": _json_float(water_depth), "rho": float(rho), "g": float(g),
        "omega": [float(w) for w in omegas], "wave_direction": [float(b) for b in directions],
        "resolution": [int(n) for n in resolution], "cog_z": float(cog_z),
        "lid_z": None if lid_z is None else float(lid_z),
    }


def _cache_path(cache_dir, key):
    return Path(cache_dir) / f"box_{key[:24]}.nc"


def _load_cached(path, inputs, key):
    """The cached dataset if it is intact and made from ``inputs``; else None (logged)."""
    from capytaine.io.xarray import merge_complex_values

    if not path.is_file():
        return None
    try:
        with xr.open_dataset(path, engine="netcdf4") as raw:
            ds = merge_complex_values(raw.load())
        problem = None
        if ds.attrs.get("salacia_cache_key") != key:
            problem = "cache key differs"
        elif json.loads(ds.attrs.get("salacia_inputs", "null")) != inputs:
            problem = "inputs differ"
        elif any(name not in ds for name in _BEM_VARIABLES):
            problem = "variables missing"
        elif ds.attrs.get("salacia_data_sha256") != _data_checksum(ds):
            problem = "data checksum differs (file modified)"
        elif not all(np.all(np.isfinite(ds[name].values)) for name in _BEM_VARIABLES):
            problem = "non-finite values"
    except Exception as exc:  # unreadable, truncated or foreign file: recompute, never use
        problem = f"unreadable ({type(exc).__name__}: {exc})"
    if problem:
        LOG.warning("BEM cache file %s rejected (%s); recomputing", path, problem)
        return None
    LOG.info("BEM results loaded from cache %s", path)
    return ds


def _write_cache(path, ds):
    """Atomic write: temporary file in the same folder, then os.replace (docs/theory/hull.md)."""
    from capytaine.io.xarray import separate_complex_values

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.stem + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        separate_complex_values(ds).to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _clean_dataset(cds, k_h, inputs, key, wall_time):
    """Salacia's dataset from Capytaine's: fixed variables, dims and units."""
    dofs = list(DOF_NAMES)
    sel = dict(influenced_dof=dofs, radiating_dof=dofs)
    coords = {"omega": cds["omega"].values, "wave_direction": cds["wave_direction"].values,
              "influenced_dof": dofs, "radiating_dof": dofs}
    mat = ("omega", "influenced_dof", "radiating_dof")
    exc = ("omega", "wave_direction", "influenced_dof")
    ds = xr.Dataset(
        {
            "added_mass": (mat, cds["added_mass"].sel(**sel).transpose(*mat).values),
            "radiation_damping": (mat, cds["radiation_damping"].sel(**sel).transpose(*mat).values),
            "hydrostatic_stiffness": (("influenced_dof", "radiating_dof"),
                                      k_h.sel(**sel).transpose("influenced_dof", "radiating_dof").values),
            "excitation_force": (exc, (cds["Froude_Krylov_force"] + cds["diffraction_force"])
                                 .sel(influenced_dof=dofs).transpose(*exc).values),
            "Froude_Krylov_force": (exc, cds["Froude_Krylov_force"].sel(influenced_dof=dofs).transpose(*exc).values),
            "diffraction_force": (exc, cds["diffraction_force"].sel(influenced_dof=dofs).transpose(*exc).values),
        },
        coords=coords,
    )
    units = {"added_mass": "kg, kg m, kg m^2", "radiation_damping": "N s/m, N s, N m s",
             "hydrostatic_stiffness": "N/m, N, N m/rad",
             "excitation_force": "N/m, N m/m (per metre of wave amplitude)",
             "Froude_Krylov_force": "N/m, N m/m", "diffraction_force": "N/m, N m/m"}
    for name, unit in units.items():
        ds[name].attrs.update(units=unit, long_name=name.replace("_", " "))
    ds["omega"].attrs.update(units="rad/s", long_name="wave angular frequency")
    ds["wave_direction"].attrs.update(units="rad", long_name="wave propagation direction from +x towards +y")
    ds.attrs.update(
        convention=("Capytaine: x(t) = Re(X exp(-i w t)); incident eta = Re(exp(i(K(x cos b + y sin b) - w t))); "
                    "matrices [influenced_dof, radiating_dof]; Salacia's f_hat = -i conj(X) (salacia.hull.model)"),
        reference_point="rotation centre = centre of gravity = (0, 0, cog_z - draught) in Capytaine's frame "
                        "(z = 0 still-water level)",
        mass="displaced mass (equilibrium)",
        salacia_inputs=json.dumps(inputs, sort_keys=True),
        salacia_cache_key=key,
        bem_wall_time_s=float(wall_time),
    )
    ds.attrs["salacia_data_sha256"] = _data_checksum(ds)
    return ds


def box_hydrodynamics(length, width, draught, water_depth, omega, heading_deg, rho=1025.0, g=9.81,
                      panel_size=None, cog_z=None, *, height=None, lid="auto", cache_dir=None, workers=None):
    """Added mass, radiation damping, hydrostatics and wave excitation of a box barge.

    Parameters
    ----------
    length, width : float
        Box length (x) and width (y) [m].
    draught : float
        Immersion of the keel below the still-water level [m].
    water_depth : float
        d [m] (``math.inf``: deep water).
    omega : float or 1-D array
        Wave angular frequency [rad/s]; an array gives a frequency sweep.
    heading_deg : float or 1-D array
        Wave propagation direction [deg] from +x towards +y (psi_h).
    rho, g : float
        Water density [kg/m^3], gravity [m/s^2].
    panel_size : float, optional
        Target panel edge [m] (default 1.0 m, docs/hull-bem.md).
    cog_z : float, optional
        Centre of gravity = rotation centre above the keel [m].  Default: the box
        centroid ``height/2`` if ``height`` is given, else ``draught/2``.
    height : float, optional
        Box height [m], only for the default ``cog_z``.
    lid : "auto", bool
        Lid for irregular frequencies: "auto" adds one at Capytaine's
        ``lowest_lid_position`` for `LID_FREQUENCY_MARGIN` x max(omega) when max(omega)
        > 0.8 x the first irregular frequency.
    cache_dir : str or os.PathLike, optional
        Folder of cached results (netCDF); None: no cache.
    workers : int, optional
        Processes that solve a sweep's frequencies (`bem_worker_count`): default (None) or
        1 solves in this process; more, each replaced after `BEM_FREQUENCIES_PER_WORKER`
        frequencies (bounded memory).  The results are the same either way (to the last bits of the LU, which follow
        OpenBLAS's thread count in each process).

    Returns
    -------
    xarray.Dataset
        ``added_mass``, ``radiation_damping`` (omega, influenced_dof, radiating_dof),
        ``hydrostatic_stiffness`` (influenced_dof, radiating_dof), complex
        ``excitation_force``, ``Froude_Krylov_force``, ``diffraction_force``
        (omega, wave_direction, influenced_dof), per metre of wave amplitude, in
        Capytaine's convention.  Scalar ``omega``/``heading_deg`` drop their dim.
    """
    for name, value, unit in (("length", length, "m"), ("width", width, "m"), ("draught", draught, "m"),
                              ("rho", rho, "kg/m^3"), ("g", g, "m/s^2")):
        _check_positive(name, value, unit)
    if not (water_depth > draught):
        raise ValueError(f"water_depth = {water_depth!r} m: allowed (draught = {draught:g} m, inf]")
    omegas = np.atleast_1d(np.asarray(omega, dtype=float))
    if omegas.ndim != 1 or not np.all(np.isfinite(omegas)) or np.any(omegas <= 0.0):
        raise ValueError(f"omega = {omega!r} rad/s: allowed finite values in (0, inf)")
    headings = np.atleast_1d(np.asarray(heading_deg, dtype=float))
    if headings.ndim != 1 or not np.all(np.isfinite(headings)):
        raise ValueError(f"heading_deg = {heading_deg!r} deg: allowed finite values")
    panel = DEFAULT_PANEL_SIZE if panel_size is None else float(panel_size)
    if not (0.0 < panel <= min(length, width)):
        raise ValueError(f"panel_size = {panel_size!r} m: allowed (0, {min(length, width):g}]")
    if cog_z is None:
        cog_z = 0.5 * (draught if height is None else height)
    if not math.isfinite(cog_z):
        raise ValueError(f"cog_z = {cog_z!r} m: must be finite")
    directions = np.radians(headings)

    lid_z = _lid_position(float(length), float(width), float(draught), panel, float(cog_z), float(g),
                          float(omegas.max()), lid)
    resolution = box_resolution(length, width, draught, panel)
    inputs = _cache_inputs(length, width, draught, water_depth, omegas, directions, rho, g,
                           resolution, cog_z, lid_z)
    key = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()
    ds = None
    if cache_dir is not None:
        path = _cache_path(cache_dir, key)
        ds = _load_cached(path, inputs, key)
    if ds is None:
        body = _box_body(length, width, draught, panel, cog_z, lid_z)
        t0 = time.perf_counter()
        from salacia.io import progress as feedback

        n_w = len(omegas)
        feedback.note(f"hull BEM: {n_w} frequenc{'y' if n_w == 1 else 'ies'} on {body.mesh.nb_faces} panels at "
                      f"draught {draught:.2f} m, the first run of this hull"
                      + (f"; cached in {cache_dir} for the next runs" if cache_dir is not None else " (no cache folder)"))
        cds = _solve_bem(body, omegas, directions, water_depth, rho, g, workers=workers,
                         show_progress=feedback.enabled())
        k_h = body.compute_hydrostatic_stiffness(rho=rho, g=g)
        ds = _clean_dataset(cds, k_h, inputs, key, time.perf_counter() - t0)
        # Capytaine logs and skips problems it cannot solve (e.g. Delhommeau's finite-depth
        # Green function below K d ~ 0.15) and fills NaN: refuse them, never cache them.
        finite = np.ones(len(omegas), dtype=bool)
        for name in _BEM_VARIABLES:
            if name != "hydrostatic_stiffness":  # every other variable has omega first
                finite &= np.isfinite(ds[name].values.reshape(len(omegas), -1)).all(axis=1)
        if not finite.all() or not np.isfinite(ds["hydrostatic_stiffness"].values).all():
            raise ValueError(f"Capytaine returned non-finite results at omega = {omegas[~finite].tolist()} rad/s "
                             f"(water_depth = {water_depth:g} m): outside the range of its Green function "
                             "(finite depth needs K d above ~0.15); raise omega or use deeper water")
        if cache_dir is not None:
            _write_cache(path, ds)
    if np.ndim(omega) == 0:
        ds = ds.isel(omega=0)
    if np.ndim(heading_deg) == 0:
        ds = ds.isel(wave_direction=0)
    return ds


def box_added_mass_infinity(length, width, draught, water_depth, rho=1025.0, g=9.81, panel_size=None,
                            cog_z=None, *, height=None, cache_dir=None):
    """Infinite-frequency added mass A_inf (6, 6) [kg, kg m, kg m^2] of the box (Cummins 1962).

    Capytaine 3 solves the radiation problems at ``omega = inf`` (the free-surface
    condition phi = 0), in finite depth too; no lid is needed there (no irregular
    frequencies at omega = inf).  Same body, rotation centre and cache folder as
    `box_hydrodynamics`; cached as a small JSON file with its inputs and a checksum.
    """
    import capytaine as cpt

    for name, value, unit in (("length", length, "m"), ("width", width, "m"), ("draught", draught, "m")):
        _check_positive(name, value, unit)
    panel = DEFAULT_PANEL_SIZE if panel_size is None else float(panel_size)
    if cog_z is None:
        cog_z = 0.5 * (draught if height is None else height)
    resolution = box_resolution(length, width, draught, panel)
    inputs = _cache_inputs(length, width, draught, water_depth, [math.inf], [], rho, g, resolution, cog_z, None)
    inputs["problem"] = "radiation at omega = inf"
    key = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()
    path = None if cache_dir is None else Path(cache_dir) / f"box_ainf_{key[:24]}.json"
    if path is not None and path.is_file():
        try:
            stored = json.loads(path.read_text())
            values = np.array(stored["added_mass_inf"], dtype=float)
            ok = (stored.get("key") == key and values.shape == (6, 6) and np.all(np.isfinite(values))
                  and stored.get("sha256") == hashlib.sha256(values.tobytes()).hexdigest())
        except (OSError, ValueError, KeyError, TypeError):
            ok = False
        if ok:
            return values
        LOG.warning("A_inf cache file %s rejected; recomputing", path)
    body = _box_body(length, width, draught, panel, cog_z)
    t0 = time.perf_counter()
    from salacia.io import progress as feedback

    feedback.note(f"hull BEM: infinite-frequency added mass on {body.mesh.nb_faces} panels at draught "
                  f"{draught:.2f} m, the first run of this hull"
                  + (f"; cached in {cache_dir}" if cache_dir is not None else ""))
    problems = [cpt.RadiationProblem(body=body, omega=np.inf, radiating_dof=dof, water_depth=water_depth,
                                     rho=rho, g=g) for dof in body.dofs]
    cpt_log = logging.getLogger("capytaine")
    level = cpt_log.level
    cpt_log.setLevel(logging.ERROR)  # its "deep finite water depth" advice: omega = inf is always "deep"
    _seed_capytaine_rng()  # the finite-depth Green function's Prony fit draws random numbers
    try:
        ds = cpt.assemble_dataset(cpt.BEMSolver().solve_all(problems, progress_bar=False))
    finally:
        cpt_log.setLevel(level)
        _clear_capytaine_matrix_cache()
    dofs = list(DOF_NAMES)
    values = np.ascontiguousarray(ds["added_mass"].sel(influenced_dof=dofs, radiating_dof=dofs)
                                  .squeeze().transpose("influenced_dof", "radiating_dof").values, dtype=float)
    LOG.info("Capytaine A_inf: %d panels in %.1f s", body.mesh.nb_faces, time.perf_counter() - t0)
    if not np.all(np.isfinite(values)):
        raise ValueError("Capytaine returned a non-finite infinite-frequency added mass")
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.stem + ".", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "w") as f:
            json.dump({"inputs": inputs, "key": key, "added_mass_inf": values.tolist(),
                       "sha256": hashlib.sha256(values.tobytes()).hexdigest()}, f)
        os.replace(tmp, path)
    return values


def box_frequency_sweep(length, width, draught, water_depth, omegas, heading_deg, rho=1025.0, g=9.81,
                        panel_size=None, cog_z=None, *, height=None, lid="auto", cache_dir=None, workers=None):
    """`box_hydrodynamics` over a 1-D array of frequencies (thesis Figures C.6-C.8).

    A lid is added automatically when the sweep reaches the irregular frequencies;
    ``workers`` as `box_hydrodynamics`.
    """
    omegas = np.asarray(omegas, dtype=float)
    if omegas.ndim != 1 or omegas.size < 2:
        raise ValueError(f"omegas = {omegas!r}: expected a 1-D array of at least 2 frequencies [rad/s]")
    return box_hydrodynamics(length, width, draught, water_depth, omegas, heading_deg, rho, g, panel_size,
                             cog_z, height=height, lid=lid, cache_dir=cache_dir, workers=workers)


def thesis_excitation(x_capytaine):
    """Salacia/thesis excitation f_hat = -i conj(X) from Capytaine's X (module docstring).

    Then f_h(t) = Re(f_hat H/2 e^{i(w t + alpha_h)}) for the wave of `salacia.sea.waves`.
    """
    return -1j * np.conj(x_capytaine)


def haskind_damping(excitation, wave_direction, omega, water_depth, rho=1025.0, g=9.81):
    """Radiation damping B_jj [N s/m ...] from the far-field energy (Haskind) relation.

    B_jj = K / (8 pi rho g C_g) * integral over 0..2 pi of |X_j(beta)|^2 d beta
    (Newman 1977, Marine Hydrodynamics §6.18; finite depth through K and C_g).

    ``excitation`` (n_directions, 6) at equally spaced ``wave_direction`` [rad] that
    cover a full period of the integrand: either the whole circle [0, 2 pi), or, for a
    body with the box's two symmetry planes (|X(b)| = |X(-b)| = |X(pi - b)|),
    the quarter [0, pi/2] including both ends.  Trapezoidal rule (spectral for
    periodic integrands).
    """
    x2 = np.abs(np.asarray(excitation)) ** 2
    beta = np.asarray(wave_direction, dtype=float)
    step = np.diff(beta)
    if not np.allclose(step, step[0]):
        raise ValueError("wave_direction must be equally spaced")
    if np.isclose(beta[0], 0.0) and np.isclose(beta[-1], 0.5 * math.pi):
        integral = 4.0 * np.trapezoid(x2, beta, axis=0)
    elif np.isclose(beta[0], 0.0) and np.isclose(beta[-1] + step[0], 2.0 * math.pi):
        integral = step[0] * x2.sum(axis=0)
    else:
        raise ValueError("wave_direction must cover [0, 2 pi) or, for a doubly symmetric body, [0, pi/2]")
    k = wave_number(omega, water_depth, g) if math.isfinite(water_depth) else omega * omega / g
    c_g = group_velocity(omega, water_depth, g) if math.isfinite(water_depth) else 0.5 * g / omega
    return k / (8.0 * math.pi * rho * g * c_g) * integral


# --------------------------------------------------------------------------- equation of motion


def hull_excitation_kernel(t, f_re, f_im, amplitude, omega, alpha, ramp_time):
    """Wave excitation f_h(t) [N, N m], shape (n_t, 6), for times ``t`` (n_t,) [s]::

        f_h(t) = r(t) sum_n Re(f_hat_n a_n e^{i(w_n t + alpha_n)})
               = r sum_n a_n (f_re_n cos(w_n t + alpha_n) - f_im_n sin(w_n t + alpha_n)),

    one regular wave (``f_re``/``f_im`` (6,), scalars ``amplitude`` a = H/2 [m], ``omega``,
    ``alpha``) or n wave components (``f_re``/``f_im`` (n, 6) [N/m], ``amplitude``,
    ``omega`` [rad/s], ``alpha`` [rad] (n,)); r(t) = (1 - cos(pi t / T_r))/2 for t < T_r,
    else 1 (optional ramp, 0 = off).
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    f_re, f_im = np.atleast_2d(f_re), np.atleast_2d(f_im)
    a, w, al = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (amplitude, omega, alpha))
    phase = np.multiply.outer(t, w) + al
    tc = np.maximum(t, 0.0)
    ramp = np.where(tc < ramp_time, 0.5 * (1.0 - np.cos(math.pi * tc / max(ramp_time, 1e-300))), 1.0)
    c = (a * ramp[:, None]) * np.cos(phase)
    s = (a * ramp[:, None]) * np.sin(phase)
    return c @ f_re - s @ f_im


@_jitable
def hull_excitation_at(t, f_re, f_im, amplitude, omega, alpha, ramp_time):
    """`hull_excitation_kernel` at one time ``t`` [s] (float) for n components
    (``f_re``/``f_im`` (n, 6), ``amplitude``/``omega``/``alpha`` (n,)): array (6,) [N, N m].

    One draught set of `hull_excitation_sets_at` (which the compiled right-hand side calls);
    one regular wave is n = 1."""
    n = amplitude.shape[0]
    f, _ = hull_excitation_sets_at(t, np.ascontiguousarray(f_re).reshape((1, n, 6)),
                                   np.ascontiguousarray(f_im).reshape((1, n, 6)), amplitude, omega, alpha,
                                   ramp_time)
    return f[0]


#: The excitation's cubic Hermite pieces (`excitation_window`) span at most this phase of the
#: fastest component, ω_max h [rad]: the interpolation error is below (ω_max h)⁴/384 ≈ 3e-11
#: of the force's amplitude (the cubic Hermite remainder h⁴ max|f⁽⁴⁾|/384 with |f⁽⁴⁾| ≤ ω⁴ |f|).
EXCITATION_PIECE_PHASE = 0.01


@_jitable
def hull_excitation_sets_at(t, f_re_sets, f_im_sets, amplitude, omega, alpha, ramp_time):
    """`hull_excitation_at` for every draught set at once, with its time derivative:
    ``(f, df)`` (n_d, 6) [N, N m] and [N/s, N m/s] at time ``t`` [s] for ``f_re_sets``/
    ``f_im_sets`` (n_d, n, 6) [N/m].  One cos and sin per component serve every set;
    df/dt = r' Σ a (f_re cos − f_im sin) − r Σ a ω (f_re sin + f_im cos)."""
    n_d = f_re_sets.shape[0]
    ramp, d_ramp = 1.0, 0.0
    tc = max(t, 0.0)
    if tc < ramp_time:
        ramp = 0.5 * (1.0 - math.cos(math.pi * tc / ramp_time))
        if t > 0.0:
            d_ramp = 0.5 * math.pi / ramp_time * math.sin(math.pi * tc / ramp_time)
    f = np.zeros((n_d, 6))
    df = np.zeros((n_d, 6))
    for n in range(amplitude.shape[0]):
        phase = omega[n] * t + alpha[n]
        c, s = math.cos(phase), math.sin(phase)
        a, aw = amplitude[n], amplitude[n] * omega[n]
        for d in range(n_d):
            for j in range(6):
                re, im = f_re_sets[d, n, j], f_im_sets[d, n, j]
                g = a * (re * c - im * s)
                f[d, j] += ramp * g
                df[d, j] += d_ramp * g - ramp * aw * (re * s + im * c)
    return f, df


@_jitable
def excitation_window(t0, t1, f_re_sets, f_im_sets, amplitude, omega, alpha, ramp_time, max_piece):
    """Knots of a piecewise cubic Hermite interpolant of every set's excitation over
    [``t0``, ``t1``] [s] (`excitation_at_knots` evaluates it): ``(t_knots (m + 1,),
    f (m + 1, n_d, 6), df (m + 1, n_d, 6))``, the exact values and derivatives
    (`hull_excitation_sets_at`) at m equal pieces no longer than ``max_piece`` [s] nor
    `EXCITATION_PIECE_PHASE` / ω_max.  An integrator step inside the window then costs a
    cubic per set instead of a sum over the wave components."""
    piece = max_piece
    for n in range(omega.shape[0]):
        if omega[n] * piece > EXCITATION_PIECE_PHASE:
            piece = EXCITATION_PIECE_PHASE / omega[n]
    m = max(1, int(math.ceil((t1 - t0) / piece - 1e-9)))
    t_knots = np.empty(m + 1)
    f = np.empty((m + 1, f_re_sets.shape[0], 6))
    df = np.empty_like(f)
    for i in range(m + 1):
        t_knots[i] = t1 if i == m else t0 + (t1 - t0) * i / m
        f_i, df_i = hull_excitation_sets_at(t_knots[i], f_re_sets, f_im_sets, amplitude, omega, alpha, ramp_time)
        f[i] = f_i
        df[i] = df_i
    return t_knots, f, df


@_jitable
def excitation_at_knots(t, t_knots, f, df, out):
    """Every set's excitation at ``t`` [s] from the knots of `excitation_window` (cubic
    Hermite; ``t`` outside the knots is clipped to them), written into ``out`` (n_d, 6) and
    returned (no allocation per integrator stage)."""
    m = t_knots.shape[0] - 1
    i = 0
    while i < m - 1 and t > t_knots[i + 1]:
        i += 1
    h = t_knots[i + 1] - t_knots[i]
    s = min(max((t - t_knots[i]) / h, 0.0), 1.0)
    h00 = (1.0 + 2.0 * s) * (1.0 - s) ** 2
    h10 = s * (1.0 - s) ** 2 * h
    h01 = s * s * (3.0 - 2.0 * s)
    h11 = s * s * (s - 1.0) * h
    for d in range(f.shape[1]):
        for j in range(6):
            out[d, j] = h00 * f[i, d, j] + h10 * df[i, d, j] + h01 * f[i + 1, d, j] + h11 * df[i + 1, d, j]
    return out


@_jitable
def hull_acceleration_kernel(q, v, f, m_inv, c, k):
    """Hull acceleration (6,) from (M_s + M_h) a + C_h v + (K_h + K_moor) q = f (eq. 3.12).

    `salacia.plant.mechanics_rhs` calls it (compiled) with the symmetrised matrices.

    ``q``, ``v`` (6,) displacement and velocity; ``f`` (6,) all external forces
    (excitation, interface); ``m_inv`` inverse of M_s + M_h; ``c`` C_h; ``k`` K_h + K_moor.
    """
    return m_inv @ (f - c @ v - k @ q)


@_jitable
def draught_interval(d, draughts):
    """``(k, w)``: the draught ``d`` [m] lies between ``draughts[k]`` and ``draughts[k + 1]``
    (ascending, (n_d,)) with weight ``w`` of set k + 1 (linear interpolation); clipped to
    the sets' range; one set: (0, 0.0)."""
    n = draughts.shape[0]
    if n == 1 or d <= draughts[0]:
        return 0, 0.0
    if d >= draughts[n - 1]:
        return n - 2, 1.0
    k = 0
    while draughts[k + 1] < d:
        k += 1
    return k, (d - draughts[k]) / (draughts[k + 1] - draughts[k])


@_jitable
def radiation_memory_force(x, rad_ct, rad_start, k, w):
    """mu (6,) = (1 - w) c_k x_k + w c_(k+1) x_(k+1): the memory force of the draught sets k
    and k + 1 (`draught_interval`), x the stacked states, ``rad_ct`` (n_r, 6) = c^T,
    ``rad_start`` (n_d + 1,) each set's first state.  Every set's states run (their
    memory of the velocity is kept); only the two sets around the draught act."""
    mu = np.zeros(6)
    n_sets = rad_start.shape[0] - 1
    for side in range(2):
        s = k + side
        weight = w if side else 1.0 - w
        if s < n_sets and weight != 0.0 and rad_start[s + 1] > rad_start[s]:
            s0, s1 = rad_start[s], rad_start[s + 1]
            mu += weight * (x[s0:s1] @ rad_ct[s0:s1])
    return mu


@_jitable
def interpolated_inertia(m_s, a_inf, k, w):
    """M_s + (1 - w) A_inf,k + w A_inf,k+1 (6, 6): the Cummins inertia at the current draught."""
    if w == 0.0:
        return m_s + a_inf[k]
    return m_s + (1.0 - w) * a_inf[k] + w * a_inf[k + 1]


def _readonly(a, dtype=float):
    a = np.array(a, dtype=dtype)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class ExcitationTable:
    """BEM wave excitation on a frequency x heading grid, for the components of an
    irregular sea (Salacia's +i w t convention, module docstring).

    ``omega`` (n_w,) [rad/s], ``heading`` (n_h,) [rad] increasing, ``f_hat`` (n_w, n_h, 6)
    complex [N/m, N m/m] per metre of wave amplitude.
    """

    omega: np.ndarray
    heading: np.ndarray
    f_hat: np.ndarray

    def at(self, omega, heading) -> np.ndarray:
        """f_hat (n, 6) at component frequencies ``omega`` (n,) [rad/s] and directions
        ``heading`` (n,) [rad]: linear in omega, then in heading, on the real and imaginary
        parts; zero above the grid (waves shorter than the BEM resolves, docs/hull-bem.md:
        < 15 m at the default 2 rad/s, which hardly move a 60 m barge).  Raises ValueError
        below the grid or outside its headings (the config checks keep runs inside)."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        psi = np.atleast_1d(np.asarray(heading, dtype=float))
        lo, hi = self.omega[0], self.omega[-1]
        if np.any(w < lo - 1e-12):
            raise ValueError(f"wave components from {w.min():.4g} rad/s below the hull's BEM grid "
                             f"{lo:.4g}-{hi:.4g} rad/s ([hull] radiationOmegaMin)")
        tol = 1e-9
        if np.any(psi < self.heading[0] - tol) or np.any(psi > self.heading[-1] + tol):
            raise ValueError(f"wave directions {np.degrees(psi.min()):.3f}-{np.degrees(psi.max()):.3f} deg outside "
                             f"the hull's BEM headings {np.degrees(self.heading[0]):.3f}-"
                             f"{np.degrees(self.heading[-1]):.3f} deg")
        by_omega = np.empty((w.size, self.heading.size, 6), dtype=complex)
        for j in range(self.heading.size):
            for i in range(6):
                by_omega[:, j, i] = (np.interp(w, self.omega, self.f_hat[:, j, i].real, right=0.0)
                                     + 1j * np.interp(w, self.omega, self.f_hat[:, j, i].imag, right=0.0))
        by_omega[w > hi + 1e-12] = 0.0
        if self.heading.size == 1:
            return by_omega[:, 0, :]
        out = np.empty((w.size, 6), dtype=complex)
        for n in range(w.size):
            for i in range(6):
                out[n, i] = (np.interp(psi[n], self.heading, by_omega[n, :, i].real)
                             + 1j * np.interp(psi[n], self.heading, by_omega[n, :, i].imag))
        return out


@dataclass(frozen=True, eq=False)
class DraughtSet:
    """The Cummins hull's hydrodynamics at one draught (``[hull] draughtSets``).

    ``draught`` [m]; ``added_mass_inf`` (6, 6) A_inf; ``radiation`` the
    `salacia.hull.radiation.RadiationRealisation` of its K(t); ``excitation_table`` its
    `ExcitationTable`; ``sweep`` its BEM dataset.  The set at zero draught (the hull out of
    the water) has A_inf = 0 and no radiation, excitation or sweep (None)."""

    draught: float
    added_mass_inf: np.ndarray
    radiation: object | None = field(default=None, repr=False)
    excitation_table: ExcitationTable | None = field(default=None, repr=False)
    sweep: xr.Dataset | None = field(default=None, repr=False)


@dataclass(frozen=True, eq=False)
class HullModel:
    """Hull terms of the coupled equation of motion (thesis 3.12, 5.1-5.3; docs/theory/hull.md).

    ``hydrodynamics = "frequency"`` (the thesis)::

        (M_s + M_h) a + C_h v + (K_h + K_moor) q = f_h(t) + f_interface,

    with M_h, C_h at the wave frequency; ``"cummins"`` (Cummins 1962)::

        (M_s + A_inf) a + mu(t) + (K_h + K_moor) q = f_h(t) + f_interface,
        mu = int_0^t K(t - tau) v(tau) dtau,

    the memory by the state-space ``radiation`` (`salacia.hull.radiation`), valid for any
    motion (start from rest, touchdown transients, irregular seas).  q = small
    displacements (Surge, Sway, Heave [m], Roll, Pitch, Yaw [rad]) of the hull node from
    its equilibrium at ``rotation_centre``.  Static forces cancel at q = 0:
    ``buoyancy_static`` + ``gravity`` = +m_leg g (heave), which the hanging legs' weight
    balances through the jacking interface.

    Attributes
    ----------
    mass_matrix : (6, 6) M_s [kg, kg m^2] (eq. 5.1)
    added_mass : (6, 6) M_h at omega
    radiation_damping : (6, 6) C_h at omega [N s/m, N m s]
    hydrostatic_stiffness : (6, 6) K_h [N/m, N m/rad]
    mooring_stiffness : (6, 6) K_moor (eq. 5.3)
    f_hat : (6,) complex excitation per metre of wave amplitude [N/m, N m/m],
        f_h(t) = Re(f_hat H/2 e^{i(w t + alpha_h)}) (module docstring)
    omega, wave_amplitude, wave_phase, ramp_time : w [rad/s], H/2 [m], alpha_h [rad], T_r [s]
    draught, z_hull : [m] (eq. 5.2)
    rotation_centre : (3,) global position of the hull node [m]
    buoyancy_static, gravity : (6,) static buoyancy rho g V and hull weight [N]
    bem : the `box_hydrodynamics` dataset the coefficients came from
    leg_restoring : (6, 6) roll/pitch restoring of the legs' weight where it really acts
        (`hanging_leg_restoring`; zero: the thesis, every displaced mass at the centroid)
    hydrodynamics : "frequency" or "cummins"
    added_mass_inf : (6, 6) A_inf (cummins), consistent with the sweep's A(omega), B(omega)
        (`salacia.hull.radiation.consistent_added_mass_inf`)
    added_mass_inf_bem : (6, 6) Capytaine's omega = inf solve (`box_added_mass_infinity`)
    radiation : `salacia.hull.radiation.RadiationRealisation` of K(t) (cummins)
    sweep : the `box_hydrodynamics` dataset over the Cummins frequency grid (cummins)
    excitation_table : `ExcitationTable` of the sweep (cummins; irregular seas)
    hydrostatics : "linear" (K_h) or "wetted_box" (`wetted_box_restoring`)
    box : (length, width, height, cog_z) [m] of the barge (cog_z above the keel)
    rho_g : rho g of the water [N/m^3] (`wetted_box_restoring`)
    draught_sets : tuple of `DraughtSet`, ascending draught, the last the initial draught
        (``[hull] draughtSets`` > 1; empty: the initial draught's terms above only).  A_inf,
        the radiation memory and the excitation are interpolated linearly in the current
        draught T - q_3 between neighbouring sets (`draught_interval`), quasi-static in
        the draught (the d/dt (A_inf) v term of a varying added mass is left out: the
        draught changes over the lift's minutes, the waves' share is second order)
    """

    mass_matrix: np.ndarray
    added_mass: np.ndarray
    radiation_damping: np.ndarray
    hydrostatic_stiffness: np.ndarray
    mooring_stiffness: np.ndarray
    f_hat: np.ndarray
    omega: float
    wave_amplitude: float
    wave_phase: float
    ramp_time: float
    draught: float
    z_hull: float
    rotation_centre: np.ndarray
    buoyancy_static: np.ndarray
    gravity: np.ndarray
    bem: xr.Dataset = field(repr=False)
    leg_restoring: np.ndarray = field(default_factory=lambda: _readonly(np.zeros((6, 6))))
    hydrodynamics: str = "frequency"
    added_mass_inf: np.ndarray | None = None
    added_mass_inf_bem: np.ndarray | None = None
    radiation: object | None = field(default=None, repr=False)
    sweep: xr.Dataset | None = field(default=None, repr=False)
    excitation_table: ExcitationTable | None = field(default=None, repr=False)
    hydrostatics: str = "linear"
    box: tuple = ()
    draught_sets: tuple = ()
    rho_g: float = 1025.0 * 9.81

    @property
    def total_mass(self):
        """The inertia of the time-domain equation: M_s + M_h(omega) (frequency) or
        M_s + A_inf (cummins) (6, 6)."""
        return self.mass_matrix + (self.added_mass_inf if self.hydrodynamics == "cummins" else self.added_mass)

    @property
    def time_domain_damping(self):
        """C_h(omega) (frequency) or zero (cummins: the damping is the radiation memory) (6, 6)."""
        return self.radiation_damping if self.hydrodynamics != "cummins" else np.zeros((6, 6))

    @property
    def total_stiffness(self):
        """K_h + K_moor (6, 6), plus ``leg_restoring`` (`hanging_leg_restoring`, zero unless
        ``[leg] geometricStiffness`` is on)."""
        return self.hydrostatic_stiffness + self.mooring_stiffness + self.leg_restoring

    def excitation_components(self, sea):
        """Excitation of every wave component for the compiled right-hand side:
        ``(f_re, f_im)`` (n, 6) [N/m, N m/m] and ``(amplitude [m], omega [rad/s], phase [rad])``
        (n,) each.  ``sea``: a `salacia.sea.waves.SeaState` (one component, ``f_hat`` at its
        frequency exactly) or an `salacia.sea.waves.IrregularSea` (``excitation_table``
        interpolated at its components; cummins only)."""
        if isinstance(sea, SeaState):
            f = self.f_hat.reshape(1, 6)
            a, w, ph = [float(sea.wave_amplitude)], [float(self.omega)], [float(sea.wave_phase)]
        else:
            if self.excitation_table is None:
                raise ValueError("an irregular sea needs the hull's excitation table ([hull] hydrodynamics = cummins)")
            f = self.excitation_table.at(sea.omega, sea.direction)
            a, w, ph = sea.amplitude, sea.omega, sea.phase
        arr = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
        return arr(f.real), arr(f.imag), arr(a), arr(w), arr(ph)

    def sets(self) -> tuple:
        """The `DraughtSet` s the time domain interpolates between: ``draught_sets``, or the
        initial draught alone (cummins) (ascending draught)."""
        if self.draught_sets:
            return self.draught_sets
        return (DraughtSet(self.draught, self.added_mass_inf if self.added_mass_inf is not None else np.zeros((6, 6)),
                           self.radiation, self.excitation_table, self.sweep),)

    @property
    def n_radiation_states(self) -> int:
        """States of the radiation memory, all draught sets (0 for the frequency model)."""
        if self.hydrodynamics != "cummins":
            return 0
        return sum(st.radiation.n_states for st in self.sets() if st.radiation is not None)

    def radiation_arrays(self):
        """Stacked radiation memory of every set for the compiled right-hand side:
        ``draughts`` (n_d,) [m], ``a_inf`` (n_d, 6, 6) [kg, kg m, kg m^2], the states'
        ``rad_a`` (n_r, n_r) block diagonal with ``rad_block`` (n_r, 2) its blocks
        (`salacia.hull.radiation.realisation_derivative`), ``rad_b`` (n_r, 6), ``rad_ct``
        (n_r, 6) = c^T, and ``rad_start`` (n_d + 1,) each set's first state.  The frequency
        model: one set without states."""
        sets = self.sets() if self.hydrodynamics == "cummins" else (DraughtSet(self.draught, np.zeros((6, 6))),)
        rads = [st.radiation for st in sets]
        sizes = [0 if r is None else r.n_states for r in rads]
        start = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        n_r = int(start[-1])
        a, b, ct = np.zeros((n_r, n_r)), np.zeros((n_r, 6)), np.zeros((n_r, 6))
        block = np.zeros((n_r, 2), dtype=np.int64)
        for r, s0, s1 in zip(rads, start[:-1], start[1:]):
            if r is None:
                continue
            a[s0:s1, s0:s1], b[s0:s1], ct[s0:s1] = r.a, r.b, r.c.T
            block[s0:s1] = r.state_blocks + s0
        draughts = np.array([st.draught for st in sets], dtype=float)
        a_inf = np.array([0.5 * (st.added_mass_inf + st.added_mass_inf.T) for st in sets], dtype=float)
        return draughts, a_inf, a, block, b, ct, start

    def excitation_component_sets(self, sea):
        """`excitation_components` at every set of `sets` (ascending draught):
        ``(f_re, f_im)`` (n_d, n, 6) and ``(amplitude, omega, phase)`` (n,).  The initial
        draught's row is `excitation_components`' exactly; the others interpolate their
        sets' `ExcitationTable` at the components (a regular wave: at its frequency and
        direction); the zero-draught set is zero."""
        f_re0, f_im0, a, w, ph = self.excitation_components(sea)
        sets = self.sets() if self.hydrodynamics == "cummins" else ()
        if len(sets) <= 1:
            return f_re0[None], f_im0[None], a, w, ph
        if isinstance(sea, SeaState):
            omega, heading = np.array([self.omega]), np.array([float(sea.wave_direction)])
        else:
            omega, heading = sea.omega, sea.direction
        f_re, f_im = np.zeros((len(sets),) + f_re0.shape), np.zeros((len(sets),) + f_re0.shape)
        for k, st in enumerate(sets[:-1]):
            if st.excitation_table is not None:
                f = st.excitation_table.at(omega, heading)
                f_re[k], f_im[k] = f.real, f.imag
        f_re[-1], f_im[-1] = f_re0, f_im0
        return f_re, f_im, a, w, ph

    def kernel_arrays(self):
        """Plain arrays for the compiled right-hand side:
        ``(m_inv, c_h, k_total, f_re, f_im, amplitude, omega, alpha, ramp_time)``, the
        excitation as one component (n = 1) of the model's regular wave."""
        return (np.linalg.inv(self.total_mass), np.array(self.time_domain_damping), np.array(self.total_stiffness),
                self.f_hat.real.reshape(1, 6).copy(), self.f_hat.imag.reshape(1, 6).copy(),
                np.array([self.wave_amplitude]), np.array([self.omega]), np.array([self.wave_phase]),
                self.ramp_time)

    def excitation_force(self, t):
        """f_h(t) [N, N m] for time(s) ``t`` [s]: shape (6,) for a float, t.shape + (6,) else."""
        tt = np.asarray(t, dtype=float)
        f = hull_excitation_kernel(tt.reshape(-1), self.f_hat.real, self.f_hat.imag, self.wave_amplitude,
                                   self.omega, self.wave_phase, self.ramp_time)
        return f.reshape(tt.shape + (6,))

    def response_amplitude(self):
        """Complex steady motion per metre of wave amplitude (6,) [m/m, rad/m], +i w t
        convention: the frequency-domain RAO with M_h, C_h at omega (either model)."""
        return frequency_domain_response(self.omega, self.mass_matrix + self.added_mass, self.radiation_damping,
                                         self.total_stiffness, self.f_hat)


#: draught below which the waterplane's roll/pitch term tapers to zero as the keel
#: emerges (an edge of the bottom leaves the water at T < B/2 |phi|: 0.1 m at 10 mrad on 20 m)
WATERPLANE_TAPER_DRAUGHT = 0.1


@_jitable
def wetted_box_restoring(q, box, draught, rho_g):
    """Excess of the wetted box's hydrostatic load over the linear K_h q (6,) [N, N m].

    ``q`` (6,) hull displacement, ``box`` (length, width, height, cog_z) [m], ``draught``
    T [m] at q = 0, ``rho_g`` rho g [N/m^3].  Instantaneous draught
    T' = clip(T - q_3, 0, height).  Heave: rho g L B (T' - T) (the buoyancy falls to zero
    when the keel leaves the water, stays at the full box when the deck submerges) in
    place of -rho g L B q_3; roll/pitch: -K(T') phi with the box's metacentric
    K_44(T') = rho g (L B^3/12 s + L B T' (T'/2 - cog_z)), K_55 likewise with B L^3/12,
    s = min(1, T'/`WATERPLANE_TAPER_DRAUGHT`), in place of -K(T) phi.  Zero while
    0 < T - q_3 < height and T > taper draught, so that the linear model is unchanged there
    in heave; roll/pitch keep the draught dependence of the metacentric height (e.g.
    Faltinsen 1990 §2.5).
    """
    length, width, height, cog = box[0], box[1], box[2], box[3]
    area = length * width
    t_now = min(max(draught - q[2], 0.0), height)
    f = np.zeros(6)
    f[2] = rho_g * area * (t_now - draught + q[2])
    s_now = min(1.0, t_now / WATERPLANE_TAPER_DRAUGHT)
    s_ref = min(1.0, draught / WATERPLANE_TAPER_DRAUGHT)
    vol_now = area * t_now * (0.5 * t_now - cog)
    vol_ref = area * draught * (0.5 * draught - cog)
    k44_now = rho_g * (length * width ** 3 / 12.0 * s_now + vol_now)
    k44_ref = rho_g * (length * width ** 3 / 12.0 * s_ref + vol_ref)
    k55_now = rho_g * (width * length ** 3 / 12.0 * s_now + vol_now)
    k55_ref = rho_g * (width * length ** 3 / 12.0 * s_ref + vol_ref)
    f[3] = -(k44_now - k44_ref) * q[3]
    f[4] = -(k55_now - k55_ref) * q[4]
    return f


def hanging_leg_restoring(weight: float, z_centre: float, z_load: float) -> np.ndarray:
    """Roll/pitch restoring (6, 6) [N m/rad] of a vertical load ``weight`` [N] (downward) that
    the hull carries at height ``z_load`` [m], the hull rotating about ``z_centre`` [m].

    Capytaine's K_h takes the whole displaced mass (hull + legs) at the hull's centre of
    gravity = rotation centre (the −m g (z_G − z_c) term vanishes, module docstring), and the
    linear model applies the legs' weight as dead loads at fixed lever arms, so nothing
    restores the heel from where the legs' weight really acts (checked by the static heel
    test, tests/test_leg_hydro.py).  A dead load W at height z above the rotation centre
    moves down by (z − z_c)(1 − cos φ) as the hull heels by φ: stiffness −W (z − z_c) in
    roll and pitch (the metacentric K44 = ρ g V GM with G the true centre of gravity; e.g.
    Faltinsen 1990, Sea Loads on Ships and Offshore Structures, §2).  ``z_load`` = the
    leg's centre of gravity (a rigid leg: its pendulum W (z_c − z_G), ≈ 1e8 N m/rad for the
    default leg) or the pinions' height when the leg's own geometric stiffness
    (`salacia.leg.truss.geometric_stiffness_matrix`) carries the rest, W (z_P − z_G).
    """
    k = np.zeros((6, 6))
    k[3, 3] = k[4, 4] = -weight * (z_load - z_centre)
    return _readonly(k)


def frequency_domain_response(omega, m, c, k, f_hat):
    """Solve (-w^2 M + i w C + K) x = f_hat for the complex amplitude x (+i w t convention)."""
    z = -omega * omega * np.asarray(m) + 1j * omega * np.asarray(c) + np.asarray(k)
    return np.linalg.solve(z, np.asarray(f_hat, dtype=complex))


def build_hull_model(cfg, m_leg, cog_z=None, cache_dir=None):
    """`HullModel` for ``cfg`` (config sections [sea], [hull], [simulation]).

    Parameters
    ----------
    cfg : salacia.config.Config
    m_leg : float
        Mass of the legs + spudcans [kg] carried by the hull, all legs (sets the draught,
        eq. 5.2).
    cog_z : float, optional
        Rotation centre / centre of gravity above the keel [m]; default h/2, the
        hull centroid (the thesis' node).  Any other value moves the hull node.
    cache_dir : str or os.PathLike, optional
        BEM cache folder; default ``cfg.hull.bem_cache_dir`` (relative to the
        working directory).
    """
    sea = SeaState.from_config(cfg)
    hc = cfg.hull
    t = draught(hc.mass, m_leg, sea.water_density, hc.length, hc.width)
    z_h = z_hull(sea.water_depth, hc.height, hc.mass, m_leg, sea.water_density, hc.length, hc.width)
    cog = 0.5 * hc.height if cog_z is None else float(cog_z)
    ds = box_hydrodynamics(hc.length, hc.width, t, sea.water_depth, sea.omega,
                           math.degrees(sea.wave_direction), sea.water_density, sea.gravity,
                           hc.panel_size, cog, height=hc.height,
                           cache_dir=hc.bem_cache_dir if cache_dir is None else cache_dir)
    cummins = {}
    if hc.hydrodynamics == "cummins":
        cache = hc.bem_cache_dir if cache_dir is None else cache_dir
        cummins = _cummins_terms(cfg, t, cog, cache_dir=cache)
        if hc.draught_sets > 1:
            cummins["draught_sets"] = _draught_sets(cfg, t, cog, cache, cummins)
    zeros6 = np.zeros(6)
    buoy = zeros6.copy()
    buoy[2] = sea.water_density * sea.gravity * hc.length * hc.width * t
    grav = zeros6.copy()
    grav[2] = -hc.mass * sea.gravity
    return HullModel(
        mass_matrix=_readonly(hull_mass_matrix(hc.mass, hc.length, hc.width, hc.height)),
        added_mass=_readonly(ds["added_mass"].values),
        radiation_damping=_readonly(ds["radiation_damping"].values),
        hydrostatic_stiffness=_readonly(ds["hydrostatic_stiffness"].values),
        mooring_stiffness=_readonly(mooring_stiffness(hc.mass, hc.length, hc.width, hc.mooring_period)),
        f_hat=_readonly(thesis_excitation(ds["excitation_force"].values), complex),
        omega=sea.omega, wave_amplitude=sea.wave_amplitude, wave_phase=sea.wave_phase,
        ramp_time=cfg.simulation.excitation_ramp_time, draught=t,
        z_hull=z_h, rotation_centre=_readonly([0.0, 0.0, sea.water_depth - t + cog]),
        buoyancy_static=_readonly(buoy), gravity=_readonly(grav), bem=ds,
        hydrodynamics=hc.hydrodynamics, hydrostatics=hc.hydrostatics,
        box=(float(hc.length), float(hc.width), float(hc.height), float(cog)),
        rho_g=float(sea.water_density * sea.gravity), **cummins,
    )


def radiation_grid(omega_min: float, step: float, omega_max: float) -> np.ndarray:
    """The Cummins BEM frequencies omega_min, omega_min + step, ..., <= omega_max [rad/s]."""
    n = int(math.floor((omega_max - omega_min) / step + 1e-9))
    return omega_min + step * np.arange(n + 1)


def excitation_headings(cfg) -> np.ndarray:
    """Wave headings [deg] of the excitation table: the mean direction of a long-crested
    or regular sea; for cos-2s spreading a grid of <= 10 deg steps over its components."""
    from salacia.sea.waves import IrregularSea

    mean = float(cfg.sea.wave_direction)
    if cfg.sea.model == "regular" or cfg.sea.spreading == "none":
        return np.array([mean])
    psi = np.degrees(IrregularSea.from_config(cfg).direction)
    lo, hi = float(psi.min()), float(psi.max())
    n = max(2, int(math.ceil((hi - lo) / 10.0)) + 1)
    return np.linspace(lo, hi, n)


#: the radiation fits of this process, {inputs digest: (A_inf, realisation)}: a model build
#: reads its sweep from the BEM cache in a second, but the Ogilvie A_inf and the state-space
#: fit take 1-2 s more; every build of the same hull (the tests, a study's cases in one
#: worker) reuses them.  Keyed on the exact sweep values and the fit's settings; arrays
#: read-only.
_RADIATION_FITS: dict = {}
_RADIATION_FITS_MAX = 32


def _radiation_fit(grid, a_w, b_w, max_order):
    """(A_inf, `RadiationRealisation`) of one sweep: `consistent_added_mass_inf`, symmetrised,
    and `fit_radiation` (ValueError as it raises), from `_RADIATION_FITS` when done before."""
    import dataclasses

    from salacia.hull.radiation import consistent_added_mass_inf, fit_radiation

    digest = hashlib.sha256()
    for a in (grid, a_w, b_w):
        digest.update(np.ascontiguousarray(a, dtype=float).tobytes())
    key = (digest.hexdigest(), grid.shape, a_w.shape, int(max_order), RADIATION_R2_MIN)
    if key in _RADIATION_FITS:
        return _RADIATION_FITS[key]
    # the inertia the memory model needs: A_inf consistent with A(w), B(w) (Ogilvie); the
    # BEM's omega = inf solve scatters ~1 % (Prony fit of the finite-depth Green function)
    a_inf = consistent_added_mass_inf(grid, a_w, b_w)
    a_inf = _readonly(0.5 * (a_inf + a_inf.T))  # reciprocity; the BEM asymmetry is mesh error (as M_h, C_h)
    r = fit_radiation(grid, a_w, b_w, a_inf, max_order=max_order, r2_min=RADIATION_R2_MIN)
    r = dataclasses.replace(r, a=_readonly(r.a), b=_readonly(r.b), c=_readonly(r.c))
    if len(_RADIATION_FITS) >= _RADIATION_FITS_MAX:
        _RADIATION_FITS.pop(next(iter(_RADIATION_FITS)))
    _RADIATION_FITS[key] = (a_inf, r)
    return a_inf, r


def _cummins_terms(cfg, draught_m, cog, cache_dir):
    """A_inf, the radiation realisation, the sweep and its excitation table (HullModel fields)."""
    sea, hc = cfg.sea, cfg.hull
    grid = radiation_grid(hc.radiation_omega_min, hc.radiation_omega_step, hc.radiation_omega_max)
    headings = excitation_headings(cfg)
    sweep = box_hydrodynamics(hc.length, hc.width, draught_m, sea.water_depth, grid, headings, sea.water_density,
                              sea.gravity, hc.panel_size, cog, height=hc.height, cache_dir=cache_dir)
    a_inf_bem = box_added_mass_infinity(hc.length, hc.width, draught_m, sea.water_depth, sea.water_density,
                                        sea.gravity, hc.panel_size, cog, height=hc.height, cache_dir=cache_dir)
    a_w, b_w = sweep["added_mass"].values, sweep["radiation_damping"].values
    try:
        a_inf, realisation = _radiation_fit(grid, a_w, b_w, hc.radiation_max_order)
    except ValueError as exc:  # bad input, not a crash: name the key that bounds the fit
        at = "" if hc.draught_sets <= 1 else f" at the draught set {draught_m:.3f} m"
        raise InputError([("hull", "radiationMaxOrder", hc.radiation_max_order,
                            f"the radiation fit{at} failed: {exc}; raise radiationMaxOrder (<= 20) or "
                            f"change the BEM grid (radiationOmegaMin/Step/Max, panelSize"
                            + (", minimumDraught" if at else "") + ")")]) from None
    table = ExcitationTable(omega=_readonly(grid), heading=_readonly(np.radians(headings)),
                            f_hat=_readonly(thesis_excitation(sweep["excitation_force"].values), complex))
    LOG.info("Cummins radiation: %d frequencies 0-%.2f rad/s, %d states\n%s", grid.size, grid[-1],
             realisation.n_states, realisation.report())
    d = np.sqrt(np.abs(np.diag(a_inf)))
    LOG.info("A_inf: Capytaine's omega = inf solve differs from the Ogilvie-consistent value by at most "
             "%.2f %% of sqrt(A_ii A_jj)", 100.0 * np.max(np.abs(a_inf_bem - a_inf) / np.outer(d, d)))
    return dict(added_mass_inf=_readonly(a_inf), added_mass_inf_bem=_readonly(a_inf_bem), radiation=realisation,
                sweep=sweep, excitation_table=table)


def draught_set_draughts(initial: float, minimum: float, n_sets: int) -> np.ndarray:
    """Draughts [m] of the BEM sets, ascending: 0 (the empty set), then ``n_sets`` equal
    steps from ``minimum`` to the ``initial`` draught."""
    return np.concatenate([[0.0], np.linspace(minimum, initial, n_sets)])


def _draught_sets(cfg, draught_m, cog, cache_dir, initial) -> tuple:
    """`DraughtSet` s of ``[hull] draughtSets`` (ascending draught), the last the initial
    draught's Cummins terms ``initial`` (`_cummins_terms`), the first the empty set."""
    hc = cfg.hull
    draughts = draught_set_draughts(draught_m, hc.minimum_draught, hc.draught_sets)
    sets = [DraughtSet(0.0, _readonly(np.zeros((6, 6))))]
    for d in draughts[1:-1]:
        terms = _cummins_terms(cfg, float(d), cog, cache_dir)
        sets.append(DraughtSet(float(d), terms["added_mass_inf"], terms["radiation"], terms["excitation_table"],
                               terms["sweep"]))
    sets.append(DraughtSet(float(draught_m), initial["added_mass_inf"], initial["radiation"],
                           initial["excitation_table"], initial["sweep"]))
    LOG.info("draught-dependent hull: %d BEM sets at %s m", len(sets) - 1,
             ", ".join(f"{d:.3f}" for d in draughts[1:]))
    return tuple(sets)


# --------------------------------------------------------------------------- time-domain check


@dataclass(frozen=True, eq=False)
class HullMotionCheck:
    """Result of `hull_time_domain_check` (amplitudes in m and rad)."""

    amplitude_time_domain: np.ndarray
    amplitude_frequency_domain: np.ndarray
    relative_error: np.ndarray
    n_rhs_evaluations: int
    wall_time_s: float


def hull_alone_rhs(model: HullModel):
    """The free-floating hull's first-order system without the legs: ``(rhs, n_states)``,
    ``rhs(t, y, f)`` with y = (q, v, radiation states) and ``f`` (6,) the external load
    [N, N m]; the frequency model (C_h(omega)) or Cummins (``radiation``), the restoring
    of ``hydrostatics`` (`wetted_box_restoring`)."""
    m_inv, c, k = np.linalg.inv(model.total_mass), np.array(model.time_domain_damping), np.array(model.total_stiffness)
    draughts, a_inf, rad_a, rad_block, rad_b, rad_ct, rad_start = model.radiation_arrays()
    n_r = int(rad_start[-1])
    varying = draughts.size > 1
    wetted = model.hydrostatics == "wetted_box"
    box, rho_g = np.array(model.box, dtype=float), model.rho_g

    def rhs(t, y, f):
        q, v = y[:6], y[6:12]
        f = np.array(f, dtype=float)
        dy = np.empty_like(y)
        k_set, w = draught_interval(model.draught - q[2], draughts)
        if n_r:
            x = y[12:]
            dy[12:] = rad_a @ x + rad_b @ v  # the dense product of radiation.realisation_derivative
            f = f - radiation_memory_force(x, rad_ct, rad_start, k_set, w)
        if wetted:
            f = f + wetted_box_restoring(q, box, model.draught, rho_g)
        dy[:6] = v
        m_now = np.linalg.inv(interpolated_inertia(model.mass_matrix, a_inf, k_set, w)) if varying else m_inv
        dy[6:12] = hull_acceleration_kernel(q, v, f, m_now, c, k)
        return dy

    return rhs, 12 + n_r


def hull_time_domain_check(model: HullModel, n_periods=60, n_fit_periods=5, rtol=1e-9, atol=1e-12,
                           ramp_time=None):
    """Integrate the free-floating hull alone (no leg) in the regular wave and compare
    its steady motion amplitudes with the frequency-domain response.

    SciPy RK45 from rest over ``n_periods`` wave periods; the amplitudes are the
    least-squares fit of ``a cos(w t) + b sin(w t) + c`` over the last
    ``n_fit_periods`` periods (the transient has decayed by then: the slowest mode,
    roll, has a decay time ~50 s at the defaults with the frequency model's constant
    damping; the Cummins model damps the 25 s mooring modes only by the small B there,
    so its check needs an excitation ramp ``ramp_time`` [s] long against 25 s, which
    hardly excites them; default the model's).  The reference is
    |(-w^2 (M_s + M_h) + i w C_h + K_h + K_moor)^{-1} f_hat| H/2.
    """
    from scipy.integrate import solve_ivp

    if n_fit_periods < 1 or n_periods <= n_fit_periods:
        raise ValueError(f"n_periods = {n_periods}, n_fit_periods = {n_fit_periods}: "
                         "allowed 1 <= n_fit_periods < n_periods")
    m_inv, c, k, f_re, f_im, amp, omega, alpha, ramp = model.kernel_arrays()
    ramp = ramp if ramp_time is None else float(ramp_time)
    rhs, n_states = hull_alone_rhs(model)
    f_wave = lambda t: hull_excitation_at(t, f_re, f_im, amp, omega, alpha, ramp)  # noqa: E731

    period = 2.0 * math.pi / omega[0]
    t_end = n_periods * period
    t_fit = np.linspace(t_end - n_fit_periods * period, t_end, 40 * n_fit_periods + 1)
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, y: rhs(t, y, f_wave(t)), (0.0, t_end), np.zeros(n_states), method="RK45",
                    t_eval=t_fit, rtol=rtol, atol=atol)
    wall = time.perf_counter() - t0
    if not sol.success:
        raise RuntimeError(f"hull time-domain integration failed: {sol.message}")
    basis = np.column_stack([np.cos(omega[0] * t_fit), np.sin(omega[0] * t_fit), np.ones_like(t_fit)])
    coef, *_ = np.linalg.lstsq(basis, sol.y[:6].T, rcond=None)
    amp_td = np.hypot(coef[0], coef[1])
    amp_fd = np.abs(model.response_amplitude()) * amp[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.where(amp_fd > 0, np.abs(amp_td - amp_fd) / amp_fd, np.abs(amp_td))
    return HullMotionCheck(amplitude_time_domain=amp_td, amplitude_frequency_domain=amp_fd,
                           relative_error=rel, n_rhs_evaluations=int(sol.nfev),
                           wall_time_s=wall)
