"""Validation of the seabed curve generator and its files (docs/theory/seabed.md; thesis 3.2.4).

References: bearing-capacity formulas of SNAME T&R 5-5A §6.2 / ISO 19905-1 A.9.3 written
out by hand here (not through the module's helpers) and the published N_q, N_γ table;
the elastic footing stiffnesses K_H, K_R (SNAME 5-5A §5.5); the shipped curve files
against the generator command recorded in their header and in seabed_curves/README.md;
the loader's errors on bad files.  The contact law: tests/test_seabed.py.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from salacia.seabed import curves as sbc

ROOT = Path(__file__).resolve().parents[1]
CURVES = ROOT / "seabed_curves"
SPUDCAN = sbc.Spudcan()  # R 8 m, h 2.5 m, underside 13°
CURVE_ARRAYS = ("p_vertical", "v_vertical", "p_horizontal", "u_horizontal", "h_horizontal",
                "p_rotational", "theta_rotational", "m_rotational")
R, ALPHA = 8.0, math.radians(13.0)
H_CONE = R * math.tan(ALPHA)


def _geometry(p):
    """Hand version of the conical spudcan's bearing diameter and depth (ISO 19905-1 A.9.3.2.1)."""
    if p < H_CONE:
        return 2.0 * p / math.tan(ALPHA), 0.0
    return 2.0 * R, p - H_CONE


# --------------------------------------------------------------------------- curve generator


@pytest.mark.parametrize("phi_deg, nq_table, ng_table", [(30.0, 18.40, 22.40), (35.0, 33.30, 48.03)])
def test_sand_factors_match_published_vesic_table(phi_deg, nq_table, ng_table):
    # Reference: Vesić (1973) table as reproduced in Das, Principles of Foundation
    # Engineering, Table 3.3; 2e-4 relative = the table's 4 printed digits
    nq, ng = sbc.sand_bearing_factors(math.radians(phi_deg))
    assert nq == pytest.approx(nq_table, rel=2e-4)
    assert ng == pytest.approx(ng_table, rel=2e-4)


@pytest.mark.parametrize("p", [0.6, 1.5, 5.0, 12.0, 20.0])
def test_sand_capacity_equals_hand_computation(p):
    # Reference: SNAME 5-5A eq. 6.3 for a circular footing, written out here:
    # V = A (0.5 γ' B N_γ s_γ + γ' D N_q s_q d_q), s_γ 0.6, s_q 1 + tanφ,
    # d_q = 1 + 2 tanφ (1 − sinφ)² κ, κ = D/B (D ≤ B) or arctan(D/B)
    phi, gamma = math.radians(30.0), 10.0e3
    nq = math.exp(math.pi * math.tan(phi)) * math.tan(math.radians(45.0) + phi / 2) ** 2
    ng = 2.0 * (nq + 1.0) * math.tan(phi)
    b, d = _geometry(p)
    kappa = d / b if d <= b else math.atan(d / b)
    d_q = 1.0 + 2.0 * math.tan(phi) * (1.0 - math.sin(phi)) ** 2 * kappa
    q = 0.5 * gamma * b * ng * 0.6 + gamma * d * nq * (1.0 + math.tan(phi)) * d_q
    v_hand = q * math.pi * b**2 / 4.0
    v = float(sbc.vertical_capacity(sbc.SOILS["medium_dense_sand"], SPUDCAN, p))
    # same formula, different arithmetic order: 1e-12 relative is rounding only
    assert v == pytest.approx(v_hand, rel=1e-12)
    # and the shipped default curve at a grid point (p on the 0.05 m grid) agrees too
    shipped = sbc.load_curves(CURVES / "medium_dense_sand")
    assert np.interp(p, shipped.p_vertical, shipped.v_vertical) == pytest.approx(v_hand, rel=1e-9)


@pytest.mark.parametrize("p", [1.0, 4.0, 10.0, 20.0])
def test_clay_capacity_equals_hand_computation(p):
    # Reference: SNAME 5-5A eq. 6.1, V = A (s_u N_c + γ'D), Skempton N_c = 6 (1 + 0.2 D/B) ≤ 9
    # (shape factor included), s_u = s_u0 + k D at the bearing depth
    b, d = _geometry(p)
    n_c = min(6.0 * (1.0 + 0.2 * d / b), 9.0)
    s_u = 10.0e3 + 1.5e3 * d
    v_hand = (s_u * n_c + 6.0e3 * d) * math.pi * b**2 / 4.0
    v = float(sbc.vertical_capacity(sbc.SOILS["soft_clay"], SPUDCAN, p))
    assert v == pytest.approx(v_hand, rel=1e-12)  # rounding only


def test_clay_depth_factor_caps_at_nine():
    # Reference: Skempton (1951): N_c of a deep circular footing = 9, reached at D/B = 2.5
    assert float(sbc.clay_bearing_factor(0.0, 16.0)) == 6.0
    assert float(sbc.clay_bearing_factor(16.0, 16.0)) == pytest.approx(7.2, rel=1e-15)
    assert float(sbc.clay_bearing_factor(40.0, 16.0)) == pytest.approx(9.0, rel=1e-15)
    assert float(sbc.clay_bearing_factor(100.0, 16.0)) == 9.0


def test_sand_over_clay_punching_capacity_equals_hand_computation():
    # Reference: Hanna & Meyerhof (1980) as SNAME 5-5A eq. 6.8, written out at p = 4 m
    # (bearing level in the 5 m sand, H = h_s − D of sand left above the clay):
    # q = s_u N_c(h_s/B) + γ'_s D + 2 (H/B)(H γ'_s + 2 γ'_s D) K_s tanφ
    soil = sbc.SOILS["sand_over_soft_clay"]
    p = 4.0
    b, d = _geometry(p)
    h = 5.0 - d
    q_punch = (15.0e3 * 6.0 * (1.0 + 0.2 * 5.0 / b) + 10.0e3 * d
               + 2.0 * (h / b) * (h * 10.0e3 + 2.0 * 10.0e3 * d) * 2.5)
    v = float(sbc.vertical_capacity(soil, SPUDCAN, p))
    assert v == pytest.approx(q_punch * math.pi * b**2 / 4.0, rel=1e-12)  # rounding only
    # below the interface: clay with the sand's overburden γ'_s h_s + γ'_c (D − h_s)
    p = 12.0
    b, d = _geometry(p)
    z = d - 5.0
    q_clay = (15.0e3 + 1.5e3 * z) * 6.0 * (1.0 + 0.2 * d / b) + 10.0e3 * 5.0 + 6.0e3 * z
    v = float(sbc.vertical_capacity(soil, SPUDCAN, p))
    assert v == pytest.approx(q_clay * math.pi * b**2 / 4.0, rel=1e-12)


def test_sand_over_clay_curve_peaks_then_drops_punch_through():
    # Reference: punch-through (SNAME 5-5A §6.2.3): capacity falls as the spudcan nears
    # the clay, lowest at the sand/clay interface, then rises with s_u and depth
    c = sbc.load_curves(CURVES / "sand_over_soft_clay")
    p, v = c.p_vertical, c.v_vertical
    interface = 5.0 + H_CONE  # bearing level reaches the clay
    before = p < interface
    i_peak = int(np.argmax(np.where(before, v, -np.inf)))
    after = p >= p[i_peak]
    i_min = i_peak + int(np.argmin(v[after][p[after] < interface + 2.0]))
    assert H_CONE < p[i_peak] < interface - 0.5, p[i_peak]
    assert abs(p[i_min] - interface) <= 0.05 + 1e-12  # 0.05 m = the curve's grid step
    drop = 1.0 - v[i_min] / v[i_peak]
    assert drop > 0.15, drop  # measured 19.5 %: a clear punch-through, not a wiggle
    assert v[-1] > v[i_peak]  # deep in the clay the capacity recovers
    # the sand alone would have carried far more: punching governs
    sand = sbc.Soil("sand_only", "sand", friction_angle_deg=35.0, interface_friction_angle_deg=30.0,
                   unit_weight_sand=10.0e3)
    assert float(sbc.vertical_capacity(sand, SPUDCAN, p[i_peak])) > 10.0 * v[i_peak]


def test_lateral_branches_follow_elastic_footing_stiffness_then_cap():
    # Reference: SNAME 5-5A eq. 5.6-5.7, K_H = 16GB(1−ν)/(7−8ν), K_R = GB³/(3(1−ν)); caps
    # H ≤ V tanδ, M ≤ 0.075 B V (sand)
    c = sbc.load_curves(CURVES / "medium_dense_sand")
    g, nu, b = 20.0e6, 0.3, 16.0
    i = 100  # p = 5 m, full base in contact
    p = c.p_horizontal[i]
    k_h = 16.0 * g * b * (1.0 - nu) / (7.0 - 8.0 * nu)
    k_r = g * b**3 / (3.0 * (1.0 - nu))
    v = float(sbc.vertical_capacity(sbc.SOILS["medium_dense_sand"], SPUDCAN, p))
    h_max, m_max = v * math.tan(math.radians(25.0)), 0.075 * b * v
    np.testing.assert_allclose(c.h_horizontal[i], np.minimum(k_h * c.u_horizontal, h_max), rtol=1e-12)
    np.testing.assert_allclose(c.m_rotational[i], np.minimum(k_r * c.theta_rotational, m_max), rtol=1e-12)
    assert c.h_horizontal[i, -1] == pytest.approx(h_max, rel=1e-12)  # the cap is reached on the axis


# --------------------------------------------------------------------------- shipped curves


def _readme_commands():
    text = (CURVES / "README.md").read_text(encoding="utf-8")
    return re.findall(r"python -m salacia\.seabed\.curves generate [^\n`;]*", text)


@pytest.mark.parametrize("soil", sorted(sbc.SOILS))
def test_shipped_curves_equal_the_documented_generator_command(soil, tmp_path, monkeypatch):
    # Reference: the command recorded in the header and listed in seabed_curves/README.md,
    # run now.  The text (format line, metadata, units header, row and column counts) must
    # match exactly; the numbers to rtol 1e-12 of each column's largest magnitude: they are
    # written with 17 significant digits, and a new numpy/scipy may move the last ulp of a
    # root or an integral (~1e-16 relative), while a changed generator moves them by far more.
    shipped = sbc.load_curves(CURVES / soil)
    command = shipped.metadata["command"]
    assert command in [c.strip() for c in _readme_commands()], command
    args = command.split()[3:]  # after "python -m salacia.seabed.curves"
    assert args[args.index("--out") + 1] == f"seabed_curves/{soil}"
    monkeypatch.chdir(tmp_path)
    assert sbc.main(args) == 0
    for name in sbc.FILE_NAMES.values():
        _assert_same_curve_file(tmp_path / "seabed_curves" / soil / name, CURVES / soil / name)


def _assert_same_curve_file(new_path, shipped_path, rtol=1e-12):
    """Comment and header lines equal; the numeric table equal to ``rtol`` of each column's range."""
    new_lines = new_path.read_text(encoding="utf-8").splitlines()
    old_lines = shipped_path.read_text(encoding="utf-8").splitlines()
    assert len(new_lines) == len(old_lines), new_path.name
    start = _header_index(old_lines)
    assert new_lines[:start] == old_lines[:start], new_path.name
    head_new, head_old = new_lines[start].split(","), old_lines[start].split(",")
    n_text = sum(1 for cell in head_old if not _is_number(cell))
    assert head_new[:n_text] == head_old[:n_text], new_path.name
    np.testing.assert_allclose(np.array(head_new[n_text:], float), np.array(head_old[n_text:], float),
                               rtol=rtol, err_msg=f"{new_path.name} column axis")
    table_new = np.array([row.split(",") for row in new_lines[start + 1:]], float)
    table_old = np.array([row.split(",") for row in old_lines[start + 1:]], float)
    scale = np.maximum(np.abs(table_old).max(axis=0), np.finfo(float).tiny)
    np.testing.assert_allclose(table_new / scale, table_old / scale, rtol=0.0, atol=rtol,
                               err_msg=new_path.name)


def _is_number(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def test_generator_command_line_runs_as_module(tmp_path):
    # Reference: the documented entry point works outside the repository; the subprocess's
    # set equals one generated here to rtol 1e-12 (same libraries, but no bit-for-bit claim)
    import subprocess
    import sys

    out = tmp_path / "clay"
    res = subprocess.run([sys.executable, "-m", "salacia.seabed.curves", "generate", "--soil", "soft_clay",
                          "--out", str(out), "--n-points", "21", "--p-max", "5"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert res.returncode == 0, res.stderr
    loaded = sbc.load_curves(out)
    ref = sbc.generate_curves(sbc.SOILS["soft_clay"], SPUDCAN, 5.0, 21, command=loaded.metadata["command"])
    assert loaded.metadata == ref.metadata
    for name in CURVE_ARRAYS:
        np.testing.assert_allclose(getattr(loaded, name), getattr(ref, name), rtol=1e-12, atol=0.0, err_msg=name)


# --------------------------------------------------------------------------- bad files


def _write_set(folder):
    curves = sbc.generate_curves(sbc.SOILS["medium_dense_sand"], SPUDCAN, 5.0, 11, 5)
    sbc.write_curves(folder, curves)
    return folder


def _header_index(lines):
    return next(i for i, s in enumerate(lines) if i > 0 and not s.startswith("#"))


def _corrupt(folder, kind, edit):
    """Apply ``edit(lines, header_index) -> 1-based line number`` to one file."""
    path = folder / sbc.FILE_NAMES[kind]
    lines = path.read_text(encoding="utf-8").splitlines()
    line_no = edit(lines, _header_index(lines))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path, line_no


def _row(lines, h, k, fn):
    cells = lines[h + 1 + k].split(",")
    lines[h + 1 + k] = ",".join(fn(cells))
    return h + 2 + k


BAD_EDITS = {
    "malformed_row": ("vertical", lambda L, h: _row(L, h, 3, lambda c: c[:1]), "malformed row"),
    "not_a_number": ("vertical", lambda L, h: _row(L, h, 4, lambda c: [c[0], "12.5.3"]),
                     "not a number"),
    "non_monotonic_penetration": ("vertical", lambda L, h: _row(L, h, 5, lambda c: ["0.1"] + c[1:]),
                                  "not strictly increasing"),
    "repeated_penetration": ("rotational", lambda L, h: _row(L, h, 2, lambda c: [L[h + 2].split(",")[0]] + c[1:]),
                             "not strictly increasing"),
    "negative_force": ("vertical", lambda L, h: _row(L, h, 6, lambda c: [c[0], "-" + c[1]]), "negative"),
    "negative_table_force": ("horizontal", lambda L, h: _row(L, h, 7, lambda c: c[:3] + ["-1.0"] + c[4:]),
                             "negative"),
    "wrong_units_header": ("vertical", lambda L, h: (L.__setitem__(h, "penetration_m,vertical_force_kN"), h + 1)[1],
                           "units header"),
    "wrong_table_units": ("horizontal", lambda L, h: (L.__setitem__(h, L[h].replace("horizontal_force_N", "horizontal_force_kN")), h + 1)[1],
                          "units header"),
    "non_monotonic_columns": ("rotational", lambda L, h: (L.__setitem__(h, ",".join(
        L[h].split(",")[:3] + [L[h].split(",")[2]] + L[h].split(",")[4:])), h + 1)[1], "column axis"),
    "missing_format_line": ("horizontal", lambda L, h: (L.__setitem__(0, "# some other csv"), 1)[1], "format line"),
}


@pytest.mark.parametrize("case", sorted(BAD_EDITS))
def test_bad_csv_raises_error_naming_file_and_line(case, tmp_path):
    # Reference: the error names the file and the offending line
    folder = _write_set(tmp_path / "set")
    sbc.load_curves(folder)  # the untouched set loads
    kind, edit, words = BAD_EDITS[case]
    path, line_no = _corrupt(folder, kind, edit)
    with pytest.raises(sbc.SeabedCurveError) as info:
        sbc.load_curves(folder)
    err = info.value
    assert Path(err.path) == path
    assert err.line == line_no
    assert f"{path}, line {line_no}" in str(err) and words in str(err), str(err)


def test_mixed_generations_are_rejected(tmp_path):
    # Reference: the three files must come from one generation (same header metadata)
    a = _write_set(tmp_path / "a")
    sbc.write_curves(tmp_path / "b", sbc.generate_curves(sbc.SOILS["soft_clay"], SPUDCAN, 5.0, 11, 5))
    (a / sbc.FILE_NAMES["rotational"]).write_bytes((tmp_path / "b" / sbc.FILE_NAMES["rotational"]).read_bytes())
    with pytest.raises(sbc.SeabedCurveError, match="seabedRotational.csv.*one generation"):
        sbc.load_curves(a)


# --------------------------------------------------------------------------- incomplete files


def _copy_shipped(tmp_path, soil="medium_dense_sand"):
    import shutil

    folder = tmp_path / soil
    shutil.copytree(CURVES / soil, folder)
    return folder


def test_truncated_vertical_curve_cannot_load(tmp_path):
    # Reference: a seabedVertical.csv cut after 89 of its 401 rows must not load: the
    # extrapolated slope would turn the seabed force into tension.  The header
    # declares n_points=401: a file holding fewer rows is refused, naming file and line.
    folder = _copy_shipped(tmp_path)
    path = folder / sbc.FILE_NAMES["vertical"]
    lines = path.read_text(encoding="utf-8").splitlines()
    h = _header_index(lines)
    kept = lines[:h + 1 + 89]
    path.write_text("\n".join(kept) + "\n", encoding="utf-8")
    with pytest.raises(sbc.SeabedCurveError) as info:
        sbc.load_curves(folder)
    err = info.value
    assert Path(err.path) == path and err.line == len(kept)
    assert "truncated: 89 data rows" in str(err) and "n_points=401" in str(err)


def test_truncated_table_and_column_count_cannot_load(tmp_path):
    folder = _copy_shipped(tmp_path)
    path = folder / sbc.FILE_NAMES["horizontal"]
    lines = path.read_text(encoding="utf-8").splitlines()
    path.write_text("\n".join(lines[:-1]) + "\n", encoding="utf-8")  # last row lost
    with pytest.raises(sbc.SeabedCurveError, match="truncated: 400 data rows"):
        sbc.load_curves(folder)
    folder = _copy_shipped(tmp_path / "b")
    path = folder / sbc.FILE_NAMES["rotational"]
    lines = path.read_text(encoding="utf-8").splitlines()
    h = _header_index(lines)
    lines[h:] = [",".join(s.split(",")[:-1]) for s in lines[h:]]  # last column dropped everywhere
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(sbc.SeabedCurveError, match="40 columns in the units header.*n_columns=41"):
        sbc.load_curves(folder)


def test_undeclared_row_count_is_refused(tmp_path):
    # a file without n_points cannot be checked for completeness: the format requires it
    folder = _write_set(tmp_path / "set")
    for name in sbc.FILE_NAMES.values():
        path = folder / name
        path.write_text(path.read_text(encoding="utf-8").replace("n_points=11; ", ""), encoding="utf-8")
    with pytest.raises(sbc.SeabedCurveError, match="n_points= missing"):
        sbc.load_curves(folder)


@pytest.mark.parametrize("kind, edit, words", [
    # penetration in mm: 1000 x the metres (p_max 5 m → 5000)
    ("vertical", lambda cells, col: [repr(float(cells[0]) * 1000.0)] + cells[1:], "not mm"),
    # forces in MN instead of N
    ("vertical", lambda cells, col: cells[:1] + [repr(float(cells[1]) / 1e6)], "not kN or MN"),
])
def test_implausible_units_are_refused(tmp_path, kind, edit, words):
    # Reference: seabed_curves.PLAUSIBLE_* — penetration <= 200 m, vertical capacity >= 10 kN
    folder = _write_set(tmp_path / "set")
    path = folder / sbc.FILE_NAMES[kind]
    lines = path.read_text(encoding="utf-8").splitlines()
    h = _header_index(lines)
    for i in range(h + 1, len(lines)):
        lines[i] = ",".join(edit(lines[i].split(","), None))
    text = "\n".join(lines) + "\n"
    if words == "not mm":  # keep the declared p_max consistent, so the unit check is the one that trips
        text = text.replace("p_max_m=5.0", "p_max_m=5000.0")
        for other in ("horizontal", "rotational"):
            o = folder / sbc.FILE_NAMES[other]
            o.write_text(o.read_text(encoding="utf-8").replace("p_max_m=5.0", "p_max_m=5000.0"), encoding="utf-8")
    path.write_text(text, encoding="utf-8")
    with pytest.raises(sbc.SeabedCurveError, match=words):
        sbc.load_curves(folder)


def test_rotation_columns_in_degrees_are_refused(tmp_path):
    folder = _write_set(tmp_path / "set")
    path = folder / sbc.FILE_NAMES["rotational"]
    lines = path.read_text(encoding="utf-8").splitlines()
    h = _header_index(lines)
    cells = lines[h].split(",")
    lines[h] = ",".join(cells[:1] + [repr(float(c) * 180.0 / 3.141592653589793) for c in cells[1:]])
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(sbc.SeabedCurveError, match="not degrees"):
        sbc.load_curves(folder)


def test_non_utf8_byte_names_the_file_and_line(tmp_path):
    folder = _write_set(tmp_path / "set")
    path = folder / sbc.FILE_NAMES["vertical"]
    data = path.read_bytes().replace(b"file=vertical", b"file=vertical\xff", 1)
    path.write_bytes(data)
    with pytest.raises(sbc.SeabedCurveError) as info:
        sbc.load_curves(folder)
    assert info.value.line == 2 and "0xff" in str(info.value) and str(path) in str(info.value)
