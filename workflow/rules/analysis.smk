# Python steps: reference theory (cached under <root>/reference), ensemble aggregation into
# <root>/data/*.nc (<root> = PLAN.root, results/<profile>). Scripts read only what the `snakemake` object hands them and log to {log}.


rule percus_yevick:
    """PY g(r) of hard spheres (analytic c, numerical inverse) or hard disks (numerical OZ+PY)."""
    output:
        f"{R}/reference/py_d{{dim}}_eta{{eta}}.nc",
    log:
        PLAN.log("reference/py_d{dim}_eta{eta}"),
    wildcard_constraints:
        dim="[23]",
        eta="[0-9.]+",
    resources:
        runtime=10,
    script:
        "../scripts/percus_yevick.py"


rule monte_carlo:
    """Hard-disk Metropolis g(r) at the dense 2D packing fraction (Fig. 7 reference), seeded."""
    output:
        PLAN.mc_file("{seed}"),
    log:
        PLAN.log("reference/mc_s{seed}"),
    params:
        mc=config["monte_carlo"],
        rmax=config["studies"]["rdf"]["rmax"],
        bins=config["studies"]["rdf"]["bins"],
    resources:
        runtime=60,
    script:
        "../scripts/monte_carlo.py"


rule aggregate_rdf:
    """One rdf ensemble with its reference curve -> <root>/data/rdf_<set>.nc."""
    input:
        rdf=PLAN.rdf_file("{rdfset}"),
        reference=rdf_reference,
        packings=rdf_inputs,
    output:
        PLAN.data("rdf_{rdfset}"),
    log:
        PLAN.log("aggregate/rdf_{rdfset}"),
    params:
        set=lambda w: vars(PLAN.rdf_sets[w.rdfset]) | {"scene": PLAN.rdf_sets[w.rdfset].scene.key},
        profile=config["profile"],
    script:
        "../scripts/aggregate_rdf.py"


rule aggregate_mechanics:
    """Every case and realization of a mechanics study on a common strain grid -> <study>.nc."""
    input:
        lambda w: study_inputs(w.study, conduct=True),
    output:
        PLAN.data("{study}"),
    log:
        PLAN.log("aggregate/{study}"),
    params:
        cases=lambda w: study_table(w.study),
        profile=config["profile"],
        grid_points=101,
        steel=config["steel_balls"],
        crystal_q6=config["crystal_q6_threshold"],
    script:
        "../scripts/aggregate_mechanics.py"


rule aggregate_moduli_pressure:
    """Fig. S4 data: B, G, G/B and Z of the frictionless packings jammed at each pressure, per N,
    over the realizations -> <root>/data/moduli_pressure.nc."""
    input:
        moduli_packings(),
    output:
        PLAN.data("moduli_pressure"),
    log:
        PLAN.log("aggregate/moduli_pressure"),
    params:
        packings=moduli_packing_table(),
        profile=config["profile"],
    script:
        "../scripts/aggregate_moduli_pressure.py"


rule contact_resistance:
    """Fig. 11 data: Hertz resistance vs load for the steel balls (+ a measured table if given)."""
    input:
        table=lambda w: [config["measured"]["load_resistance"]] if config["measured"]["load_resistance"] else [],
    output:
        PLAN.data("contact_resistance"),
    log:
        PLAN.log("aggregate/contact_resistance"),
    params:
        steel=config["steel_balls"],
    script:
        "../scripts/contact_resistance.py"


rule figures_readme:
    """<root>/figures/README.md: one sentence per figure, from the figures' caption files."""
    input:
        [f"{R}/figures/{fig}.caption.md" for fig in planlib.FIGURES],
    output:
        f"{R}/figures/README.md",
    log:
        PLAN.log("figures/README"),
    params:
        profile=config["profile"],
        figures=list(planlib.FIGURES),
    script:
        "../scripts/figures_readme.py"
