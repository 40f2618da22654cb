# One rule per figure; each runs one thin script of analysis/figures/ that writes PNG, PDF and a
# caption file (the caption names the scene and the ensemble size; README.md collects them).

FIGDIR = "../../analysis/figures"


def fig_out(name):
    return {
        "png": f"{R}/figures/{name}.png",
        "pdf": f"{R}/figures/{name}.pdf",
        "caption": f"{R}/figures/{name}.caption.md",
    }


COMMON = {"profile": config["profile"], "steel": config["steel_balls"], "measured": config["measured"]}


rule fig03_autocorrelation:
    input:
        table=f"{R}/data/autocorrelation.csv",
        speed=f"{R}/data/shuffle_speed.csv",
    output:
        **fig_out("fig03_autocorrelation"),
    log:
        PLAN.log("figures/fig03_autocorrelation"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig03_autocorrelation.py"


rule fig04_loose_packing:
    input:
        state=PLAN.picture_loose(),
    output:
        **fig_out("fig04_loose_packing"),
    log:
        PLAN.log("figures/fig04_loose_packing"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig04_loose_packing.py"


rule fig05_dense_packing:
    input:
        state=PLAN.picture_dense(),
    output:
        **fig_out("fig05_dense_packing"),
    log:
        PLAN.log("figures/fig05_dense_packing"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig05_dense_packing.py"


rule fig06_rdf_disks_loose:
    input:
        data=PLAN.data("rdf_fig06"),
    output:
        **fig_out("fig06_rdf_disks_loose"),
    log:
        PLAN.log("figures/fig06_rdf_disks_loose"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig06_rdf_disks_loose.py"


rule fig07_rdf_disks_dense:
    input:
        data=PLAN.data("rdf_fig07"),
    output:
        **fig_out("fig07_rdf_disks_dense"),
    log:
        PLAN.log("figures/fig07_rdf_disks_dense"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig07_rdf_disks_dense.py"


rule fig08_rdf_spheres_loose:
    input:
        data=PLAN.data("rdf_fig08"),
    output:
        **fig_out("fig08_rdf_spheres_loose"),
    log:
        PLAN.log("figures/fig08_rdf_spheres_loose"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig08_rdf_spheres_loose.py"


rule fig09_rdf_spheres_dense:
    input:
        data=PLAN.data("rdf_fig09"),
    output:
        **fig_out("fig09_rdf_spheres_dense"),
    log:
        PLAN.log("figures/fig09_rdf_spheres_dense"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig09_rdf_spheres_dense.py"


rule fig10_resistor_network:
    input:
        state=PLAN.picture_network(),
    output:
        **fig_out("fig10_resistor_network"),
    log:
        PLAN.log("figures/fig10_resistor_network"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig10_resistor_network.py"


rule fig11_contact_resistance:
    input:
        data=PLAN.data("contact_resistance"),
    output:
        **fig_out("fig11_contact_resistance"),
    log:
        PLAN.log("figures/fig11_contact_resistance"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig11_contact_resistance.py"


def mechanics_figure(name, study):
    """Declare a figure rule reading one study's NetCDF (rules in a loop need `name:`)."""

    rule:
        name:
            name
        input:
            data=PLAN.data(study),
        output:
            **fig_out(name),
        log:
            PLAN.log(f"figures/{name}"),
        params:
            **COMMON,
        script:
            f"{FIGDIR}/{name}.py"


for _name, _study in [
    ("fig12_dilatancy_friction", "friction"),
    ("fig13_stress_ratio_friction", "friction"),
    ("fig14_coordination_friction", "friction"),
    ("fig15_dilatancy_nonlinearity", "nonlinearity"),
    ("fig16_stress_ratio_nonlinearity", "nonlinearity"),
    ("fig17_dilatancy_density", "density"),
    ("fig18_solid_fraction_density", "density"),
    ("fig19_stress_ratio_density", "density"),
    ("fig20_coordination_density", "density"),
    ("fig21_conductivity_density", "density"),
    ("fig22_exact_vs_meanfield", "density"),
    ("fig23_strength_physical", "density"),
    ("fig24_conductivity_physical", "density"),
    ("figS1_sample_size", "sample_size"),
    ("figS2_conductivity_anisotropy", "density"),
]:
    mechanics_figure(_name, _study)


rule figS3_active_contacts:
    input:
        friction=PLAN.data("friction"),
        density=PLAN.data("density"),
    output:
        **fig_out("figS3_active_contacts"),
    log:
        PLAN.log("figures/figS3_active_contacts"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/figS3_active_contacts.py"
