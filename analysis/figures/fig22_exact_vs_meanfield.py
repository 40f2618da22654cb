"""Fig. 22: exact K_zz vs Batchelor-O'Brien mean-field K_zz along the test (phi0 = 0.60)."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from granular_analysis import plotting as gp

gp.start(snakemake)  # noqa: F821
ds = xr.open_dataset(snakemake.input.data)  # noqa: F821
d = ds.sel(phi0=float(ds["phi0"].max()))
x = ds["strain_k"].values
fig, ax = plt.subplots(figsize=(6.4, 4.4))
gp.band(ax, x, d["K_zz_exact_mean"].values, d["K_zz_exact_std"].values, label="exact (Kirchhoff solve)", marker="o")
gp.band(ax, x, d["K_zz_meanfield_mean"].values, d["K_zz_meanfield_std"].values,
        label=r"mean field, own $g_c$ per contact", ls="--", marker="s")
uniform = "K_zz_meanfield_uniform_mean" in d
if uniform:  # the paper's Fig. 22: eq. 17 with Rbar_c the number average of the contact resistances
    gp.band(ax, x, d["K_zz_meanfield_uniform_mean"].values, d["K_zz_meanfield_uniform_std"].values,
            label=r"mean field, eq. 17 with $\bar R_c$ (paper)", ls=":", marker="^")
ax.set_xlabel(r"axial strain $\varepsilon_{zz}$")
ax.set_ylabel(r"axial conductivity $K_{zz}$ (S/m)")
ax.legend()
ratio = d["K_zz_exact"] / d["K_zz_meanfield"]
r = float(ratio.mean(skipna=True))
above = bool((d["K_zz_meanfield"] >= d["K_zz_exact"] * (1 - 1e-9)).where(d["K_zz_exact"].notnull()).fillna(True).all())
ok = np.isfinite(d["K_zz_exact_mean"].values) & np.isfinite(d["K_zz_meanfield_mean"].values)
corr = float(np.corrcoef(d["K_zz_exact_mean"].values[ok], d["K_zz_meanfield_mean"].values[ok])[0, 1]) if ok.sum() > 2 else float("nan")
caption = (f"phi0 = {float(d.phi0):g} of the density study; " + gp.scene_caption(ds, ["phi0"])
           + " Mean field with each contact's own conductance, K_MF = (1/V) sum g_c l_c l_c"
           + ("; and eq. 17 with the number-averaged resistance Rbar_c, as in the paper." if uniform else "."))
finding = (f"Exact/mean-field K_zz = {r:.2f} on average; mean field >= exact everywhere: {above}; the two curves "
           f"correlate with r = {corr:.2f}. Paper: mean field follows the exact solution's pattern, useful qualitatively.")
if uniform:
    ru = float((d["K_zz_meanfield_uniform"] / d["K_zz_exact"]).median(skipna=True))
    finding += (f" Eq. 17 with the number-averaged resistance gives {ru:.2g} of the exact value (median): Rbar_c is "
                "dominated by the few contacts that carry almost no force (Hertz R_c ~ f^(-1/3)).")
gp.finish(fig, snakemake, caption, finding, "Fig. 22  Exact vs mean-field conductivity")  # noqa: F821
