"""The one Python module that knows the layout of our HDF5 files (the twin of tools/core io.cpp).

Every state, run, conductivity and rdf file written by the C++ tools is H5MD 1.1 with our
additions (docs/file-format.md):
  /                     attrs granular_schema, granular_kind, complete
  /particles/trajectory/box            attrs dimension D, boundary
  /particles/trajectory/box/edges/{step,time,value[T][D][D]}   rows = cell vectors (lower-triangular)
  /particles/trajectory/position/{step,time,value[T][N][D]}
  /particles/trajectory/rotation/{step,time,value[T][N][R]}    optional
  /particles/trajectory/radius[N]
  /particles/trajectory/<field>/{step,time,value[T][N]}        per-particle fields ("potential")
  /connectivity/contacts/{offset[T+1],step[T],time[T],i[M],j[M],shift[M][D],normal_force[M],
                          tangential_force[M][D],sliding[M],<field>[M]}
  /observables/<name>/{step,time,value[T...]}   each series with its own steps
  /tables/<name>/<column>
  /parameters (attrs), /parameters/provenance (attrs)
  frame t's contacts are rows offset[t]..offset[t+1]; branch vector l = x_j + shift.H - x_i.

Two ways to read them, over the same paths (the constants below):
  `load(path)`       the whole file as one `xarray.Dataset` (analysis, figures, workflow scripts);
  `StateFile(path)`  an open file whose frames are read one at a time, `Frame` by `Frame`
                     (granular_viz: the renderers and the XDMF writer, which must not hold a long
                     run in memory).
`write(path, model)` writes the same layout from a plain dict (used by the tests and by
synthetic demos, never by the workflow, whose files come from the tools).

Dataset conventions of `load`'s Dataset
---------------------------------------
dims      frame (snapshots), particle, axis (x, y[, z]), cell_vector (a, b[, c]), rot (rotation
          components), contact (all frames' contacts concatenated; `contact_frame` says which),
          row (one row per observable sample; observables sharing their `step` share `row`),
          moduli_row (the elastic moduli, MODULI_OBSERVABLES: one row per frame, their own
          steps `moduli_step`, never `row`), <table>_row for tables.
variables edges[frame, cell_vector, axis], position[frame, particle, axis], radius[particle],
          rotation[frame, particle, rot], <particle field>[frame, particle];
          contact_i, contact_j, contact_shift[contact, axis], normal_force, tangential_force
          [contact, axis], sliding, <contact field> (prefixed `contact_`), contact_frame;
          observables by name: scalar [row] or tensor [row, axis, axis2]; the stiffness
          tensors [moduli_row, axis, axis2, axis3, axis4];
          tables as <table>_<column> over <table>_row.
attrs     kind, schema, complete, dim, provenance_* (tool, version, git_describe,
          command_line, options, parents, parent_provenance), param_<key> for /parameters.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import xarray as xr

# Schema 2 stores each /parameters value as its own type (numbers as numbers); schema 1 stored
# text. Both read; param_* attributes come out as text either way. Files this module writes are
# schema 1 (their parameters are text).
SCHEMA_VERSION = 2
OLDEST_SCHEMA_VERSION = 1
WRITTEN_SCHEMA_VERSION = 1
AXES = ("x", "y", "z")
CELL_VECTORS = ("a", "b", "c")

# Paths inside the file: the only place these strings appear in Python.
TRAJ = "particles/trajectory"
BOX = TRAJ + "/box"
EDGES = BOX + "/edges"                # group: step, time, value
POSITION = TRAJ + "/position"         # group: step, time, value
ROTATION = TRAJ + "/rotation"         # group: step, time, value
RADIUS = TRAJ + "/radius"             # dataset [N]
EDGES_VALUE = EDGES + "/value"        # [T][D][D]
POSITION_VALUE = POSITION + "/value"  # [T][N][D]
ROTATION_VALUE = ROTATION + "/value"  # [T][N][R]
CONTACTS = "connectivity/contacts"
OBSERVABLES = "observables"
PARAMETERS = "parameters"
PROVENANCE = "parameters/provenance"
TABLES = "tables"
# Members of the trajectory group that are not per-particle fields.
TRAJ_RESERVED = {"box", "position", "rotation", "radius"}
# Members of the contacts group that are not extra per-contact fields.
CONTACT_RESERVED = {"offset", "step", "time", "i", "j", "shift", "normal_force", "tangential_force", "sliding"}


def particle_field_path(name: str) -> str:
    """Dataset path of a per-particle field's values [T][N]."""
    return f"{TRAJ}/{name}/value"


def contact_field_path(name: str) -> str:
    """Dataset path of a per-contact dataset [M] (the core ones and the extra fields)."""
    return f"{CONTACTS}/{name}"


def observable_path(name: str) -> str:
    """Group path of an observable (step, time, value)."""
    return f"{OBSERVABLES}/{name}"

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


# The elastic moduli (`compact --moduli`, `deform --moduli`; the C++ names in
# tools/core/compact/include/granular/compact/moduli_series.hpp): one row per trajectory frame, with
# the frame's step and time, so not on the `row` of the per-increment observables. Units: the file's
# parameter moduli_unit (k_n/R).
MODULI_OBSERVABLES = ("stiffness_tensor", "affine_stiffness_tensor", "bulk_modulus", "shear_modulus",
                      "affine_bulk_modulus", "affine_shear_modulus", "moduli_pressure", "moduli_min_eigenvalue",
                      "moduli_asymmetry", "moduli_force_residual", "moduli_excluded_force", "moduli_solve_residual",
                      "moduli_particles", "moduli_contacts")
MODULI_TENSORS = ("stiffness_tensor", "affine_stiffness_tensor")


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
        if not OLDEST_SCHEMA_VERSION <= attrs["schema"] <= SCHEMA_VERSION:
            raise LayoutError(f"{path}: schema {attrs['schema']}, this loader reads "
                              f"{OLDEST_SCHEMA_VERSION} to {SCHEMA_VERSION}")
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
        if BOX in f:
            dim = int(_attr(f[BOX], "dimension"))
        elif POSITION in f:
            dim = f[POSITION + "/value"].shape[-1]
        if dim is not None:
            attrs["dim"] = dim
            axes = list(AXES[:dim])
            coords["axis"] = axes
            coords["axis2"] = axes
            coords["cell_vector"] = list(CELL_VECTORS[:dim])
        if EDGES in f:
            step, time, value = _series(f[EDGES])
            coords["frame_step"] = ("frame", step)
            coords["frame_time"] = ("frame", time)
            data["edges"] = (("frame", "cell_vector", "axis"), value.astype(float))
        if POSITION in f:
            _, _, value = _series(f[POSITION])
            data["position"] = (("frame", "particle", "axis"), value.astype(float))
        if ROTATION in f:
            _, _, value = _series(f[ROTATION])
            data["rotation"] = (("frame", "particle", "rot"), value.astype(float))
        if RADIUS in f:
            r = f[RADIUS]
            value = r["value"][()] if isinstance(r, h5py.Group) else r[()]
            data["radius"] = (("particle",), np.asarray(value, dtype=float).reshape(-1))
        if TRAJ in f:
            for name, g in f[TRAJ].items():
                if name in TRAJ_RESERVED or not isinstance(g, h5py.Group) or "value" not in g:
                    continue
                _, _, value = _series(g)
                data[name] = (("frame", "particle"), value.astype(float))
        if CONTACTS in f:
            g = f[CONTACTS]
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
                if name in CONTACT_RESERVED or not isinstance(ds, h5py.Dataset):
                    continue
                data["contact_" + name] = (("contact",), np.asarray(ds[()], dtype=float))
        if OBSERVABLES in f:
            _read_observables(f[OBSERVABLES], data, coords)
        if TABLES in f:
            for tname, tg in f[TABLES].items():
                for col, ds in tg.items():
                    data[f"{tname}_{col}"] = ((f"{tname}_row",), np.asarray(ds[()]))
        if PARAMETERS in f:
            for k, v in f[PARAMETERS].attrs.items():
                if k == "rng_state":  # long generator state: only say it is there
                    attrs["has_rng_state"] = int(bool(_text(v)))
                    continue
                attrs["param_" + k] = _text(v)
        if PROVENANCE in f:
            for k, v in f[PROVENANCE].attrs.items():
                attrs["provenance_" + k] = _text(v)
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _read_observables(g: h5py.Group, data: dict, coords: dict) -> None:
    """Observables sharing their `step` array share the `row` dimension; others get their own. The
    moduli (MODULI_OBSERVABLES) are on `moduli_row`, so that they never decide what `row` is."""
    shared_step = None
    for name, og in g.items():
        if not isinstance(og, h5py.Group) or "value" not in og:
            continue
        if name in MODULI_OBSERVABLES:
            _read_moduli(name, og, data, coords)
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


def _read_moduli(name: str, og: h5py.Group, data: dict, coords: dict) -> None:
    step, time, value = _series(og)
    if "moduli_step" not in coords:
        coords["moduli_step"] = ("moduli_row", step)
        coords["moduli_time"] = ("moduli_row", time)
    elif not np.array_equal(coords["moduli_step"][1], step):
        raise LayoutError(f"{og.file.filename}: moduli series {name} has other steps than the others")
    if name in MODULI_TENSORS:
        for k in (3, 4):
            coords.setdefault(f"axis{k}", coords.get("axis", list(AXES[: value.shape[-1]])))
        extra = ("axis", "axis2", "axis3", "axis4")
    else:
        extra = ()
    data[name] = (("moduli_row",) + extra, value.astype(float))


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
# Frame by frame (granular_viz): the file stays open, each frame is read when asked for
# --------------------------------------------------------------------------------------------

@dataclass
class Frame:
    """One snapshot. Arrays are plain numpy; contact arrays are this frame's rows only."""

    index: int
    step: int
    time: float
    edges: np.ndarray          # [D][D], rows = cell vectors
    position: np.ndarray       # [N][D]
    radius: np.ndarray         # [N]
    i: np.ndarray              # [M]
    j: np.ndarray              # [M]
    shift: np.ndarray          # [M][D] int
    normal_force: np.ndarray   # [M]
    tangential_force: np.ndarray  # [M][D]
    sliding: np.ndarray        # [M] bool
    row0: int                  # first contact row of this frame in the file
    particle_fields: dict = field(default_factory=dict)  # name -> [N]
    contact_fields: dict = field(default_factory=dict)   # name -> [M]

    @property
    def dim(self) -> int:
        return self.position.shape[1]

    @property
    def n_contacts(self) -> int:
        return len(self.i)

    def branch(self) -> np.ndarray:
        """Branch vectors l = x_j + shift.H - x_i, [M][D]."""
        return self.position[self.j] + self.shift @ self.edges - self.position[self.i]


class StateFile:
    """Read-only view of one state/run/conductivity file; frames are read on demand.

    `h5` is the open h5py.File (for the dataset paths above); per-particle fields are the
    trajectory groups with a value[T][N], extra contact fields the 1-D contact datasets."""

    def __init__(self, path: str | os.PathLike):
        self.path = os.path.abspath(os.fspath(path))
        if not os.path.isfile(self.path):
            raise FileNotFoundError(f"{self.path}: no such file")
        if not h5py.is_hdf5(self.path):
            raise ValueError(f"{self.path}: not an HDF5 file")
        self.h5 = h5py.File(self.path, "r")
        f = self.h5
        if POSITION_VALUE not in f:
            raise ValueError(f"{self.path}: no particle trajectory ({POSITION_VALUE} missing; kind "
                             f"{f.attrs.get('granular_kind', '?')})")
        self.kind = _text(f.attrs.get("granular_kind", ""))
        self.complete = bool(int(f.attrs.get("complete", 1)))
        self.dim = int(f[BOX].attrs["dimension"])
        self.n_frames, self.n_particles, d = f[POSITION_VALUE].shape
        if d != self.dim:
            raise ValueError(f"{self.path}: position has {d} columns, box dimension is {self.dim}")
        self.radius = f[RADIUS][()]
        self.steps = f[POSITION + "/step"][()]
        self.times = f[POSITION + "/time"][()]
        self.has_contacts = contact_field_path("offset") in f
        self.has_rotation = (ROTATION_VALUE in f
                             and f[ROTATION_VALUE].shape[:2] == (self.n_frames, self.n_particles))
        self.offset = (f[contact_field_path("offset")][()] if self.has_contacts
                       else np.zeros(self.n_frames + 1, dtype=np.int64))
        self.particle_field_names = sorted(
            k for k in f[TRAJ] if k not in TRAJ_RESERVED and isinstance(f[TRAJ][k], h5py.Group)
            and "value" in f[TRAJ][k] and f[TRAJ][k]["value"].shape == (self.n_frames, self.n_particles))
        self.contact_field_names = sorted(
            k for k in f[CONTACTS] if k not in CONTACT_RESERVED
            and isinstance(f[CONTACTS][k], h5py.Dataset) and f[CONTACTS][k].ndim == 1) if self.has_contacts else []

    def close(self):
        self.h5.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def frame_index(self, frame: int) -> int:
        """Normalise a possibly negative frame index; raise IndexError when out of range."""
        t = frame + self.n_frames if frame < 0 else frame
        if not 0 <= t < self.n_frames:
            raise IndexError(f"{self.path}: frame {frame} out of range (file has {self.n_frames})")
        return t

    def frame(self, frame: int = -1) -> Frame:
        """Read one snapshot with its contacts."""
        t = self.frame_index(frame)
        f = self.h5
        D = self.dim
        b, e = (int(self.offset[t]), int(self.offset[t + 1]))

        def rows(name):
            return f[contact_field_path(name)][b:e]

        if self.has_contacts and e > b:
            ci, cj = rows("i").astype(np.int64), rows("j").astype(np.int64)
            sh = rows("shift").astype(np.int64).reshape(-1, D)
            fn = rows("normal_force")
            ft = rows("tangential_force").reshape(-1, D)
            sl = rows("sliding").astype(bool)
            cf = {k: rows(k) for k in self.contact_field_names}
        else:
            ci = cj = np.zeros(0, dtype=np.int64)
            sh = np.zeros((0, D), dtype=np.int64)
            fn = np.zeros(0)
            ft = np.zeros((0, D))
            sl = np.zeros(0, dtype=bool)
            cf = {k: np.zeros(0) for k in self.contact_field_names}
        pf = {k: f[particle_field_path(k)][t] for k in self.particle_field_names}
        return Frame(index=t, step=int(self.steps[t]), time=float(self.times[t]), edges=f[EDGES_VALUE][t],
                     position=f[POSITION_VALUE][t], radius=self.radius, i=ci, j=cj, shift=sh, normal_force=fn,
                     tangential_force=ft, sliding=sl, row0=b, particle_fields=pf, contact_fields=cf)

    def observable(self, name: str):
        """(step, value) of an observable, or None if absent."""
        p = observable_path(name)
        if p not in self.h5:
            return None
        g = self.h5[p]
        return g["step"][()], g["value"][()]

    def observable_series(self, name: str):
        """(time, value) of an observable, or None if absent (time = accumulated control strain)."""
        p = observable_path(name)
        if p not in self.h5:
            return None
        g = self.h5[p]
        return g["time"][()], g["value"][()]

    def observable_names(self) -> list[str]:
        return sorted(self.h5[OBSERVABLES]) if OBSERVABLES in self.h5 else []

    def dataset_shape(self, path: str) -> tuple:
        return tuple(self.h5[path].shape)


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
        f.attrs["granular_schema"] = np.int32(WRITTEN_SCHEMA_VERSION)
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
            tr = f.create_group(TRAJ)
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
                cg = f.create_group(CONTACTS)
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
                extra = set().union(*[set(cc) for cc in cons]) - CONTACT_RESERVED
                for name in sorted(extra):
                    cg.create_dataset(name, data=cat(name, float))
        if model.get("observables"):
            og = f.create_group(OBSERVABLES)
            for name, (step, time, value) in model["observables"].items():
                _put_series(og, name, step, time, value)
        pg = f.create_group(PARAMETERS)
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
            tg = f.create_group(f"{TABLES}/{tname}")
            lens = {len(v) for v in cols.values()}
            if len(lens) > 1:
                raise ValueError(f"table {tname}: columns of unequal length {lens}")
            for col, v in cols.items():
                tg.create_dataset(col, data=np.asarray(v))
    os.replace(tmp, path)
