"""Fig. 19: stress ratio vs axial strain for the study's phi0 (paper: 0.52, 0.56, 0.60), triaxial."""
import _figure  # noqa: F401
import numpy as np

from granular_analysis import plotting as gp


def finding(ds):
    out = []
    for p in ds["phi0"].values:
        m = ds["stress_ratio_mean"].sel(phi0=p).values
        k = int(np.nanargmax(m))
        late = gp.final_value(ds, "stress_ratio", {"phi0": p})
        out.append(f"phi0 {gp.fmt_value(p)}: peak {m[k]:.2f} at {float(ds['strain'][k]):.3f}, late {late:.2f}")
    return "; ".join(out) + ". Paper: loose strengthen monotonically, dense peak then soften."


gp.mechanics_figure(snakemake, 19, "stress_ratio", ["phi0"],  # noqa: F821
                    "Effect of initial density on strength, triaxial", finding)
