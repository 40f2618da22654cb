"""granular_viz command line: xdmf, render, animate.

  /usr/bin/python3 -m granular_viz xdmf FILE.h5 [--out FILE.xmf] [--force]
  /usr/bin/python3 -m granular_viz render FILE.h5 [--frame -1] [--view forces] --out pic.png
  /usr/bin/python3 -m granular_viz animate RUN.h5 --out shear.gif [--fps 8] [--every 1]

Exit codes: 0 ok, 1 bad input or output, 2 usage.  Errors are one line: "granular_viz: reason".
"""
from __future__ import annotations

import argparse
import sys


def _size(s: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in s.lower().split("x"))
        if w < 16 or h < 16:
            raise ValueError
        return w, h
    except ValueError:
        raise argparse.ArgumentTypeError(f"--size wants WIDTHxHEIGHT in pixels, got {s!r}")


def main(argv=None) -> int:
    from . import __version__

    ap = argparse.ArgumentParser(prog="granular_viz", description="Visualise granular state and run files.")
    ap.add_argument("--version", action="version", version=f"granular_viz {__version__}")
    sub = ap.add_subparsers(dest="cmd", required=True)

    x = sub.add_parser("xdmf", help="write an XDMF 2 sidecar (FILE.xmf + FILE.xmf.h5) for ParaView")
    x.add_argument("file")
    x.add_argument("--out", help="sidecar path (default: next to FILE, .h5 -> .xmf)")
    x.add_argument("--force", action="store_true", help="replace an existing sidecar")

    r = sub.add_parser("render", help="render one frame to a PNG")
    r.add_argument("file")
    r.add_argument("--frame", type=int, default=-1, help="frame index, negative from the end (default -1)")
    r.add_argument("--view", choices=["packing", "forces", "current", "forces3d"],
                   help="default: forces3d for 3D files, forces when contacts carry force, else packing")
    r.add_argument("--engine", choices=["matplotlib", "paraview"], default="matplotlib",
                   help="forces3d only: paraview renders spheres and tubes through pvpython under xvfb-run")
    r.add_argument("--size", type=_size, default=(1000, 1000), help="WIDTHxHEIGHT pixels (default 1000x1000)")
    r.add_argument("--dpi", type=int, default=100)
    r.add_argument("--out", required=True)

    a = sub.add_parser("animate", help="animate a 2D run's force network over its frames (GIF or MP4)")
    a.add_argument("file")
    a.add_argument("--out", required=True, help=".gif (Pillow) or .mp4 (ffmpeg)")
    a.add_argument("--fps", type=float, default=6.0)
    a.add_argument("--every", type=int, default=1, help="use every k-th frame")
    a.add_argument("--max-frames", type=int, default=400)
    a.add_argument("--scale", choices=["frame", "run"], default="frame",
                   help="line width relative to each frame's mean f_n, or to the whole run's")
    a.add_argument("--size", type=_size, default=(800, 900))
    a.add_argument("--dpi", type=int, default=100)

    args = ap.parse_args(argv)
    try:
        if args.cmd == "xdmf":
            from .xdmf import write_xdmf

            print(write_xdmf(args.file, args.out, args.force))
        elif args.cmd == "render":
            if args.engine == "paraview":
                from .pvrender import render_paraview

                print(render_paraview(args.file, args.frame, args.out, args.size[0], args.size[1]))
            else:
                from .render import render

                print(render(args.file, args.frame, args.out, args.view, args.size[0], args.size[1], args.dpi))
        elif args.cmd == "animate":
            from .animate import animate

            print(animate(args.file, args.out, fps=args.fps, every=args.every, max_frames=args.max_frames,
                          scale=args.scale, width=args.size[0], height=args.size[1], dpi=args.dpi))
    except (OSError, ValueError, IndexError, KeyError, RuntimeError) as e:
        print(f"granular_viz: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
