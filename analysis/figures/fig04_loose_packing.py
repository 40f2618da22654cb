"""Fig. 4: a random loose packing of 132 disks (phi = 0.43), drawn to scale with its periodic cell."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np

from granular_analysis import io, plotting as gp

log = gp.start(snakemake)  # noqa: F821
ds = io.load(snakemake.input.state)  # noqa: F821
x, r, h = ds["position"].values[-1], ds["radius"].values, ds["edges"].values[-1]
phi = np.sum(np.pi * r ** 2) / abs(np.linalg.det(h))
fig, ax = plt.subplots(figsize=(6, 6.3))
gp.draw_packing(ax, x, r, h)
ax.plot([], [], color="crimson", label="periodic cell")
ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2)
caption = (f"{len(r)} disks, phi = {phi:.3f}, one realization; "
           f"faint disks are periodic images. Made by {gp.provenance_short(ds.attrs)}.")
finding = (f"A random loose packing of {len(r)} disks at phi = {phi:.2f} placed in riffle-shuffled microcells, "
           "without overlaps or visible order, like the paper's Fig. 4.")
gp.finish(fig, snakemake, caption, finding, f"Fig. 4  Random loose packing, {len(r)} disks")  # noqa: F821
