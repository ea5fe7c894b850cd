"""tools/validation_figures.py: the thesis C.1-C.8 equivalents and the references they are drawn against."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
import validation_figures as vf  # noqa: E402  (tools/validation_figures.py)
from salacia.post import neptunus  # noqa: E402

DPI = 60


def _valid_png(path):
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        w, h = im.size
    assert w == round(neptunus.THESIS_WIDTH_IN * DPI) and 2.5 * DPI <= h <= 6.0 * DPI, (path.name, w, h)


@pytest.fixture(scope="module")
def krause_fe(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    written, checks = vf.make_validation_figures(out, ("krause", "fe"), dpi=DPI, fast=True)
    return out, written, {(c.figure, c.quantity.split(" (")[0]): c for c in checks}


def test_krause_and_fe_figures_written(krause_fe):
    out, written, _ = krause_fe
    assert {p.stem for p in written} == {"C1_krause_torque", "C2_krause_speed", "C3_krause_rotor_current",
                                         "C4_krause_stator_current", "C5_krause_torque_speed", "C_fe_cantilever"}
    for path in written:
        _valid_png(path)
    lines = (out / "checks.csv").read_text().strip().splitlines()
    assert len(lines) == 1 + 6 and all(len(line.split(",")) == 6 for line in lines)


def test_krause_settles_on_the_equivalent_circuit_point(krause_fe):
    checks = krause_fe[2]
    # after the T_B step the machine settles at the T-circuit point (≈ 1786 rpm, 456 A);
    # rtol 1e-7 and 2 s of settling leave < 1e-5 (speed) and < 1e-4 (current, ripple of the mean)
    assert checks[("krause_speed", "settled speed after the T_B step")].rel_error < 1e-5
    assert checks[("krause_speed", "settled speed after the T_B step")].reference == pytest.approx(1786.4, abs=0.1)
    assert checks[("krause_stator_current", "settled stator current")].rel_error < 1e-4
    assert checks[("krause_torque", "settled torque")].rel_error < 1e-5
    # the held-speed torque of the flux ODE is the steady state of the same circuit: after 0.6 s
    # of settling (decay ≈ 18 1/s above 15 % speed) the worst point is within 1e-4
    worst = next(c for k, c in checks.items() if k[0] == "krause_torque_speed")
    assert worst.rel_error < 1e-4


def test_fe_cantilever_matches_exact_timoshenko_and_euler_bernoulli(krause_fe):
    checks = krause_fe[2]
    # the Timoshenko beam element is exact at the nodes for end loads: round-off only
    assert checks[("fe_cantilever", "tip deflection")].rel_error < 1e-10
    # consistent-mass Euler-Bernoulli converges as h^4: 32 elements give ~1e-8 on mode 1
    assert next(c for k, c in checks.items() if k[1].startswith("f1")).rel_error < 1e-6
    data = vf.cantilever_data(n_static=4, n_elements=(4, 8))
    np.testing.assert_allclose(data["u_fe"], np.interp(data["z"], data["z_fine"], data["u_timoshenko"]),
                               rtol=1e-3, atol=1e-12)  # nodes vs the 200-point exact curve (interpolation error)
    err = np.abs(data["f_fe"] / data["f_eb"] - 1.0)
    assert np.all(err[1] < err[0] / 10.0)  # halving h divides the error by ~16 (h^4)


def test_hull_figures_with_coarse_bem_and_cache(tmp_path):
    cache = tmp_path / "bem"
    t0 = time.perf_counter()
    written, checks = vf.make_validation_figures(tmp_path / "fig", ("hull",), dpi=DPI, cache_dir=cache,
                                                 panel_size=3.0, n_omega=5)
    t_first = time.perf_counter() - t0
    assert {p.stem for p in written} == {"C6_hull_added_mass", "C7_hull_damping", "C8_hull_excitation"}
    for path in written:
        _valid_png(path)
    by_name = {c.quantity.split(" at")[0]: c for c in checks}
    # long-wave limit of the heave excitation is the hydrostatic ρ g L B; at ω = 0.1 rad/s in 40 m
    # (kL ≈ 0.3) the Froude-Krylov and diffraction corrections are a few per cent
    assert by_name["|X3|"].rel_error < 0.05
    # Haskind: radiation damping from the far field of the diffraction solution; 3 m panels and
    # 15° heading steps agree within a few per cent
    assert by_name["B33"].rel_error < 0.03 and by_name["B55"].rel_error < 0.03
    assert list(cache.glob("*.nc")), "BEM result not cached"
    t0 = time.perf_counter()
    vf.hull_data(3.0, 5, cache_dir=cache)
    assert time.perf_counter() - t0 < max(0.5 * t_first, 1.0)  # second call reads the cache


def test_command_line_errors(tmp_path, capsys):
    assert vf.main(["--out", str(tmp_path), "--dpi", "5"]) == 2
    assert "--dpi 5 out of range" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        vf.main(["--out", str(tmp_path), "--only", "wind"])
