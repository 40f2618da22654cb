"""Fig. 11: contact resistance vs load, Hertz (eqs. 15-16, Table I) and any measured table."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import xarray as xr

from granular_analysis import plotting as gp

log = gp.start(snakemake)  # noqa: F821
ds = xr.open_dataset(snakemake.input.data)  # noqa: F821
a = ds.attrs
fig, ax = plt.subplots(figsize=(6, 4.2))
ax.loglog(ds["load"], ds["hertz_resistance"], "-", color="crimson",
          label=r"Hertz, $R_c = 1/(2 a k_p)$, $a = [3(1-\nu^2) f R/4E]^{1/3}$")
if "measured_resistance" in ds:
    ax.loglog(ds["measured_load"], ds["measured_resistance"], "o", label=f"measured ({a['measured_source']})")
    meas = "Measured points from " + a["measured_source"] + "."
else:
    meas = "No measured load-resistance table given in config (measured.load_resistance), so none shown."
ax.axvline(a["mean_contact_force_n"], color="0.5", ls=":")
ax.text(a["mean_contact_force_n"] * 1.1, ax.get_ylim()[1] * 0.5, "typical load\nin the test", fontsize=8, color="0.4")
ax.set_xlabel("normal load $f_n$ (N)")
ax.set_ylabel(r"contact resistance $R_c$ ($\Omega$)")
ax.legend(loc="lower left")
caption = (f"Steel balls, Table I as printed: d = {a['steel_diameter_m'] * 1e3:.2f} mm, E = {a['steel_youngs_modulus_mpa']:g} MPa, "
           f"nu = {a['steel_poisson']}, k_p = {a['steel_conductivity_s_per_m']} S/m (printed units doubtful: see config). "
           f"Typical load 4 pi R^2 P/(Z phi) at P = {a['steel_confining_pressure_pa']:g} Pa (assumed), Z = 6, phi = 0.6. {meas}")
finding = ("Hertz theory gives R_c ~ f^(-1/3), a weak dependence on load; the paper's measured resistances of oxidised "
           "balls were far larger than Hertz and fell more steeply with load (not reproducible without their table).")
gp.finish(fig, snakemake, caption, finding, "Fig. 11  Contact resistance vs load")  # noqa: F821
