# One rule per tool call. Flags come from the run table (PLAN), never from the tools reading the
# config. Every tool writes its output atomically and refuses to overwrite; Snakemake removes stale
# outputs before a job, so no --force is needed.

if config["realizations_by"] == "shuffle":

    rule pack_base:
        """The scene's first loose packing; every realization is a re-shuffle of it (Sec. IV)."""
        output:
            PLAN.base("{scene}"),
        log:
            PLAN.log("pack/{scene}_base"),
        params:
            bin=BIN,
            flags=lambda w: pack_flags(scene_of(w)),
            seed=config["pack_seed"],
            log_level=config["log_level"],
        resources:
            runtime=5,
        shell:
            "{params.bin}/pack {params.flags} --seed {params.seed} --log-level {params.log_level}"
            " --out {output} > {log} 2>&1"

    rule shuffle_realization:
        """Realization s: the base packing's microcells re-shuffled with seed s (same cell, sizes, phi)."""
        input:
            PLAN.base("{scene}"),
        output:
            PLAN.loose("{scene}", "{seed}"),
        log:
            PLAN.log("shuffle/{scene}_s{seed}"),
        params:
            bin=BIN,
            log_level=config["log_level"],
        resources:
            runtime=5,
        shell:
            "{params.bin}/shuffle {input} --seed {wildcards.seed} --log-level {params.log_level}"
            " --out {output} > {log} 2>&1"

else:

    rule pack_realization:
        """Realization s: an independent pack with seed s."""
        output:
            PLAN.loose("{scene}", "{seed}"),
        log:
            PLAN.log("pack/{scene}_s{seed}"),
        params:
            bin=BIN,
            flags=lambda w: pack_flags(scene_of(w)),
            log_level=config["log_level"],
        resources:
            runtime=5,
        shell:
            "{params.bin}/pack {params.flags} --seed {wildcards.seed} --log-level {params.log_level}"
            " --out {output} > {log} 2>&1"


rule autocorrelation:
    """Fig. 3: eq. 4 autocorrelation vs number of riffle shuffles, and the speed table."""
    output:
        table=PLAN.table("autocorrelation"),
        speed=PLAN.table("shuffle_speed"),
    log:
        PLAN.log("shuffle/autocorrelation"),
    params:
        bin=BIN,
        a=config["studies"]["autocorrelation"],
        log_level=config["log_level"],
    resources:
        runtime=10,
    shell:
        "{params.bin}/shuffle --autocorrelation --length {params.a[length]}"
        " --max-shuffles {params.a[max_shuffles]} --trials {params.a[trials]} --seed {params.a[seed]}"
        " --log-level {params.log_level} --speed-out {output.speed} --out {output.table} > {log} 2>&1"


rule compact:
    """Frictionless compaction under isotropic pressure with cyclic shear to solid fraction phi0 (Sec. V).
    Only for phi0 at or above frictionless jamming: below it the state written is not jammed at P."""
    input:
        PLAN.loose("{scene}", "{seed}"),
    output:
        PLAN.dense("{scene}", "{phi0}", "{seed}"),
    log:
        PLAN.log("compact/{scene}_phi{phi0}_s{seed}"),
    params:
        bin=BIN,
        pressure=lambda w: config["pressure"][str(scene_of(w).dim)],
        extra=option_flags(config["compact"]["extra"]),
        log_level=config["log_level"],
    threads: config["tool_threads"]
    resources:
        runtime=lambda w: 10 + scene_of(w).n // 20,
    shell:
        "{params.bin}/compact {input} --phi {wildcards.phi0} --pressure {params.pressure} --mu 0"
        " {params.extra} --threads {threads} --log-level {params.log_level} --out {output} > {log} 2>&1"


rule compact_jammed:
    """A state jammed at the confining pressure, compacted with preparation friction prep_mu
    (compact without --phi): the loose states of a nominal phi0 below frictionless jamming (the
    study's prep_mu map; the measured phi0 is what the figures report)."""
    input:
        PLAN.loose("{scene}", "{seed}"),
    output:
        PLAN.jammed("{scene}", "{prep_mu}", "{seed}"),
    log:
        PLAN.log("compact/{scene}_jammed_mu{prep_mu}_s{seed}"),
    params:
        bin=BIN,
        pressure=lambda w: config["pressure"][str(scene_of(w).dim)],
        log_level=config["log_level"],
    threads: config["tool_threads"]
    resources:
        runtime=lambda w: 10 + scene_of(w).n // 5,
    shell:
        "{params.bin}/compact {input} --pressure {params.pressure}"
        " --mu {wildcards.prep_mu} --threads {threads} --log-level {params.log_level} --out {output} > {log} 2>&1"


rule compact_moduli:
    """Frictionless jamming at the pressure P of the moduli study (compact without --phi) and the
    elastic moduli of the jammed state (--moduli): one packing of Fig. S4."""
    input:
        PLAN.loose("{scene}", "{seed}"),
    output:
        PLAN.moduli_packing("{scene}", "{pressure}", "{seed}"),
    log:
        PLAN.log("compact/{scene}_moduli_p{pressure}_s{seed}"),
    wildcard_constraints:
        pressure=r"[0-9][0-9.e+-]{0,15}",
    params:
        bin=BIN,
        log_level=config["log_level"],
    threads: config["tool_threads"]
    resources:
        runtime=lambda w: 10 + scene_of(w).n // 5,
    shell:
        "{params.bin}/compact {input} --pressure {wildcards.pressure} --mu 0 --moduli"
        " --threads {threads} --log-level {params.log_level} --out {output} > {log} 2>&1"


rule deform:
    """Quasi-static deformation of a dense packing (simple shear or triaxial), one realization."""
    input:
        dense_input_of_run,
    output:
        PLAN.run_file("{study}", "{case}", "{seed}"),
    log:
        PLAN.log("deform/{study}/{case}_s{seed}"),
    params:
        bin=BIN,
        flags=lambda w: deform_flags(run_of(w)),
        log_level=config["log_level"],
    threads: config["tool_threads"]
    resources:
        runtime=deform_runtime,
    shell:
        # exit 1 = the run stopped early (no progress in 3 increments, an engine limitation): deform
        # still writes a complete file (status "failed: ...") whose rows are the strain reached;
        # keep it, the figures say where each realization ended. Any other failure fails the job.
        "rc=0; {params.bin}/deform {input} {params.flags} --threads {threads} --log-level {params.log_level}"
        " --out {output} > {log} 2>&1 || rc=$?;"
        " if [ $rc -eq 1 ] && [ -s {output} ]; then echo 'workflow: deform exit 1 (stopped early), run file kept' >> {log};"
        " elif [ $rc -ne 0 ]; then exit $rc; fi"


rule conduct_run:
    """Effective conductivity (exact and mean-field) at every snapshot of a deform run (Sec. VI, VIII)."""
    input:
        PLAN.run_file("{study}", "{case}", "{seed}"),
    output:
        PLAN.cond_file("{study}", "{case}", "{seed}"),
    log:
        PLAN.log("conduct/{study}/{case}_s{seed}"),
    params:
        bin=BIN,
        law=lambda w: conduct_law_flag(run_of(w).conduct_law),
        material=steel_flags(),
        log_level=config["log_level"],
    resources:
        runtime=10,
    shell:
        "{params.bin}/conduct {input} {params.law} {params.material}"
        " --log-level {params.log_level} --out {output} > {log} 2>&1"


rule conduct_packing:
    """Fig. 10: the dense 2D picture packing as a resistor network (Hertz law, steel balls)."""
    input:
        f"{R}/packings/{{scene}}/{{packing}}.h5",
    output:
        f"{R}/packings/{{scene}}/{{packing}}.cond.h5",
    log:
        PLAN.log("conduct/{scene}_{packing}"),
    wildcard_constraints:
        packing=r"(dense[0-9.]{1,12}|jammed_mu[0-9.]{1,12})_s[0-9]{1,9}",
    params:
        bin=BIN,
        material=steel_flags(),
        log_level=config["log_level"],
    resources:
        runtime=5,
    shell:
        "{params.bin}/conduct {input} --law hertz {params.material}"
        " --log-level {params.log_level} --out {output} > {log} 2>&1"


rule rdf:
    """g(r) over an ensemble of packings (Figs. 6-9)."""
    input:
        rdf_inputs,
    output:
        PLAN.rdf_file("{rdfset}"),
    log:
        PLAN.log("rdf/{rdfset}"),
    params:
        bin=BIN,
        rmax=lambda w: PLAN.rdf_sets[w.rdfset].rmax,
        bins=lambda w: PLAN.rdf_sets[w.rdfset].bins,
        log_level=config["log_level"],
    resources:
        runtime=5,
    shell:
        "{params.bin}/rdf {input} --rmax {params.rmax} --bins {params.bins} --threads 1"
        " --log-level {params.log_level} --out {output} > {log} 2>&1"
