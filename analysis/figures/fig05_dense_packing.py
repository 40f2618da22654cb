"""Fig. 5: the dense packing of the pictures study (132 disks), to scale, periodic cell; the caption
quotes its hexatic order (structure.hexatic), so that it says how crystalline the picture is."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np

from granular_analysis import io, plotting as gp, structure

log = gp.start(snakemake)  # noqa: F821
ds = io.load(snakemake.input.state)  # noqa: F821
x, r, h = ds["position"].values[-1], ds["radius"].values, ds["edges"].values[-1]
phi = np.sum(np.pi * r ** 2) / abs(np.linalg.det(h))
nc = int(ds["contact_offset"].values[-1] - ds["contact_offset"].values[-2]) if "contact_offset" in ds else 0
psi6 = structure.hexatic(x, h)
ordered = float(np.mean(np.abs(psi6) > structure.HEXATIC_ORDERED))
aligned = float(abs(psi6.mean()))
log.info("hexatic order: %.3f of the disks with |psi6| > %g, |<psi6>| = %.3f",
         ordered, structure.HEXATIC_ORDERED, aligned)
fig, ax = plt.subplots(figsize=(6, 6.3))
gp.draw_packing(ax, x, r, h)
ax.plot([], [], color="crimson", label="periodic cell")
ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2)
z = 2 * nc / len(r)
opts = gp.tool_options(ds.attrs)
mu = float(opts.get("mu") or 0.0)
p = opts.get("pressure")
p = f"{p:g}" if isinstance(p, (int, float)) else "?"
if opts.get("stop_at_jamming"):
    how = (f"compacted to the pressure p R/k_n = {p} with preparation friction mu_prep = {mu:g} "
           "(compact --stop-at-jamming): jammed at P")
    route = f"Compaction to P with mu_prep = {mu:g} jams the loose packing at phi = {phi:.3f} (paper: 0.80)"
else:
    how = (f"compacted {'frictionless' if mu == 0 else f'with mu = {mu:g}'} under isotropic pressure "
           f"{p} with cyclic shear to the target")
    route = f"Compaction with static jiggling brings the loose packing to phi = {phi:.3f} (paper: 0.80)"
if ordered >= 0.5:
    order = "most disks sit in hexagonal (crystalline) domains"
elif ordered >= 0.2:
    order = "hexagonal patches among disordered regions"
else:
    order = "a disordered packing without extended hexagonal order"
measure = (f"{100 * ordered:.0f} % of the disks with hexatic order |psi6| > {structure.HEXATIC_ORDERED:g} "
           f"over their Delaunay neighbours, |<psi6>| = {aligned:.2f} over all disks "
           "(a triangular lattice: 100 % and 1; uniformly random disks: under 10 %)")
caption = (f"{len(r)} disks {how}, phi = {phi:.3f}; {nc} contacts, Z = {z:.2f}; {measure}; one "
           f"realization. Made by {gp.provenance_short(ds.attrs)}.")
finding = (f"{route}: {order} ({100 * ordered:.0f} % of the disks with |psi6| > "
           f"{structure.HEXATIC_ORDERED:g}, |<psi6>| = {aligned:.2f}).")
gp.finish(fig, snakemake, caption, finding, f"Fig. 5  Dense packing, {len(r)} disks")  # noqa: F821
