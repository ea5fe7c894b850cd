"""The 3D animation of a run: hull box, truss leg (deformation magnified) and spudcan (docs/user-guide/outputs.md).

`render_animation` reads a `neptunus.Run` and writes an MP4 (ffmpeg: the binary bundled by
imageio-ffmpeg, `ffmpeg_executable`) or a GIF; the
frames are the results interpolated linearly in time (`frame_times`, `interp_time`).
`animator.py` is its command line.  Plain NumPy and matplotlib (Agg canvas).
"""

from __future__ import annotations

import logging
import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib import animation as mpl_animation
from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from salacia.post.neptunus import (STYLE, THESIS_WIDTH_IN, Run, hull_reference_height, leg_geometry,
                              spudcan_node_index)
from salacia.io.results import hull_displacement

log = logging.getLogger(__name__)

__all__ = ["rotation_matrix", "hull_box_corners", "scaled_leg_positions", "frame_times", "interp_time",
           "choose_writer", "ffmpeg_executable", "render_animation", "AnimationResult"]


def rotation_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation R = R_z(yaw) R_y(pitch) R_x(roll) (3, 3), angles in rad."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    r_x = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    r_y = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    r_z = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return r_z @ r_y @ r_x


_BOX_FACES = np.array([[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6],
                       [0, 2, 6, 4], [1, 3, 7, 5]])


def hull_box_corners(q_hull: np.ndarray, z_hull: float, length: float, width: float,
                     height: float) -> np.ndarray:
    """The 8 corners (8, 3) m of the hull box displaced by ``q_hull`` (6,) [m, rad]
    from its rest position with the centroid at (0, 0, z_hull)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    local = 0.5 * signs * np.array([length, width, height])
    q = np.asarray(q_hull, dtype=float)
    return local @ rotation_matrix(q[3], q[4], q[5]).T + np.array([q[0], q[1], z_hull + q[2]])


def scaled_leg_positions(ref: np.ndarray, disp: np.ndarray, scale: float) -> np.ndarray:
    """Node positions with the deformation magnified by ``scale``.

    The leg's rigid-body motion — the least-squares translation and small rotation of all
    its nodes (lowering by metres, tilting with the hull, swinging about the spudcan) — is
    kept true; only the displacement relative to it (bending, twist of the truss) is
    multiplied by ``scale``.  ``ref`` (n_node, 3), ``disp`` (..., n_node, 3) m →
    (..., n_node, 3) m.
    """
    ref = np.asarray(ref, dtype=float)
    disp = np.asarray(disp, dtype=float)
    n = ref.shape[0]
    r = ref - ref.mean(axis=0)
    # rigid field u = a + θ × r: rows [I, -[r]x] per node (6 unknowns)
    A = np.zeros((n, 3, 6))
    A[:, :, :3] = np.eye(3)
    A[:, 0, 4], A[:, 0, 5] = r[:, 2], -r[:, 1]
    A[:, 1, 3], A[:, 1, 5] = -r[:, 2], r[:, 0]
    A[:, 2, 3], A[:, 2, 4] = r[:, 1], -r[:, 0]
    A = A.reshape(3 * n, 6)
    flat = disp.reshape(disp.shape[:-2] + (3 * n,))
    rigid = (flat @ np.linalg.pinv(A).T) @ A.T
    rigid = rigid.reshape(disp.shape)
    return ref + rigid + scale * (disp - rigid)


# =========================================================================== animation


def frame_times(t_start: float, t_end: float, fps: float, speed: float) -> np.ndarray:
    """Simulated times of the animation frames: every ``speed/fps`` s from ``t_start``
    up to ``t_end`` (``speed``: simulated seconds per second of video)."""
    if not (fps > 0 and speed > 0):
        raise ValueError(f"fps {fps} and speed {speed} must be > 0")
    if t_end < t_start:
        raise ValueError(f"t_end {t_end} is before t_start {t_start}")
    n = int(math.floor((t_end - t_start) * fps / speed + 1e-9)) + 1
    return t_start + np.arange(n) * (speed / fps)


def interp_time(t_data: np.ndarray, values: np.ndarray, t_new: np.ndarray) -> np.ndarray:
    """Linear interpolation in time of ``values`` (n_t, ...) at ``t_new`` (k,),
    held constant outside the data; vectorised over the trailing dims."""
    t_data = np.asarray(t_data, dtype=float)
    values = np.asarray(values, dtype=float)
    t_new = np.asarray(t_new, dtype=float)
    if t_data.size == 1:
        return np.repeat(values[:1], t_new.size, axis=0)
    k = np.clip(np.searchsorted(t_data, t_new, side="right") - 1, 0, t_data.size - 2)
    s = np.clip((t_new - t_data[k]) / (t_data[k + 1] - t_data[k]), 0.0, 1.0)
    s = s.reshape((-1,) + (1,) * (values.ndim - 1))
    return (1.0 - s) * values[k] + s * values[k + 1]


def ffmpeg_executable() -> str | None:
    """The ffmpeg matplotlib should drive: the static binary bundled by the ``imageio-ffmpeg``
    wheel (a dependency, so MP4 works on a machine without system packages), else an
    ``ffmpeg`` on PATH; None if neither.  Sets ``matplotlib.rcParams["animation.ffmpeg_path"]``."""
    import matplotlib

    exe = None
    try:
        import imageio_ffmpeg

        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as exc:  # not installed, or no binary for this platform
        log.info("imageio-ffmpeg's ffmpeg not available (%s); looking for ffmpeg on PATH", exc)
        exe = shutil.which("ffmpeg")
    if exe:
        matplotlib.rcParams["animation.ffmpeg_path"] = exe
    return exe


def choose_writer(out: str | Path | None, fps: float, default_stem: Path):
    """The animation writer and output path: MP4 through ffmpeg (`ffmpeg_executable`) when
    matplotlib can drive it, else an animated GIF (PillowWriter).

    A requested ``.mp4`` without ffmpeg becomes ``.gif`` (logged).
    Returns ``(writer, path, kind)`` with kind ``"mp4"`` or ``"gif"``.
    """
    have_ffmpeg = ffmpeg_executable() is not None and mpl_animation.writers.is_available("ffmpeg")
    path = Path(out) if out is not None else Path(str(default_stem) + (".mp4" if have_ffmpeg else ".gif"))
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValueError(f"--out {path}: the animation is written as .mp4 or .gif")
    if suffix == ".mp4" and not have_ffmpeg:
        log.warning("ffmpeg not available: writing a GIF instead of %s", path)
        path, suffix = path.with_suffix(".gif"), ".gif"
    if suffix == ".mp4":
        return mpl_animation.FFMpegWriter(fps=fps, codec="h264", bitrate=2400,
                                          extra_args=["-pix_fmt", "yuv420p"]), path, "mp4"
    return mpl_animation.PillowWriter(fps=fps), path, "gif"


@dataclass(frozen=True)
class AnimationResult:
    """Where the animation went, how many frames, which writer."""

    path: Path
    n_frames: int
    kind: str
    times: np.ndarray = field(repr=False)


def _cylinder_faces(center_xy, z_bottom: float, radius: float, height: float, n: int = 24):
    phi = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    ring = np.stack([center_xy[0] + radius * np.cos(phi), center_xy[1] + radius * np.sin(phi)], 1)
    low = np.column_stack([ring, np.full(n, z_bottom)])
    high = np.column_stack([ring, np.full(n, z_bottom + height)])
    nxt = np.roll(np.arange(n), -1)
    sides = np.stack([low, low[nxt], high[nxt], high], axis=1)
    return [low, high, *sides]


def render_animation(run: Run, out: str | Path | None = None, t0: float | None = None,
                     t1: float | None = None, speed: float = 5.0, scale: float = 1.0,
                     fps: float = 10.0, dpi: int = 100, progress: bool = True,
                     size: tuple[float, float] = (THESIS_WIDTH_IN, 5.0)) -> AnimationResult:
    """3D animation of a run: hull box, all truss members, spudcan, seabed, still-water level.

    ``speed``: simulated seconds per second of video; ``scale``: magnification of the leg
    deformation (relative to its mean translation, `scaled_leg_positions`); ``fps``:
    frames per second.  Frames are the results interpolated linearly at `frame_times`.
    Written to ``out`` (default ``<run folder>/animation.mp4|gif``).
    """
    if not (scale >= 0 and math.isfinite(scale)):
        raise ValueError(f"--scale {scale} must be a finite number >= 0")
    for name in ("node_displacement", "node_reference_position", "element_nodes"):
        if not run.has(name):
            raise ValueError(f"run {run.run_id!r} has no {name}: cannot draw the leg")
    t = run.time
    if t.size == 0:
        raise ValueError(f"run {run.run_id!r}: no time written")
    lo = t[0] if t0 is None else max(t0, t[0])
    hi = t[-1] if t1 is None else min(t1, t[-1])
    if hi < lo:
        raise ValueError(f"run {run.run_id!r}: no output between t0 = {t0} and t1 = {t1} s "
                         f"(the run holds {t[0]:g}-{t[-1]:g} s)")
    times = frame_times(lo, hi, fps, speed)
    writer, path, kind = choose_writer(out, fps, run.path / "animation")
    path.parent.mkdir(parents=True, exist_ok=True)

    ref, ends, kind_e = leg_geometry(run)
    disp = interp_time(t, run.ds["node_displacement"].values, times)
    legs = scaled_leg_positions(ref, disp, scale)
    q_hull = (interp_time(t, hull_displacement(run.ds), times)
              if run.has("hull_translation", "hull_rotation") else np.zeros((times.size, 6)))
    spud_node = spudcan_node_index(ref, ends, kind_e)
    z_tip0 = run.value("leg", "spudcanClearance", 1.4)
    # the spudcan follows its node of the *scaled* leg (a magnified tilt would otherwise leave
    # the spudcan behind); its tip keeps the reference offset z_tip0 below that node's travel
    w_spud = legs[:, spud_node, :] - ref[spud_node]
    r_spud, h_spud = run.value("leg", "spudcanRadius", 8.0), run.value("leg", "spudcanHeight", 2.5)
    length, width = run.value("hull", "length", 60.0), run.value("hull", "width", 20.0)
    height = run.value("hull", "height", 8.0)
    z_hull = hull_reference_height(run)
    depth = run.value("sea", "waterDepth", 40.0)

    with rc_context(STYLE):
        fig = Figure(figsize=size, layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(projection="3d")
        half = 0.5 * max(length, width) + 5.0
        z_top = float(max(legs[..., 2].max(), z_hull + height))
        z_low = float(min(0.0, (z_tip0 + w_spud[:, 2]).min())) - 2.0
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_zlim(z_low, z_top + 2.0)
        ax.set_box_aspect((2 * half, 2 * half, z_top + 2.0 - z_low))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.view_init(elev=12, azim=-55)
        plane = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
        ax.add_collection3d(Poly3DCollection([np.column_stack([plane, np.zeros(4)])],
                                             facecolor="tan", alpha=0.45, edgecolor="saddlebrown"))
        ax.add_collection3d(Poly3DCollection([np.column_stack([plane, np.full(4, depth)])],
                                             facecolor="C0", alpha=0.12, edgecolor="C0"))
        members = Line3DCollection(legs[0][ends], colors="0.2", linewidths=0.6)
        ax.add_collection3d(members)
        hull = Poly3DCollection(list(hull_box_corners(q_hull[0], z_hull, length, width, height)[_BOX_FACES]),
                                facecolor="0.55", alpha=0.35, edgecolor="0.25", linewidths=0.5)
        ax.add_collection3d(hull)
        spud_xy = ref[spud_node, :2] + w_spud[0, :2]
        spudcan = Poly3DCollection(_cylinder_faces(spud_xy, z_tip0 + w_spud[0, 2], r_spud, h_spud),
                                   facecolor="C1", alpha=0.5, edgecolor="none")
        ax.add_collection3d(spudcan)
        label = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=9)
        note = f"  ({run.note})" if run.note else ""
        ax.set_title(f"run {run.run_id}: deformation × {scale:g}, {speed:g}× real time{note}", fontsize=8)
        bar = None
        if progress:
            from tqdm import tqdm
            from salacia.io.progress import mininterval

            bar = tqdm(total=times.size, desc=f"rendering {path.name}", unit="frame", mininterval=mininterval())
        try:
            with writer.saving(fig, str(path), dpi):
                for i, time_i in enumerate(times):
                    members.set_segments(legs[i][ends])
                    hull.set_verts(list(hull_box_corners(q_hull[i], z_hull, length, width, height)[_BOX_FACES]))
                    spud_xy = ref[spud_node, :2] + w_spud[i, :2]
                    spudcan.set_verts(_cylinder_faces(spud_xy, z_tip0 + w_spud[i, 2], r_spud, h_spud))
                    label.set_text(f"t = {time_i:7.2f} s")
                    writer.grab_frame()
                    if bar is not None:
                        bar.update(1)
        finally:
            if bar is not None:
                bar.close()
    return AnimationResult(path, int(times.size), kind, times)
