"""Rule aggregate_moduli_pressure: the frictionless packings jammed at each pressure (compact
--pressure P --moduli) -> one NetCDF Dataset over (n, pressure, realization) for Fig. S4.

Per packing: the relaxed and affine B and G of the load-bearing network (k_n/R, the file's
moduli_unit), G/B, the pressure the network carries, the solid fraction, Z of the non-rattlers
(compact's coordination_nonrattler) and the excess coordination Z - 2d, also against the isostatic
count of N' = N - rattlers particles in a periodic cell, Z_iso(N') = 2d - 2(d - 1)/N' (d(N' - 1) + 1
contacts: Goodrich, Liu & Nagel, PRL 109, 095704 (2012)), and the checks (moduli_force_residual,
moduli_excluded_force: the largest force on a contact left out with the rattlers, the smallest
eigenvalue of the Voigt matrix, jammed). Each variable v comes with v_mean, v_std,
v_sem, v_min, v_max, v_n over the realizations (granular_analysis.ensemble).
"""
import json

import numpy as np
import xarray as xr

from _common import start, tool_versions

log = start(snakemake)  # noqa: F821
from granular_analysis import ensemble, io, mechanics  # noqa: E402

UNIT = "k_n/R"  # the tools' moduli_unit
table = snakemake.params.packings  # noqa: F821
ns = sorted({t["n"] for t in table})
pressures = sorted({t["pressure"] for t in table})
seeds = sorted({t["seed"] for t in table})
dim = int(table[0]["dim"])
VARS = ("bulk_modulus", "shear_modulus", "G_over_B", "affine_bulk_modulus", "affine_shear_modulus",
        "moduli_pressure", "solid_fraction", "z_nonrattler", "excess_coordination", "excess_coordination_finite",
        "rattlers", "moduli_force_residual", "moduli_excluded_force", "moduli_min_eigenvalue", "moduli_particles",
        "jammed")
data = {v: np.full((len(ns), len(pressures), len(seeds)), np.nan) for v in VARS}
loaded, units = [], set()
for t in table:
    ds = io.load(t["path"])
    loaded.append(ds)
    m = mechanics.moduli_table(t["path"])
    if m.sizes["row"] != 1:
        raise ValueError(f"{t['path']}: expected one row of moduli, found {m.sizes['row']} (compact --moduli?)")
    units.add(ds.attrs.get("param_moduli_unit", "?"))
    k = (ns.index(t["n"]), pressures.index(t["pressure"]), seeds.index(t["seed"]))
    for v in ("bulk_modulus", "shear_modulus", "G_over_B", "affine_bulk_modulus", "affine_shear_modulus",
              "moduli_pressure", "moduli_force_residual", "moduli_excluded_force", "moduli_min_eigenvalue",
              "moduli_particles"):
        data[v][k] = float(m[v].values[0])
    z = float(ds.attrs["param_coordination_nonrattler"])
    rattlers = float(ds.attrs["param_rattlers"])
    n_net = t["n"] - rattlers
    data["z_nonrattler"][k] = z
    data["excess_coordination"][k] = z - 2 * dim
    data["excess_coordination_finite"][k] = z - (2 * dim - 2 * (dim - 1) / n_net)
    data["rattlers"][k] = rattlers
    data["solid_fraction"][k] = float(ds.attrs["param_solid_fraction"])
    data["jammed"][k] = float(ds.attrs.get("param_jammed", "1"))
    log.info("%s: p %.3g B %.4g G %.4g Z %.4f residual %.2g, force left out %.2g", t["path"],
             data["moduli_pressure"][k], data["bulk_modulus"][k], data["shear_modulus"][k], z,
             data["moduli_force_residual"][k], data["moduli_excluded_force"][k])
if units != {UNIT}:
    raise ValueError(f"moduli in {sorted(units)}, expected {UNIT}")
dims = ("n", "pressure", "realization")
st = xr.Dataset({v: (dims, a) for v, a in data.items()},
                coords={"n": ns, "pressure": pressures, "realization": np.arange(len(seeds)),
                        "seed": ("realization", seeds)})
out = ensemble.with_summary(st.drop_vars("seed"))
out = out.assign_coords(seed=("realization", seeds))
for v in ("bulk_modulus", "shear_modulus", "affine_bulk_modulus", "affine_shear_modulus", "moduli_pressure"):
    out[v].attrs["units"] = UNIT
out["pressure"].attrs["long_name"] = "confining pressure P R / k_n the packing was jammed at (compact --pressure)"
out["excess_coordination"].attrs["long_name"] = f"Z of the non-rattlers - 2d (Z_iso = {2 * dim})"
out["excess_coordination_finite"].attrs["long_name"] = "Z of the non-rattlers - (2d - 2(d-1)/N'), N' non-rattlers"
out.attrs.update({
    "study": "moduli_pressure", "profile": snakemake.params.profile,  # noqa: F821
    "dim": dim, "mu": 0.0, "law": "linear", "dispersity": "mono", "n": json.dumps(ns),
    "realizations": len(seeds), "seeds": json.dumps(seeds), "moduli_unit": UNIT,
    "tool_versions": tool_versions(loaded),
    "spread": "v_std: standard deviation over realizations (ddof 1); v_sem: standard error of the mean",
})
out.to_netcdf(snakemake.output[0])  # noqa: F821
