"""salacia.post.vtk_export: the leg as a ParaView .pvd time series, checked by parsing
the XML back and comparing with results.nc (a synthetic run in the results format)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from salacia.post import neptunus
from salacia.post import vtk_export
from tests._synthetic_run import write_synthetic_run


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    folder = tmp_path_factory.mktemp("vtk")
    write_synthetic_run(folder, "run", duration=1.0, rate=10.0)
    return folder


def _array(piece, section, name):
    el = piece.find(f"{section}/DataArray[@Name='{name}']")
    comps = int(el.get("NumberOfComponents", "1"))
    values = np.array(el.text.split(), dtype=float)
    return values.reshape(-1, comps) if comps > 1 else values


def test_pvd_and_vtp_hold_the_run(out, capsys):
    # Reference: the VTK XML formats (PolyData: Points, Lines connectivity/offsets, PointData,
    # CellData; Collection: DataSet timestep/file) and the run's own results.nc
    assert vtk_export.main(["run", "--output-dir", str(out), "--t0", "0.2", "--t1", "0.8", "--every", "3"]) == 0
    pvd = out / "run" / "vtk" / "leg.pvd"
    assert str(pvd) in capsys.readouterr().out
    root = ET.parse(pvd).getroot()
    assert root.get("type") == "Collection"
    sets = root.findall("Collection/DataSet")
    run = neptunus.load_run("run", out)
    t = run.time
    index = np.flatnonzero((t >= 0.2 - 1e-12) & (t <= 0.8 + 1e-12))[::3]  # 0.2, 0.5, 0.8 s
    assert [float(s.get("timestep")) for s in sets] == pytest.approx(t[index])
    ref = run.ds["node_reference_position"].values
    ends = run.ds["element_nodes"].values
    for s, i in zip(sets, index):
        vtp = ET.parse(pvd.parent / s.get("file")).getroot()
        assert vtp.get("type") == "PolyData"
        assert float(vtp.find("PolyData/FieldData/DataArray[@Name='TimeValue']").text) == pytest.approx(t[i])
        piece = vtp.find("PolyData/Piece")
        n, e = int(piece.get("NumberOfPoints")), int(piece.get("NumberOfLines"))
        assert (n, e) == (ref.shape[0], ends.shape[0])
        disp = run.ds["node_displacement"].values[i]
        np.testing.assert_array_equal(_array(piece, "PointData", "displacement"), disp)  # 17 digits: exact
        np.testing.assert_array_equal(_array(piece, "Points", "Points"), ref + disp)
        np.testing.assert_array_equal(_array(piece, "CellData", "axial_force"),
                                      run.ds["element_axial_force"].values[i])
        np.testing.assert_array_equal(_array(piece, "CellData", "element_type"), run.ds["element_type"].values)
        conn = _array(piece, "Lines", "connectivity").astype(int)
        offsets = _array(piece, "Lines", "offsets").astype(int)
        np.testing.assert_array_equal(conn.reshape(-1, 2), ends)
        np.testing.assert_array_equal(offsets, 2 * np.arange(1, e + 1))


def test_reference_points_and_no_overwrite(out, tmp_path, capsys):
    target = tmp_path / "ref"
    assert vtk_export.main(["run", "--output-dir", str(out), "--out", str(target), "--reference-points"]) == 0
    first = sorted(target.glob("*.vtp"))[0]
    piece = ET.parse(first).getroot().find("PolyData/Piece")
    run = neptunus.load_run("run", out)
    np.testing.assert_array_equal(_array(piece, "Points", "Points"), run.ds["node_reference_position"].values)
    capsys.readouterr()
    assert vtk_export.main(["run", "--output-dir", str(out), "--out", str(target)]) == 2  # never overwritten
    assert "exists" in capsys.readouterr().err
    assert vtk_export.main(["run", "--output-dir", str(out), "--out", str(tmp_path / "x"), "--every", "0"]) == 2
    assert vtk_export.main(["nope", "--output-dir", str(out)]) == 2
