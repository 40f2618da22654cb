"""Fig. 13: stress ratio (sigma1 - sigma3)/p vs shear strain for mu = 0, 0.3, 0.5, mono and poly."""
import _figure  # noqa: F401

from granular_analysis import plotting as gp


def finding(ds):
    out = []
    for d in ds["dispersity"].values:
        txt, vals = gp.trend_text(ds, "stress_ratio", "mu", {"dispersity": d})
        out.append(f"{d}: late-strain stress ratio {txt} ({'rises' if gp.monotone(vals) else 'not monotonic'} with mu)")
    return "; ".join(out) + ". Paper: strength increases with mu; polydispersity has a noticeable effect."


gp.mechanics_figure(snakemake, 13, "stress_ratio", ["dispersity", "mu"],  # noqa: F821
                    "Effect of friction on strength, simple shear", finding)
