"""Fig. 20: coordination number vs axial strain for the study's phi0 (paper: 0.52, 0.56, 0.60), triaxial."""
import _figure  # noqa: F401

from granular_analysis import plotting as gp


def finding(ds):
    txt, _ = gp.trend_text(ds, "coordination", "phi0", fmt="{:.2f}")
    z0 = ", ".join(f"{gp.fmt_value(p)}: {float(ds['coordination_mean'].sel(phi0=p).values[0]):.2f}" for p in ds["phi0"].values)
    return (f"Z at start {z0}; late {txt}. Paper: Z drops early then fluctuates, slightly increasing.")


gp.mechanics_figure(snakemake, 20, "coordination", ["phi0"],  # noqa: F821
                    "Effect of initial density on coordination number, triaxial", finding)
