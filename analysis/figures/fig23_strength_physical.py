"""Fig. 23: strength of the steel-ball test in physical units (phi0 = 0.60, mu = 0.15)."""
import _figure  # noqa: F401
import csv

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from granular_analysis import plotting as gp
from granular_analysis.theory import contact

gp.start(snakemake)  # noqa: F821
ds = xr.open_dataset(snakemake.input.data)  # noqa: F821
steel = snakemake.params.steel  # noqa: F821
PHI0 = gp.nominal_case(ds, "phi0", gp.PAPER_PHI0)  # the paper: "initial phi = 0.60"
d = ds.sel(phi0=PHI0)
PHI0_TEXT = f"nominal phi0 = {PHI0:g} (measured {gp.measured_phi0(ds, {'phi0': PHI0}):.3f})"
p_nd = float(next(iter(__import__("json").loads(ds.attrs["parameters"]).values()))["pressure"])
scale = contact.stress_scale(float(steel["confining_pressure_pa"]), p_nd) / 1e3  # kPa per unit
x = ds["strain"].values
fig, ax = plt.subplots(figsize=(6.4, 4.4))
line = gp.band(ax, x, d["deviator_mean"].values * scale, d["deviator_std"].values * scale,
               label=r"simulation, $\sigma_1-\sigma_3$", n=d["deviator_n"].values if "deviator_n" in d else None)
out = gp.excluded(d, {})  # crystallized starts: dotted, not in the mean
for y, o in zip(d["deviator"].transpose("realization", ...).values * scale, out):  # thin lines: the realizations
    gp.realization_line(ax, x, y, line.get_color(), left_out=bool(o))
if out.any():
    gp.excluded_legend(ax, ds)
meas = snakemake.params.measured.get("triaxial")  # noqa: F821
if meas:
    with open(meas) as fh:
        rows = [r for r in csv.DictReader(fh)]
    ax.plot([float(r["axial_strain"]) for r in rows], [float(r["deviator_pa"]) / 1e3 for r in rows], "o",
            label=f"measured ({meas})")
ax.set_xlabel(r"axial strain $\varepsilon_{zz}$")
ax.set_ylabel(r"deviator stress $\sigma_1-\sigma_3$ (kPa)")
ax2 = ax.twinx()
ax2.set_ylim(np.array(ax.get_ylim()) / (float(steel["confining_pressure_pa"]) / 1e3))
ax2.set_ylabel(r"stress ratio $(\sigma_1-\sigma_3)/\sigma_3$ at $\sigma_3 = P$")
ax2.grid(False)
ax.legend(loc="lower right")
peak = float(np.nanmax(d["deviator_mean"].values)) * scale
caption = (f"{PHI0_TEXT}, mu = {steel['friction']}; stresses scaled by P/p_nd with confining pressure "
           f"P = {steel['confining_pressure_pa']:g} Pa (an assumption: not printed in the paper) and p_nd = {p_nd:g}. "
           + ("Measured points from " + meas + "." if meas else "No measured triaxial table given (measured.triaxial): simulation only. ")
           + gp.scene_caption(ds, ["phi0"]))
finding = (f"Peak deviator {peak:.0f} kPa at P = {steel['confining_pressure_pa'] / 1e3:g} kPa; the paper found "
           "qualitative agreement with the dirty-ball experiments (data not available here).")
gp.finish(fig, snakemake, caption, finding, "Fig. 23  Strength of the steel-ball test, physical units")  # noqa: F821
