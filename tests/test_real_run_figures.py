"""visualiser.py and animator.py on a real (short) coupled run, not only the synthetic one:
a simulation of a few seconds, and every figure checked."""

import pytest
from PIL import Image

import animator
import visualiser
from salacia.config import load_config
from salacia.runner import run_simulation


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("output")
    cfg = load_config("config.ini", {"simulation.duration": "2.0", "control.law": "dtc",
                                     "output.rate": "20"})
    res = run_simulation(cfg, run_id="real", output_dir=out, progress=False)
    assert res.complete
    return out


def test_every_figure_of_a_real_run_is_a_valid_image(real_run):
    assert visualiser.main(["real", "--output-dir", str(real_run), "--dpi", "60"]) == 0
    pngs = sorted((real_run / "real" / "figures").glob("*.png"))
    names = {p.stem for p in pngs}
    for expected in ("hull_heave", "hull_surge", "hull_pitch", "leg_node_heave", "leg_extension", "leg_trace_3d",
                     "chord_axial_force", "seabed_force", "spudcan_displacement", "leg_moment", "pinion_force",
                     "machine_torque", "stator_current", "stator_flux", "slip", "rotor_speed",
                     "switching_rate", "mode_shapes", "rack_phase_difference", "load_sharing_spread"):
        assert expected in names, expected
    for p in pngs:
        with Image.open(p) as im:
            im.verify()
        with Image.open(p) as im:
            w, h = im.size
        assert 300 <= w <= 2000 and 150 <= h <= 2000, (p.name, w, h)


def test_animation_of_a_real_run_has_the_expected_frames(real_run, tmp_path):
    out = tmp_path / "real.gif"
    rc = animator.main(["real", "--output-dir", str(real_run), "--t0", "0", "--t1", "2", "--speed", "2",
                        "--fps", "2", "--scale", "100", "--dpi", "30", "--out", str(out), "--no-progress"])
    assert rc == 0
    with Image.open(out) as im:
        assert im.n_frames == 3  # 2 s at 2 s per video second, 2 frames/s: t = 0, 1, 2 s
