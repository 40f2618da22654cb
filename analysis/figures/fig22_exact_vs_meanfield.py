"""Fig. 22: exact K_zz vs Batchelor-O'Brien mean-field K_zz along the test (phi0 = 0.60)."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from granular_analysis import plotting as gp

gp.start(snakemake)  # noqa: F821
ds = xr.open_dataset(snakemake.input.data)  # noqa: F821
PHI0 = gp.nominal_case(ds, "phi0", gp.PAPER_PHI0)  # the paper: "initial phi = 0.60"
d = ds.sel(phi0=PHI0)
PHI0_TEXT = f"nominal phi0 = {PHI0:g} (measured {gp.measured_phi0(ds, {'phi0': PHI0}):.3f})"
x = ds["strain_k"].values
uniform = "K_zz_meanfield_uniform_mean" in d
# left: the curves on a linear axis; right: mean field / exact per snapshot on a log axis (eq. 17 with
# Rbar_c scatters over decades, and a +-1 s.d. band of it went below zero on the linear axis)
fig, (ax, axr) = plt.subplots(1, 2, figsize=(10, 4.3), gridspec_kw={"width_ratios": [1.25, 1]})
gp.band(ax, x, d["K_zz_exact_mean"].values, d["K_zz_exact_std"].values, label="exact (Kirchhoff solve)", marker="o")
gp.band(ax, x, d["K_zz_meanfield_mean"].values, d["K_zz_meanfield_std"].values,
        label=r"mean field, own $g_c$ per contact", ls="--", marker="s")
if uniform:  # the paper's Fig. 22: eq. 17 with Rbar_c the number average of the contact resistances
    gp.band(ax, x, d["K_zz_meanfield_uniform_mean"].values, None,
            label=r"mean field, eq. 17 with $\bar R_c$ (paper; spread: right)", ls=":", marker="^")
ax.set_xlabel(r"axial strain $\varepsilon_{zz}$")
ax.set_ylabel(r"axial conductivity $K_{zz}$ (S/m)")
ax.set_ylim(bottom=0)
ax.legend(loc="lower right")
variants = [("K_zz_meanfield", r"own $g_c$ per contact", "s", "C1")]
if uniform:
    variants.append(("K_zz_meanfield_uniform", r"eq. 17 with $\bar R_c$", "^", "C2"))
keep = np.nonzero(~gp.excluded(d, {}))[0]  # crystallized starts: hollow markers, not in the means
for var, lab, mk, col in variants:
    rat = (d[var] / d["K_zz_exact"]).transpose("realization", ...).values
    for k, y in enumerate(rat):
        axr.plot(x, y, mk, color=col, ms=4, alpha=0.6, label=f"{lab} (each realization)" if k == 0 else None,
                 mfc=None if k in keep else "none")
    axr.plot(x, np.exp(np.nanmean(np.log(rat[keep]), axis=0)), "-", color=col, lw=1, label=f"{lab}, geometric mean")
axr.axhline(1, color="k", lw=0.8)
axr.set_yscale("log")
axr.set_xlabel(r"axial strain $\varepsilon_{zz}$")
axr.set_ylabel(r"mean field / exact, $K^{MF}_{zz}/K_{zz}$")
axr.legend(fontsize=7)
ratio = d["K_zz_exact"] / d["K_zz_meanfield"]
r = float(ratio.isel(realization=keep).mean(skipna=True))
above = bool((d["K_zz_meanfield"] >= d["K_zz_exact"] * (1 - 1e-9)).where(d["K_zz_exact"].notnull()).fillna(True).all())
ok = np.isfinite(d["K_zz_exact_mean"].values) & np.isfinite(d["K_zz_meanfield_mean"].values)
corr = float(np.corrcoef(d["K_zz_exact_mean"].values[ok], d["K_zz_meanfield_mean"].values[ok])[0, 1]) if ok.sum() > 2 else float("nan")
caption = (f"{PHI0_TEXT} of the density study (the paper's Fig. 22: initial phi = 0.60); " + gp.scene_caption(ds, ["phi0"])
           + " Mean field with each contact's own conductance, K_MF = (1/V) sum g_c l_c l_c"
           + ("; and eqs. 13/17 with the number-averaged resistance Rbar_c, as in the paper (left: its ensemble mean "
              "only, its spread is on the right)." if uniform else ".")
           + " Right: mean field / exact per conductivity snapshot (markers: realizations; line: geometric mean); "
           "the own-g_c mean field is an upper bound (ratio >= 1).")
finding = (f"Exact/mean-field K_zz = {r:.2f} on average; mean field >= exact everywhere: {above}; the two curves "
           f"correlate with r = {corr:.2f}. Paper: mean field follows the exact solution's pattern, useful qualitatively.")
if uniform:
    ru = float((d["K_zz_meanfield_uniform"] / d["K_zz_exact"]).isel(realization=keep).median(skipna=True))
    finding += (f" Eq. 17 with the number-averaged resistance gives {ru:.2g} of the exact value (median): Rbar_c is "
                "dominated by the few contacts that carry almost no force (Hertz R_c ~ f^(-1/3)).")
gp.finish(fig, snakemake, caption, finding, "Fig. 22  Exact vs mean-field conductivity")  # noqa: F821
