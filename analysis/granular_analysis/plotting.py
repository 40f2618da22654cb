"""Shared figure machinery: style, ensemble bands, packing drawings, caption + PNG/PDF output.

Every figure script calls `start(snakemake)`, draws, then `finish(fig, snakemake, caption,
finding)`: the caption (scene and ensemble size) is printed under the plot and, with the one-line
`finding` (what the figure shows against the paper), written to <figure>.caption.md for the
generated results/<profile>/figures/README.md.
"""
from __future__ import annotations

import itertools
import json
import logging
import os
import sys
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

plt.rcParams.update({"figure.dpi": 110, "savefig.dpi": 150, "font.size": 10, "axes.grid": True,
                     "grid.alpha": 0.3, "legend.fontsize": 8, "legend.frameon": False})

LABELS = {
    "volumetric_strain": r"dilatancy $\varepsilon_v = \ln V/V_0$",
    "stress_ratio": r"stress ratio $(\sigma_1-\sigma_3)/p$",
    "coordination": r"coordination number $Z$",
    "coordination_nonrattler": r"coordination number $Z$ (rattlers excluded)",
    "solid_fraction": r"solid fraction $\phi$",
    "pressure": r"mean pressure $pR/k_n$",
    "fabric_anisotropy": r"fabric anisotropy $F_{zz}/F_{xx}$",
}
PARAM_LABELS = {"mu": r"$\mu$", "lambda": r"$\lambda$", "phi0": r"$\phi_0$", "n": r"$N$", "dispersity": ""}


def start(snakemake) -> logging.Logger:
    if snakemake.log:
        fh = open(snakemake.log[0], "w")
        sys.stderr = fh
        logging.basicConfig(stream=fh, level=logging.INFO, format="%(asctime)s %(message)s")
    return logging.getLogger("figure")


def synthetic_note(ds_attrs: dict) -> str:
    """' [SYNTHETIC DATA]' when the inputs were not written by the tools."""
    tv = ds_attrs.get("tool_versions", "")
    return " [SYNTHETIC DATA, not tool output]" if "synthetic" in str(tv) else ""


CAPTION_LINES = 6  # caption lines a figure holds at its own height; each further line adds:
CAPTION_LINE_INCH = 0.11  # 7 pt text at matplotlib's line spacing (1.2 x 7 pt = 0.117 in)


def finish(fig, snakemake, caption: str, finding: str, title: str | None = None) -> None:
    name = os.path.basename(snakemake.output.png).rsplit(".", 1)[0]
    if title:
        fig.suptitle(title, fontsize=11)
    width_chars = int(fig.get_figwidth() * 19)  # ~7 pt characters per inch
    wrapped = "\n".join(textwrap.wrap(caption, width_chars))
    nlines = wrapped.count("\n") + 1
    if nlines > CAPTION_LINES:  # a long caption (run notes, crystallized starts) must not squeeze the plot
        fig.set_figheight(fig.get_figheight() + (nlines - CAPTION_LINES) * CAPTION_LINE_INCH)
    fig.text(0.01, 0.005, wrapped, fontsize=7, va="bottom", ha="left", color="0.25")
    fig.tight_layout(rect=(0, (nlines * CAPTION_LINE_INCH + 0.05) / fig.get_figheight(), 1, 0.97 if title else 1))
    fig.savefig(snakemake.output.png)
    fig.savefig(snakemake.output.pdf)
    plt.close(fig)
    with open(snakemake.output.caption, "w") as fh:
        fh.write(json.dumps({"figure": name, "title": title or name, "caption": caption,
                             "finding": finding}) + "\n")


def case_iter(ds: xr.Dataset, dims: list[str]):
    """(label, selection dict) over the product of the given dims' values. A phi0 label carries
    the measured ensemble-mean phi0 of that case when the data has it (phi0_measured)."""
    dims = [d for d in dims if d in ds.dims]
    for combo in itertools.product(*(ds[d].values for d in dims)):
        sel = dict(zip(dims, combo))
        parts = []
        for d, v in sel.items():
            lab = PARAM_LABELS.get(d, d)
            text = f"{lab} = {fmt_value(v)}" if lab else str(v)
            if d == "phi0" and "phi0_measured_mean" in ds:
                m = measured_phi0(ds, sel)
                if np.isfinite(m):
                    text += f" (measured {m:.3f})"
            parts.append(text)
        yield ", ".join(parts), sel


def measured_phi0(ds: xr.Dataset, sel: dict) -> float:
    """Ensemble-mean measured phi0 of the cases matching sel (NaN when not recorded)."""
    if "phi0_measured_mean" not in ds:
        return float("nan")
    v = ds["phi0_measured_mean"].sel({k: x for k, x in sel.items() if k in ds["phi0_measured_mean"].dims}).values
    return float(np.nanmean(v)) if np.any(np.isfinite(v)) else float("nan")


def fmt_value(v) -> str:
    if isinstance(v, (float, np.floating)):
        return f"{float(v):g}"
    return str(v)


def band(ax, x, mean, std, label=None, color=None, ls="-", marker=None, n=None):
    """Mean with a +-1 s.d. band. With counts n (realizations per point): mean and band only where
    every realization of the case is still running (a mean over the survivors would jump where
    one stops); a case with a single point left is drawn as a marker."""
    mean = np.asarray(mean, dtype=float)
    ok = np.isfinite(mean)
    if n is not None:
        n = np.asarray(n)
        nmax = int(np.nanmax(n)) if n.size else 0
        ok &= n >= max(nmax, 1)
    y = np.where(ok, mean, np.nan)
    isolated = ok & ~np.concatenate([[False], ok[:-1]]) & ~np.concatenate([ok[1:], [False]])
    line, = ax.plot(x, y, ls=ls, color=color, label=label, marker=marker, ms=3)
    if isolated.any() and marker is None:
        ax.plot(np.asarray(x)[isolated], y[isolated], "o", ms=3, color=line.get_color())
    if std is not None and np.any(np.isfinite(std)):
        std = np.asarray(std, dtype=float)
        okb = ok & np.isfinite(std)
        ax.fill_between(x, mean - std, mean + std, where=okb, color=line.get_color(), alpha=0.2, lw=0)
    return line


DISPERSITY_LS = {"mono": "-", "poly": "--"}


def case_styles(ds: xr.Dataset, dims: list[str]) -> dict:
    """Line styles per case index of case_iter: with several dispersities, the colour follows the
    other parameters (e.g. mu) and the line style the dispersity (mono solid, poly dashed), so
    mono and poly curves of the same mu share a colour. {} otherwise (the default colour cycle)."""
    dims = [d for d in dims if d in ds.dims]
    if "dispersity" not in dims or ds.sizes["dispersity"] < 2:
        return {}
    others = [d for d in dims if d != "dispersity"]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    index = {c: i for i, c in enumerate(itertools.product(*(ds[d].values.tolist() for d in others)))}
    styles = {}
    for k, (_, sel) in enumerate(case_iter(ds, dims)):
        key = tuple(np.asarray(sel[d]).item() for d in others)
        styles[k] = {"color": colours[index[key] % len(colours)],
                     "ls": DISPERSITY_LS.get(str(sel["dispersity"]), ":")}
    return styles


def plot_vs_strain(ax, ds: xr.Dataset, var: str, dims: list[str], xdim: str = "strain", scale: float = 1.0,
                   styles: dict | None = None, label_prefix: str = "", realizations: bool = True):
    """Ensemble mean of `var` per case with a +-1 s.d. band (thin lines: the realizations; x: where
    a realization stopped early); returns realization counts per case."""
    counts = {}
    x = ds[xdim].values
    styles = case_styles(ds, dims) if styles is None else styles
    for k, (label, sel) in enumerate(case_iter(ds, dims)):
        mean = ds[f"{var}_mean"].sel(sel).values * scale
        std = ds[f"{var}_std"].sel(sel).values * scale
        nvar = ds[f"{var}_n"].sel(sel).values if f"{var}_n" in ds else None
        n = int(np.nanmax(nvar)) if nvar is not None and nvar.size else 0
        counts[label] = n
        st = styles.get(k, {})
        line = band(ax, x, mean, std, label=f"{label_prefix}{label}", n=nvar, **st)
        if realizations and var in ds and "realization" in ds[var].dims:
            per = ds[var].sel(sel).transpose("realization", ...).values * scale
            out = excluded(ds, sel)
            for r, y in enumerate(per):
                realization_line(ax, x, y, line.get_color(), line.get_linestyle(), bool(out[r]))
                ok = np.nonzero(np.isfinite(y))[0]
                early = ("stopped_early" in ds and float(np.nan_to_num(ds["stopped_early"].sel(sel).values[r])) > 0)
                if early and ok.size:
                    ax.plot(x[ok[-1]], y[ok[-1]], "x", ms=5, mew=1.2, color=line.get_color())
    if realizations and "excluded" in ds and bool((ds["excluded"] > 0).any()):
        excluded_legend(ax, ds)
    return counts


def excluded(ds: xr.Dataset, sel: dict) -> np.ndarray:
    """Per realization of the case `sel`: True if it was left out of the ensemble statistics (the
    aggregation's `excluded`: a crystallized start); all False for data without the flag."""
    if "excluded" not in ds:
        return np.zeros(ds.sizes.get("realization", 0), dtype=bool)
    e = ds["excluded"].sel({k: v for k, v in sel.items() if k in ds["excluded"].dims})
    return np.asarray(e.transpose("realization", ...).values).reshape(ds.sizes["realization"], -1).any(axis=1)


def realization_line(ax, x, y, color, ls="-", left_out: bool = False):
    """A thin line of one realization; one left out of the mean (a crystallized start) dotted and
    fainter, so it stays visible without reading as part of the ensemble."""
    if left_out:
        return ax.plot(x, y, lw=0.9, alpha=0.7, color=color, ls=":")[0]
    return ax.plot(x, y, lw=0.5, alpha=0.45, color=color, ls=ls)[0]


def excluded_legend(ax, ds: xr.Dataset) -> None:
    """One legend entry for the dotted lines (once per axes)."""
    label = f"crystallized start (Q6 > {float(ds.attrs.get('crystal_q6', float('nan'))):g}), not in the mean"
    if label not in ax.get_legend_handles_labels()[1]:
        ax.plot([], [], lw=0.9, ls=":", color="0.3", label=label)


def full_ensemble(ds: xr.Dataset, var: str, sel: dict) -> np.ndarray:
    """Mask over the strain axis of var_mean: True where every realization of the case still runs
    (var_n at its maximum), as `band` draws it. Without var_n: where the mean is finite."""
    mean = np.asarray(ds[f"{var}_mean"].sel(sel).values, dtype=float)
    ok = np.isfinite(mean)
    if f"{var}_n" in ds:
        n = np.asarray(ds[f"{var}_n"].sel(sel).values)
        nmax = int(np.nanmax(n)) if n.size else 0
        ok &= n >= max(nmax, 1)
    return ok


def final_value(ds: xr.Dataset, var: str, sel: dict, frac: float = 0.2) -> float:
    """Late-strain value of a case: the mean of its ensemble mean over the last `frac` of the strain
    range that the FULL ensemble reached (points where a realization had already stopped are left
    out, as in the plotted curve: a mean over the survivors would jump). NaN if none."""
    da = ds[f"{var}_mean"].sel(sel)
    xdim = [d for d in da.dims][0]
    x = ds[xdim].values
    ok = full_ensemble(ds, var, sel)
    if not ok.any():
        return float("nan")
    xend = float(x[ok].max())
    m = ok & (x >= xend * (1 - frac) - 1e-12 * max(abs(xend), 1.0))
    return float(np.nanmean(da.values[m]))


PAPER_PHI0 = 0.60  # the initial density of the paper's Figs. 22-24 ("initial phi = 0.60")


def nominal_case(ds: xr.Dataset, dim: str, value: float) -> float:
    """The value of `dim` nearest the nominal `value` (e.g. the phi0 = 0.60 case of the density
    study for Figs. 22-24, whatever other densities the profile runs)."""
    vals = np.asarray(ds[dim].values, dtype=float)
    return float(vals[int(np.argmin(np.abs(vals - value)))])


def draw_packing(ax, position: np.ndarray, radius: np.ndarray, edges: np.ndarray, images: bool = True,
                 facecolor="0.75", edgecolor="0.2", lw=0.4, alpha=1.0):
    """Disks to scale in a periodic (possibly sheared) cell; images across the cell borders drawn
    faintly so the picture tiles; the cell outlined."""
    a, b = edges[0], edges[1]
    patches, ghost = [], []
    shifts = [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)] if images else [(0, 0)]
    for (i, j) in shifts:
        off = i * a + j * b
        for x, r in zip(position, radius):
            c = Circle(x + off, r)
            (patches if (i, j) == (0, 0) else ghost).append(c)
    ax.add_collection(PatchCollection(ghost, facecolor=facecolor, edgecolor=edgecolor, lw=lw, alpha=0.3 * alpha))
    ax.add_collection(PatchCollection(patches, facecolor=facecolor, edgecolor=edgecolor, lw=lw, alpha=alpha))
    cell = np.array([[0, 0], a, a + b, b])
    ax.add_patch(Polygon(cell, closed=True, fill=False, ec="crimson", lw=1.2))
    pad = 0.08 * np.linalg.norm(a)
    xs = cell[:, 0]
    ys = cell[:, 1]
    ax.set_xlim(xs.min() - pad, xs.max() + pad)
    ax.set_ylim(ys.min() - pad, ys.max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x/R$")
    ax.set_ylabel(r"$y/R$")
    ax.grid(False)


def draw_bonds(ax, position: np.ndarray, branch: np.ndarray, i: np.ndarray, width: np.ndarray, color="k"):
    """Segments from x_i along the branch vector (periodic bonds cross the cell border)."""
    seg = np.stack([position[i], position[i] + branch], axis=1)
    lc = LineCollection(seg, linewidths=width, colors=color, capstyle="round")
    ax.add_collection(lc)
    return lc


def tool_options(attrs: dict) -> dict:
    """The options a tool ran with, from a loaded file's `provenance_options`: the top-level entries
    and those under "command_line_options" (names with '_' for '-'; a one-element list as its
    value). {} when absent or not JSON."""
    try:
        opts = json.loads(attrs.get("provenance_options", "{}"))
    except (TypeError, ValueError):
        return {}
    if not isinstance(opts, dict):
        return {}
    out = {k: v for k, v in opts.items() if k != "command_line_options"}
    for k, v in (opts.get("command_line_options") or {}).items():
        out[k.replace("-", "_")] = v[0] if isinstance(v, list) and len(v) == 1 else v
    return out


def provenance_short(attrs: dict) -> str:
    """'shuffle 0.1.0 (git 60d84cc), seed 2' from a loaded file's attrs."""
    opts = tool_options(attrs)
    seed = f", seed {opts['seed']}" if opts.get("seed") is not None else ""
    return (f"{attrs.get('provenance_tool', '?')} {attrs.get('provenance_version', '?')} "
            f"(git {attrs.get('provenance_git_describe', '?')}){seed}")


def rdf_figure(snakemake, number: int, what: str, paper_says: str) -> None:
    """g(r) of an ensemble (points with standard-error bars) against its reference curve."""
    start(snakemake)
    ds = xr.open_dataset(snakemake.input.data)
    a = ds.attrs
    refs = json.loads(a.get("reference_attrs", "[{}]"))
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    err = ds["g_stderr"].values if "g_stderr" in ds else None
    ax.errorbar(ds["r"].values, ds["g"].values, yerr=err, fmt="o", ms=2.5, capsize=1.5, lw=0.8,
                label=f"simulation, {a['realizations']} realization(s) (mean +- s.e.)")
    rr = ds["r_ref"].values
    m = rr <= ds["r"].values.max() + 1e-9
    if a["reference"] == "percus_yevick":
        ok = bool(refs[0].get("converged", 1))
        neg = refs[0].get("min_g", 0) < 0
        lab = f"Percus-Yevick, $\\eta$ = {fmt_value(a['phi'])}"
        if not ok:
            lab += " (NOT converged)"
        elif neg:
            lab += " (g < 0 somewhere: PY unphysical here)"
        ax.plot(rr[m], ds["g_reference"].values[m], "-", color="crimson", lw=1.4, label=lab)
        ref_desc = (f"Percus-Yevick ({refs[0].get('method', '')}; contact value {refs[0].get('contact_value', float('nan')):.3f})")
    else:
        r0 = refs[0]
        ax.plot(rr[m], ds["g_reference"].values[m], "-", color="crimson", lw=1.2,
                label=f"hard-disk Monte Carlo, $\\phi$ = {fmt_value(r0.get('phi'))}, N = {r0.get('n')}")
        ref_desc = (f"hard-disk Metropolis MC, N = {r0.get('n')}, {len(refs)} run(s) of {r0.get('sweeps_compress')} "
                    f"compression + {r0.get('sweeps_equilibrate')} equilibration + {r0.get('sweeps_sample')} sampling "
                    f"sweeps (g every {r0.get('sample_every')}), seed(s) {', '.join(str(r.get('seed')) for r in refs)}")
    ax.axhline(1, color="k", lw=0.6)
    clip_contact_peak(ax, ds["r"].values, ds["g"].values, ds["g_reference"].values[m])
    ax.set_xlabel(r"$r$ / mean diameter")
    ax.set_ylabel(r"$g(r)$")
    ax.set_xlim(0, ds["r"].values.max())
    ax.legend(loc="best")
    dim = int(a["dim"])
    kind = "disks" if dim == 2 else "spheres"
    stage = "compacted" if int(a["compacted"]) else "loose"
    caption = (f"{a['n']} {kind}, {stage} phi = {fmt_value(a['phi'])} (measured {a['phi_measured_mean']:.4f}), "
               f"ensemble of {a['realizations']} realizations ({a['profile']} profile). Reference: {ref_desc}.")
    # agreement measure: rms difference beyond contact, and first-peak height
    rs = ds["r"].values
    gref = np.interp(rs, rr, ds["g_reference"].values)
    sel = rs > 1.1
    rms = float(np.sqrt(np.nanmean((ds["g"].values[sel] - gref[sel]) ** 2)))
    peak_sim = float(np.nanmax(ds["g"].values[rs > 0.95]))
    peak_ref = float(np.nanmax(gref[rs > 0.95]))
    finding = (f"{what}: first-peak height {peak_sim:.2f} vs reference {peak_ref:.2f}, rms difference {rms:.2f} "
               f"beyond r = 1.1; {paper_says}")
    finish(fig, snakemake, caption, finding, f"Fig. {number}  g(r), {a['n']} {kind}, {stage} $\\phi$ = {fmt_value(a['phi'])}")


def clip_contact_peak(ax, r: np.ndarray, g: np.ndarray, g_ref: np.ndarray, factor: float = 2.5) -> float | None:
    """A compacted packing's contact peak (particles in contact: a delta function, its height set by
    the bin width) can be many times the reference's and flatten everything else. If the simulated
    peak exceeds `factor` x the reference's maximum, cap the y axis above the rest of the data and
    write the peak's value at the clipped bin. Returns the cap (None: nothing clipped)."""
    g = np.asarray(g, dtype=float)
    ok = np.isfinite(g)
    if not ok.any():
        return None
    k = int(np.nanargmax(np.where(ok, g, -np.inf)))
    ref_max = float(np.nanmax(g_ref)) if np.size(g_ref) else 0.0
    if not (g[k] > factor * max(ref_max, 1.0)):
        return None
    rest = np.delete(g, [j for j in (k - 1, k, k + 1) if 0 <= j < g.size])
    cap = 1.15 * max(ref_max, float(np.nanmax(rest)) if rest.size else 0.0)
    ax.set_ylim(top=cap)
    ax.annotate(f"contact peak g = {g[k]:.1f}\n(off scale; height set by the bin width)", xy=(r[k], cap),
                xytext=(r[k] + 0.08 * (r.max() - r.min()), 0.7 * cap), fontsize=7, color="0.25",
                arrowprops={"arrowstyle": "->", "color": "0.4", "lw": 0.8})
    return cap


MODE_TEXT = {"simple-shear": "simple shear at constant mean pressure",
             "triaxial": "triaxial compression, sigma2 = sigma3 held",
             "triaxial-mean-pressure": "triaxial compression at constant mean pressure"}
XLABEL = {"simple-shear": r"shear strain $\gamma$", "triaxial": r"axial strain $\varepsilon_{zz}$",
          "triaxial-mean-pressure": r"axial strain $\varepsilon_{zz}$"}


def run_notes(ds: xr.Dataset, dims: list[str]) -> str:
    """Measured phi0 per case, the start state and where realizations stopped, for captions."""
    a = ds.attrs
    params = json.loads(a["parameters"])
    out = []
    if "phi0_measured" in ds:
        preps = {p["phi0"]: ("frictionless compaction to phi0" if p.get("prep_mu") is None
                             else f"jammed at P with mu_prep {p['prep_mu']:g}") for p in params.values()}
        out.append("Initial states: " + "; ".join(f"nominal {fmt_value(k)}: {v}" for k, v in sorted(preps.items())) + ".")
        pm = ds["phi0_measured"]
        pp = ds["phi_prepared"] if "phi_prepared" in ds else None
        # the mean as the legends show it (phi0_measured_mean: crystallized starts left out), the
        # range over every realization
        ex = (ds["excluded"] > 0) if "excluded" in ds else xr.zeros_like(pm, dtype=bool)
        ex = ex.broadcast_like(pm).transpose(*pm.dims)
        keys = [d for d in ("phi0", "dispersity", "n") if d in pm.dims]
        per = []
        for combo in itertools.product(*(pm[d].values for d in keys)):
            sel = dict(zip(keys, combo))
            v = pm.sel(sel).values.ravel()
            e = ex.sel(sel).values.ravel()
            fin = np.isfinite(v)
            if not fin.any():
                continue
            kept = fin & ~e if (fin & ~e).any() else fin
            name = ", ".join(f"{'N' if d == 'n' else d} {fmt_value(x)}" for d, x in sel.items()) or "all"
            txt = f"{name}: {v[kept].mean():.3f} ({v[fin].min():.3f}-{v[fin].max():.3f})"
            if pp is not None:
                w = pp.sel(sel).values.ravel()
                w = w[kept & np.isfinite(w)]
                if w.size and abs(w.mean() - v[kept].mean()) > 0.002:
                    txt += f", as prepared {w.mean():.3f}"
            per.append(txt)
        what = "mean without the crystallized starts, range of all" if bool(ex.any()) else "mean, range"
        out.append(f"Measured phi0 at the start of deform ({what}): " + "; ".join(per) + ".")
        if pp is not None:
            w = moved_phi0(ds)
            if w:
                out.append(w)
    c = crystal_note(ds)
    if c:
        out.append(c)
    if "stress_ratio_initial" in ds:
        q = ds["stress_ratio_initial"].values
        q = q[np.isfinite(q)]
        hs = ds["hydrostatic_start"].values if "hydrostatic_start" in ds else np.array([])
        hs = hs[np.isfinite(hs)]
        if q.size:
            out.append(f"Start q/p {q.min():.2f}-{q.max():.2f}"
                       + (f" ({int((hs < 0.5).sum())} of {hs.size} runs could not be brought to P I by deform and start "
                          "at p = P with the packing's own deviator)" if hs.size and (hs < 0.5).any() else "") + ".")
    if "stopped_early" in ds:
        se = ds["stopped_early"].values
        sr = ds["strain_reached"].values
        m = np.isfinite(se) & (se > 0)
        tot = int(np.isfinite(se).sum())
        if m.any():
            out.append(f"{int(m.sum())} of {tot} runs stopped early (deform: no progress in 3 increments, an engine "
                       f"limitation; x marks the end) at strain {np.nanmin(sr[m]):.3g}-{np.nanmax(sr[m]):.3g}; "
                       "mean and band are drawn while every realization of a case runs.")
    if "increments_failed" in ds:
        f = ds["increments_failed"].values
        nf = int(np.nansum(f))
        if nf:
            out.append(f"{nf} non-converged increments left out.")
    return " ".join(out)


def case_name(sel: dict) -> str:
    """'mono, mu 0' or 'N 48': a case in captions (a dispersity by its value alone)."""
    return ", ".join(fmt_value(v) if d == "dispersity" else f"{'N' if d == 'n' else d} {fmt_value(v)}"
                     for d, v in sel.items())


def crystal_note(ds: xr.Dataset) -> str:
    """Caption text on the start structure: the range of Q6 of the random starts and every
    crystallized one (case #realization, Q6, phi0), left out of the mean or, when a whole case is
    crystallized, kept and said so. '' for data without q6_initial (2D, older files)."""
    if "q6_initial" not in ds or not np.isfinite(ds["q6_initial"].values).any():
        return ""
    thr = float(ds.attrs.get("crystal_q6", float("nan")))
    q6 = ds["q6_initial"]
    keys = [d for d in q6.dims if d != "realization"]
    crys = (ds["crystallized"] if "crystallized" in ds else q6 > thr).transpose(*q6.dims)
    out_flag = (ds["excluded"] if "excluded" in ds else crys).transpose(*q6.dims)
    left, kept, random = [], [], []
    for combo in itertools.product(*(q6[d].values for d in keys)):
        sel = dict(zip(keys, combo))
        qs = q6.sel(sel).values
        cs = np.asarray(crys.sel(sel).values) > 0
        os_ = np.asarray(out_flag.sel(sel).values) > 0
        for r, q in enumerate(qs):
            if not np.isfinite(q):
                continue
            if not cs[r]:
                random.append(q)
                continue
            txt = f"{case_name(sel)} #{r + 1} (Q6 {q:.2f}"
            if "phi0_measured" in ds:
                txt += f", phi0 {float(ds['phi0_measured'].sel(sel).values[r]):.3f}"
            qp = float(ds["q6_prepared"].sel(sel).values[r]) if "q6_prepared" in ds else float("nan")
            if np.isfinite(qp) and qp <= thr:
                pp = float(ds["phi_prepared"].sel(sel).values[r]) if "phi_prepared" in ds else float("nan")
                txt += f"; prepared random, Q6 {qp:.2f} at phi {pp:.3f}: ordered in deform's consolidation"
            (left if os_[r] else kept).append(txt + ")")
    parts = []
    if random:
        cut = float(ds.attrs.get("q6_bond_cutoff", float("nan")))
        parts.append(f"Start structure (global Steinhardt Q6, bonds < {cut:g} (R_i + R_j); FCC 0.575, HCP 0.485): "
                     f"random starts {min(random):.2f}-{max(random):.2f}.")
    if left:
        parts.append(f"Excluded as crystallized (Q6 > {thr:g}) from means, bands and n, drawn apart "
                     "(dotted lines, hollow markers): " + "; ".join(left) + ".")
    if kept:
        parts.append(f"Crystallized (Q6 > {thr:g}) but KEPT in the mean, as every realization of their case is: "
                     + "; ".join(kept) + ".")
    return " ".join(parts)


def crystal_short(*datasets: xr.Dataset) -> str:
    """A clause for findings (read alone in results/<profile>/figures/README.md): how many
    crystallized starts the means of these studies leave out. '' when none."""
    with_flag = [d for d in datasets if "excluded" in d]
    n = sum(int((d["excluded"] > 0).sum()) for d in with_flag)
    if not n:
        return ""
    return (f" (Means leave out {n} crystallized start{'s' if n > 1 else ''}, Q6 > "
            f"{float(with_flag[0].attrs.get('crystal_q6', float('nan'))):g}: see the caption.)")


MOVED_PHI0 = 0.01  # |phi0 measured at row 0 - phi as prepared| beyond which a caption warns


def moved_phi0(ds: xr.Dataset, limit: float = MOVED_PHI0) -> str:
    """A caption WARNING naming the runs whose deform consolidation to P I (with the run's own
    friction) moved phi0 by more than `limit` from the prepared packing; '' when none did."""
    if "phi0_measured" not in ds or "phi_prepared" not in ds:
        return ""
    pm, pp = xr.broadcast(ds["phi0_measured"], ds["phi_prepared"])
    keys = [d for d in pm.dims if d != "realization"]
    pm = pm.transpose(*keys, "realization")
    pp = pp.transpose(*keys, "realization")
    moved, total = [], 0
    for combo in itertools.product(*(pm[d].values for d in keys)):
        sel = dict(zip(keys, combo))
        a, b = pm.sel(sel).values.ravel(), pp.sel(sel).values.ravel()
        for r, (m, q) in enumerate(zip(a, b)):
            if not (np.isfinite(m) and np.isfinite(q)):
                continue
            total += 1
            if abs(m - q) > limit:
                moved.append(f"{case_name(sel)} #{r + 1}: {q:.3f} -> {m:.3f}")
    if not moved:
        return ""
    return (f"WARNING: deform's consolidation to P I (with the run's friction) moved phi0 by more than {limit:g} "
            f"from the prepared packing in {len(moved)} of {total} runs ({'; '.join(moved)}): "
            + ("this run does not start from its prepared packing." if len(moved) == 1
               else "these runs do not start from their prepared packings."))


def scene_caption(ds: xr.Dataset, dims: list[str]) -> str:
    """'48 spheres, phi0 = 0.6, simple shear ..., p = 4e-05, mu = 0/0.3/0.5; 2 realizations per curve'."""
    a = ds.attrs
    params = json.loads(a["parameters"])
    reals = json.loads(a["realizations"])
    first = next(iter(params.values()))
    kind = "disks" if int(first["dim"]) == 2 else "spheres"
    varied = {k: [fmt_value(v) for v in sorted({p[k] for p in params.values()})]
              for k in ("n", "phi0", "mu", "lambda", "dispersity")}
    parts = []
    parts.append(f"N = {'/'.join(varied['n'])} {kind}")
    for k, lab in (("phi0", "phi0 (nominal)"), ("mu", "mu"), ("lambda", "lambda"), ("dispersity", "")):
        vals = varied[k]
        if k == "dispersity":
            if "poly" in vals:
                parts.append("mono- and polydisperse (27 x R 0.8, 14 x R 1, 7 x R 1.25)" if len(vals) > 1 else "polydisperse")
            continue
        parts.append(f"{lab} = {'/'.join(vals)}")
    rs = sorted(set(reals.values()))
    ens = f"{'/'.join(map(str, rs))} realization{'s' if max(rs) > 1 else ''} per curve"
    return (f"{MODE_TEXT.get(first['mode'], first['mode'])}, p R/k_n = {first['pressure']:g}, "
            + ", ".join(parts) + f", {accuracy_text(first)}; {ens} ({a.get('profile')} profile); "
            "line = ensemble mean, band = +-1 s.d. over realizations, thin lines = realizations. "
            + run_notes(ds, dims) + synthetic_note(a))


def accuracy_text(params: dict) -> str:
    """The deform setting of a case: its --accuracy preset, increments and force tolerance."""
    acc = params.get("accuracy")
    tol = params.get("tolerance")
    eta = params.get("increment_tolerance") or 0.0
    setting = (f"adaptive increments at a contact turnover of {eta:g}" if eta > 0 else
               f"strain increment {params['increment']:g}") + (f", tolerance {tol:g}" if tol is not None else "")
    return f"deform --accuracy {acc} ({setting})" if acc else setting


def mechanics_figure(snakemake, number, var: str, dims: list[str], title: str, finding_fn,
                     ylabel: str | None = None, scale: float = 1.0, xdim: str = "strain",
                     extra=None) -> None:
    """A study's ensemble curves of `var` vs strain, one per case of `dims`."""
    start(snakemake)
    ds = xr.open_dataset(snakemake.input.data)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    plot_vs_strain(ax, ds, var, dims, xdim=xdim, scale=scale)
    ax.set_xlabel(XLABEL.get(ds.attrs.get("mode"), "strain"))
    ax.set_ylabel(ylabel or LABELS.get(var, var))
    if extra:
        extra(ax, ds)
    ax.legend(loc="best", ncol=2 if len(list(case_iter(ds, dims))) > 4 else 1)
    finish(fig, snakemake, scene_caption(ds, dims), finding_fn(ds) + crystal_short(ds), f"Fig. {number}  {title}")


def trend_text(ds: xr.Dataset, var: str, dim: str, others: dict | None = None, frac: float = 0.2,
               fmt: str = "{:.3g}") -> tuple[str, list[float]]:
    """'0: a, 0.3: b, 0.5: c' of the late-strain mean of var along dim, and the values."""
    vals = []
    for v in ds[dim].values:
        sel = {dim: v, **(others or {})}
        vals.append(final_value(ds, var, sel, frac))
    return ", ".join(f"{fmt_value(v)}: {fmt.format(x)}" for v, x in zip(ds[dim].values, vals)), vals


def monotone(vals, increasing=True) -> bool:
    d = np.diff(vals)
    return bool(np.all(d > 0) if increasing else np.all(d < 0))
