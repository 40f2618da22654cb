"""Beyond the paper: the tangent elastic moduli along the triaxial test (deform --moduli at every
snapshot), C_zzzz, C_xxxx and C_xzxz, beside the stress ratio q/p."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from granular_analysis import plotting as gp

gp.start(snakemake)  # noqa: F821
ds = xr.open_dataset(snakemake.input.data)  # noqa: F821
dims = ["phi0"]
x = ds["strain_m"].values
COMPONENTS = (("C_zzzz", r"$C_{zzzz}$ (axial)"), ("C_xxxx", r"$C_{xxxx}$ (lateral, mean of xx, yy)"),
              ("C_xzxz", r"$C_{xzxz}$ (mean of xz, yz)"))
colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
fig, axes = plt.subplots(1, 2, figsize=(11.5, 4.6))
ax = axes[0]
cases = list(gp.case_iter(ds, dims))
for k, (var, label) in enumerate(COMPONENTS):
    c = colours[k % len(colours)]
    for j, (case_label, sel) in enumerate(cases):
        ls = ("-", "--", ":", "-.")[j % 4]
        lab = label + (f", {case_label}" if len(cases) > 1 else "")
        gp.band(ax, x, ds[f"{var}_mean"].sel(sel).values, ds[f"{var}_std"].sel(sel).values, label=lab, color=c,
                ls=ls, marker="o", n=ds[f"{var}_n"].sel(sel).values)
        out = gp.excluded(ds, sel)
        for r, y in enumerate(ds[var].sel(sel).transpose("realization", ...).values):
            gp.realization_line(ax, x, y, c, ls, bool(out[r]))
        ax.plot(x, ds[f"affine_{var}_mean"].sel(sel).values, color=c, lw=0.8, ls=(0, (1, 2)), alpha=0.8)
ax.plot([], [], color="0.3", lw=0.8, ls=(0, (1, 2)), label="dotted: the same, affine (no relaxation)")
ax.set_xlabel(gp.XLABEL.get(ds.attrs.get("mode"), "strain"))
ax.set_ylabel(r"tangent stiffness ($k_n/R$)")
ax.set_ylim(bottom=0)
ax.legend(fontsize=7)
ax.set_title("relaxed tangent moduli of the elastic network (every contact sticking)", fontsize=9)
gp.plot_vs_strain(axes[1], ds, "stress_ratio", dims)
axes[1].set_xlabel(gp.XLABEL.get(ds.attrs.get("mode"), "strain"))
axes[1].set_ylabel(gp.LABELS["stress_ratio"])
axes[1].legend(fontsize=7)
axes[1].set_title("stress ratio of the same runs", fontsize=9)

sel = cases[0][1]


def at(var, where):
    v = ds[f"{var}_mean"].sel(sel).values
    ok = np.nonzero(np.isfinite(v))[0]
    return float(v[ok[0] if where == "first" else ok[-1]]) if ok.size else float("nan")


qp = ds["stress_ratio_mean"].sel(sel).values
peak = int(np.nanargmax(qp))
start = {v: at(v, "first") for v, _ in COMPONENTS}
end = {v: at(v, "last") for v, _ in COMPONENTS}
ratio0, ratio1 = start["C_zzzz"] / start["C_xxxx"], end["C_zzzz"] / end["C_xxxx"]
resid = float(np.nanmax(ds["moduli_force_residual"].values))
left = float(np.nanmax(ds["moduli_excluded_force"].values))
unstable = int(np.nansum(ds["moduli_min_eigenvalue"].values < 0))
frames = int(np.isfinite(ds["moduli_min_eigenvalue"].values).sum())
snap = float(np.median(np.diff(x))) if x.size > 1 else float("nan")
caption = (gp.scene_caption(ds, dims) + f" Tangent moduli (deform --moduli) at every snapshot, every ~{snap:.2g} of "
           "axial strain: the relaxed (non-affine) stiffness tensor of the load-bearing network at fixed cell, every "
           "contact sticking with k_t = 0.8 k_n (also those sliding in the test: the elastic, unloading stiffness, "
           "not the elastoplastic tangent of continued loading), pre-stress included, rattlers left out; in k_n/R. "
           "Lateral components are the means of xx/yy and xz/yz; dotted thin lines: the affine moduli. Markers/bands: "
           f"ensemble mean +-1 s.d. over realizations. {unstable} of {frames} snapshots have a negative eigenvalue of "
           f"the Voigt matrix; force balance of the snapshots at most {resid:.1e} of the mean contact force (deform's "
           f"force tolerance); largest force on a contact left out with the rattlers {left:.1e} of it.")
finding = (f"From the isotropic start to strain {x[np.isfinite(ds['C_zzzz_mean'].sel(sel).values)].max():.3g}: "
           + ", ".join(f"{v} {start[v]:.3g} -> {end[v]:.3g}" for v, _ in COMPONENTS)
           + f" k_n/R; q/p peaks at {float(qp[peak]):.2f} (strain {float(ds['strain'].values[peak]):.3g}). "
           f"The isotropic start has C_zzzz/C_xxxx = {ratio0:.2f}; the compression makes the stiffness anisotropic, "
           f"{ratio1:.2f} at the end: " + ("stiffer along the axis, where it adds contacts, than across it, where "
                                           "contacts open (the fabric anisotropy seen by the stiffness)"
                                           if ratio1 > ratio0 else "softer along the axis than across it")
           + f"; the shear stiffness C_xzxz falls to {end['C_xzxz'] / start['C_xzxz']:.2f} of its start. "
           "The paper does not compute moduli." + gp.crystal_short(ds))
gp.finish(fig, snakemake, caption, finding, "Beyond the paper  Tangent moduli along the triaxial test")  # noqa: F821
