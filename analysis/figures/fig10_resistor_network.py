"""Fig. 10: a dense 2D packing drawn as its resistor network, line width by contact conductance."""
import _figure  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np

from granular_analysis import io, plotting as gp
from granular_analysis.theory import contact

log = gp.start(snakemake)  # noqa: F821
ds = io.load(snakemake.input.state)  # noqa: F821
x, r, h = ds["position"].values[-1], ds["radius"].values, ds["edges"].values[-1]
c = io.contacts_of_frame(ds, -1)
branch = io.branch_vectors(ds, -1)
source = None
for name in ("contact_resistance_ohm", "contact_resistance", "contact_conductance"):
    if name in c:
        v = c[name].values.astype(float)
        with np.errstate(divide="ignore"):
            g = v if name == "contact_conductance" else 1.0 / v
        source = f"conduct's per-contact {name.replace('contact_', '')}"
        break
if source is None:  # the conduct file carries no per-contact field: Hertz from the normal forces
    steel = snakemake.params.steel  # noqa: F821
    mat = contact.Material.from_config(steel)
    f_n = c["normal_force"].values * contact.force_scale(float(steel["confining_pressure_pa"]), mat.radius, 6e-5)
    g = 1.0 / contact.hertz_resistance(f_n, mat)
    source = "Hertz law (eqs. 15-16) from the contact forces, steel balls"
g = np.where(np.isfinite(g), g, 0.0)
width = 0.3 + 3.0 * g / g.max() if g.max() > 0 else np.full(g.shape, 0.5)
fig, ax = plt.subplots(figsize=(6, 6.3))
gp.draw_packing(ax, x, r, h, images=False, facecolor="0.92", edgecolor="0.7", lw=0.3)
gp.draw_bonds(ax, x, branch, c["contact_i"].values, width, color="black")
ax.plot(x[:, 0], x[:, 1], ".", color="tab:blue", ms=3, label="particle centre (node)")
ax.plot([], [], "k-", lw=2, label="contact resistor (width ~ conductance)")
ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2)
cond = (g > 0).sum()
caption = (f"{len(r)} disks at phi = {np.sum(np.pi * r ** 2) / abs(np.linalg.det(h)):.3f}, {len(g)} contacts "
           f"({cond} conducting); conductance from {source}; conductances span "
           f"{g[g > 0].min() / g.max():.2g}..1 of the largest. One realization. Made by {gp.provenance_short(ds.attrs)}.")
finding = ("The contact network as the random resistor network of Sec. VI: the widest resistors follow the "
           "heavily loaded force chains, since Hertz conductance grows as f^(1/3).")
gp.finish(fig, snakemake, caption, finding, "Fig. 10  Packing as a resistor network")  # noqa: F821
