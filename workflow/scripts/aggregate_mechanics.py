"""Rule aggregate_mechanics: every case x realization of a study -> one NetCDF Dataset.

Dims: the study's parameters (e.g. dispersity, mu / lambda / phi0 / n), realization, strain (the
deform increments on a common grid) and strain_k (the conductivity snapshots). Each variable v
comes with v_mean, v_std, v_sem, v_min, v_max, v_n over realizations (granular_analysis.ensemble).
"""
import json

import numpy as np
import xarray as xr

from _common import start, tool_versions

log = start(snakemake)  # noqa: F821
from granular_analysis import ensemble, mechanics  # noqa: E402

cases = snakemake.params.cases  # noqa: F821
n_grid = int(snakemake.params.grid_points)  # noqa: F821
names = list(cases[0]["swept"])
max_strain = max(c["parameters"]["strain"] for c in cases)
grid = np.linspace(0.0, max_strain, n_grid)

mech, cond, loaded = {}, {}, []
for c in cases:
    key = tuple(c["swept"][k] for k in names)
    runs = [mechanics.run_table(p) for p in c["runs"]]
    loaded += runs
    st = ensemble.stack_runs(runs, x="strain", grid=grid)
    st = st.assign_coords(realization=("realization", np.arange(len(runs))), seed=("realization", c["seeds"]))
    mech[key] = st.drop_vars("seed")
    log.info("case %s: %d realizations, final strains %s", c["case"], len(runs),
             [float(r.strain.values.max()) for r in runs])
    if c["conductivity"]:
        tabs = [mechanics.conductivity_table(p, r) for p, r in zip(c["conductivity"], runs)]
        loaded += tabs
        xs = [t["strain"].values for t in tabs]
        if all(x.shape == xs[0].shape and np.allclose(x, xs[0]) for x in xs):
            grid_k = xs[0]  # the snapshot strains (the same in every realization)
        else:  # adaptive increments moved the snapshots: a uniform grid over the common range
            grid_k = np.linspace(0.0, min(x.max() for x in xs), max(t.sizes["row"] for t in tabs))
        ck = ensemble.stack_runs(tabs, x="strain", grid=grid_k).rename(strain="strain_k")
        cond[key] = ck

ds = ensemble.combine_cases(mech, names)
if cond:
    ds = xr.merge([ds, ensemble.combine_cases(cond, names)])
ds = ensemble.with_summary(ds)
ds["strain"].attrs["long_name"] = "|control strain| (gamma in simple shear, eps_zz in triaxial)"
p0 = cases[0]["parameters"]
ds.attrs.update({
    "study": snakemake.wildcards.study,  # noqa: F821
    "profile": snakemake.params.profile,  # noqa: F821
    "parameters": json.dumps({c["case"]: c["parameters"] for c in cases}),
    "realizations": json.dumps({c["case"]: len(c["runs"]) for c in cases}),
    "tool_versions": tool_versions(loaded),
    "dim": p0["dim"], "mode": p0["mode"], "n": json.dumps(sorted({c["parameters"]["n"] for c in cases})),
    "spread": "v_std: standard deviation over realizations (ddof 1); v_sem: standard error of the mean",
    "steel_balls": json.dumps(snakemake.params.steel),  # noqa: F821
})
for v in list(ds.data_vars):  # netCDF cannot hold object/bool
    if ds[v].dtype == bool:
        ds[v] = ds[v].astype(np.int8)
ds.to_netcdf(snakemake.output[0])  # noqa: F821
log.info("wrote %s: dims %s", snakemake.output[0], dict(ds.sizes))  # noqa: F821
