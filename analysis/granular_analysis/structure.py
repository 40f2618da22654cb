"""Bond-orientational order of a periodic packing: is a state random or a crystal?

3D: global Steinhardt order parameter Q6 (Steinhardt, Nelson & Ronchetti, PRB 28, 784, 1983):
Q6 = sqrt(4 pi / 13 * sum_m |<Y_6m(bond)>|^2), the average running over every bond of the
packing. Rotation invariant; perfect lattices give FCC 0.5745, HCP 0.4848, BCC (8 neighbours)
0.6285, simple cubic 0.3536, while uncorrelated bond directions give ~1/sqrt(bonds), so a random
packing of 48-2000 spheres sits well below any crystal. The aggregation flags realizations whose
start state is crystallized with it (docs/workflow.md, "Crystallized starts").

Bonds: pairs with centre distance < BOND_CUTOFF x (R_i + R_j), in the periodic (possibly sheared)
cell of the state file: H rows = cell vectors, positions wrapped through fractional coordinates.

2D: local hexatic order psi6_j = (1/n_j) sum_k exp(6 i theta_jk) of each disk over its n_j
Delaunay (Voronoi) neighbours k, theta_jk the direction of the bond j -> k (Halperin & Nelson's
bond-orientational order). |psi6_j| = 1 for a disk in a perfect triangular lattice, 0 for a square
one, ~1/sqrt(n_j) for random bond directions; `hexatic_fraction` counts the disks with
|psi6_j| > HEXATIC_ORDERED, the disks in hexagonal (crystalline) surroundings.
"""
from __future__ import annotations

import itertools
import os

import numpy as np
import xarray as xr
from scipy.spatial import Delaunay, cKDTree
from scipy.special import sph_harm

from . import io

# 1.2 x contact distance: contacts and near-contacts of the first shell of a jammed packing are
# in, while the second shell is out: a lattice's next neighbours sit at sqrt(2) (FCC, HCP, simple
# cubic), and a random close packing's g(r) has its first minimum at ~1.3-1.4 diameters. (The
# 2/sqrt(3) = 1.155 of BCC's second shell is inside; BCC is not what monodisperse spheres form.)
BOND_CUTOFF = 1.2
L = 6
# |psi6| above which a disk counts as hexagonally ordered: a triangular lattice with Gaussian noise
# of 5 % of the spacing keeps 98-100 % of its disks above it, uniformly random disks 1-7 %
# (tests/python/test_structure.py); six random bond directions give |psi6| ~ 0.36 on average.
HEXATIC_ORDERED = 0.7


def bonds(position: np.ndarray, radius: np.ndarray, edges: np.ndarray,
          cutoff: float = BOND_CUTOFF) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, r_ij) of every bond i < j, or i == j with an image shift (each bond once) in the
    periodic cell `edges` (rows = cell vectors); r_ij = x_j + n.H - x_i, the bond vector."""
    x = np.asarray(position, dtype=float)
    rad = np.asarray(radius, dtype=float)
    h = np.asarray(edges, dtype=float)
    hinv = np.linalg.inv(h)
    s = x @ hinv
    x = (s - np.floor(s)) @ h  # wrapped into the cell
    rc = cutoff * 2.0 * float(rad.max())
    # image shifts n with |n_k| <= ceil(rc |b_k|), b_k = column k of H^-1 (1/|b_k| = the cell's
    # width across its k-th face): enough for any wrapped pair within rc, even in a sheared cell
    m = np.ceil(rc * np.linalg.norm(hinv, axis=0)).astype(int)
    shifts = np.array(list(itertools.product(*(range(-k, k + 1) for k in m))), dtype=float)
    images = (x[None, :, :] + (shifts @ h)[:, None, :]).reshape(-1, x.shape[1])
    pairs = cKDTree(x).sparse_distance_matrix(cKDTree(images), rc, output_type="ndarray")
    i = pairs["i"].astype(np.int64)
    k = pairs["j"].astype(np.int64)
    j, img = k % len(x), k // len(x)
    vec = images[k] - x[i]
    dist = np.linalg.norm(vec, axis=1)
    zero = np.nonzero(np.all(shifts == 0, axis=1))[0][0]
    # each bond once: (i, j, n) and (j, i, -n) are the same bond; keep i < j, and for i == j
    # (a particle and its own image) the one with the lexicographically positive shift
    sh = shifts[img]
    first_nonzero = np.take_along_axis(sh, np.argmax(sh != 0, axis=1)[:, None], axis=1)[:, 0]
    once = (i < j) | ((i == j) & (img != zero) & (first_nonzero > 0))
    keep = once & (dist < cutoff * (rad[i] + rad[j])) & (dist > 0)
    return i[keep], j[keep], vec[keep]


def q6_of_bonds(vec: np.ndarray) -> float:
    """Global Q6 of bond vectors (NaN without bonds). Y_6m(-r) = Y_6m(r) (l even), so each bond
    counted once or in both directions gives the same average."""
    vec = np.asarray(vec, dtype=float)
    if len(vec) == 0:
        return float("nan")
    r = np.linalg.norm(vec, axis=1)
    polar = np.arccos(np.clip(vec[:, 2] / r, -1.0, 1.0))
    azimuth = np.arctan2(vec[:, 1], vec[:, 0])
    m = np.arange(-L, L + 1)[:, None]
    qm = sph_harm(m, L, azimuth[None, :], polar[None, :]).mean(axis=1)  # scipy: (m, l, azimuth, polar)
    return float(np.sqrt(4.0 * np.pi / (2 * L + 1) * np.sum(np.abs(qm) ** 2)))


def q6(position: np.ndarray, radius: np.ndarray, edges: np.ndarray, cutoff: float = BOND_CUTOFF) -> float:
    """Global Q6 of one 3D periodic configuration."""
    if np.shape(position)[-1] != 3:
        raise ValueError("q6: a 3D configuration is needed (Q6 is the l = 6 order of 3D bonds)")
    return q6_of_bonds(bonds(position, radius, edges, cutoff)[2])


def q6_of_state(st: xr.Dataset, frame: int = 0, cutoff: float = BOND_CUTOFF) -> float:
    """Q6 of one frame of a loaded state or run file (io.load); NaN for a 2D file."""
    if int(st.attrs.get("dim", 3)) != 3:
        return float("nan")
    return q6(st["position"].values[frame], st["radius"].values, st["edges"].values[frame], cutoff)


def q6_of_file(path: str | os.PathLike, frame: int = 0, cutoff: float = BOND_CUTOFF) -> float:
    """Q6 of one frame of a state or run file (frame 0 of a deform run: its start, after the
    consolidation to P I; -1 of a compaction: the packing written). NaN for a 2D file."""
    return q6_of_state(io.load(path), frame, cutoff)


def hexatic(position: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """psi6_j (complex) of every disk of a 2D periodic configuration, over its Delaunay neighbours
    in the periodic cell `edges` (rows = cell vectors; the neighbours of a disk must lie within one
    cell width of it, true for any packing of more than a handful of disks)."""
    x = np.asarray(position, dtype=float)
    h = np.asarray(edges, dtype=float)
    if x.shape[-1] != 2:
        raise ValueError("hexatic: a 2D configuration is needed (psi6 is the order of 2D bonds)")
    s = x @ np.linalg.inv(h)
    x = (s - np.floor(s)) @ h
    n = len(x)
    shifts = np.array(list(itertools.product((-1, 0, 1), repeat=2)), dtype=float)
    images = (x[None, :, :] + (shifts @ h)[:, None, :]).reshape(-1, 2)
    first = int(np.nonzero(np.all(shifts == 0, axis=1))[0][0]) * n  # the unshifted copy
    indptr, neighbours = Delaunay(images).vertex_neighbor_vertices
    psi = np.empty(n, dtype=complex)
    for j in range(n):
        k = neighbours[indptr[first + j]:indptr[first + j + 1]]
        bond = images[k] - x[j]
        psi[j] = np.exp(6j * np.arctan2(bond[:, 1], bond[:, 0])).mean()
    return psi


def hexatic_fraction(position: np.ndarray, edges: np.ndarray, ordered: float = HEXATIC_ORDERED) -> float:
    """The fraction of disks with |psi6| > `ordered`."""
    return float(np.mean(np.abs(hexatic(position, edges)) > ordered))
