"""Fig. 6: g(r) of the loose disks ensemble against its reference (docs/workflow.md, "Reference theory")."""
import _figure  # noqa: F401

from granular_analysis import plotting as gp

gp.rdf_figure(snakemake, 6, "Loose disks", "the paper found PY a fair description of the loose 2D packing.")  # noqa: F821
