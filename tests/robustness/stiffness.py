"""The frictionless stiffness matrix K of a state file, assembled independently of the engine
(numpy/scipy), and its conditioning.

For the linear law (k_n = 1) and frictionless contacts, the engine's K (tools/core/mechanics,
engine/stiffness_assembly.cpp: sum over contacts of B^T k B with k = k_n n n^T, no geometric term) is
    K_ii += k n n^T,  K_jj += k n n^T,  K_ij = K_ji -= k n n^T     (D x D blocks)
(for a contact of a particle with its own image, i == j, the blocks cancel: it adds nothing).
Rattlers (recursively < D+1 contacts) carry no load and are removed; the D rigid translations of
the periodic cell are the remaining exact zero modes and are projected out. What is left is
positive definite iff the non-rattler network is rigid; its smallest eigenvalue measures how
close the packing is to losing rigidity (jamming: lambda_min -> 0 as Z - 2D -> 0)."""
import numpy as np

from physics import geometry


def stiffness(fr, kn=1.0, remove_rattlers=True):
    """(K dense [n'D][n'D], index of the kept particles) of a frame (dict from physics.frame)."""
    d = fr["dim"]
    N = fr["x"].shape[0]
    ok = fr["fn"] > 0
    i, j = fr["i"][ok], fr["j"][ok]
    _, _, n, _ = geometry({**fr, "i": i, "j": j, "shift": fr["shift"][ok]})
    alive = np.ones(N, bool)
    if remove_rattlers:
        while True:
            keep = alive[i] & alive[j] & (i != j)
            deg = np.bincount(i[keep], minlength=N) + np.bincount(j[keep], minlength=N)
            drop = alive & (deg < d + 1)
            if not drop.any():
                break
            alive &= ~drop
    idx = np.flatnonzero(alive)
    pos = -np.ones(N, int)
    pos[idx] = np.arange(idx.size)
    K = np.zeros((idx.size * d, idx.size * d))
    for c in range(i.size):
        a, b = i[c], j[c]
        if a == b or not (alive[a] and alive[b]):
            continue
        k = kn * np.outer(n[c], n[c])
        pa, pb = pos[a] * d, pos[b] * d
        K[pa:pa + d, pa:pa + d] += k
        K[pb:pb + d, pb:pb + d] += k
        K[pa:pa + d, pb:pb + d] -= k
        K[pb:pb + d, pa:pa + d] -= k
    return K, idx


def translation_basis(nparticles, d):
    """Orthonormal basis of the D rigid translations."""
    Q = np.zeros((nparticles * d, d))
    for a in range(d):
        Q[a::d, a] = 1.0 / np.sqrt(nparticles)
    return Q


def spectrum(K, d):
    """Eigenvalues of K with the rigid translations projected out (ascending), and the number of
    extra (floppy) zero modes below 1e-10 x lambda_max."""
    m = K.shape[0] // d
    if m == 0:
        return np.array([]), 0
    Q = translation_basis(m, d)
    # basis of the orthogonal complement of the translations
    U, _, _ = np.linalg.svd(np.eye(K.shape[0]) - Q @ Q.T)
    P = U[:, : K.shape[0] - d]
    ev = np.linalg.eigvalsh(P.T @ K @ P)
    floppy = int((ev < 1e-10 * ev.max()).sum()) if ev.size else 0
    return ev, floppy


def condition(fr):
    """Summary of the conditioning of a frame: Z - 2D (non-rattlers), lambda_min, lambda_max,
    condition number, floppy modes."""
    d = fr["dim"]
    K, idx = stiffness(fr)
    ev, floppy = spectrum(K, d)
    ok = fr["fn"] > 0
    alive = np.zeros(fr["x"].shape[0], bool)
    alive[idx] = True
    nc = int((alive[fr["i"][ok]] & alive[fr["j"][ok]] & (fr["i"][ok] != fr["j"][ok])).sum())
    nprime = idx.size
    z = 2.0 * nc / nprime if nprime else 0.0
    # isostatic count of a periodic frictionless packing at fixed cell shape and pressure:
    # N_c = D (N' - 1) + 1
    iso = d * (nprime - 1) + 1
    pos = ev[ev > 1e-10 * ev.max()] if ev.size else ev
    lmin = float(pos.min()) if pos.size else 0.0
    lmax = float(ev.max()) if ev.size else 0.0
    return dict(particles=int(fr["x"].shape[0]), nonrattlers=int(nprime), contacts=nc, z=z, dz=z - 2 * d,
                excess=nc - iso, lambda_min=lmin, lambda_max=lmax,
                cond=lmax / lmin if lmin > 0 else np.inf, floppy=floppy)
