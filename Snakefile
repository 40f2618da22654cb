# Every figure of the paper and five beyond it (docs/workflow.md, "Figure index"), from scratch, by chaining the tools.
#
#   /usr/bin/snakemake --cores all                                  # default = quick profile
#   /usr/bin/snakemake --cores all --configfile config/paper.yaml   # paper's N and ensembles
#   /usr/bin/snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml
#
# The config is validated against config/schema.yaml; workflow/lib/plan.py turns it into the run
# table (scenes, packings, runs, rdf sets) that drives wildcards and targets. One rule per tool
# call with explicit flags (the tools never read the config), a log for every rule.
# Snakemake 7.21 (Debian): no conda directives, no 8.x features.
import os
import sys

from snakemake.utils import min_version, validate

min_version("7.21")

configfile: "config/config.yaml"

validate(config, "config/schema.yaml")

sys.path.insert(0, os.path.join(workflow.basedir, "workflow", "lib"))
sys.path.insert(0, os.path.join(workflow.basedir, "analysis"))
import plan as planlib  # noqa: E402

PLAN = planlib.build(config)
R = PLAN.root
BIN = os.path.abspath(os.environ.get("GRANULAR_BIN", config["bin_dir"]))


wildcard_constraints:
    seed=r"[0-9]{1,9}",
    scene=r"d[23]_n[0-9]{1,9}_[A-Za-z0-9]{1,32}_phi[0-9.]{1,12}",
    phi0=r"[0-9.]{1,12}",
    prep_mu=r"[0-9.]{1,12}",
    study="|".join(planlib.MECHANICS_STUDIES),
    case=r"[A-Za-z0-9._]{1,200}",
    rdfset=r"[A-Za-z0-9_]{1,64}",


include: "workflow/rules/common.smk"
include: "workflow/rules/tools.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/render.smk"


rule all:
    input:
        PLAN.targets(),
        render_targets(),
    default_target: True
