"""Rule percus_yevick: PY g(r) for hard spheres/disks at one packing fraction -> NetCDF."""
import time

import numpy as np
import xarray as xr

from _common import start

log = start(snakemake)  # noqa: F821
from granular_analysis.theory import percus_yevick as py  # noqa: E402

dim = int(snakemake.wildcards.dim)  # noqa: F821
eta = float(snakemake.wildcards.eta)  # noqa: F821
r = np.linspace(0.0, 5.0, 1001)
t0 = time.time()
res = py.g_of_r(dim, eta, r)
log.info("PY d=%d eta=%g: converged=%s contact=%.6g residual=%.3g in %.1f s",
         dim, eta, res.converged, res.contact, res.residual, time.time() - t0)
ds = xr.Dataset({"g": (("r",), res.g)}, coords={"r": r})
ds["r"].attrs["units"] = "particle diameters"
ds.attrs.update(dict(theory="Percus-Yevick", dim=dim, eta=eta, converged=int(res.converged),
                     residual=res.residual, contact_value=res.contact, method=res.method,
                     eta_reached=res.eta_reached, min_g=float(res.g[r > 1].min()),
                     seconds=time.time() - t0))
if dim == 3:
    ds.attrs["contact_value_exact"] = py.contact_value_exact_3d(eta)
else:
    ds.attrs["contact_value_henderson"] = py.henderson_contact_2d(eta)
ds.to_netcdf(snakemake.output[0])  # noqa: F821
