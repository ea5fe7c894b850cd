"""3D animation of a Salacia run: hull (box), truss leg (all members), spudcan, seabed
plane and still-water level, with a time label.

    python animator.py RUN_ID [--t0 T0] [--t1 T1] [--speed S] [--scale K] [--fps F]
                       [--dpi DPI] [--out PATH] [--output-dir output]

``--speed``: simulated seconds per second of video (default 5); ``--scale``:
magnification of the leg deformation relative to its mean translation (default 1: true
scale; 50-200 makes bending visible); ``--fps``: frames per second (default 10).
Written to ``<output-dir>/<run-id>/animation.mp4`` through the ffmpeg binary bundled by
the ``imageio-ffmpeg`` dependency (no system package needed; an ``ffmpeg`` on PATH if that
wheel has no binary for the platform), else ``animation.gif`` (Pillow); a progress bar
shows while frames are rendered.  The leg for ParaView: ``python -m salacia.post.vtk_export``.
"""

from __future__ import annotations

import argparse
import logging
import sys

from salacia.post import animation
from salacia.post import neptunus


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_id", metavar="RUN_ID", help="run id under --output-dir")
    parser.add_argument("--t0", type=float, default=None, help="first simulated time shown (s)")
    parser.add_argument("--t1", type=float, default=None, help="last simulated time shown (s)")
    parser.add_argument("--speed", type=float, default=5.0, help="simulated seconds per video second (> 0)")
    parser.add_argument("--scale", type=float, default=1.0, help="deformation magnification (>= 0)")
    parser.add_argument("--fps", type=float, default=10.0, help="frames per second of the video (> 0)")
    parser.add_argument("--dpi", type=int, default=100, help="resolution of the frames (10-600)")
    parser.add_argument("--out", default=None, help="output file (.mp4 or .gif); default in the run folder")
    parser.add_argument("--output-dir", default="output", help="folder holding the run folders")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if not 10 <= args.dpi <= 600:
        print(f"animator: error: --dpi {args.dpi} out of range; allowed 10-600", file=sys.stderr)
        return 2
    try:
        run = neptunus.load_run(args.run_id, args.output_dir)
        result = animation.render_animation(run, out=args.out, t0=args.t0, t1=args.t1, speed=args.speed,
                                           scale=args.scale, fps=args.fps, dpi=args.dpi,
                                           progress=not args.no_progress)
    except (neptunus.RunNotFoundError, ValueError) as exc:
        print(f"animator: error: {exc}", file=sys.stderr)
        return 2
    if run.note:
        logging.getLogger("animator").warning("run %s is %s", run.run_id, run.note)
    print(f"{result.path} ({result.kind}, {result.n_frames} frames, "
          f"t = {result.times[0]:.6g}-{result.times[-1]:.6g} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
