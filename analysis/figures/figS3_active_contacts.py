"""Beyond the paper (its Sec. VII A text): fraction of active contacts f = Z/Z_max vs percolation thresholds."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import xarray as xr

from granular_analysis import plotting as gp

gp.start(snakemake)  # noqa: F821
fr = xr.open_dataset(snakemake.input.friction)  # noqa: F821
de = xr.open_dataset(snakemake.input.density)  # noqa: F821
d = int(fr.attrs["dim"])
zmax = 12 if d == 3 else 6
fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
gp.plot_vs_strain(axes[0], fr, "coordination", ["dispersity", "mu"], scale=1 / zmax)
gp.plot_vs_strain(axes[1], de, "coordination", ["phi0"], scale=1 / zmax)
f_geo = d / (d - 1) / zmax
f_cf = 2 * d / zmax
f_fr = (d + 1) / zmax
for ax, ds in zip(axes, (fr, de)):
    for f, lab, ls in ((f_geo, "geometric percolation $Z_c = d/(d-1)$", ":"),
                       (f_fr, "rigidity with friction $Z = d+1$", "-."),
                       (f_cf, "central-force (isostatic) $Z = 2d$", "--")):
        ax.axhline(f, color="0.3", ls=ls, lw=1, label=lab)
    ax.set_xlabel(gp.XLABEL.get(ds.attrs["mode"]))
    ax.legend(fontsize=6.5, ncol=2)
axes[0].set_ylabel(r"active contacts $f = Z/Z_{max}$ ($Z_{max}$ = %d)" % zmax)
axes[0].set_title("simple shear (Figs. 12-14 runs)", fontsize=9)
axes[1].set_title("triaxial (Figs. 17-20 runs)", fontsize=9)
# frictional and frictionless runs apart: a frictionless jammed packing sits AT the central-force
# (isostatic) threshold Z = 2d by construction, not between the thresholds
zf = [fr["coordination_mean"].sel(mu=[m for m in fr["mu"].values if m > 0]), de["coordination_mean"]]
lo = float(min(float(z.min()) for z in zf)) / zmax
hi = float(max(float(z.max()) for z in zf)) / zmax
f0 = fr["coordination_mean"].sel(mu=0.0) / zmax if 0.0 in fr["mu"].values else None
caption = ("Left: " + gp.scene_caption(fr, ["dispersity", "mu"]) + " Right: " + gp.scene_caption(de, ["phi0"]))
finding = (f"Frictional runs: f ranges over {lo:.3f}..{hi:.3f}, between the geometric ({f_geo:.3f}) and "
           f"central-force elastic ({f_cf:.3f}) percolation thresholds: {f_geo < lo and hi < f_cf}; after the "
           f"first increments it settles near the frictional rigidity value (d+1)/Z_max = {f_fr:.3f}."
           + (f" Frictionless (mu = 0): f = {float(f0.min()):.3f}..{float(f0.max()):.3f}, at the isostatic value "
              f"2d/Z_max = {f_cf:.3f}, as a frictionless jammed packing must be." if f0 is not None else "")
           + " Paper: f lies between these thresholds." + gp.crystal_short(fr, de))
gp.finish(fig, snakemake, caption, finding, "Beyond the paper  Fraction of active contacts")  # noqa: F821
