"""The leg's motion as a ParaView time series: a ``.pvd`` collection of VTK XML PolyData
(``.vtp``) files, one per exported output sample.

    python -m salacia.post.vtk_export RUN_ID [--output-dir output] [--t0 T0] [--t1 T1]
                                        [--every N] [--out DIR] [--reference-points]

Each ``.vtp`` is the truss at one time: points = the leg's nodes (their position at that
time, reference + displacement, so the lowering by metres is seen; ``--reference-points``
writes the reference positions instead, for ParaView's *Warp By Vector* with a scale
factor), lines = the elements (two nodes each), point data ``displacement`` [m] (3
components), cell data ``axial_force`` [N] (tension positive) and ``element_type`` (0
chord, 1 horizontal, 2 diagonal, 3 spudcan link), field data ``TimeValue`` [s].
``leg.pvd`` lists the files with their times (open it in ParaView: File → Open).
Written to ``<run folder>/vtk/`` unless ``--out``; an existing export is never
overwritten.  Plain Python and NumPy (ASCII XML, numbers with 17 significant digits);
no VTK library needed.  Exit status 0, or 2 with one line on stderr.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from salacia.post import neptunus

__all__ = ["export_run", "write_vtp", "write_pvd", "main"]

PVD_NAME = "leg.pvd"


def _numbers(values) -> str:
    flat = np.asarray(values).ravel()
    if flat.dtype.kind == "f":
        return " ".join(repr(float(v)) for v in flat)
    return " ".join(str(int(v)) for v in flat)


def write_vtp(path: Path, points: np.ndarray, lines: np.ndarray, point_data: dict, cell_data: dict,
              time: float) -> None:
    """One VTK XML PolyData file: ``points`` (n, 3) [m], ``lines`` (e, 2) node indices,
    ``point_data`` ``{name: (n, k) or (n,)}``, ``cell_data`` ``{name: (e,) or (e, k)}``,
    field data ``TimeValue`` = ``time`` [s]."""
    points = np.asarray(points, dtype=float)
    lines = np.asarray(lines, dtype=np.int64)
    n, e = points.shape[0], lines.shape[0]

    def arrays(data):
        out = []
        for name, values in data.items():
            a = np.asarray(values)
            comps = 1 if a.ndim == 1 else a.shape[1]
            typ = "Float64" if a.dtype.kind == "f" else "Int32"
            out.append(f'        <DataArray type="{typ}" Name="{name}" NumberOfComponents="{comps}" '
                       f'format="ascii">{_numbers(a)}</DataArray>')
        return out

    vectors = next((k for k, v in point_data.items() if np.ndim(v) == 2), None)
    scalars = next((k for k, v in cell_data.items() if np.ndim(v) == 1), None)
    text = ['<?xml version="1.0"?>',
            '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
            "  <PolyData>",
            "    <FieldData>",
            f'      <DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">{float(time)!r}'
            "</DataArray>",
            "    </FieldData>",
            f'    <Piece NumberOfPoints="{n}" NumberOfVerts="0" NumberOfLines="{e}" NumberOfStrips="0" '
            f'NumberOfPolys="0">',
            f'      <PointData{f" Vectors={chr(34)}{vectors}{chr(34)}" if vectors else ""}>',
            *arrays(point_data),
            "      </PointData>",
            f'      <CellData{f" Scalars={chr(34)}{scalars}{chr(34)}" if scalars else ""}>',
            *arrays(cell_data),
            "      </CellData>",
            "      <Points>",
            f'        <DataArray type="Float64" Name="Points" NumberOfComponents="3" format="ascii">'
            f"{_numbers(points)}</DataArray>",
            "      </Points>",
            "      <Lines>",
            f'        <DataArray type="Int64" Name="connectivity" format="ascii">{_numbers(lines)}</DataArray>',
            f'        <DataArray type="Int64" Name="offsets" format="ascii">'
            f"{_numbers(2 * np.arange(1, e + 1))}</DataArray>",
            "      </Lines>",
            "    </Piece>",
            "  </PolyData>",
            "</VTKFile>", ""]
    Path(path).write_text("\n".join(text), encoding="ascii")


def write_pvd(path: Path, entries: list[tuple[float, str]]) -> None:
    """A ParaView collection of ``(time [s], file name relative to the .pvd)``."""
    text = ['<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="1.0" byte_order="LittleEndian">',
            "  <Collection>",
            *(f'    <DataSet timestep="{float(t)!r}" group="" part="0" file="{name}"/>' for t, name in entries),
            "  </Collection>",
            "</VTKFile>", ""]
    Path(path).write_text("\n".join(text), encoding="ascii")


def export_run(run: neptunus.Run, out_dir: Path | None = None, t0: float | None = None,
               t1: float | None = None, every: int = 1, reference_points: bool = False) -> Path:
    """Write the run's leg as ``out_dir/leg.pvd`` + ``leg_<k>.vtp`` (module docstring);
    returns the .pvd path.  Raises ValueError (no samples, bad arguments, an existing export)."""
    if not (isinstance(every, (int, np.integer)) and every >= 1):
        raise ValueError(f"--every {every!r}: expected an integer >= 1")
    for name in ("node_reference_position", "node_displacement", "element_nodes", "element_axial_force"):
        if not run.has(name):
            raise ValueError(f"run {run.run_id!r} has no {name}: cannot export the leg")
    t = run.time
    if t.size == 0:
        raise ValueError(f"run {run.run_id!r} holds no output samples: nothing to export")
    lo = -np.inf if t0 is None else t0
    hi = np.inf if t1 is None else t1
    index = np.flatnonzero((t >= lo - 1e-12) & (t <= hi + 1e-12))[::every]
    if index.size == 0:
        raise ValueError(f"run {run.run_id!r}: no output between t0 = {t0} and t1 = {t1} s "
                         f"(the run holds {t[0]:g}-{t[-1]:g} s)")
    out_dir = Path(out_dir) if out_dir is not None else run.path / "vtk"
    if (out_dir / PVD_NAME).exists():
        raise ValueError(f"{out_dir / PVD_NAME} exists (an earlier export); give another --out folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    ds = run.ds
    ref = np.asarray(ds["node_reference_position"].values, dtype=float)
    lines = np.asarray(ds["element_nodes"].values, dtype=np.int64)
    kind = (np.asarray(ds["element_type"].values, dtype=np.int32) if run.has("element_type")
            else np.zeros(lines.shape[0], dtype=np.int32))
    disp = ds["node_displacement"]
    force = ds["element_axial_force"]
    width = max(4, len(str(int(index[-1]))))
    entries = []
    for i in index:
        d = np.asarray(disp[int(i)].values, dtype=float)
        name = f"leg_{int(i):0{width}d}.vtp"
        write_vtp(out_dir / name, ref if reference_points else ref + d, lines, {"displacement": d},
                  {"axial_force": np.asarray(force[int(i)].values, dtype=float), "element_type": kind},
                  float(t[i]))
        entries.append((float(t[i]), name))
    pvd = out_dir / PVD_NAME
    write_pvd(pvd, entries)
    return pvd


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m salacia.post.vtk_export",
                                     description="The leg's motion as a ParaView .pvd time series (VTK XML).")
    parser.add_argument("run_id", metavar="RUN_ID", help="run id under --output-dir")
    parser.add_argument("--output-dir", default="output", help="folder holding the run folders")
    parser.add_argument("--t0", type=float, default=None, help="first simulated time exported (s)")
    parser.add_argument("--t1", type=float, default=None, help="last simulated time exported (s)")
    parser.add_argument("--every", type=int, default=1, help="every N-th output sample (default 1)")
    parser.add_argument("--out", default=None, help="folder of the .pvd and .vtp files (default <run>/vtk)")
    parser.add_argument("--reference-points", action="store_true",
                        help="points at the reference geometry (for Warp By Vector), not the deformed one")
    args = parser.parse_args(argv)
    try:
        run = neptunus.load_run(args.run_id, args.output_dir)
        pvd = export_run(run, args.out, args.t0, args.t1, args.every, args.reference_points)
    except (neptunus.RunNotFoundError, ValueError, OSError) as exc:
        print(f"vtk_export: error: {exc}", file=sys.stderr)
        return 2
    n = pvd.read_text(encoding="ascii").count("<DataSet ")
    print(f"{pvd} ({n} frames)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
