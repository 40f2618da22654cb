"""Fig. 18: solid fraction vs axial strain for the study's phi0 (paper: 0.52, 0.56, 0.60), triaxial."""
import _figure  # noqa: F401
import numpy as np

from granular_analysis import plotting as gp


def finding(ds):
    first = [float(ds["solid_fraction_mean"].sel(phi0=p).values[0]) for p in ds["phi0"].values]
    txt, vals = gp.trend_text(ds, "solid_fraction", "phi0", fmt="{:.3f}")
    return (f"Solid fraction spread {np.ptp(first):.3f} at start, {np.ptp(vals):.3f} late ({txt}). "
            "Paper: the densities approach a common critical-state value.")


gp.mechanics_figure(snakemake, 18, "solid_fraction", ["phi0"],  # noqa: F821
                    "Effect of initial density on solid fraction, triaxial", finding)
