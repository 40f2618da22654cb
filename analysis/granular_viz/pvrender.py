"""3D pictures through ParaView (pvpython under xvfb-run), for spheres.

render_paraview() writes a temporary XDMF sidecar, then runs _pv_render.py in pvpython headless.
Needs Debian's paraview, python3-paraview and xvfb (scripts/install-viz-deps.sh).
"""
from __future__ import annotations

import os
import random
import shutil
import subprocess
import tempfile

from granular_analysis import io

from . import xdmf

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_pv_render.py")


def pvpython_command() -> list[str]:
    """The headless pvpython command, or raise RuntimeError naming what is missing."""
    pv = shutil.which("pvpython") or shutil.which("pvbatch")
    if pv is None:
        raise RuntimeError("pvpython not found: run scripts/install-viz-deps.sh (paraview, python3-paraview, xvfb)")
    if os.environ.get("DISPLAY"):
        return [pv]
    xv = shutil.which("xvfb-run")
    if xv is None:
        raise RuntimeError("xvfb-run not found (no DISPLAY): run scripts/install-viz-deps.sh")
    # -a picks a free display starting at -n; a random start avoids racing other xvfb-run users
    return [xv, "-a", "-n", str(random.randint(100, 30000)), pv]


def run_pvpython(args, timeout=600, attempts=3):
    """Run pvpython headless; retry when the X server was not reachable (an xvfb-run race)."""
    for k in range(attempts):
        p = subprocess.run(pvpython_command() + list(args), capture_output=True, text=True, timeout=timeout)
        if p.returncode == 0 or "bad X server connection" not in p.stderr:
            return p
    return p


def render_paraview(path, frame=-1, out="render3d.png", width=1000, height=1000, timeout=600) -> str:
    with io.StateFile(path) as sf:
        t = sf.frame_index(frame)
        if sf.dim != 3:
            raise ValueError(f"{path}: the ParaView view is for 3D files")
    out = os.path.abspath(out)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="granular_viz_pv_") as d:
        side = xdmf.write_xdmf(path, os.path.join(d, "state.xmf"), force=True)
        tmp = os.path.join(d, "out.png")
        p = run_pvpython([SCRIPT, side, str(t), tmp, str(width), str(height), os.path.basename(str(path))],
                         timeout=timeout)
        if p.returncode != 0 or not os.path.exists(tmp):
            tail = (p.stderr or p.stdout).strip().splitlines()[-5:]
            raise RuntimeError("pvpython failed: " + " | ".join(tail))
        shutil.move(tmp, out)
    return out
