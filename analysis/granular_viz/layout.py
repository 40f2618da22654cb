"""Every HDF5 path granular_viz reads, and a small frame loader over h5py.

This is the visualisation package's only module that names datasets.  It mirrors the C++ I/O
module (tools/core/src/io.cpp, authoritative) and duplicates what analysis/granular_analysis/io.py
knows; the two could share one loader later (this one reads single frames lazily, which the
renderer and the XDMF writer need for long runs).

Layout (H5MD 1.1 plus our additions):
  /                     attrs granular_schema, granular_kind, complete
  /particles/trajectory/box            attrs dimension D, boundary
  /particles/trajectory/box/edges/{step,time,value[T][D][D]}   rows = cell vectors (lower-triangular)
  /particles/trajectory/position/{step,time,value[T][N][D]}
  /particles/trajectory/rotation/{step,time,value[T][N][R]}    optional
  /particles/trajectory/radius[N]
  /particles/trajectory/<field>/{step,time,value[T][N]}        per-particle fields ("potential")
  /connectivity/contacts/{offset[T+1],step[T],time[T],i[M],j[M],shift[M][D],normal_force[M],
                          tangential_force[M][D],sliding[M],<field>[M]}
  /observables/<name>/{step,time,value[T...]}
  /tables/<name>/<column>
  frame t's contacts are rows offset[t]..offset[t+1]; branch vector l = x_j + shift.H - x_i.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import h5py
import numpy as np

TRAJ = "particles/trajectory"
BOX = TRAJ + "/box"
EDGES = BOX + "/edges/value"
POSITION = TRAJ + "/position/value"
POSITION_STEP = TRAJ + "/position/step"
POSITION_TIME = TRAJ + "/position/time"
RADIUS = TRAJ + "/radius"
ROTATION = TRAJ + "/rotation/value"
CONTACTS = "connectivity/contacts"
C_OFFSET = CONTACTS + "/offset"
C_I = CONTACTS + "/i"
C_J = CONTACTS + "/j"
C_SHIFT = CONTACTS + "/shift"
C_FN = CONTACTS + "/normal_force"
C_FT = CONTACTS + "/tangential_force"
C_SLIDING = CONTACTS + "/sliding"
OBSERVABLES = "observables"
TABLES = "tables"
RDF_TABLE = "tables/rdf"
PROVENANCE = "parameters/provenance"
# Members of the trajectory group that are not per-particle fields.
TRAJ_RESERVED = {"box", "position", "rotation", "radius"}
# Members of the contacts group that are not extra per-contact fields.
CONTACT_RESERVED = {"offset", "step", "time", "i", "j", "shift", "normal_force", "tangential_force", "sliding"}


def particle_field_path(name: str) -> str:
    """Dataset path of a per-particle field's values [T][N]."""
    return f"{TRAJ}/{name}/value"


def contact_field_path(name: str) -> str:
    """Dataset path of an extra per-contact field [M]."""
    return f"{CONTACTS}/{name}"


def observable_path(name: str) -> str:
    """Group path of an observable (step, time, value)."""
    return f"{OBSERVABLES}/{name}"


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
    """Read-only view of one state/run/conductivity file; frames are read on demand."""

    def __init__(self, path: str | os.PathLike):
        self.path = os.path.abspath(os.fspath(path))
        if not os.path.isfile(self.path):
            raise FileNotFoundError(f"{self.path}: no such file")
        if not h5py.is_hdf5(self.path):
            raise ValueError(f"{self.path}: not an HDF5 file")
        self.h5 = h5py.File(self.path, "r")
        f = self.h5
        if POSITION not in f:
            raise ValueError(f"{self.path}: no particle trajectory ({POSITION} missing; kind "
                             f"{f.attrs.get('granular_kind', '?')})")
        self.kind = _str(f.attrs.get("granular_kind", ""))
        self.complete = bool(int(f.attrs.get("complete", 1)))
        self.dim = int(f[BOX].attrs["dimension"])
        self.n_frames, self.n_particles, d = f[POSITION].shape
        if d != self.dim:
            raise ValueError(f"{self.path}: position has {d} columns, box dimension is {self.dim}")
        self.radius = f[RADIUS][()]
        self.steps = f[POSITION_STEP][()]
        self.times = f[POSITION_TIME][()]
        self.has_contacts = C_OFFSET in f
        self.has_rotation = ROTATION in f and f[ROTATION].shape[:2] == (self.n_frames, self.n_particles)
        self.offset = f[C_OFFSET][()] if self.has_contacts else np.zeros(self.n_frames + 1, dtype=np.int64)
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
        if self.has_contacts and e > b:
            ci, cj = f[C_I][b:e].astype(np.int64), f[C_J][b:e].astype(np.int64)
            sh = f[C_SHIFT][b:e].astype(np.int64).reshape(-1, D)
            fn = f[C_FN][b:e]
            ft = f[C_FT][b:e].reshape(-1, D)
            sl = f[C_SLIDING][b:e].astype(bool)
            cf = {k: f[contact_field_path(k)][b:e] for k in self.contact_field_names}
        else:
            ci = cj = np.zeros(0, dtype=np.int64)
            sh = np.zeros((0, D), dtype=np.int64)
            fn = np.zeros(0)
            ft = np.zeros((0, D))
            sl = np.zeros(0, dtype=bool)
            cf = {k: np.zeros(0) for k in self.contact_field_names}
        pf = {k: f[particle_field_path(k)][t] for k in self.particle_field_names}
        return Frame(index=t, step=int(self.steps[t]), time=float(self.times[t]), edges=f[EDGES][t],
                     position=f[POSITION][t], radius=self.radius, i=ci, j=cj, shift=sh, normal_force=fn,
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


def _str(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)
