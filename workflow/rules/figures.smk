# One rule per figure; each runs one thin script of analysis/figures/ that writes PNG, PDF and a
# caption file (the caption names the scene and the ensemble size; README.md collects them).

# Figure scripts live in analysis/figures (paths relative to this file).
FIGDIR = "../../analysis/figures"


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


rule fig12_dilatancy_friction:
    input:
        data=PLAN.data("friction"),
    output:
        **fig_out("fig12_dilatancy_friction"),
    log:
        PLAN.log("figures/fig12_dilatancy_friction"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig12_dilatancy_friction.py"


rule fig13_stress_ratio_friction:
    input:
        data=PLAN.data("friction"),
    output:
        **fig_out("fig13_stress_ratio_friction"),
    log:
        PLAN.log("figures/fig13_stress_ratio_friction"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig13_stress_ratio_friction.py"


rule fig14_coordination_friction:
    input:
        data=PLAN.data("friction"),
    output:
        **fig_out("fig14_coordination_friction"),
    log:
        PLAN.log("figures/fig14_coordination_friction"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig14_coordination_friction.py"


rule fig15_dilatancy_nonlinearity:
    input:
        data=PLAN.data("nonlinearity"),
    output:
        **fig_out("fig15_dilatancy_nonlinearity"),
    log:
        PLAN.log("figures/fig15_dilatancy_nonlinearity"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig15_dilatancy_nonlinearity.py"


rule fig16_stress_ratio_nonlinearity:
    input:
        data=PLAN.data("nonlinearity"),
    output:
        **fig_out("fig16_stress_ratio_nonlinearity"),
    log:
        PLAN.log("figures/fig16_stress_ratio_nonlinearity"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig16_stress_ratio_nonlinearity.py"


rule fig17_dilatancy_density:
    input:
        data=PLAN.data("density"),
    output:
        **fig_out("fig17_dilatancy_density"),
    log:
        PLAN.log("figures/fig17_dilatancy_density"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig17_dilatancy_density.py"


rule fig18_solid_fraction_density:
    input:
        data=PLAN.data("density"),
    output:
        **fig_out("fig18_solid_fraction_density"),
    log:
        PLAN.log("figures/fig18_solid_fraction_density"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig18_solid_fraction_density.py"


rule fig19_stress_ratio_density:
    input:
        data=PLAN.data("density"),
    output:
        **fig_out("fig19_stress_ratio_density"),
    log:
        PLAN.log("figures/fig19_stress_ratio_density"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig19_stress_ratio_density.py"


rule fig20_coordination_density:
    input:
        data=PLAN.data("density"),
    output:
        **fig_out("fig20_coordination_density"),
    log:
        PLAN.log("figures/fig20_coordination_density"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig20_coordination_density.py"


rule fig21_conductivity_density:
    input:
        data=PLAN.data("density"),
    output:
        **fig_out("fig21_conductivity_density"),
    log:
        PLAN.log("figures/fig21_conductivity_density"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig21_conductivity_density.py"


rule fig22_exact_vs_meanfield:
    input:
        data=PLAN.data("density"),
    output:
        **fig_out("fig22_exact_vs_meanfield"),
    log:
        PLAN.log("figures/fig22_exact_vs_meanfield"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig22_exact_vs_meanfield.py"


rule fig23_strength_physical:
    input:
        data=PLAN.data("density"),
    output:
        **fig_out("fig23_strength_physical"),
    log:
        PLAN.log("figures/fig23_strength_physical"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig23_strength_physical.py"


rule fig24_conductivity_physical:
    input:
        data=PLAN.data("density"),
    output:
        **fig_out("fig24_conductivity_physical"),
    log:
        PLAN.log("figures/fig24_conductivity_physical"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/fig24_conductivity_physical.py"


rule figS1_sample_size:
    input:
        data=PLAN.data("sample_size"),
    output:
        **fig_out("figS1_sample_size"),
    log:
        PLAN.log("figures/figS1_sample_size"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/figS1_sample_size.py"


rule figS2_conductivity_anisotropy:
    input:
        data=PLAN.data("density"),
    output:
        **fig_out("figS2_conductivity_anisotropy"),
    log:
        PLAN.log("figures/figS2_conductivity_anisotropy"),
    params:
        **COMMON,
    script:
        f"{FIGDIR}/figS2_conductivity_anisotropy.py"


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
