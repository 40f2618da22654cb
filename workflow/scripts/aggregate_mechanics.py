"""Rule aggregate_mechanics: every case x realization of a study -> one NetCDF Dataset.

Dims: the study's parameters (e.g. dispersity, mu / lambda / phi0 / n), realization, strain (the
deform increments on a common grid) and strain_k (the conductivity snapshots). Each variable v
comes with v_mean, v_std, v_sem, v_min, v_max, v_n over realizations (granular_analysis.ensemble).

Increments that did not converge (converged = 0: the engine's state is the last converged
sub-step) are left out before interpolation; a run that stopped early (deform exit 1) is NaN
beyond the strain it reached. Per realization (no strain dim): phi0_measured (solid fraction of
row 0, after deform's consolidation), stress_ratio_initial (q/p of row 0), strain_reached,
increments_failed, stopped_early, hydrostatic_start (1: row 0 is at P I; 0: only p = P held),
phi_prepared (solid fraction of the compacted packing the run started from), and its structure
(3D): q6_initial (global Steinhardt Q6 of the run's start, row 0 = frame 0), q6_prepared (Q6 of
the compacted packing), crystallized (1: q6_initial > the crystal_q6 param) and excluded (1: left
out of v_mean, v_std, v_sem, v_min, v_max, v_n: the crystallized ones, unless every realization of
the case is; docs/workflow.md "Crystallized starts"). The per-realization data keep every run.
A study run with deform --moduli also has the elastic moduli of every snapshot on their own grid,
strain_m (mechanics.moduli_table: B, G, G/B, C_zzzz, C_xxxx, C_xzxz, C_xxzz, relaxed and affine,
in k_n/R, and their checks).
"""
import json

import numpy as np
import xarray as xr

from _common import start, tool_versions

log = start(snakemake)  # noqa: F821
from granular_analysis import ensemble, io, mechanics, structure  # noqa: E402

cases = snakemake.params.cases  # noqa: F821
n_grid = int(snakemake.params.grid_points)  # noqa: F821
crystal_q6 = float(snakemake.params.crystal_q6)  # noqa: F821
STRUCTURE = ["q6_initial", "q6_prepared", "crystallized", "excluded"]  # per realization, not averaged
names = list(cases[0]["swept"])
max_strain = max(c["parameters"]["strain"] for c in cases)
grid = np.linspace(0.0, max_strain, n_grid)

def prepared_state(path):
    """(phi, Q6) of the last frame of a state file (the packing deform started from)."""
    try:
        st = io.load(path)
    except (OSError, ValueError):
        return np.nan, np.nan
    r = st["radius"].values.astype(float)
    h = st["edges"].values[-1]
    d = h.shape[-1]
    vol = np.sum(np.pi * r ** 2) if d == 2 else np.sum(4.0 / 3.0 * np.pi * r ** 3)
    return float(vol / abs(np.linalg.det(h))), structure.q6_of_state(st, -1)


def start_q6(run_path, start_path):
    """Q6 of the state deform started from: the run's frame 0 when it is row 0 (step 0, after the
    consolidation to P I, which can order a frictionless packing), else the packing it read."""
    try:
        st = io.load(run_path)
        if "position" in st and st.sizes.get("frame", 0) and int(st["frame_step"].values[0]) == 0:
            return structure.q6_of_state(st, 0)
        return structure.q6_of_file(start_path, -1) if start_path else np.nan
    except (OSError, ValueError):
        return np.nan


def run_facts(r):
    """Per-realization facts of one run table (all rows, before dropping failed ones)."""
    ok = r["converged"].values > 0.5 if "converged" in r else np.ones(r.sizes["row"], bool)
    status = str(r.attrs.get("param_status", "done"))
    return {
        "phi0_measured": float(r["solid_fraction"].values[0]) if "solid_fraction" in r else np.nan,
        "stress_ratio_initial": float(r["stress_ratio"].values[0]) if "stress_ratio" in r else np.nan,
        "strain_reached": float(np.max(r["strain"].values[ok])) if ok.any() else 0.0,
        "increments_failed": int((~ok).sum()),
        "stopped_early": int(status.startswith("failed")),
        "hydrostatic_start": int(str(r.attrs.get("param_initial_state", "hydrostatic")) == "hydrostatic"),
    }, status


mech, cond, moduli, loaded, statuses = {}, {}, {}, [], {}
for c in cases:
    key = tuple(c["swept"][k] for k in names)
    raw = [mechanics.run_table(p) for p in c["runs"]]
    loaded += raw
    facts = [run_facts(r) for r in raw]
    statuses[c["case"]] = [f[1] for f in facts]
    # only converged rows: a failed increment's row holds the last converged sub-step
    runs = [r.isel(row=np.nonzero(r["converged"].values > 0.5)[0]) if "converged" in r else r for r in raw]
    st = ensemble.stack_runs(runs, x="strain", grid=grid)
    st = st.assign_coords(realization=("realization", np.arange(len(runs))), seed=("realization", c["seeds"]))
    for name in facts[0][0]:
        st[name] = ("realization", np.array([f[0][name] for f in facts], dtype=float))
    # phi and Q6 of the packing as compacted (deform's consolidation at P I may change them:
    # phi0_measured, q6_initial)
    starts = c.get("starts") or [None] * len(runs)
    prep = np.array([prepared_state(s) if s else (np.nan, np.nan) for s in starts], dtype=float).reshape(-1, 2)
    st["phi_prepared"] = ("realization", prep[:, 0])
    q6 = np.array([start_q6(p, s) for p, s in zip(c["runs"], starts)], dtype=float)
    st["q6_initial"] = ("realization", q6)
    st["q6_prepared"] = ("realization", prep[:, 1])
    crystal = np.nan_to_num(q6, nan=0.0) > crystal_q6  # NaN: a 2D study (no Q6) or no frame
    st["crystallized"] = ("realization", crystal.astype(float))
    st["excluded"] = ("realization", ensemble.left_out(crystal).astype(float))
    mech[key] = st.drop_vars("seed")
    log.info("case %s: %d realizations, strain reached %s, failed increments %s, status %s, Q6 of the starts %s%s",
             c["case"], len(runs), [f[0]["strain_reached"] for f in facts], [f[0]["increments_failed"] for f in facts],
             statuses[c["case"]], np.round(q6, 3).tolist(),
             "" if not crystal.any() else (" (all crystallized: kept)" if crystal.all() else
                                           f" (left out: #{', #'.join(str(k + 1) for k in np.nonzero(crystal)[0])})"))
    if c["conductivity"]:
        tabs = [mechanics.conductivity_table(p, r) for p, r in zip(c["conductivity"], raw)]
        loaded += tabs
        cond[key] = tabs
    if c.get("moduli"):
        moduli[key] = [mechanics.moduli_table(p, r).drop_vars("step") for p, r in zip(c["runs"], raw)]


def snapshot_grid(tables):
    """The snapshot strains of every realization of every case (as for strain_k below)."""
    xs = np.concatenate([t["strain"].values for tabs in tables.values() for t in tabs])
    return np.unique(np.round(xs[np.isfinite(xs)], 12))


if moduli:
    grid_m = snapshot_grid(moduli)
    moduli = {key: ensemble.stack_runs(tabs, x="strain", grid=grid_m).rename(strain="strain_m")
              for key, tabs in moduli.items()}

if cond:
    # one strain_k grid for every case: the snapshot strains of every realization (runs that
    # stopped early, or whose sub-steps moved a snapshot, have their own; a stalled run repeats
    # its last strain), so no case has holes at another case's snapshots
    xs = np.concatenate([t["strain"].values for tabs in cond.values() for t in tabs])
    grid_k = np.unique(np.round(xs[np.isfinite(xs)], 12))
    cond = {key: ensemble.stack_runs(tabs, x="strain", grid=grid_k).rename(strain="strain_k")
            for key, tabs in cond.items()}

ds = ensemble.combine_cases(mech, names)
if cond:
    ds = xr.merge([ds, ensemble.combine_cases(cond, names)])
if moduli:
    ds = xr.merge([ds, ensemble.combine_cases(moduli, names)])
flags = ds[STRUCTURE]
# padded realizations (a case with fewer runs) are NaN: not excluded, they hold no data anyway
ds = xr.merge([ensemble.with_summary(ds.drop_vars(STRUCTURE), keep=flags["excluded"] != 1), flags],
              combine_attrs="override")
for v in ("crystallized", "excluded"):
    ds[v] = ds[v].fillna(0).astype(bool)
ds["q6_initial"].attrs.update({"long_name": "global Steinhardt Q6 of the start of deform (row 0)",
                               "bond_cutoff": f"{structure.BOND_CUTOFF} x (R_i + R_j)"})
ds["crystallized"].attrs["long_name"] = f"q6_initial > {crystal_q6:g} (a crystal, not a random packing)"
ds["excluded"].attrs["long_name"] = "left out of the ensemble statistics (v_mean ... v_n)"
ds["strain"].attrs["long_name"] = "|control strain| (gamma in simple shear, eps_zz in triaxial)"
if "strain_m" in ds.coords:
    ds["strain_m"].attrs["long_name"] = "|control strain| of the snapshots with elastic moduli (deform --moduli)"
p0 = cases[0]["parameters"]
ds.attrs.update({
    "study": snakemake.wildcards.study,  # noqa: F821
    "profile": snakemake.params.profile,  # noqa: F821
    "parameters": json.dumps({c["case"]: c["parameters"] for c in cases}),
    "realizations": json.dumps({c["case"]: len(c["runs"]) for c in cases}),
    "run_status": json.dumps(statuses),
    "tool_versions": tool_versions(loaded),
    "dim": p0["dim"], "mode": p0["mode"], "n": json.dumps(sorted({c["parameters"]["n"] for c in cases})),
    "spread": "v_std: standard deviation over realizations (ddof 1); v_sem: standard error of the mean",
    "steel_balls": json.dumps(snakemake.params.steel),  # noqa: F821
    "crystal_q6": crystal_q6,
    "q6_bond_cutoff": structure.BOND_CUTOFF,
})
for v in list(ds.data_vars):  # netCDF cannot hold object/bool
    if ds[v].dtype == bool:
        ds[v] = ds[v].astype(np.int8)
ds.to_netcdf(snakemake.output[0])  # noqa: F821
log.info("wrote %s: dims %s", snakemake.output[0], dict(ds.sizes))  # noqa: F821
