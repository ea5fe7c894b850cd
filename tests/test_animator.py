"""animator.py and the animation helpers of salacia.post.neptunus on synthetic runs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

import animator
from salacia.post import animation
from salacia.post import neptunus
from tests._synthetic_run import write_synthetic_run


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("output")
    write_synthetic_run(out, "full", duration=2.0, rate=10.0)
    write_synthetic_run(out, "killed", duration=2.0, rate=10.0, stop_at=1.0)
    return out


def _gif_frames(path):
    with Image.open(path) as im:
        return im.n_frames, im.size


def test_gif_has_the_expected_frame_count(runs, tmp_path):
    out = tmp_path / "anim.gif"
    rc = animator.main(["full", "--output-dir", str(runs), "--t0", "0.5", "--t1", "1.5", "--speed", "1",
                        "--fps", "4", "--scale", "50", "--dpi", "30", "--out", str(out), "--no-progress"])
    assert rc == 0
    n, size = _gif_frames(out)
    # 1 s of simulation at 1 s per video second and 4 frames/s: frames at 0.5, 0.75, ..., 1.5 s
    assert n == 5
    assert size == (round(neptunus.THESIS_WIDTH_IN * 30), 150)  # 6.3 x 5 in at 30 dpi


def test_default_output_in_run_folder_and_incomplete_run(runs):
    run = neptunus.load_run("killed", runs)
    res = animation.render_animation(run, speed=1.0, fps=3.0, dpi=25, progress=False)
    # the killed run holds 0-1 s: frames every 1/3 s → 4 frames, written next to its results
    assert res.path.parent == runs / "killed" and res.n_frames == 4
    if res.kind == "gif":
        assert _gif_frames(res.path)[0] == 4
    np.testing.assert_allclose(res.times, [0.0, 1 / 3, 2 / 3, 1.0], atol=1e-12)


def test_mp4_with_the_bundled_ffmpeg(runs, tmp_path):
    """MP4 on a machine without a system ffmpeg: imageio-ffmpeg's bundled binary (a
    dependency) drives matplotlib's FFMpegWriter.  Reference: 2 s of the run at 2 s per
    video second and 2 frames/s → frames at 0, 1, 2 s: 3 frames, counted back by ffmpeg."""
    import imageio_ffmpeg

    res = animation.render_animation(neptunus.load_run("full", runs), out=tmp_path / "a.mp4", speed=2.0,
                                    fps=2.0, dpi=30, progress=False)
    assert res.kind == "mp4" and res.path.stat().st_size > 1000 and res.n_frames == 3
    n_frames, _ = imageio_ffmpeg.count_frames_and_secs(str(res.path))
    assert n_frames == 3
    with open(res.path, "rb") as f:
        assert f.read(12)[4:8] == b"ftyp"  # an ISO base media (MP4) file


def test_unknown_run_id_is_a_clear_error(runs, capsys):
    assert animator.main(["nope", "--output-dir", str(runs), "--no-progress"]) == 2
    assert "unknown run id 'nope'" in capsys.readouterr().err


def test_bad_arguments_are_clear_errors(runs, capsys):
    assert animator.main(["full", "--output-dir", str(runs), "--fps", "0", "--no-progress"]) == 2
    assert "must be > 0" in capsys.readouterr().err
    assert animator.main(["full", "--output-dir", str(runs), "--out", "x.avi", "--no-progress"]) == 2
    assert ".mp4 or .gif" in capsys.readouterr().err


def test_hull_rest_height_is_read_from_the_run_and_an_old_run_is_a_clear_error(runs, tmp_path, capsys):
    """The animation places the hull at the run's own hull_reference_position; a results.nc
    without it (an older version's) is refused by name, not re-derived from config keys."""
    import xarray as xr

    run = neptunus.load_run("full", runs)
    assert neptunus.hull_reference_height(run) == pytest.approx(
        float(run.ds["hull_reference_position"].values[2]), rel=1e-12)
    old = tmp_path / "old"
    write_synthetic_run(old, "before", duration=1.0, rate=10.0)
    path = old / "before" / "results.nc"
    with xr.open_dataset(path, decode_times=False) as ds:
        stripped = ds.load().drop_vars("hull_reference_position")
    stripped.to_netcdf(path)
    assert animator.main(["before", "--output-dir", str(old), "--no-progress"]) == 2
    assert "no hull_reference_position" in capsys.readouterr().err


def test_frame_times_follow_speed_and_fps():
    # 10 s shown at 5 s per video second and 10 fps: a frame every 0.5 s, both ends included
    t = animation.frame_times(2.0, 12.0, fps=10.0, speed=5.0)
    assert t.size == 21 and t[0] == 2.0 and t[-1] == pytest.approx(12.0, abs=1e-12)


def test_interp_time_is_exact_for_linear_data():
    t = np.array([0.0, 1.0, 3.0])
    values = np.stack([2.0 * t + 1.0, -t], axis=1)
    got = animation.interp_time(t, values, np.array([0.5, 2.0, 5.0]))
    # linear data are reproduced exactly inside, held constant beyond the last sample
    np.testing.assert_allclose(got, [[2.0, -0.5], [5.0, -2.0], [7.0, -3.0]], atol=1e-14)


def test_scaled_leg_keeps_rigid_motion_and_magnifies_deformation():
    rng = np.random.default_rng(0)
    ref = rng.normal(size=(7, 3))
    r = ref - ref.mean(axis=0)
    theta = np.array([0.01, -0.02, 0.005])
    rigid = np.array([0.0, 0.0, -3.0]) + np.cross(theta, r)  # 3 m lowering and a small tilt
    bend = rng.normal(size=(7, 3)) * 1e-3
    # remove bend's own rigid part (least squares on the 6 rigid fields)
    A = np.concatenate([np.tile(np.eye(3), (7, 1)),
                        np.stack([np.cross(e, r).ravel() for e in np.eye(3)], axis=1)], axis=1)
    bend = (bend.ravel() - A @ np.linalg.lstsq(A, bend.ravel(), rcond=None)[0]).reshape(7, 3)
    disp = rigid + bend
    np.testing.assert_allclose(animation.scaled_leg_positions(ref, disp, 1.0), ref + disp, atol=1e-14)
    np.testing.assert_allclose(animation.scaled_leg_positions(ref, disp, 0.0), ref + rigid, atol=1e-12)
    np.testing.assert_allclose(animation.scaled_leg_positions(ref, disp, 100.0), ref + rigid + 100.0 * bend,
                               atol=1e-10)


def test_hull_box_corners_rigid_rotation():
    # a rigid rotation keeps the box's edge lengths and its centroid at the displaced origin
    q = np.array([0.3, -0.2, 0.1, 0.02, -0.03, 0.05])
    c = animation.hull_box_corners(q, 39.0, 60.0, 20.0, 8.0)
    np.testing.assert_allclose(c.mean(axis=0), [0.3, -0.2, 39.1], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(c[4] - c[0]), 60.0, rtol=1e-12)  # x edge
    np.testing.assert_allclose(np.linalg.norm(c[2] - c[0]), 20.0, rtol=1e-12)  # y edge
    r = animation.rotation_matrix(*q[3:])
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-14)
    assert math.isclose(np.linalg.det(r), 1.0, rel_tol=1e-12)
