"""Rule monte_carlo: hard-disk Metropolis g(r) (analysis/granular_analysis/montecarlo.py) -> NetCDF."""
import time

import xarray as xr

from _common import start

log = start(snakemake)  # noqa: F821
from granular_analysis import montecarlo as mc  # noqa: E402

p = snakemake.params.mc  # noqa: F821
seed = int(snakemake.wildcards.seed)  # noqa: F821
t0 = time.time()
res = mc.run(n=int(p["n"]), phi=float(p["phi"]), seed=seed, sweeps_equilibrate=int(p["sweeps_equilibrate"]),
             sweeps_sample=int(p["sweeps_sample"]), sample_every=int(p["sample_every"]),
             rmax=min(float(snakemake.params.rmax), 0.499 * (int(p["n"]) * 3.141592653589793 / 4 / float(p["phi"])) ** 0.5),  # noqa: F821
             bins=int(snakemake.params.bins))  # noqa: F821
secs = time.time() - t0
log.info("MC n=%d phi=%g seed=%d: %d compression sweeps, acceptance %.3f, delta %.4f, min distance %.6f, %.1f s",
         res.n, res.phi, seed, res.compress_sweeps, res.acceptance, res.delta, res.min_distance, secs)
ds = xr.Dataset({"g": (("r",), res.g), "g_stderr": (("r",), res.g_stderr),
                 "position": (("particle", "axis"), res.positions)}, coords={"r": res.r})
ds["r"].attrs["units"] = "particle diameters"
ds.attrs.update(dict(method="hard-disk Metropolis MC (single-disk moves), compressed random start",
                     n=res.n, phi=res.phi, box=res.box, seed=seed,
                     sweeps_compress=res.compress_sweeps, sweeps_equilibrate=res.sweeps_equilibrate,
                     sweeps_sample=res.sweeps_sample, sample_every=res.sample_every,
                     acceptance=res.acceptance, delta=res.delta, min_distance=res.min_distance,
                     seconds=secs))
ds.to_netcdf(snakemake.output[0])  # noqa: F821
