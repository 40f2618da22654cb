"""Fig. 17: dilatancy vs axial strain for the study's phi0 (paper: 0.52, 0.56, 0.60), triaxial."""
import _figure  # noqa: F401

from granular_analysis import plotting as gp


def finding(ds):
    txt, vals = gp.trend_text(ds, "volumetric_strain", "phi0")
    lo, hi = vals[0], vals[-1]
    return (f"Late eps_v by phi0: {txt}; the loosest {'contracts' if lo < 0 else 'dilates'}, the densest "
            f"{'dilates' if hi > 0 else 'contracts'}. Paper: loose packings contract, phi0 = 0.60 dilates from the start.")


gp.mechanics_figure(snakemake, 17, "volumetric_strain", ["phi0"],  # noqa: F821
                    "Effect of initial density on dilatancy, triaxial", finding)
