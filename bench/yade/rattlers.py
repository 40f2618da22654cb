"""Coordination with and without rattlers, by the rule of our `measure`: a particle with fewer than
D + 1 force-bearing contacts is a rattler, removed recursively (its contacts stop counting for its
neighbours). One implementation for the YADE twins (bench/yade/*.py, inside YADE's interpreter) and
for bench/yade_compare.py (our state files), so that both codes' Z' are computed the same way."""
import numpy as np


def coordination(pairs, n, dim=3):
    """(Z, Z without rattlers, rattlers) of n particles whose force-bearing contacts are the (k, 2)
    index pairs `pairs`."""
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    alive = np.ones(n, dtype=bool)
    while True:
        keep = alive[pairs[:, 0]] & alive[pairs[:, 1]]
        drop = alive & (np.bincount(pairs[keep].ravel(), minlength=n) < dim + 1)
        if not drop.any():
            break
        alive &= ~drop
    n_nr = int(alive.sum())
    z_nr = 2.0 * int(keep.sum()) / n_nr if n_nr else 0.0
    return 2.0 * len(pairs) / n, z_nr, n - n_nr
