"""Fig. 14: coordination number Z vs shear strain for mu = 0, 0.3, 0.5 (all contacts counted)."""
import _figure  # noqa: F401
import numpy as np

from granular_analysis import plotting as gp


def finding(ds):
    out = []
    for d in ds["dispersity"].values:
        z0 = [float(ds["coordination_mean"].sel(dispersity=d, mu=m).values[0]) for m in ds["mu"].values]
        txt, vals = gp.trend_text(ds, "coordination", "mu", {"dispersity": d}, fmt="{:.2f}")
        out.append(f"{d}: Z from {np.mean(z0):.2f} at start to {txt} late "
                   f"({'falls' if gp.monotone(vals, False) else 'not monotonic'} with mu)")
    zc = 1.5
    zmin = float(np.nanmin(ds["coordination_mean"].values))
    return ("; ".join(out) + f"; Z stays above Z_c = d/(d-1) = {zc}: {zmin > zc}. Paper: Z drops within ~1% strain, "
            "then fluctuates; higher mu gives lower Z.")


def extra(ax, ds):
    # in the legend, not as text: loc="best" ignores text and once put the legend on top of it
    ax.axhline(1.5, color="0.4", ls=":", lw=1, label=r"geometric percolation $Z_c = d/(d-1)$")


gp.mechanics_figure(snakemake, 14, "coordination", ["dispersity", "mu"],  # noqa: F821
                    "Effect of friction on coordination number, simple shear", finding, extra=extra)
