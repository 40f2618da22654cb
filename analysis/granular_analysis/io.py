"""The one Python module that knows the layout of our HDF5 files (the twin of tools/core io.cpp).

Every state, run, conductivity and rdf file written by the C++ tools is H5MD 1.1 with our
additions (README "File format").  `load(path)` maps any of them to one `xarray.Dataset`;
`write(path, model)` writes the same layout from a plain dict (used by the tests and by
synthetic demos, never by the workflow, whose files come from the tools).

Dataset conventions of the returned Dataset
-------------------------------------------
dims      frame (snapshots), particle, axis (x, y[, z]), cell_vector (a, b[, c]), rot (rotation
          components), contact (all frames' contacts concatenated; `contact_frame` says which),
          row (one row per observable sample; observables sharing their `step` share `row`),
          <table>_row for tables.
variables edges[frame, cell_vector, axis], position[frame, particle, axis], radius[particle],
          rotation[frame, particle, rot], <particle field>[frame, particle];
          contact_i, contact_j, contact_shift[contact, axis], normal_force, tangential_force
          [contact, axis], sliding, <contact field> (prefixed `contact_`), contact_frame;
          observables by name: scalar [row] or tensor [row, axis, axis2];
          tables as <table>_<column> over <table>_row.
attrs     kind, schema, complete, dim, provenance_* (tool, version, git_describe,
          command_line, options, parents, parent_provenance), param_<key> for /parameters.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import xarray as xr

SCHEMA_VERSION = 1
AXES = ("x", "y", "z")
CELL_VECTORS = ("a", "b", "c")

# Paths inside the file: the only place these strings appear in Python.
_TRAJ = "particles/trajectory"
_BOX = _TRAJ + "/box"
_EDGES = _BOX + "/edges"
_POSITION = _TRAJ + "/position"
_ROTATION = _TRAJ + "/rotation"
_RADIUS = _TRAJ + "/radius"
_CONTACTS = "connectivity/contacts"
_OBS = "observables"
_PARAMS = "parameters"
_PROV = "parameters/provenance"
_TABLES = "tables"
_TIME_ELEMENTS = {"box", "position", "rotation", "radius"}
_CONTACT_CORE = {"offset", "step", "time", "i", "j", "shift", "normal_force", "tangential_force", "sliding"}

# Observable names the analysis uses, mapped to what the tools write.  If a tool names an
# observable differently, adapt it HERE (left: analysis name, right: candidates in the file).
OBSERVABLE_ALIASES: dict[str, tuple[str, ...]] = {
    "strain": ("strain", "control_strain"),
    "stress": ("stress",),
    "pressure": ("pressure", "mean_pressure"),
    "stress_ratio": ("stress_ratio",),
    "volumetric_strain": ("volumetric_strain", "dilatancy"),
    "solid_fraction": ("solid_fraction",),
    "coordination": ("coordination", "coordination_number"),
    "coordination_nonrattler": ("coordination_nonrattler", "coordination_nonrattlers"),
    "rattlers": ("rattlers",),
    "sliding_fraction": ("sliding_fraction",),
    "fabric": ("fabric",),
    "iterations": ("iterations",),
    "residual": ("residual",),
    "converged": ("converged",),
    "conductivity_exact": ("conductivity_exact", "conductivity"),
    "conductivity_meanfield": ("conductivity_meanfield", "conductivity_mean_field"),
    "conductivity_meanfield_uniform": ("conductivity_mean_field_uniform",),  # eq. 17 with Rbar_c
    "conductivity_exact_reduced": ("conductivity_exact_reduced",),
    "conductivity_meanfield_reduced": ("conductivity_mean_field_reduced",),
    "mean_contact_resistance": ("mean_contact_resistance",),
    "conducting_contacts": ("conducting_contacts",),
    "spanning_particles": ("spanning_particles", "spanning_cluster_particles"),
}


class LayoutError(ValueError):
    """A file that is not one of ours (or not yet complete)."""


def _text(v: Any) -> str:
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray) and v.dtype.kind in "SO" and v.size == 1:
        return _text(v.reshape(-1)[0])
    return str(v) if not isinstance(v, str) else v


def _attr(obj, name, default=None):
    if name not in obj.attrs:
        return default
    v = obj.attrs[name]
    if isinstance(v, (bytes, np.bytes_)):
        return v.decode()
    if isinstance(v, np.ndarray) and v.shape == ():
        v = v[()]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _series(g: h5py.Group) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.asarray(g["step"][()]), np.asarray(g["time"][()], dtype=float), np.asarray(g["value"][()])


def load(path: str | os.PathLike, require_complete: bool = True) -> xr.Dataset:
    """Read any of our files into one Dataset (see module docstring for the names)."""
    path = Path(path)
    with h5py.File(path, "r") as f:
        attrs: dict[str, Any] = {"source": str(path)}
        if "granular_schema" not in f.attrs:
            raise LayoutError(f"{path}: no granular_schema attribute (not a granular file)")
        attrs["schema"] = int(_attr(f, "granular_schema"))
        if attrs["schema"] != SCHEMA_VERSION:
            raise LayoutError(f"{path}: schema {attrs['schema']}, this loader reads {SCHEMA_VERSION}")
        attrs["kind"] = str(_attr(f, "granular_kind", "state"))
        attrs["complete"] = int(_attr(f, "complete", 1))
        if require_complete and not attrs["complete"]:
            raise LayoutError(f"{path}: file is marked incomplete (a run still checkpointing?)")
        if "h5md/creator" in f:
            attrs["creator"] = str(_attr(f["h5md/creator"], "name", ""))
            attrs["creator_version"] = str(_attr(f["h5md/creator"], "version", ""))
        coords: dict[str, Any] = {}
        data: dict[str, Any] = {}
        dim = None
        if _BOX in f:
            dim = int(_attr(f[_BOX], "dimension"))
        elif _POSITION in f:
            dim = f[_POSITION + "/value"].shape[-1]
        if dim is not None:
            attrs["dim"] = dim
            axes = list(AXES[:dim])
            coords["axis"] = axes
            coords["axis2"] = axes
            coords["cell_vector"] = list(CELL_VECTORS[:dim])
        if _EDGES in f:
            step, time, value = _series(f[_EDGES])
            coords["frame_step"] = ("frame", step)
            coords["frame_time"] = ("frame", time)
            data["edges"] = (("frame", "cell_vector", "axis"), value.astype(float))
        if _POSITION in f:
            _, _, value = _series(f[_POSITION])
            data["position"] = (("frame", "particle", "axis"), value.astype(float))
        if _ROTATION in f:
            _, _, value = _series(f[_ROTATION])
            data["rotation"] = (("frame", "particle", "rot"), value.astype(float))
        if _RADIUS in f:
            r = f[_RADIUS]
            value = r["value"][()] if isinstance(r, h5py.Group) else r[()]
            data["radius"] = (("particle",), np.asarray(value, dtype=float).reshape(-1))
        if _TRAJ in f:
            for name, g in f[_TRAJ].items():
                if name in _TIME_ELEMENTS or not isinstance(g, h5py.Group) or "value" not in g:
                    continue
                _, _, value = _series(g)
                data[name] = (("frame", "particle"), value.astype(float))
        if _CONTACTS in f:
            g = f[_CONTACTS]
            offset = np.asarray(g["offset"][()], dtype=np.int64)
            m = int(offset[-1]) if offset.size else 0
            frame_of = np.repeat(np.arange(offset.size - 1), np.diff(offset))
            data["contact_offset"] = (("frame_edge",), offset)
            data["contact_frame"] = (("contact",), frame_of)
            data["contact_i"] = (("contact",), np.asarray(g["i"][()], dtype=np.int64))
            data["contact_j"] = (("contact",), np.asarray(g["j"][()], dtype=np.int64))
            d = dim or 3
            data["contact_shift"] = (("contact", "axis"),
                                     np.asarray(g["shift"][()], dtype=np.int64).reshape(m, d))
            data["normal_force"] = (("contact",), np.asarray(g["normal_force"][()], dtype=float))
            data["tangential_force"] = (("contact", "axis"),
                                        np.asarray(g["tangential_force"][()], dtype=float).reshape(m, d))
            data["sliding"] = (("contact",), np.asarray(g["sliding"][()], dtype=np.uint8))
            for name, ds in g.items():
                if name in _CONTACT_CORE or not isinstance(ds, h5py.Dataset):
                    continue
                data["contact_" + name] = (("contact",), np.asarray(ds[()], dtype=float))
        if _OBS in f:
            _read_observables(f[_OBS], data, coords)
        if _TABLES in f:
            for tname, tg in f[_TABLES].items():
                for col, ds in tg.items():
                    data[f"{tname}_{col}"] = ((f"{tname}_row",), np.asarray(ds[()]))
        if _PARAMS in f:
            for k, v in f[_PARAMS].attrs.items():
                if k == "rng_state":  # long generator state: only say it is there
                    attrs["has_rng_state"] = int(bool(_text(v)))
                    continue
                attrs["param_" + k] = _text(v)
        if _PROV in f:
            for k, v in f[_PROV].attrs.items():
                attrs["provenance_" + k] = _text(v)
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _read_observables(g: h5py.Group, data: dict, coords: dict) -> None:
    """Observables sharing their `step` array share the `row` dimension; others get their own."""
    shared_step = None
    for name, og in g.items():
        if not isinstance(og, h5py.Group) or "value" not in og:
            continue
        step, time, value = _series(og)
        if shared_step is None:
            shared_step = step
            coords["step"] = ("row", step)
            coords["time"] = ("row", time)
        if step.shape == shared_step.shape and np.array_equal(step, shared_step):
            rdim = "row"
        else:
            rdim = f"{name}_row"
            coords[f"{name}_step"] = (rdim, step)
        extra = tuple(["axis", "axis2"][: value.ndim - 1]) if value.ndim <= 3 else tuple(
            f"{name}_d{k}" for k in range(value.ndim - 1))
        if value.dtype.kind in "iub":
            value = value.astype(np.int64 if value.dtype.kind != "b" else np.uint8)
        data[name] = ((rdim,) + extra, value)


def observable(ds: xr.Dataset, name: str) -> xr.DataArray:
    """An observable by its analysis name (see OBSERVABLE_ALIASES); KeyError if absent."""
    for cand in OBSERVABLE_ALIASES.get(name, (name,)):
        if cand in ds:
            return ds[cand]
    raise KeyError(f"{ds.attrs.get('source', '?')}: no observable {name!r} "
                   f"(tried {OBSERVABLE_ALIASES.get(name, (name,))})")


def has_observable(ds: xr.Dataset, name: str) -> bool:
    return any(c in ds for c in OBSERVABLE_ALIASES.get(name, (name,)))


def contacts_of_frame(ds: xr.Dataset, frame: int = -1) -> xr.Dataset:
    """The contacts of one frame (negative counts from the end), as a Dataset over `contact`."""
    off = ds["contact_offset"].values
    nf = off.size - 1
    t = frame % nf
    sub = ds[[v for v in ds.data_vars if "contact" in ds[v].dims]].isel(contact=slice(int(off[t]), int(off[t + 1])))
    return sub


def branch_vectors(ds: xr.Dataset, frame: int = -1) -> np.ndarray:
    """l = x_j + shift·H − x_i for every contact of `frame` (H rows = cell vectors)."""
    c = contacts_of_frame(ds, frame)
    t = frame % ds.sizes["frame"]
    x = ds["position"].values[t]
    h = ds["edges"].values[t]
    i = c["contact_i"].values
    j = c["contact_j"].values
    return x[j] + c["contact_shift"].values @ h - x[i]


def rdf(path: str | os.PathLike) -> xr.Dataset:
    """An rdf file as Dataset(r) with g, g_stderr, counts (r in mean diameters)."""
    ds = load(path)
    cols = {v[len("rdf_"):]: ds[v].values for v in ds.data_vars if v.startswith("rdf_")}
    if "r" not in cols or "g" not in cols:
        raise LayoutError(f"{path}: no /tables/rdf with columns r and g")
    r = cols.pop("r")
    out = xr.Dataset({k: (("r",), v) for k, v in cols.items()}, coords={"r": r}, attrs=ds.attrs)
    return out


def run_table(path: str | os.PathLike, names: tuple[str, ...] | None = None) -> xr.Dataset:
    """The observables of a run (or conductivity) file on one `row` dimension, renamed to the
    analysis names of OBSERVABLE_ALIASES, with `strain` as a coordinate when present."""
    ds = load(path)
    out = {}
    for name in (names or tuple(OBSERVABLE_ALIASES)):
        if has_observable(ds, name):
            da = observable(ds, name)
            if da.dims[0] != "row":
                continue
            out[name] = da.drop_vars([c for c in da.coords if c not in ("row", "axis", "axis2")])
    res = xr.Dataset(out, coords={k: ds.coords[k] for k in ("step", "time", "axis", "axis2") if k in ds.coords},
                     attrs=ds.attrs)
    return res


# --------------------------------------------------------------------------------------------
# Writer (tests and synthetic data only)
# --------------------------------------------------------------------------------------------

def _put_series(g: h5py.Group, name: str, step, time, value) -> None:
    sg = g.create_group(name)
    sg.create_dataset("step", data=np.asarray(step, dtype=np.int64))
    sg.create_dataset("time", data=np.asarray(time, dtype=float))
    sg.create_dataset("value", data=np.asarray(value))


def write(path: str | os.PathLike, model: dict) -> None:
    """Write `model` in the tools' layout.  Keys (all optional except dim):
    kind, dim, complete, radius[N], frames: list of dict(step, time, edges[D][D], position[N][D],
    rotation?, contacts?: dict(i, j, shift, normal_force, tangential_force, sliding, **fields),
    fields?: dict name -> [N]), observables: dict name -> (step, time, value), parameters: dict,
    provenance: dict, tables: dict name -> dict col -> array.  Atomic (temporary, then rename).
    """
    path = Path(path)
    dim = int(model["dim"])
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["granular_schema"] = np.int32(SCHEMA_VERSION)
        f.attrs["granular_kind"] = model.get("kind", "state")
        f.attrs["complete"] = np.int32(model.get("complete", 1))
        h = f.create_group("h5md")
        h.attrs["version"] = np.array([1, 1], dtype=np.int32)
        h.create_group("author").attrs["name"] = "granular_analysis (synthetic)"
        c = h.create_group("creator")
        c.attrs["name"] = "granular_analysis.io.write"
        c.attrs["version"] = "0"
        frames = model.get("frames", [])
        if frames:
            tr = f.create_group(_TRAJ)
            box = tr.create_group("box")
            box.attrs["dimension"] = np.int32(dim)
            box.attrs["boundary"] = np.array([b"periodic"] * dim)
            steps = [fr.get("step", k) for k, fr in enumerate(frames)]
            times = [fr.get("time", float(k)) for k, fr in enumerate(frames)]
            _put_series(box, "edges", steps, times, np.array([fr["edges"] for fr in frames], dtype=float))
            _put_series(tr, "position", steps, times, np.array([fr["position"] for fr in frames], dtype=float))
            if all("rotation" in fr for fr in frames):
                _put_series(tr, "rotation", steps, times, np.array([fr["rotation"] for fr in frames], dtype=float))
            tr.create_dataset("radius", data=np.asarray(model["radius"], dtype=float))
            for name in frames[0].get("fields", {}):
                _put_series(tr, name, steps, times, np.array([fr["fields"][name] for fr in frames], dtype=float))
            if any("contacts" in fr for fr in frames):
                cg = f.create_group(_CONTACTS)
                cons = [fr.get("contacts", {}) for fr in frames]
                counts = [len(cc.get("i", [])) for cc in cons]
                cg.create_dataset("offset", data=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64))
                cg.create_dataset("step", data=np.asarray(steps, dtype=np.int64))
                cg.create_dataset("time", data=np.asarray(times, dtype=float))

                def cat(key, dtype, width=None):
                    parts = [np.asarray(cc.get(key, np.zeros((n,) + ((width,) if width else ()))), dtype=dtype)
                             .reshape((n,) + ((width,) if width else ())) for cc, n in zip(cons, counts)]
                    return np.concatenate(parts) if parts else np.zeros(0, dtype=dtype)

                cg.create_dataset("i", data=cat("i", np.int32))
                cg.create_dataset("j", data=cat("j", np.int32))
                cg.create_dataset("shift", data=cat("shift", np.int32, dim))
                cg.create_dataset("normal_force", data=cat("normal_force", float))
                cg.create_dataset("tangential_force", data=cat("tangential_force", float, dim))
                cg.create_dataset("sliding", data=cat("sliding", np.uint8))
                extra = set().union(*[set(cc) for cc in cons]) - _CONTACT_CORE
                for name in sorted(extra):
                    cg.create_dataset(name, data=cat(name, float))
        if model.get("observables"):
            og = f.create_group(_OBS)
            for name, (step, time, value) in model["observables"].items():
                _put_series(og, name, step, time, value)
        pg = f.create_group(_PARAMS)
        for k, v in model.get("parameters", {}).items():
            pg.attrs[k] = str(v)
        pv = pg.create_group("provenance")
        prov = {"tool": "synthetic", "version": "0", "git_describe": "none", "command_line": "",
                "options": "{}", "parents": "[]", "parent_provenance": "[]"}
        prov.update({k: (v if isinstance(v, str) else json.dumps(v)) for k, v in model.get("provenance", {}).items()})
        for k, v in prov.items():
            pv.attrs[k] = v
        pg.attrs["rng_state"] = model.get("rng_state", "")
        for tname, cols in model.get("tables", {}).items():
            tg = f.create_group(f"{_TABLES}/{tname}")
            lens = {len(v) for v in cols.values()}
            if len(lens) > 1:
                raise ValueError(f"table {tname}: columns of unequal length {lens}")
            for col, v in cols.items():
                tg.create_dataset(col, data=np.asarray(v))
    os.replace(tmp, path)
