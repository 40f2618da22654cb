"""Beyond the paper: effect of the number of particles per cell N on the triaxial curves."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
from matplotlib.ticker import MaxNLocator
import numpy as np
import xarray as xr

from granular_analysis import plotting as gp

gp.start(snakemake)  # noqa: F821
ds = xr.open_dataset(snakemake.input.data)  # noqa: F821
fig, axes = plt.subplots(1, 2, figsize=(9.5, 4.2))
for ax, var in zip(axes, ("stress_ratio", "volumetric_strain")):
    gp.plot_vs_strain(ax, ds, var, ["n"])
    ax.set_xlabel(r"axial strain $\varepsilon_{zz}$")
    ax.set_ylabel(gp.LABELS[var])
    ax.xaxis.set_major_locator(MaxNLocator(5))
axes[0].legend()
late = {int(n): gp.final_value(ds, "stress_ratio", {"n": n}, 0.3) for n in ds["n"].values}
ref = late[max(late)]
dev = ", ".join(f"N={n}: {v:.3f} ({(v - ref) / ref:+.1%})" for n, v in late.items())
spread = {int(n): float(np.nanmean(ds["stress_ratio_std"].sel(n=n).values)) for n in ds["n"].values}
phi0s = {int(n): gp.measured_phi0(ds, {"n": n}) for n in ds["n"].values}
finding = (f"Late-strain stress ratio vs the largest N: {dev}. Realization spread (s.d.) by N: "
           + ", ".join(f"{n}: {s:.3f}" for n, s in spread.items())
           + ". Measured phi0 by N: " + ", ".join(f"{n}: {v:.3f}" for n, v in phi0s.items())
           + (f" (spread {np.ptp(list(phi0s.values())):.3f}: the same preparation jams at an N-dependent density, so "
              "the N cases do not start at one density)" if np.ptp(list(phi0s.values())) > 0.005 else "")
           + ". Paper: a fraction of a percent change for N = 48 to 200." + gp.crystal_short(ds))
gp.finish(fig, snakemake, gp.scene_caption(ds, ["n"]), finding, "Beyond the paper  Effect of N per cell, triaxial")  # noqa: F821
