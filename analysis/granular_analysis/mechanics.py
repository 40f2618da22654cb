"""Per-realization tables of a deform run (and its conductivity file), in analysis names.

Conventions: stress compression positive (as the tools write it); principal stresses
sigma1 >= sigma2 >= sigma3; strain = |control strain| (shear strain gamma for simple shear, axial
strain eps_zz for triaxial, compression positive); dilatancy eps_v = ln V/V0 (positive = dilation).
Lateral (x) values of tensors in triaxial tests are the mean of the xx and yy components.
Only cross-checks and unit conversions are computed here; physics comes from the files.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from . import io

SCALARS = ("pressure", "stress_ratio", "volumetric_strain", "solid_fraction", "coordination",
           "coordination_nonrattler", "rattlers", "sliding_fraction", "iterations", "residual", "converged")


def _lateral(t: np.ndarray) -> np.ndarray:
    """Mean of the diagonal components other than the last axis (xx, yy in 3D; xx in 2D)."""
    d = t.shape[-1]
    return np.mean([t[..., a, a] for a in range(d - 1)], axis=0)


def run_table(path: str) -> xr.Dataset:
    """One deform run -> Dataset over `row` with strain and the scalars of SCALARS plus
    deviator (sigma1 - sigma3), stress_zz, stress_xx (lateral), fabric_zz, fabric_xx, fabric_anisotropy."""
    ds = io.load(path)
    out: dict[str, tuple] = {}
    # the control strain: a scalar `strain` observable if a file has one, else the series' time
    # (deform writes `strain` as the accumulated [D][D] strain tensor and time = control strain)
    strain = None
    if io.has_observable(ds, "strain"):
        s = io.observable(ds, "strain")
        if s.dims == ("row",):
            strain = s.values
    if strain is None:
        strain = ds["time"].values
    out["strain"] = (("row",), np.abs(np.asarray(strain, dtype=float)))
    out["step"] = (("row",), ds["step"].values)
    for name in SCALARS:
        if io.has_observable(ds, name):
            da = io.observable(ds, name)
            if da.dims == ("row",):
                out[name] = (("row",), da.values.astype(float))
    if io.has_observable(ds, "stress"):
        s = io.observable(ds, "stress").values.astype(float)
        sym = 0.5 * (s + np.swapaxes(s, -1, -2))
        ev = np.linalg.eigvalsh(sym)  # ascending
        p = np.trace(sym, axis1=-2, axis2=-1) / s.shape[-1]
        out["deviator"] = (("row",), ev[:, -1] - ev[:, 0])
        out["stress_zz"] = (("row",), sym[:, -1, -1])
        out["stress_xx"] = (("row",), _lateral(sym))
        if "pressure" not in out:
            out["pressure"] = (("row",), p)
        if "stress_ratio" not in out:
            with np.errstate(divide="ignore", invalid="ignore"):
                out["stress_ratio"] = (("row",), (ev[:, -1] - ev[:, 0]) / p)
    if io.has_observable(ds, "fabric"):
        f = io.observable(ds, "fabric").values.astype(float)
        out["fabric_zz"] = (("row",), f[:, -1, -1])
        out["fabric_xx"] = (("row",), _lateral(f))
        with np.errstate(divide="ignore", invalid="ignore"):
            out["fabric_anisotropy"] = (("row",), f[:, -1, -1] / _lateral(f))
    if "volumetric_strain" not in out and "solid_fraction" in out:
        phi = out["solid_fraction"][1]
        out["volumetric_strain"] = (("row",), np.log(phi[0] / phi))
    res = xr.Dataset(out, attrs={k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float))})
    return res


def conductivity_table(path: str, run: xr.Dataset | None = None) -> xr.Dataset:
    """A conduct file -> Dataset over `row` (one per snapshot): strain (from the run's step ->
    strain map when given, else the file's time), K_zz, K_xx (lateral) exact and mean-field,
    anisotropy K_zz/K_xx, conducting contacts, spanning particles; fabric anisotropy interpolated
    from the run at the snapshot strains."""
    ds = io.load(path)
    out: dict[str, tuple] = {}
    step = ds["step"].values
    if run is not None and "step" in run:
        lookup = dict(zip(run["step"].values.tolist(), run["strain"].values.tolist()))
        strain = np.array([lookup.get(int(s), np.nan) for s in step], dtype=float)
        if np.isnan(strain).any():  # snapshot steps not in the run table: fall back to time
            strain = np.abs(ds["time"].values.astype(float))
    else:
        strain = np.abs(ds["time"].values.astype(float))
    out["strain"] = (("row",), strain)
    for key, name in (("exact", "conductivity_exact"), ("meanfield", "conductivity_meanfield"),
                      ("meanfield_uniform", "conductivity_meanfield_uniform"),
                      ("exact_reduced", "conductivity_exact_reduced"),
                      ("meanfield_reduced", "conductivity_meanfield_reduced")):
        if io.has_observable(ds, name):
            k = io.observable(ds, name).values.astype(float)
            out[f"K_zz_{key}"] = (("row",), k[:, -1, -1])
            out[f"K_xx_{key}"] = (("row",), _lateral(k))
            with np.errstate(divide="ignore", invalid="ignore"):
                out[f"K_anisotropy_{key}"] = (("row",), k[:, -1, -1] / _lateral(k))
    for name in ("conducting_contacts", "spanning_particles", "mean_contact_resistance"):
        if io.has_observable(ds, name):
            out[name] = (("row",), io.observable(ds, name).values.astype(float))
    if run is not None and "fabric_anisotropy" in run:
        x = run["strain"].values
        order = np.argsort(x)
        out["fabric_anisotropy_k"] = (("row",), np.interp(strain, x[order], run["fabric_anisotropy"].values[order]))
        out["coordination_k"] = (("row",), np.interp(strain, x[order], run["coordination"].values[order])) \
            if "coordination" in run else (("row",), np.full(strain.shape, np.nan))
    return xr.Dataset(out, attrs={k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float))})


def tangent_components(c: np.ndarray) -> dict[str, np.ndarray]:
    """The components of stiffness tensors c[..., i, j, k, l] a triaxial test looks at: C_zzzz
    (the axial one), C_xxxx (lateral: mean of xx and yy in 3D), C_xzxz (mean of xz and yz in 3D:
    the shear moduli in the planes through the axis) and C_xxzz (the axial-lateral coupling)."""
    d = c.shape[-1]
    z = d - 1
    lat = range(d - 1)
    return {"C_zzzz": c[..., z, z, z, z],
            "C_xxxx": np.mean([c[..., a, a, a, a] for a in lat], axis=0),
            "C_xzxz": np.mean([c[..., a, z, a, z] for a in lat], axis=0),
            "C_xxzz": np.mean([c[..., a, a, z, z] for a in lat], axis=0)}


MODULI_SCALARS = ("bulk_modulus", "shear_modulus", "affine_bulk_modulus", "affine_shear_modulus",
                  "moduli_pressure", "moduli_min_eigenvalue", "moduli_force_residual", "moduli_excluded_force",
                  "moduli_solve_residual", "moduli_particles", "moduli_contacts")


def moduli_table(path: str, run: xr.Dataset | None = None) -> xr.Dataset:
    """The elastic moduli of a state or run file (compact / deform --moduli) -> Dataset over `row`
    (one per frame): strain (from the run's step -> strain map when given, else |time|), the scalars
    of MODULI_SCALARS, G_over_B, and tangent_components of the relaxed tensor (C_*) and of the affine
    one (affine_C_*). Units as the file's parameter moduli_unit (k_n/R). Empty (no rows) when the file
    holds no moduli."""
    ds = io.load(path)
    if "bulk_modulus" not in ds:
        return xr.Dataset({"strain": (("row",), np.zeros(0))}, attrs={})
    step = ds["moduli_step"].values
    strain = np.abs(ds["moduli_time"].values.astype(float))
    if run is not None and "step" in run:
        lookup = dict(zip(run["step"].values.tolist(), run["strain"].values.tolist()))
        mapped = np.array([lookup.get(int(k), np.nan) for k in step], dtype=float)
        if not np.isnan(mapped).any():
            strain = mapped
    out: dict[str, tuple] = {"strain": (("row",), strain), "step": (("row",), step)}
    for name in MODULI_SCALARS:
        if name in ds:
            out[name] = (("row",), ds[name].values.astype(float))
    with np.errstate(divide="ignore", invalid="ignore"):
        out["G_over_B"] = (("row",), out["shear_modulus"][1] / out["bulk_modulus"][1])
    for prefix, name in (("", "stiffness_tensor"), ("affine_", "affine_stiffness_tensor")):
        if name in ds:
            for k, v in tangent_components(ds[name].values.astype(float)).items():
                out[prefix + k] = (("row",), v)
    return xr.Dataset(out, attrs={k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float))})
