"""Rule aggregate_rdf: an rdf ensemble and its reference (PY or hard-disk MC) -> one NetCDF."""
import json

import numpy as np
import xarray as xr

from _common import start, tool_versions

log = start(snakemake)  # noqa: F821
from granular_analysis import io  # noqa: E402

s = snakemake.params.set  # noqa: F821
g = io.rdf(snakemake.input.rdf)  # noqa: F821
packs = [io.load(p) for p in snakemake.input.packings]  # noqa: F821
phis = []
for p in packs:
    v = abs(np.linalg.det(p["edges"].values[-1]))
    d = p.attrs["dim"]
    vol = np.sum(np.pi * p["radius"].values ** 2) if d == 2 else np.sum(4 / 3 * np.pi * p["radius"].values ** 3)
    phis.append(vol / v)
refs = [xr.open_dataset(p) for p in snakemake.input.reference]  # noqa: F821
ref_g = np.mean([r["g"].values for r in refs], axis=0)
out = xr.Dataset({"g": (("r",), g["g"].values)}, coords={"r": g["r"].values,
                                                           "r_ref": refs[0]["r"].values})
for col in ("g_stderr", "counts"):
    if col in g:
        out[col] = (("r",), g[col].values)
out["g_reference"] = (("r_ref",), ref_g)
if len(refs) > 1:
    out["g_reference_spread"] = (("r_ref",), np.std([r["g"].values for r in refs], axis=0, ddof=1))
elif "g_stderr" in refs[0]:
    out["g_reference_stderr"] = (("r_ref",), refs[0]["g_stderr"].values)
out["r"].attrs["units"] = "mean particle diameters"
out["r_ref"].attrs["units"] = "particle diameters"
out.attrs.update({
    "set": s["name"], "scene": s["scene"], "dim": s["scene"].split("_")[0][1:], "n": packs[0].sizes["particle"],
    "phi": s["phi"], "compacted": int(s["compacted"]), "realizations": len(packs),
    "phi_measured_mean": float(np.mean(phis)), "phi_measured_std": float(np.std(phis)),
    "reference": s["reference"], "profile": snakemake.params.profile,  # noqa: F821
    "reference_attrs": json.dumps([{k: (v if isinstance(v, (int, float, str)) else str(v))
                                    for k, v in r.attrs.items()} for r in refs]),
    "tool_versions": tool_versions(packs + [g]),
})
out.to_netcdf(snakemake.output[0])  # noqa: F821
log.info("rdf %s: %d realizations, phi %.4f +- %.4f", s["name"], len(packs), np.mean(phis), np.std(phis))
