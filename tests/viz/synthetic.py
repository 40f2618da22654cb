"""Synthetic state/run files in the tools' H5MD layout (tools/core/src/io.cpp), for viz tests.

A periodic lattice (2D triangular, 3D fcc) of slightly overlapping particles, sheared affinely
frame by frame (x with height y in 2D, x with height z in 3D: the cell stays lower-triangular),
with a small seeded jiggle, contacts found by brute force over periodic images, and normal forces
that are large along one rotating direction so that "force chains" exist to be seen.
Optional conduction fields: per-contact "current", per-particle "potential".

Run as a script to write a demo file:
  /usr/bin/python3 tests/viz/synthetic.py out.h5 --dim 2 --frames 12
"""
from __future__ import annotations

import argparse
import itertools

import h5py
import numpy as np


def lattice(dim: int, n: int, radius: float = 0.5, squeeze: float = 1.02):
    """Positions [N][D] and cell rows [D][D] of an n-per-side lattice of spacing 2r*squeeze."""
    d = 2 * radius * squeeze
    if dim == 2:
        h = d * np.sqrt(3) / 2
        ny = n + (n % 2)
        pts = [((ix + 0.5 * (iy % 2)) * d, iy * h) for iy in range(ny) for ix in range(n)]
        edges = np.array([[n * d, 0.0], [0.0, ny * h]])
    else:
        a = d * np.sqrt(2)
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * a
        pts = [np.array(c) * a + b for c in itertools.product(range(n), repeat=3) for b in basis]
        edges = np.eye(3) * n * a
    return np.array(pts, dtype=float) + 0.01 * d, edges


# Near-contacts within this fraction of a radius count as contacts (the lattice has small gaps so
# that shear never makes overlaps beyond a few percent, which the tools would refuse).
CONTACT_TOL = 0.1


def find_contacts(x, radius, edges, tol=0.0):
    """Brute-force contacts over periodic images: i<j, shift with |x_j + shift.H - x_i| < r_i+r_j+tol."""
    D = x.shape[1]
    shifts = np.array(list(itertools.product((-1, 0, 1), repeat=D)))
    ci, cj, cs = [], [], []
    for s in shifts:
        img = x + s @ edges
        dist = np.linalg.norm(img[None, :, :] - x[:, None, :], axis=2)
        touch = dist < (radius[:, None] + radius[None, :] + tol)
        ii, jj = np.nonzero(touch)
        for i, j in zip(ii, jj):
            if i < j:
                ci.append(i), cj.append(j), cs.append(s)
    return np.array(ci, dtype=np.int32), np.array(cj, dtype=np.int32), np.array(cs, dtype=np.int32).reshape(-1, D)


def make_frames(dim=2, n=8, frames=5, gamma_max=0.06, seed=1, jiggle=0.002, radius=0.5, polydisperse=False):
    rng = np.random.default_rng(seed)
    x0, e0 = lattice(dim, n, radius)
    N = len(x0)
    r = np.full(N, radius)
    if polydisperse:
        r = radius * (1 + 0.02 * rng.standard_normal(N)).clip(0.95, 1.05)
    out = []
    s0 = np.linalg.solve(e0.T, x0.T).T
    for t in range(frames):
        gamma = gamma_max * t / max(frames - 1, 1)
        e = e0.copy()
        e[-1, 0] = gamma * e0[-1, -1]  # shear x with height y (2D) or z (3D)
        s = s0 + jiggle * rng.standard_normal(s0.shape) / n
        s -= np.floor(s)
        x = s @ e
        ci, cj, cs = find_contacts(x, r, e, tol=CONTACT_TOL * radius)
        l = x[cj] + cs @ e - x[ci]
        nvec = l / np.linalg.norm(l, axis=1)[:, None]
        angle = np.pi / 4 + 0.3 * t / max(frames - 1, 1)
        major = np.zeros(dim)
        major[0], major[1] = np.cos(angle), np.sin(angle)
        fn = np.exp(3 * np.abs(nvec @ major) ** 4) * rng.uniform(0.5, 1.5, len(ci)) - 1.2
        fn = np.where(fn > 0, fn, 0.0)
        ft = 0.2 * rng.standard_normal((len(ci), dim)) * fn[:, None]
        ft -= (ft * nvec).sum(1)[:, None] * nvec  # tangential
        sliding = (rng.uniform(size=len(ci)) < 0.1).astype(np.uint8)
        potential = x[:, 0] / e[0, 0]
        current = fn * (1 + 0.1 * rng.standard_normal(len(ci)))
        out.append(dict(step=t * 10, time=gamma, edges=e, position=x, ci=ci, cj=cj, shift=cs, fn=fn, ft=ft,
                        sliding=sliding, potential=potential, current=current))
    return r, out


def write(path, dim=2, n=8, frames=5, kind="run", conduction=True, seed=1, gamma_max=0.06, empty_frame=False,
          polydisperse=False):
    """Write a synthetic file; returns a dict of the expected sizes."""
    r, fr = make_frames(dim, n, frames, gamma_max, seed, polydisperse=polydisperse)
    if empty_frame:  # a frame with no contacts at all (e.g. a loose packing)
        for k in ("ci", "cj", "fn", "sliding", "current"):
            fr[0][k] = fr[0][k][:0]
        fr[0]["shift"] = fr[0]["shift"][:0]
        fr[0]["ft"] = fr[0]["ft"][:0]
    T, N = len(fr), len(r)
    step = np.array([f["step"] for f in fr], dtype=np.int64)
    time = np.array([f["time"] for f in fr], dtype=float)
    vstr = h5py.string_dtype("utf-8")
    with h5py.File(path, "w") as f:
        f.attrs.create("granular_schema", 1, dtype=np.int32)
        f.attrs.create("granular_kind", kind, dtype=vstr)
        f.attrs.create("complete", 1, dtype=np.int32)
        h = f.create_group("h5md")
        h.attrs.create("version", [1, 1], dtype=np.int32)
        h.create_group("author").attrs.create("name", "granular", dtype=vstr)
        c = h.create_group("creator")
        c.attrs.create("name", "synthetic", dtype=vstr)
        c.attrs.create("version", "0", dtype=vstr)
        g = f.create_group("particles/trajectory")
        g["radius"] = r
        box = g.create_group("box")
        box.attrs.create("dimension", dim, dtype=np.int32)
        box.attrs.create("boundary", ["periodic"] * dim, dtype=vstr)

        def series(parent, name, value):
            s = parent.create_group(name)
            s["step"], s["time"], s["value"] = step, time, value

        series(box, "edges", np.array([x["edges"] for x in fr]))
        series(g, "position", np.array([x["position"] for x in fr]))
        series(g, "rotation", np.zeros((T, N, 1 if dim == 2 else 3)))
        if conduction:
            series(g, "potential", np.array([x["potential"] for x in fr]))
        cg = f.create_group("connectivity/contacts")
        cg["offset"] = np.concatenate([[0], np.cumsum([len(x["ci"]) for x in fr])]).astype(np.int64)
        cg["step"], cg["time"] = step, time
        cg["i"] = np.concatenate([x["ci"] for x in fr]).astype(np.int32)
        cg["j"] = np.concatenate([x["cj"] for x in fr]).astype(np.int32)
        cg["shift"] = np.concatenate([x["shift"] for x in fr]).astype(np.int32).reshape(-1, dim)
        cg["normal_force"] = np.concatenate([x["fn"] for x in fr])
        cg["tangential_force"] = np.concatenate([x["ft"] for x in fr]).reshape(-1, dim)
        cg["sliding"] = np.concatenate([x["sliding"] for x in fr]).astype(np.uint8)
        if conduction:
            cg["current"] = np.concatenate([x["current"] for x in fr])
        o = f.create_group("observables")
        series(o, "strain", time)
        series(o, "stress_ratio", 0.3 * np.sqrt(time / max(time.max(), 1e-12)))
        p = f.create_group("parameters")
        pr = p.create_group("provenance")
        for k, v in dict(tool="synthetic", version="0", git_describe="", command_line="synthetic.py",
                         options="{}").items():
            pr.attrs.create(k, v, dtype=vstr)
        pr.attrs.create("parents", [], dtype=vstr)
        pr.attrs.create("parent_provenance", [], dtype=vstr)
    M = [len(x["ci"]) for x in fr]
    crossing = [int(np.any(x["shift"] != 0, axis=1).sum()) if len(x["ci"]) else 0 for x in fr]
    return dict(T=T, N=N, M=M, crossing=crossing, dim=dim)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--gamma", type=float, default=0.06)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    print(write(a.out, a.dim, a.n, a.frames, seed=a.seed, gamma_max=a.gamma))
