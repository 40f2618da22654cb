"""Fig. 12: dilatancy eps_v = ln V/V0 vs shear strain for mu = 0, 0.3, 0.5, mono and polydisperse."""
import _figure  # noqa: F401

from granular_analysis import plotting as gp


def finding(ds):
    out = []
    for d in ds["dispersity"].values:
        txt, vals = gp.trend_text(ds, "volumetric_strain", "mu", {"dispersity": d})
        out.append(f"{d}: eps_v at the largest strain {txt} ({'rises' if gp.monotone(vals) else 'does NOT rise monotonically'} with mu)")
    return ("; ".join(out) + ". Paper: dilatancy increases with friction from the start of shear, "
            "contrary to Reynolds' hypothesis.")


gp.mechanics_figure(snakemake, 12, "volumetric_strain", ["dispersity", "mu"],  # noqa: F821
                    "Effect of friction on dilatancy, simple shear", finding)
