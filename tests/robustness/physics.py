"""Independent checks of a state/run file, recomputed in numpy from what the file holds (positions,
cell, radii, contacts with their forces), so that a test does not trust the tool's own residuals.

Conventions (docs/file-format.md, "Conventions"): edges rows are the cell vectors; a contact (i, j, shift) has the
branch vector l = x_j + shift @ edges - x_i, normal n = l/|l| (i -> j), overlap R_i + R_j - |l|;
the force ON j is f_n n + f_t (on i the opposite); torques about the centres from the contact
point: on i -R_i n x f_t, on j -R_j n x f_t."""
import h5py
import numpy as np

T = "particles/trajectory/"
C = "connectivity/contacts/"


def frames(path):
    with h5py.File(path) as f:
        return f[T + "position/value"].shape[0]


def frame(path, t=-1):
    """One frame as a dict of numpy arrays."""
    with h5py.File(path) as f:
        pos = f[T + "position/value"][()]
        nT = pos.shape[0]
        t = t % nT
        edges = f[T + "box/edges/value"][()]
        off = f[C + "offset"][()]
        a, b = int(off[t]), int(off[t + 1])
        d = pos.shape[2]
        out = dict(
            dim=d, x=pos[t], edges=edges[min(t, edges.shape[0] - 1)], radius=f[T + "radius"][()],
            i=f[C + "i"][a:b], j=f[C + "j"][a:b], shift=f[C + "shift"][a:b].reshape(-1, d),
            fn=f[C + "normal_force"][a:b], ft=f[C + "tangential_force"][a:b].reshape(-1, d),
            sliding=f[C + "sliding"][a:b], step=int(f[T + "position/step"][t]),
        )
    return out


def geometry(fr):
    """Branch vectors, distances, normals and overlaps of the contacts of a frame."""
    l = fr["x"][fr["j"]] + fr["shift"] @ fr["edges"] - fr["x"][fr["i"]]
    r = np.linalg.norm(l, axis=1)
    n = l / r[:, None]
    overlap = fr["radius"][fr["i"]] + fr["radius"][fr["j"]] - r
    return l, r, n, overlap


def net_forces(fr):
    """(net force per particle [N][D], net torque / R per particle [N][R])."""
    _, _, n, _ = geometry(fr)
    f = fr["fn"][:, None] * n + fr["ft"]
    N, d = fr["x"].shape
    F = np.zeros((N, d))
    np.add.at(F, fr["j"], f)
    np.add.at(F, fr["i"], -f)
    if d == 2:
        cr = n[:, 0] * fr["ft"][:, 1] - n[:, 1] * fr["ft"][:, 0]
        cr = cr[:, None]
    else:
        cr = np.cross(n, fr["ft"])
    R = fr["radius"]
    tq = np.zeros((N, cr.shape[1]))
    np.add.at(tq, fr["i"], -R[fr["i"]][:, None] * cr)
    np.add.at(tq, fr["j"], -R[fr["j"]][:, None] * cr)
    return F, tq / R[:, None]


def stress(fr):
    """sigma = (1/V) sum f (x) l, compression positive; and the pressure tr/D."""
    l, _, n, _ = geometry(fr)
    f = fr["fn"][:, None] * n + fr["ft"]
    V = abs(np.linalg.det(fr["edges"]))
    s = np.einsum("ca,cb->ab", f, l) / V
    return s, np.trace(s) / fr["dim"]


def balance(fr):
    """Largest net force and torque/R relative to the mean normal force of the frame."""
    F, tq = net_forces(fr)
    scale = fr["fn"][fr["fn"] > 0].mean() if (fr["fn"] > 0).any() else 1.0
    return np.abs(F).max() / scale, (np.abs(tq).max() / scale if tq.size else 0.0)


def cone_ratio(fr, mu):
    """Largest |f_t| / (mu f_n) over the force-bearing contacts (0 when frictionless or mu = inf)."""
    ok = fr["fn"] > 0
    if not ok.any():
        return 0.0
    ft = np.linalg.norm(fr["ft"][ok], axis=1)
    if mu == 0:
        return np.inf if (ft > 0).any() else 0.0
    if np.isinf(mu):
        return 0.0
    return float((ft / (mu * fr["fn"][ok])).max())


def tangential_normal_product(fr):
    """|f_t . n| / f_n: the tangential force must be tangent (0 up to round-off)."""
    _, _, n, _ = geometry(fr)
    ok = fr["fn"] > 0
    if not ok.any():
        return 0.0
    return float((np.abs((fr["ft"] * n).sum(1))[ok] / fr["fn"][ok]).max())


def non_rattler_contacts(fr, dim):
    """(N', N_c') after removing rattlers recursively (< dim+1 force-bearing contacts, frictionless)."""
    N = fr["x"].shape[0]
    ok = fr["fn"] > 0
    i, j = fr["i"][ok], fr["j"][ok]
    alive = np.ones(N, bool)
    while True:
        keep = alive[i] & alive[j] & (i != j)
        deg = np.bincount(i[keep], minlength=N) + np.bincount(j[keep], minlength=N)
        selfc = (i == j) & alive[i]
        deg += 2 * np.bincount(i[selfc], minlength=N)
        drop = alive & (deg < dim + 1)
        if not drop.any():
            break
        alive &= ~drop
    keep = alive[i] & alive[j]
    return int(alive.sum()), int(keep.sum())
