"""Pictures of packings and their contact networks (matplotlib, Agg; no display needed).

2D views tile the periodic cell exactly: every disk and every contact segment x_i -> x_i + l is
drawn together with its periodic images and clipped to the (possibly sheared) cell outline, so a
chain leaving through one side re-enters through the opposite side where it belongs.

Views
  packing   disks coloured by contact count (contacts with f_n > 1e-12, network.LOADED_MIN; 0 = rattler)
  forces    force network: segment width proportional to f_n (relative to the frame's mean),
            black = sticking, red = sliding contact; disks in light grey
  current   current network from `conduct`: width proportional to |current|, disks coloured
            by potential when the file has it
  forces3d  3D: spheres as points, contacts as lines of width proportional to f_n (contacts across
            the boundary drawn as two spokes ending at the contact point), cell wireframe
"""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from granular_analysis import io  # noqa: E402

from . import network  # noqa: E402

VIEWS = ("packing", "forces", "current", "forces3d")
MAX_WIDTH = 6.0  # points, cap on a segment's width
SLIDING_COLOR = "#d62728"
STICK_COLOR = "#111111"
CURRENT_COLOR = "#1a6e2e"


def default_view(sf: io.StateFile, frame: io.Frame) -> str:
    """forces3d for 3D, forces when the frame has loaded contacts, else packing."""
    if sf.dim == 3:
        return "forces3d"
    return "forces" if frame.n_contacts and np.any(network.loaded(frame)) else "packing"


# ---------------------------------------------------------------- 2D periodic drawing helpers
def _clip_patch(ax, edges):
    poly = Polygon(network.cell_polygon(edges), closed=True, transform=ax.transData, facecolor="none")
    return poly


def draw_cell(ax, edges, **kw):
    kw = {"color": "0.3", "lw": 1.0, "zorder": 5, **kw}
    p = np.vstack([network.cell_polygon(edges), [0.0, 0.0]])
    ax.plot(p[:, 0], p[:, 1], **kw)


def _image_offsets(edges):
    return network.image_shifts(2) @ edges  # [9][2]


def periodic_disks(ax, frame, facecolors, edgecolor="0.35", lw=0.4, zorder=1, alpha=1.0):
    """Disks and their images, clipped to the cell. facecolors: one colour per particle."""
    x = network.wrapped(frame.position, frame.edges)
    r = frame.radius
    patches, colors = [], []
    lo, hi = _bbox(frame.edges)
    fc = np.asarray(facecolors, dtype=object) if not isinstance(facecolors, np.ndarray) else facecolors
    for off in _image_offsets(frame.edges):
        y = x + off
        keep = np.all((y + r[:, None] >= lo) & (y - r[:, None] <= hi), axis=1)
        for k in np.flatnonzero(keep):
            patches.append(Circle(y[k], r[k]))
            colors.append(fc[k])
    pc = PatchCollection(patches, facecolors=colors, edgecolors=edgecolor, linewidths=lw, zorder=zorder,
                         alpha=alpha)
    ax.add_collection(pc)
    pc.set_clip_path(_clip_patch(ax, frame.edges))
    return pc


def periodic_segments(frame, select=None):
    """Segments x_i -> x_i + l (wrapped x_i) with all images touching the cell.
    Returns (segments [K][2][2], contact index [K])."""
    if frame.n_contacts == 0:
        return np.zeros((0, 2, 2)), np.zeros(0, dtype=int)
    idx = np.arange(frame.n_contacts) if select is None else np.flatnonzero(select)
    x = network.wrapped(frame.position, frame.edges)
    l = frame.branch()[idx]
    a = x[frame.i[idx]]
    b = a + l
    lo, hi = _bbox(frame.edges)
    segs, which = [], []
    for off in _image_offsets(frame.edges):
        s0, s1 = a + off, b + off
        keep = np.all((np.maximum(s0, s1) >= lo) & (np.minimum(s0, s1) <= hi), axis=1)
        segs.append(np.stack([s0[keep], s1[keep]], axis=1))
        which.append(idx[keep])
    return np.concatenate(segs), np.concatenate(which)


def _bbox(edges):
    p = network.cell_polygon(edges)
    return p.min(0), p.max(0)


def _widths(values, scale):
    w = MAX_WIDTH * 0.35 * np.abs(values) / scale if scale > 0 else np.zeros_like(values)
    return np.minimum(w, MAX_WIDTH)


def _setup_axes(ax, edges_list, pad=0.6):
    los, his = zip(*(_bbox(e) for e in edges_list))
    lo, hi = np.min(los, axis=0) - pad, np.max(his, axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for s in ax.spines.values():
        s.set_visible(False)


def _fs(ax_or_fig):
    """Font size (points) that fits the figure's width: 9 pt at 900 px, clamped to 5..11."""
    fig = getattr(ax_or_fig, "figure", ax_or_fig)
    return float(np.clip(9.0 * fig.get_figwidth() * fig.dpi / 900.0, 5.0, 11.0))


def _label(sf, frame):
    return f"{os.path.basename(sf.path)}  frame {frame.index}/{sf.n_frames - 1}  step {frame.step}  t={frame.time:.4g}"


# ---------------------------------------------------------------- views
def draw_packing(ax, sf, frame, cax=None):
    z = network.contact_count(frame).astype(int)
    zmax = max(6 if frame.dim == 2 else 12, int(z.max()) if len(z) else 0)
    base = plt.get_cmap("viridis", zmax + 1)
    cmap = ListedColormap([(0.85, 0.85, 0.85, 1.0)] + [base(k) for k in range(1, zmax + 1)])
    norm = BoundaryNorm(np.arange(-0.5, zmax + 1.5), zmax + 1)
    periodic_disks(ax, frame, cmap(norm(z)))
    draw_cell(ax, frame.edges)
    if cax is not None:
        sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
        cb = plt.colorbar(sm, cax=cax, ticks=range(zmax + 1))
        cb.set_label("contacts with $f_n>0$ (0 = rattler)", fontsize=_fs(ax))
        cb.ax.tick_params(labelsize=_fs(ax))
    loaded = z > 0
    zbar = z[loaded].mean() if loaded.any() else 0.0
    ax.set_title(f"packing coloured by contact count\nZ = {zbar:.2f} without rattlers; "
                 f"{(~loaded).sum()} rattlers of {len(z)}", fontsize=_fs(ax))


def draw_forces(ax, sf, frame, scale=None, cax=None):
    periodic_disks(ax, frame, np.full(len(frame.radius), "#e6e6e6", dtype=object), edgecolor="0.7", lw=0.3)
    loaded = network.loaded(frame)
    segs, which = periodic_segments(frame, loaded)
    fmean = frame.normal_force[loaded].mean() if loaded.any() else 0.0
    s = fmean if scale is None else scale
    colors = np.where(frame.sliding[which], SLIDING_COLOR, STICK_COLOR)
    lc = LineCollection(segs, linewidths=_widths(frame.normal_force[which], s), colors=colors,
                        capstyle="round", zorder=3)
    ax.add_collection(lc)
    lc.set_clip_path(_clip_patch(ax, frame.edges))
    draw_cell(ax, frame.edges)
    ax.set_title(f"force network: width ∝ $f_n$, red = sliding\n"
                 f"{loaded.sum()} loaded contacts, mean $f_n$ = {fmean:.3g}", fontsize=_fs(ax))
    return lc


def draw_current(ax, sf, frame, cax=None):
    if "current" not in frame.contact_fields:
        raise ValueError(f"{sf.path}: no per-contact 'current' (run conduct first)")
    cur = np.abs(frame.contact_fields["current"])
    if "potential" in frame.particle_fields:
        pot = frame.particle_fields["potential"]
        cmap = plt.get_cmap("coolwarm")
        norm = plt.Normalize(pot.min(), pot.max() if pot.max() > pot.min() else pot.min() + 1)
        periodic_disks(ax, frame, cmap(norm(pot)), edgecolor="0.6", lw=0.3, alpha=0.55)
        if cax is not None:
            cb = plt.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), cax=cax)
            cb.set_label("potential", fontsize=_fs(ax))
            cb.ax.tick_params(labelsize=_fs(ax))
    else:
        periodic_disks(ax, frame, np.full(len(frame.radius), "#e6e6e6", dtype=object), edgecolor="0.7", lw=0.3)
    keep = cur > 1e-12 * max(cur.max(), 1e-300)  # relative: currents have no fixed scale
    segs, which = periodic_segments(frame, keep)
    cmean = cur[keep].mean() if keep.any() else 0.0
    lc = LineCollection(segs, linewidths=_widths(cur[which], cmean), colors=CURRENT_COLOR, capstyle="round",
                        zorder=3)
    ax.add_collection(lc)
    lc.set_clip_path(_clip_patch(ax, frame.edges))
    draw_cell(ax, frame.edges)
    ax.set_title(f"current network: width ∝ |current|\nmean |current| = {cmean:.3g}"
                 + ("; disks by potential" if "potential" in frame.particle_fields else ""), fontsize=_fs(ax))


def draw_forces3d(ax, sf, frame):
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    x = frame.position
    z = network.contact_count(frame)
    ax.scatter(*x.T, s=18, c=np.where(z > 0, "0.35", "#e08000"), depthshade=True, linewidths=0)
    loaded = network.loaded(frame)
    P, S, R, part = network.spoke_segments(frame)
    keep = loaded[R] if len(R) else np.zeros(0, dtype=bool)
    segs = P[S[keep]] if len(S) else np.zeros((0, 2, 3))
    f = frame.normal_force[R[keep]]
    fmean = f.mean() if len(f) else 0.0
    order = np.argsort(f)
    cmap = plt.get_cmap("inferno_r")
    norm = plt.Normalize(0, np.percentile(f, 98) if len(f) else 1)
    lc = Line3DCollection(segs[order], linewidths=_widths(f[order], fmean) * 1.2,
                          colors=cmap(0.25 + 0.75 * norm(f[order]).clip(0, 1)))
    ax.add_collection3d(lc)
    for a, b in network.cell_edges_segments(frame.edges):
        ax.plot(*np.stack([a, b]).T, color="0.5", lw=0.8)
    c = network.cell_edges_segments(frame.edges).reshape(-1, 3)
    lo, hi = c.min(0), c.max(0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.view_init(elev=18, azim=-60)
    ax.set_title(f"3D force network: width and colour ∝ $f_n$ (mean {fmean:.3g}); orange = rattler\n"
                 f"contacts across the boundary drawn to their contact points", fontsize=_fs(ax))


def render(path, frame=-1, out="render.png", view=None, width=1000, height=1000, dpi=100) -> str:
    """Render one frame of a file to a PNG of exactly width x height pixels; return the path."""
    with io.StateFile(path) as sf:
        fr = sf.frame(frame)
        view = view or default_view(sf, fr)
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r} (choose from {', '.join(VIEWS)})")
        if view == "forces3d" and sf.dim != 3:
            raise ValueError(f"{path}: forces3d needs a 3D file")
        if view != "forces3d" and sf.dim != 2:
            raise ValueError(f"{path}: view {view} is 2D; use forces3d for spheres")
        fig = plt.figure(figsize=((width + 0.25) / dpi, (height + 0.25) / dpi), dpi=dpi)  # exact pixels
        if view == "forces3d":
            ax = fig.add_axes([0.02, 0.06, 0.96, 0.86], projection="3d")
            draw_forces3d(ax, sf, fr)
        else:
            bar = view == "packing" or (view == "current" and "potential" in fr.particle_fields)
            ax = fig.add_axes([0.03, 0.06, 0.78, 0.84] if bar else [0.03, 0.06, 0.94, 0.84])
            cax = fig.add_axes([0.84, 0.2, 0.025, 0.6]) if bar else None
            _setup_axes(ax, [fr.edges])
            if view == "packing":
                draw_packing(ax, sf, fr, cax)
            elif view == "forces":
                draw_forces(ax, sf, fr)
            else:
                draw_current(ax, sf, fr, cax)
        fig.text(0.01, 0.01, _label(sf, fr), fontsize=_fs(ax) - 1, color="0.3")
        _save(fig, out, dpi)
    return out


def _save(fig, out, dpi):
    d = os.path.dirname(os.path.abspath(out))
    os.makedirs(d, exist_ok=True)
    root, ext = os.path.splitext(out)
    tmp = f"{root}.tmp{os.getpid()}{ext or '.png'}"
    try:
        fig.savefig(tmp, dpi=dpi)
        os.replace(tmp, out)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
