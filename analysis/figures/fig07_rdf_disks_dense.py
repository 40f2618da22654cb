"""Fig. 7: g(r) of the dense disks ensemble against its reference (docs/workflow.md, "Reference theory")."""
import _figure  # noqa: F401

from granular_analysis import plotting as gp

gp.rdf_figure(snakemake, 7, "Dense disks", "the paper compared with an (unavailable) M-C curve, we with our own hard-disk MC.")  # noqa: F821
