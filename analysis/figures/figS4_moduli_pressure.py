"""Beyond the paper: bulk and shear moduli and excess coordination of frictionless jammed packings
against pressure (compact --pressure P --moduli), against the jamming scaling of O'Hern et al. 2003."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from granular_analysis import plotting as gp

gp.start(snakemake)  # noqa: F821
ds = xr.open_dataset(snakemake.input.data)  # noqa: F821
d = int(ds.attrs["dim"])
p = ds["pressure"].values
colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]


# The fits: over every pressure, and from FIT_FROM on, where p N^2 >= 1 for every N drawn (N >= 100):
# below it the fixed-cell packings are in the finite-size regime (Goodrich, Liu & Nagel 2012), where
# many are unstable to some shear at fixed cell (Dagois-Bohy et al. 2012) and <G> falls below p^1/2.
FIT_FROM = 1e-4


def slope(x, y, lo=0.0):
    """Least-squares exponent a of y ~ x^a over the positive points with x >= lo (NaN below two)."""
    ok = np.isfinite(y) & (y > 0) & (x >= lo * (1 - 1e-9))
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0]) if ok.sum() >= 2 else float("nan")


def points(ax, n, var, colour, marker, label, hollow=False):
    """Ensemble mean +- 1 s.d. of var at each pressure for N = n (positive means only: log axes)."""
    mean = ds[f"{var}_mean"].sel(n=n).values
    std = ds[f"{var}_std"].sel(n=n).values
    ok = np.isfinite(mean) & (mean > 0)
    ax.errorbar(p[ok], mean[ok], yerr=np.nan_to_num(std[ok]), color=colour, marker=marker, ms=5, capsize=3,
                lw=1, ls="-", mfc="none" if hollow else colour, label=label)


def guide(ax, x0, y0, exponent, text):
    """A dashed power-law guide through (x0, y0) over the pressure range."""
    x = np.array([p.min(), p.max()])
    ax.plot(x, y0 * (x / x0) ** exponent, ls="--", color="0.45", lw=1)
    ax.text(x[-1], y0 * (x[-1] / x0) ** exponent, " " + text, fontsize=8, color="0.3", va="center")


fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.6))
fits, fits_all = {}, {}
VARS = {"B": "bulk_modulus", "G": "shear_modulus", "G/B": "G_over_B", "dZ": "excess_coordination",
        "dZ_N": "excess_coordination_finite"}
for k, n in enumerate(ds["n"].values):
    c = colours[k % len(colours)]
    f = fits[int(n)] = {key: slope(p, ds[f"{v}_mean"].sel(n=n).values, FIT_FROM) for key, v in VARS.items()}
    fits_all[int(n)] = {key: slope(p, ds[f"{v}_mean"].sel(n=n).values) for key, v in VARS.items()}
    points(axes[0], n, "bulk_modulus", c, "o", f"B, N = {n} ($p^{{{f['B']:.2f}}}$)")
    points(axes[0], n, "shear_modulus", c, "s", f"G, N = {n} ($p^{{{f['G']:.2f}}}$)", hollow=True)
    points(axes[1], n, "G_over_B", c, "s", f"N = {n} ($p^{{{f['G/B']:.2f}}}$)")
    points(axes[2], n, "excess_coordination", c, "o", f"N = {n}: $Z - 2d$ ($p^{{{f['dZ']:.2f}}}$)")
    points(axes[2], n, "excess_coordination_finite", c, "^", f"N = {n}: $Z - Z_{{iso}}(N')$ ($p^{{{f['dZ_N']:.2f}}}$)",
           hollow=True)
# guides through the largest N's geometric-mean point
nmax = ds["n"].values[-1]
for ax, var, expo, text in ((axes[0], "shear_modulus", 0.5, r"$p^{1/2}$"), (axes[0], "bulk_modulus", 0.0, r"$p^0$"),
                            (axes[1], "G_over_B", 0.5, r"$p^{1/2}$"), (axes[2], "excess_coordination", 0.5,
                                                                       r"$p^{1/2}$")):
    y = ds[f"{var}_mean"].sel(n=nmax).values
    ok = np.isfinite(y) & (y > 0)
    if ok.any():
        x0 = float(np.exp(np.mean(np.log(p[ok]))))
        guide(ax, x0, float(np.exp(np.mean(np.log(y[ok])))) * (1.6 if expo else 1.25), expo, text)
for ax in axes:
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"pressure $pR/k_n$")
    ax.legend(fontsize=7)
axes[0].set_ylabel(r"relaxed moduli $B$, $G$ ($k_n/R$)")
axes[1].set_ylabel(r"$G/B$")
axes[2].set_ylabel(r"excess coordination (non-rattlers)")
axes[0].set_title("bulk and shear modulus", fontsize=9)
axes[1].set_title("shear over bulk modulus", fontsize=9)
axes[2].set_title(r"$Z - Z_{iso}$, $Z_{iso} = 2d = %d$" % (2 * d), fontsize=9)

ns = [int(n) for n in ds["n"].values]
low = np.isclose(p, p.min())
g_low = ds["shear_modulus"].values[:, low, :]
eig_low = ds["moduli_min_eigenvalue"].values[:, low, :]
reals = int(ds.attrs["realizations"])
resid = float(np.nanmax(ds["moduli_force_residual"].values))
left_out = ds["moduli_excluded_force"].values
n_left = int(np.sum(left_out > 1e-3))
unstable = int(np.sum(ds["moduli_min_eigenvalue"].values < 0))
total = int(np.sum(np.isfinite(ds["moduli_min_eigenvalue"].values)))
caption = (f"Frictionless monodisperse spheres (d = {d}), N = {', '.join(map(str, ns))}, {reals} realizations per "
           f"point (loose packings phi = 0.27 re-shuffled, seeds {', '.join(map(str, ds['seed'].values))}), each "
           f"compacted to jamming at P = {', '.join(f'{x:g}' for x in p)} (compact --pressure P --mu 0 --moduli, no "
           "--phi: FIRE at fixed cell shape) with linear contacts (k_n = 1). Moduli in k_n/R of the load-bearing "
           "network (rattlers and floating clusters left out) at fixed cell, relaxed (non-affine), Voigt averages of "
           "the stiffness tensor; markers = ensemble mean, bars = +-1 s.d. over realizations (log axes: only "
           "positive means drawn); exponents in the legends fitted to the means from "
           f"P = {FIT_FROM:g} on (p N^2 >= 1). "
           "Z of the non-rattlers (compact's coordination_nonrattler); hollow triangles use "
           "the isostatic count of N' non-rattlers in a periodic cell, Z_iso(N') = 2d - 2(d-1)/N' (Goodrich et al. "
           f"2012). {unstable} of {total} packings have a negative eigenvalue of the Voigt matrix (unstable to a "
           f"shear at fixed cell, Dagois-Bohy et al. 2012). Force balance of the states: at most {resid:.1e} of the "
           f"mean contact force; in {n_left} of {total} packings the rattler rule leaves out a contact carrying more "
           f"than 1e-3 of it (largest {float(np.nanmax(left_out)):.1e}: a contact in the smoothed-touch zone, which "
           "the rule does not count). " + f"{ds.attrs['profile']} profile." + gp.synthetic_note(ds.attrs))
def fit_text(table):
    return "; ".join(f"N = {n}: G ~ p^{f['G']:.2f}, B ~ p^{f['B']:.2f}, G/B ~ p^{f['G/B']:.2f}, Z - 2d ~ "
                     f"p^{f['dZ']:.2f} (Z - Z_iso(N') ~ p^{f['dZ_N']:.2f})" for n, f in table.items())


finding = (f"Fitted from P = {FIT_FROM:g} to {p.max():g}: {fit_text(fits)}. Over the whole range down to "
           f"{p.min():g}: {fit_text(fits_all)}. O'Hern et al. (2003), linear contacts: B ~ p^0, G ~ p^0.5, "
           "G/B ~ p^0.5, Z - Z_iso ~ p^0.5 near jamming. "
           f"At P = {p.min():g} (p N^2 = {', '.join(f'{p.min() * n * n:.2g}' for n in ns)}) the fixed-cell packings "
           f"are in the finite-size regime: {int(np.sum(eig_low < 0))} of {int(np.isfinite(eig_low).sum())} are "
           f"unstable to some shear at fixed cell and {int(np.sum(g_low < 0))} have G < 0, so <G> falls below "
           "p^0.5 there and steepens the whole-range fit.")
gp.finish(fig, snakemake, caption, finding,  # noqa: F821
          "Beyond the paper  Elastic moduli of jammed packings against pressure")
