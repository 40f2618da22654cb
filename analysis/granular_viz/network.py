"""Contact-network geometry shared by the XDMF writer and the renderers (no file access).

Conventions: cell rows are cell vectors (x = s.H with s fractional, row vectors), branch vector
l = x_j + shift.H - x_i points from i to j; the contact point sits at x_i + l r_i/(r_i + r_j).
Force convention assumed for the net force (the C++ engine is authoritative): the contact force
acting on j is f_n n + f_t with n = l/|l|, and i feels the opposite.
"""
from __future__ import annotations

import itertools

import numpy as np

from granular_analysis.io import Frame


def fractional(position: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Fractional coordinates s with x = s.H."""
    return np.linalg.solve(edges.T, position.T).T


def wrapped(position: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Positions mapped into the primary cell (fractional coordinates in [0, 1))."""
    s = fractional(position, edges)
    return (s - np.floor(s)) @ edges


def cell_edges_segments(edges: np.ndarray) -> np.ndarray:
    """The cell's edges as segments [K][2][D] (4 in 2D, 12 in 3D)."""
    D = edges.shape[0]
    segs = []
    for corner in itertools.product((0, 1), repeat=D):
        for k in range(D):
            if corner[k] == 0:
                other = list(corner)
                other[k] = 1
                segs.append([np.array(corner) @ edges, np.array(other) @ edges])
    return np.array(segs, dtype=float)


def cell_polygon(edges: np.ndarray) -> np.ndarray:
    """2D cell outline, counter-clockwise [4][2]: 0, a, a+b, b."""
    a, b = edges[0], edges[1]
    return np.array([np.zeros(2), a, a + b, b])


# A contact is "loaded" when f_n exceeds this (forces are nondimensional, in units of k_n R):
# an unjammed state's balanced forces are round-off (~1e-16) and must not be drawn as chains.
LOADED_MIN = 1e-12


def loaded(frame: Frame) -> np.ndarray:
    """Contacts carrying a real normal force (f_n > LOADED_MIN)."""
    return frame.normal_force > LOADED_MIN


def contact_count(frame: Frame, loaded_only: bool = True) -> np.ndarray:
    """Contacts per particle; with loaded_only only loaded ones (f_n > LOADED_MIN) count."""
    keep = loaded(frame) if loaded_only else np.ones(frame.n_contacts, dtype=bool)
    n = len(frame.position)
    return (np.bincount(frame.i[keep], minlength=n) + np.bincount(frame.j[keep], minlength=n)).astype(float)


def net_force(frame: Frame) -> np.ndarray:
    """Vector sum of contact forces on each particle, [N][D] (convention in the module doc)."""
    n = len(frame.position)
    out = np.zeros((n, frame.dim))
    if frame.n_contacts == 0:
        return out
    l = frame.branch()
    unit = l / np.maximum(np.linalg.norm(l, axis=1), 1e-300)[:, None]
    fc = frame.normal_force[:, None] * unit + frame.tangential_force
    np.add.at(out, frame.j, fc)
    np.add.at(out, frame.i, -fc)
    return out


def tangential_magnitude(frame: Frame) -> np.ndarray:
    return np.linalg.norm(frame.tangential_force, axis=1) if frame.n_contacts else np.zeros(0)


def crosses_boundary(frame: Frame) -> np.ndarray:
    """True for contacts whose branch vector leaves the cell (shift != 0)."""
    return np.any(frame.shift != 0, axis=1) if frame.n_contacts else np.zeros(0, dtype=bool)


def spoke_segments(frame: Frame):
    """Contacts as line segments that stay with the drawn particles.

    A contact inside the cell (shift = 0) is one segment x_i -> x_j.  A contact across the periodic
    boundary is split at its contact point into two spokes, x_i -> x_i + l r_i/(r_i+r_j) and
    x_j -> x_j - l r_j/(r_i+r_j), each inside its own particle, so nothing is drawn across the cell.
    Returns (points [P][D], segments [C][2] indices into points, contact_row [C] index of the
    contact within the frame, part [C]: 0 whole, 1 spoke of i, 2 spoke of j).
    """
    D = frame.dim
    M = frame.n_contacts
    if M == 0:
        return np.zeros((0, D)), np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int8)
    x = frame.position
    r = frame.radius
    l = frame.branch()
    cross = crosses_boundary(frame)
    wi = (r[frame.i] / (r[frame.i] + r[frame.j]))[:, None]
    starts = [x[frame.i]]
    ends = [np.where(cross[:, None], x[frame.i] + wi * l, x[frame.j])]
    rows = [np.arange(M)]
    part = [np.where(cross, 1, 0)]
    ci = np.flatnonzero(cross)
    starts.append(x[frame.j[ci]])
    ends.append(x[frame.j[ci]] - (1 - wi[ci]) * l[ci])
    rows.append(ci)
    part.append(np.full(len(ci), 2))
    s, e = np.concatenate(starts), np.concatenate(ends)
    C = len(s)
    pts = np.empty((2 * C, D))
    pts[0::2], pts[1::2] = s, e
    segs = np.arange(2 * C, dtype=np.int64).reshape(C, 2)
    return pts, segs, np.concatenate(rows).astype(np.int64), np.concatenate(part).astype(np.int8)


def image_shifts(dim: int) -> np.ndarray:
    """Integer image offsets {-1,0,1}^D."""
    return np.array(list(itertools.product((-1, 0, 1), repeat=dim)), dtype=float)
