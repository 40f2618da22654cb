"""Rule contact_resistance: Hertz R_c(f) for the steel balls (eqs. 15-16) + measured table -> NetCDF."""
import numpy as np
import xarray as xr

from _common import start

log = start(snakemake)  # noqa: F821
from granular_analysis.theory import contact  # noqa: E402

steel = snakemake.params.steel  # noqa: F821
mat = contact.Material.from_config(steel)
load = np.logspace(-3, 2, 201)
ds = xr.Dataset({"hertz_resistance": (("load",), contact.hertz_resistance(load, mat)),
                 "hertz_contact_radius": (("load",), contact.hertz_contact_radius(
                     load, mat.radius, mat.radius, mat.youngs_modulus, mat.poisson))},
                coords={"load": load})
ds["load"].attrs["units"] = "N"
ds["hertz_resistance"].attrs["units"] = "ohm"
ds["hertz_contact_radius"].attrs["units"] = "m"
ds.attrs.update({f"steel_{k}": v for k, v in steel.items()})
# Typical contact load of the steel-ball test: p = Z phi <f> / (4 pi R^2) for spheres, so
# <f> = 4 pi R^2 P / (Z phi); marked on the figure for Z = 6, phi = 0.6.
P = float(steel["confining_pressure_pa"])
ds.attrs["mean_contact_force_n"] = 4 * np.pi * mat.radius ** 2 * P / (6 * 0.6)
ds.attrs["force_unit_n"] = contact.force_scale(P, mat.radius, 4e-5)
tables = snakemake.input.table  # noqa: F821
if tables:
    lo, res = contact.read_load_resistance(tables[0])
    ds["measured_resistance"] = (("measured_load",), res)
    ds = ds.assign_coords(measured_load=lo)
    ds.attrs["measured_source"] = tables[0]
log.info("Hertz R_c from %.3g to %.3g ohm over %.0e..%.0e N", ds.hertz_resistance.max(), ds.hertz_resistance.min(),
         load[0], load[-1])
ds.to_netcdf(snakemake.output[0])  # noqa: F821
