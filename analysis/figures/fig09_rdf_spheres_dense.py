"""Fig. 9: g(r) of the compacted spheres ensemble against its reference (docs/workflow.md, "Reference theory")."""
import _figure  # noqa: F401

from granular_analysis import plotting as gp

gp.rdf_figure(snakemake, 9, "Compacted spheres", "the paper saw a weak split second peak, which an ensemble this size may or may not resolve.")  # noqa: F821
