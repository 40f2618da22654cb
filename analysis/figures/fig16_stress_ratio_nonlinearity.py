"""Fig. 16: stress ratio vs axial strain for contact nonlinearity lambda = 0, 1/3, 1/2, 1."""
import _figure  # noqa: F401

from granular_analysis import plotting as gp


def finding(ds):
    txt, vals = gp.trend_text(ds, "stress_ratio", "lambda")
    rel = (vals[-1] - vals[0]) / abs(vals[0]) if vals[0] else float("nan")
    return (f"Late stress ratio {txt}; lambda = {gp.fmt_value(ds['lambda'].values[-1])} vs linear: {rel:+.0%}. "
            "Paper: strength increases somewhat with extreme nonlinearity, otherwise small effect: "
            "linear contacts suffice near the rigid limit.")


gp.mechanics_figure(snakemake, 16, "stress_ratio", ["lambda"],  # noqa: F821
                    "Effect of contact nonlinearity on strength, triaxial", finding)
