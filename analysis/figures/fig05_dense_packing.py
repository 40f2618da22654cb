"""Fig. 5: a random dense packing of 132 disks (compacted to phi = 0.80), to scale, periodic cell."""
import json

import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np

from granular_analysis import io, plotting as gp

log = gp.start(snakemake)  # noqa: F821
ds = io.load(snakemake.input.state)  # noqa: F821
x, r, h = ds["position"].values[-1], ds["radius"].values, ds["edges"].values[-1]
phi = np.sum(np.pi * r ** 2) / abs(np.linalg.det(h))
nc = int(ds["contact_offset"].values[-1] - ds["contact_offset"].values[-2]) if "contact_offset" in ds else 0
fig, ax = plt.subplots(figsize=(6, 6.3))
gp.draw_packing(ax, x, r, h)
ax.plot([], [], color="crimson", label="periodic cell")
ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2)
z = 2 * nc / len(r)
try:
    opts = json.loads(ds.attrs.get("provenance_options", "{}"))
except ValueError:
    opts = {}
mu = float(opts.get("mu", 0.0))
p = opts.get("pressure", "?")
if opts.get("stop_at_jamming"):
    how = (f"compacted to the pressure p R/k_n = {p:g} with preparation friction mu_prep = {mu:g} "
           "(compact --stop-at-jamming): jammed at P")
    route = f"Compaction to P with mu_prep = {mu:g} jams the loose packing at phi = {phi:.3f} (paper: 0.80)"
else:
    how = (f"compacted {'frictionless' if mu == 0 else f'with mu = {mu:g}'} under isotropic pressure "
           f"{p:g} with cyclic shear to the target")
    route = f"Compaction with static jiggling brings the loose packing to phi = {phi:.3f} (paper: 0.80)"
caption = (f"{len(r)} disks {how}, phi = {phi:.3f}; {nc} contacts, Z = {z:.2f}; one realization. "
           f"Made by {gp.provenance_short(ds.attrs)}.")
finding = f"{route}: a random dense state, locally hexagonal patches but no long-range crystalline order."
gp.finish(fig, snakemake, caption, finding, f"Fig. 5  Random dense packing, {len(r)} disks")  # noqa: F821
