# Helpers shared by the rules: table look-ups from wildcards and flag builders.
import json


def scene_of(wildcards):
    try:
        return PLAN.scenes[wildcards.scene]
    except KeyError:
        raise ValueError(f"unknown scene {wildcards.scene!r}; known: {sorted(PLAN.scenes)}")


def run_of(wildcards):
    try:
        return PLAN.runs[(wildcards.study, wildcards.case)]
    except KeyError:
        raise ValueError(f"unknown run {wildcards.study}/{wildcards.case}")


def radii_flag(scene):
    return f"--radii {scene.radii}" if scene.radii else ""


def pack_flags(scene):
    return f"--dim {scene.dim} --n {scene.n} --phi {scene.phi_loose} {radii_flag(scene)}".strip()


def option_flags(extra):
    """{key: value} -> '--key value' (value None: flag alone)."""
    return " ".join(f"--{k}" if v is None else f"--{k} {v}" for k, v in (extra or {}).items())


def deform_flags(run):
    f = [f"--mode {run.mode}", f"--strain {run.strain}", f"--mu {run.mu}",
         f"--pressure {run.pressure}", f"--accuracy {run.accuracy}",
         f"--snapshot-strain {run.snapshot_strain}"]
    if run.increment is not None:
        f.append(f"--increment {run.increment}")
    if run.tolerance is not None:
        f.append(f"--tolerance {run.tolerance}")
    if run.lam:
        f.append(f"--lambda {run.lam}")
    if run.solver:
        f.append(f"--solver {run.solver}")
    if run.moduli:
        f.append("--moduli")
    return " ".join(f)


def dense_input_of_run(wildcards):
    return PLAN.start_of_run(run_of(wildcards), wildcards.seed)


def rdf_inputs(wildcards):
    s = PLAN.rdf_sets[wildcards.rdfset]
    if s.compacted:
        return [PLAN.dense(s.scene.key, s.phi, seed) for seed in s.seeds]
    return [PLAN.loose(s.scene.key, seed) for seed in s.seeds]


def study_inputs(study, conduct=False):
    """Run files (and conductivity files) of every case and realization of a study."""
    out = []
    for run in PLAN.study_cases(study):
        for seed in run.seeds:
            out.append(PLAN.run_file(study, run.case, seed))
            if conduct and run.conduct_law:
                out.append(PLAN.cond_file(study, run.case, seed))
    return out


def study_table(study):
    """JSON-able description of a study's cases for the aggregation script."""
    cases = []
    for run in PLAN.study_cases(study):
        cases.append({
            "case": run.case, "swept": run.swept, "seeds": run.seeds,
            "runs": [PLAN.run_file(study, run.case, s) for s in run.seeds],
            "starts": [PLAN.start_of_run(run, s) for s in run.seeds],
            "conductivity": [PLAN.cond_file(study, run.case, s) for s in run.seeds] if run.conduct_law else [],
            "moduli": run.moduli,
            "parameters": {"dim": run.scene.dim, "n": run.scene.n, "dispersity": run.scene.dispersity,
                           "radii": run.scene.radii, "phi0": run.phi0, "mode": run.mode,
                           "strain": run.strain, "mu": run.mu, "lambda": run.lam,
                           "pressure": run.pressure,
                           # (a setting given by hand is no preset's: the caption names the values alone)
                           "accuracy": run.accuracy if run.increment is None and run.tolerance is None else None,
                           "increment": planlib.increment_of(run), "tolerance": planlib.tolerance_of(run),
                           "increment_tolerance": planlib.increment_tolerance_of(run),
                           "conduct_law": run.conduct_law or "",
                           "prep_mu": run.prep_mu, "moduli": run.moduli},
        })
    return cases


def deform_runtime(wildcards):
    return planlib.deform_runtime_minutes(config, run_of(wildcards))


def conduct_law_flag(law):
    if law == "table":
        table = config["measured"]["load_resistance"]
        if not table:
            raise ValueError("conduct law 'table' needs measured.load_resistance in the config")
        return f"--law table:{table}"
    return f"--law {law}"


def steel_flags():
    s = config["steel_balls"]
    return (f"--radius-m {0.5 * float(s['diameter_m'])} --youngs-modulus {float(s['youngs_modulus_mpa']) * 1e6}"
            f" --poisson {s['poisson']} --particle-conductivity {s['conductivity_s_per_m']}"
            f" --pressure-pa {s['confining_pressure_pa']}")


def rdf_reference(wildcards):
    s = PLAN.rdf_sets[wildcards.rdfset]
    if s.reference == "percus_yevick":
        return [PLAN.py_file(s.scene.dim, s.phi)]
    return [PLAN.mc_file(seed) for seed in config["monte_carlo"]["seeds"]]


def fig_out(name):
    return {
        "png": f"{R}/figures/{name}.png",
        "pdf": f"{R}/figures/{name}.pdf",
        "caption": f"{R}/figures/{name}.caption.md",
    }


def fig_script(name):
    """A figure's script, analysis/figures/<name>.py, relative to workflow/rules/figures.smk."""
    return f"../../analysis/figures/{name}.py"


COMMON = {"profile": config["profile"], "steel": config["steel_balls"], "measured": config["measured"]}


def moduli_packings():
    """Every packing of the moduli-pressure study (Fig. S4), as paths."""
    return [PLAN.moduli_packing(m.scene.key, m.pressure, m.seed) for m in PLAN.moduli_packings]


def moduli_packing_table():
    """JSON-able description of the moduli-pressure packings for the aggregation script."""
    return [{"path": PLAN.moduli_packing(m.scene.key, m.pressure, m.seed), "n": m.scene.n, "dim": m.scene.dim,
             "pressure": m.pressure, "seed": m.seed} for m in PLAN.moduli_packings]
