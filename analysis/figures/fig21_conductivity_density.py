"""Fig. 21: axial conductivity K_zz (exact) vs axial strain for the study's phi0 (paper: 0.52, 0.56, 0.60)."""
import _figure  # noqa: F401
import numpy as np

from granular_analysis import plotting as gp


def finding(ds):
    out = []
    for p in ds["phi0"].values:
        m = ds["K_zz_exact_mean"].sel(phi0=p).values
        if not np.any(np.isfinite(m)):
            out.append(f"phi0 {gp.fmt_value(p)}: no data")
            continue
        k = int(np.nanargmax(m))
        out.append(f"phi0 {gp.fmt_value(p)}: K_zz {m[0]:.3g} -> peak {m[k]:.3g} S/m at {float(ds['strain_k'][k]):.3f}")
    return "; ".join(out) + ". Paper: dense peaks within ~2% strain then decreases; loose increases steadily."


def extra(ax, ds):
    ax.set_xlabel(r"axial strain $\varepsilon_{zz}$")


gp.mechanics_figure(snakemake, 21, "K_zz_exact", ["phi0"], "Axial conductivity vs strain and initial density",  # noqa: F821
                    finding, ylabel=r"axial conductivity $K_{zz}$ (S/m), exact", xdim="strain_k", extra=extra)
