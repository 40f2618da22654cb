"""Animation of a 2D run's force network over its frames (GIF through Pillow, MP4 through ffmpeg).

Each frame shows the sheared periodic cell with the force network (width proportional to f_n,
red = sliding), drawn exactly as render's "forces" view, in fixed axes spanning every frame's cell
so that the cell's tilt under simple shear is visible.  When the run records observables, a strip
below plots the stress ratio (or the first of stress_ratio, pressure, ... found) against the
observable's time (the accumulated control strain) with a marker at the current frame: chains form while it rises and buckle where it drops.
"""
from __future__ import annotations

import os
import shutil

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402

from granular_analysis import io  # noqa: E402

from . import network, render  # noqa: E402

STRIP_CANDIDATES = ("stress_ratio", "deviatoric_stress_ratio", "pressure", "mean_pressure")


def _observable_at(sf, names):
    """(name, (time, value)) of the first scalar observable found among names."""
    for n in names:
        g = sf.observable_series(n)
        if g is not None and np.ndim(g[1]) == 1:
            return n, g
    return None, None


def _at_times(obs, times):
    """Observable value at each frame time (the last sample with time <= frame time)."""
    t, v = obs
    k = np.clip(np.searchsorted(t, np.asarray(times) + 1e-12 * (1 + np.abs(times)), side="right") - 1, 0, len(t) - 1)
    return v[k]


def animate(path, out, fps=6.0, every=1, max_frames=400, scale="frame", width=800, height=900, dpi=100) -> str:
    """Write the animation; return the output path."""
    ext = os.path.splitext(out)[1].lower()
    if ext not in (".gif", ".mp4"):
        raise ValueError(f"{out}: animation output must end in .gif or .mp4")
    if ext == ".mp4" and shutil.which("ffmpeg") is None:
        raise RuntimeError("ffmpeg is not installed (apt-get install ffmpeg), or write a .gif")
    sf = io.StateFile(path)
    try:
        if sf.dim != 2:
            raise ValueError(f"{path}: animate draws 2D runs (file is {sf.dim}D)")
        idx = np.arange(0, sf.n_frames, max(1, every))
        if len(idx) > max_frames:
            idx = idx[np.linspace(0, len(idx) - 1, max_frames).round().astype(int)]
        edges = [sf.h5[io.EDGES_VALUE][t] for t in idx]
        run_scale = None
        if scale == "run":
            fn = sf.h5[io.contact_field_path("normal_force")][()]
            big = fn > network.LOADED_MIN
            run_scale = fn[big].mean() if np.any(big) else 1.0
        yname, yobs = _observable_at(sf, STRIP_CANDIDATES)
        times = sf.times[idx]  # the accumulated control strain (docs/file-format.md)
        fig = plt.figure(figsize=((width + 0.25) / dpi, (height + 0.25) / dpi), dpi=dpi)  # exact pixels
        if yobs is not None:
            ax = fig.add_axes([0.02, 0.26, 0.96, 0.68])
            sax = fig.add_axes([0.13, 0.06, 0.82, 0.15])
            sax.plot(yobs[0], yobs[1], color="0.4", lw=1)
            sax.set_xlabel("control strain (frame time)", fontsize=render._fs(fig) - 1)
            sax.set_ylabel(yname, fontsize=render._fs(fig) - 1)
            sax.tick_params(labelsize=render._fs(fig) - 2)
            fy = _at_times(yobs, times)
            (marker,) = sax.plot([times[0]], [fy[0]], "o", color=render.SLIDING_COLOR, ms=6)
        else:
            ax = fig.add_axes([0.02, 0.04, 0.96, 0.90])
            marker = None
        label = fig.text(0.01, 0.005, "", fontsize=8, color="0.3")

        def draw(k):
            ax.clear()
            render._setup_axes(ax, edges)
            fr = sf.frame(int(idx[k]))
            render.draw_forces(ax, sf, fr, scale=run_scale)
            label.set_text(render._label(sf, fr) + ("" if sf.complete else "  (run incomplete)"))
            if marker is not None:
                marker.set_data([times[k]], [fy[k]])
            return []

        anim = animation.FuncAnimation(fig, draw, frames=len(idx), blit=False)
        writer = animation.PillowWriter(fps=fps) if ext == ".gif" else animation.FFMpegWriter(fps=fps)
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        tmp = f"{os.path.splitext(out)[0]}.tmp{os.getpid()}{ext}"
        try:
            anim.save(tmp, writer=writer, dpi=dpi)
            os.replace(tmp, out)
        finally:
            plt.close(fig)
            if os.path.exists(tmp):
                os.unlink(tmp)
    finally:
        sf.close()
    return out
