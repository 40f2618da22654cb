"""Fig. 15: dilatancy vs axial strain for contact nonlinearity lambda = 0, 1/3, 1/2, 1."""
import _figure  # noqa: F401
import numpy as np

from granular_analysis import plotting as gp


def finding(ds):
    early = ds["volumetric_strain_mean"].sel(strain=slice(0, 0.3 * float(ds["strain"].max())))
    spread_early = float(np.nanmax(early.max("lambda") - early.min("lambda")))
    txt, _ = gp.trend_text(ds, "volumetric_strain", "lambda")
    return (f"Spread between lambda values at small-intermediate strain <= {spread_early:.2g}; late eps_v {txt}. "
            "Paper: nonlinearity has little influence on dilatancy at small to intermediate strain.")


gp.mechanics_figure(snakemake, 15, "volumetric_strain", ["lambda"],  # noqa: F821
                    "Effect of contact nonlinearity on dilatancy, triaxial", finding)
