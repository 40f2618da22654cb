# One rule per figure, made from workflow/lib/plan.py's FIGURES: the rule and its script,
# analysis/figures/<id>.py, share the figure's id; the inputs are the entry's (Plan.figure_inputs).
# Each script writes PNG, PDF and a caption file (the caption names the scene and the ensemble
# size; README.md collects them). Adding a figure is one entry in FIGURES and its script.

for fig in planlib.FIGURES:

    rule:
        name:
            fig
        input:
            **PLAN.figure_inputs(fig),
        output:
            **fig_out(fig),
        log:
            PLAN.log(f"figures/{fig}"),
        params:
            **COMMON,
        # Snakemake evaluates `script:` twice: here, and again inside the rule's function when the
        # job runs, where `fig` is the loop's last value; there `rule` (the job's rule name, which
        # is the figure id) gives the right script.
        script:
            fig_script(locals().get("rule", fig))
