"""Fig. 8: g(r) of the loose spheres ensemble against its reference (docs/workflow.md, "Reference theory")."""
import _figure  # noqa: F401

from granular_analysis import plotting as gp

gp.rdf_figure(snakemake, 8, "Loose spheres", "the paper found PY close to the loose 3D packing.")  # noqa: F821
