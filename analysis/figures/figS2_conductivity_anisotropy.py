"""Beyond the paper: conductivity anisotropy K_zz/K_xx against fabric anisotropy F_zz/F_xx."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from granular_analysis import plotting as gp

gp.start(snakemake)  # noqa: F821
ds = xr.open_dataset(snakemake.input.data)  # noqa: F821
fig, ax = plt.subplots(figsize=(6.2, 4.6))
allx, ally = [], []
for label, sel in gp.case_iter(ds, ["phi0"]):
    d = ds.sel(sel)
    fx = d["fabric_anisotropy_k"].transpose("realization", ...).values
    ky = d["K_anisotropy_exact"].transpose("realization", ...).values
    out = np.broadcast_to(gp.excluded(d, {})[:, None], fx.shape).ravel()  # crystallized starts: hollow, not in r
    fx, ky = fx.ravel(), ky.ravel()
    finite = np.isfinite(fx) & np.isfinite(ky)
    ok, left = finite & ~out, finite & out
    sc = ax.scatter(fx[ok], ky[ok], s=12, alpha=0.7, label=label)
    if left.any():
        ax.scatter(fx[left], ky[left], s=12, alpha=0.7, facecolors="none", edgecolors=sc.get_facecolor()[0])
    allx += list(fx[ok])
    ally += list(ky[ok])
    ax.plot(d["fabric_anisotropy_k_mean"].values, d["K_anisotropy_exact_mean"].values, "-", color=sc.get_facecolor()[0], lw=1)
allx, ally = np.array(allx), np.array(ally)
ax.plot([1], [1], "k+", ms=12, label="isotropic")
r = float(np.corrcoef(allx, ally)[0, 1]) if len(allx) > 2 else float("nan")
slope = float(np.polyfit(np.log(allx), np.log(ally), 1)[0]) if len(allx) > 2 else float("nan")
ax.set_xlabel(r"fabric anisotropy $F_{zz}/F_{xx}$,  $F = \langle n \otimes n \rangle$")
ax.set_ylabel(r"conductivity anisotropy $K^*_{zz}/K^*_{xx}$ (exact)")
ax.legend(title="initial density (points: snapshots x realizations, line: ensemble mean)", fontsize=7, title_fontsize=7)
caption = ("x: mean of the two lateral axes. " + gp.scene_caption(ds, ["phi0"]))
finding = (f"Conductivity anisotropy tracks fabric anisotropy: Pearson r = {r:.2f} over {len(allx)} snapshots, "
           f"log-log slope {slope:.2f}; quantifies the paper's claim that conduction probes contact topology.")
gp.finish(fig, snakemake, caption, finding, "Beyond the paper  Conductivity vs fabric anisotropy")  # noqa: F821
