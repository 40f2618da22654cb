"""A stand-in for `compact` while it is being written: squeeze a 2D/3D loose packing (square or
cubic cell) affinely to a target solid fraction and relax the overlaps by minimising the harmonic
overlap energy (L-BFGS over the positions, periodic), then write it as a state file in the same
layout.  Not the paper's compaction (no cyclic shear); it only gives `deform` a jammed input so
the viz tests and demo pictures use real force networks.   usage:
  /usr/bin/python3 tests/viz/densify.py loose.h5 dense.h5 --phi 0.84
"""
from __future__ import annotations

import argparse
import shutil

import h5py
import numpy as np
from scipy.optimize import minimize
from scipy.spatial import cKDTree


def relax(x, r, L, iters=5000):
    N, D = x.shape
    rmax = r.max()

    def energy(flat):
        y = np.mod(flat.reshape(N, D), L)
        pairs = cKDTree(y, boxsize=L).query_pairs(2 * rmax, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        d = y[j] - y[i]
        d -= L * np.round(d / L)
        dist = np.linalg.norm(d, axis=1)
        ov = r[i] + r[j] - dist
        m = ov > 0
        i, j, d, dist, ov = i[m], j[m], d[m], dist[m], ov[m]
        e = 0.5 * np.sum(ov ** 2)
        g = np.zeros((N, D))
        f = (ov / dist)[:, None] * d  # dE/dx_j = -ov * n
        np.add.at(g, j, -f)
        np.add.at(g, i, f)
        return e, g.ravel()

    res = minimize(energy, x.ravel(), jac=True, method="L-BFGS-B", options={"maxiter": iters, "gtol": 1e-12})
    return np.mod(res.x.reshape(N, D), L), res.fun


def contacts(x, r, L):
    """Overlapping pairs (i<j), shift (l = x_j + shift L - x_i), overlap, branch vectors."""
    pairs = cKDTree(x, boxsize=L).query_pairs(2 * r.max(), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = x[j] - x[i]
    shift = -np.round(d / L).astype(np.int32)
    l = d + shift * L
    ov = r[i] + r[j] - np.linalg.norm(l, axis=1)
    m = ov > 0
    return i[m], j[m], shift[m], ov[m], l[m]


def pressure(x, r, L):
    """p = tr(sigma)/D with sigma = (1/V) sum f (x) l, linear law f_n = overlap (k_n = 1)."""
    i, j, s, ov, l = contacts(x, r, L)
    D = x.shape[1]
    return np.sum(ov * np.linalg.norm(l, axis=1)) / (D * L ** D)


def main(src, dst, phi, target_p=None):
    shutil.copyfile(src, dst)
    with h5py.File(dst, "r+") as f:
        E = f["particles/trajectory/box/edges/value"]
        P = f["particles/trajectory/position/value"]
        r = f["particles/trajectory/radius"][()]
        edges = E[0]
        if not np.allclose(edges, np.diag(np.diag(edges))) or not np.allclose(np.diag(edges), edges[0, 0]):
            raise SystemExit("densify: needs a square/cubic cell")
        D = edges.shape[0]
        vol_p = np.sum(np.pi * r ** 2) if D == 2 else np.sum(4 / 3 * np.pi * r ** 3)
        L = (vol_p / phi) ** (1 / D)
        x = P[0] * (L / edges[0, 0])
        x, e = relax(x, r, L)
        if target_p:  # shrink/grow the cell until the relaxed packing carries the target pressure
            lo, hi = None, None
            for _ in range(40):
                p = pressure(x, r, L)
                if abs(p / target_p - 1) < 0.05:
                    break
                if p > target_p:
                    lo = L
                else:
                    hi = L
                Ln = (lo + hi) / 2 if lo and hi else L * (1.002 if p > target_p else 0.998)
                x, e = relax(x * (Ln / L), r, Ln)
                L = Ln
            phi = vol_p / L ** D
        i, j, s, ov, l = contacts(x, r, L)
        M = len(i)
        cg = f["connectivity/contacts"]
        for k in list(cg):
            del cg[k]
        cg["offset"] = np.array([0, M], dtype=np.int64)
        cg["step"] = np.zeros(1, dtype=np.int64)
        cg["time"] = np.zeros(1)
        cg["i"], cg["j"] = i.astype(np.int32), j.astype(np.int32)
        cg["shift"] = s.astype(np.int32)
        cg["normal_force"] = ov
        cg["tangential_force"] = np.zeros((M, D))
        cg["sliding"] = np.zeros(M, dtype=np.uint8)
        f["parameters"].attrs["pressure"] = repr(pressure(x, r, L))
        E[0] = np.eye(D) * L
        P[0] = x
        f["parameters/provenance"].attrs["tool"] = "densify.py (test stand-in for compact)"
        f["parameters/provenance"].attrs["command_line"] = f"densify.py {src} {dst} --phi {phi}"
        f.attrs["granular_kind"] = "state"
    print(f"densify: phi {phi:.4f}, L {L:.4f}, {M} contacts, p {pressure(x, r, L):.3e} -> {dst}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--phi", type=float, required=True, help="starting solid fraction")
    ap.add_argument("--pressure", type=float, help="then adjust the cell to carry this p (k_n = 1)")
    a = ap.parse_args()
    main(a.src, a.dst, a.phi, a.pressure)
