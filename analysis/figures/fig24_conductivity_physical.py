"""Fig. 24: conductivity of the steel-ball test in physical units (phi0 = 0.60), exact and mean field."""
import _figure  # noqa: F401
import csv

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from granular_analysis import plotting as gp

gp.start(snakemake)  # noqa: F821
ds = xr.open_dataset(snakemake.input.data)  # noqa: F821
steel = snakemake.params.steel  # noqa: F821
PHI0 = gp.nominal_case(ds, "phi0", gp.PAPER_PHI0)  # the paper: "initial phi = 0.60"
d = ds.sel(phi0=PHI0)
PHI0_TEXT = f"nominal phi0 = {PHI0:g} (measured {gp.measured_phi0(ds, {'phi0': PHI0}):.3f})"
x = ds["strain_k"].values
fig, ax = plt.subplots(figsize=(6.4, 4.4))
gp.band(ax, x, d["K_zz_exact_mean"].values, d["K_zz_exact_std"].values, label=r"simulation $K_{zz}$, exact", marker="o")
gp.band(ax, x, d["K_xx_exact_mean"].values, d["K_xx_exact_std"].values, label=r"simulation $K_{xx}$ (lateral), exact",
        marker="^", ls="-.")
meas = snakemake.params.measured.get("triaxial")  # noqa: F821
if meas:
    with open(meas) as fh:
        rows = [r for r in csv.DictReader(fh)]
    ax.plot([float(r["axial_strain"]) for r in rows], [float(r["conductivity_s_per_m"]) for r in rows], "o",
            label=f"measured ({meas})")
ax.set_xlabel(r"axial strain $\varepsilon_{zz}$")
ax.set_ylabel(r"effective conductivity (S/m)")
ax.legend()
law = json_law = __import__("json").loads(ds.attrs["parameters"])
law = next(iter(json_law.values()))["conduct_law"]
caption = (f"{PHI0_TEXT}, contact law {law} with Table I steel (E = {steel['youngs_modulus_mpa']:g} MPa, "
           f"k_p = {steel['conductivity_s_per_m']} S/m as printed), forces scaled with P = {steel['confining_pressure_pa']:g} Pa "
           "(assumed). " + ("Measured points from " + meas + ". " if meas else "No measured table given: simulation only. ")
           + gp.scene_caption(ds, ["phi0"]))
an = float(np.nanmean(d["K_zz_exact_mean"].values[1:] / d["K_xx_exact_mean"].values[1:]))
finding = (f"Axial conduction exceeds lateral along the test (mean K_zz/K_xx = {an:.2f}), the anisotropy the paper "
           "attributes to load-bearing chains along z; absolute values depend on the doubtful Table I units.")
gp.finish(fig, snakemake, caption, finding, "Fig. 24  Conductivity of the steel-ball test, physical units")  # noqa: F821
