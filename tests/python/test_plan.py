"""The run table built from each profile's config (no Snakemake needed)."""
import copy
import os

import pytest
import yaml

import plan as planlib

PROFILES = ("quick", "test", "paper", "large")


def merged(repo, profile):
    def deep(a, b):
        for k, v in b.items():
            a[k] = deep(a.get(k, {}), v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v
        return a
    with open(os.path.join(repo, "config", "config.yaml")) as fh:
        base = yaml.safe_load(fh)
    with open(os.path.join(repo, "config", f"{profile}.yaml")) as fh:
        return deep(base, yaml.safe_load(fh) or {})


@pytest.mark.parametrize("profile", PROFILES)
def test_schema_and_plan(repo, profile):
    import jsonschema
    cfg = merged(repo, profile)
    with open(os.path.join(repo, "config", "schema.yaml")) as fh:
        jsonschema.validate(cfg, yaml.safe_load(fh))
    p = planlib.build(cfg)
    assert len(p.targets()) == 2 * len(planlib.FIGURES) + 1
    for study in planlib.MECHANICS_STUDIES:
        runs = p.study_cases(study)
        assert runs, study
        for r in runs:
            assert set(planlib.PRIMARY[study]) <= set(r.swept)
            assert len(r.seeds) == cfg["studies"][study]["realizations"]


def test_paper_ensembles(repo):
    p = planlib.build(merged(repo, "paper"))
    assert [len(p.rdf_sets[k].seeds) for k in ("fig06", "fig07", "fig08", "fig09")] == [100, 100, 30, 10]
    fr = p.study_cases("friction")
    assert len(fr) == 6 and all(len(r.seeds) == 5 and r.scene.n == 48 for r in fr)
    assert {r.swept["mu"] for r in fr} == {0.0, 0.3, 0.5}
    assert max(r.scene.n for r in p.study_cases("sample_size")) >= 2000


def test_profiles_write_apart(repo):
    """Each profile writes under <results_dir>/<profile>/ and names itself after its file, so no
    two profiles share an output path (PROFILE=test make figures leaves the quick results alone)."""
    roots = {}
    for profile in PROFILES:
        cfg = merged(repo, profile)
        assert cfg["profile"] == profile
        p = planlib.build(cfg)
        assert p.root == f"results/{profile}"
        assert all(t.startswith(p.root + "/") for t in p.targets())
        roots[profile] = p.root
    assert len(set(roots.values())) == len(PROFILES)
    cfg = merged(repo, "test")
    cfg["results_dir"] = "/tmp/x/"
    assert planlib.build(cfg).root == "/tmp/x/test"


def test_poly_counts_must_match_n(repo):
    cfg = copy.deepcopy(merged(repo, "quick"))
    cfg["studies"]["friction"]["n"] = 50
    with pytest.raises(ValueError, match="not n = 50"):
        planlib.build(cfg)


def test_case_names_unique_and_parsable(repo):
    p = planlib.build(merged(repo, "quick"))
    names = [c for (_, c) in p.runs]
    assert len(names) == len(set((s, c) for (s, c) in p.runs))
    assert all(" " not in n and "/" not in n for n in names)


@pytest.mark.parametrize("profile", PROFILES)
def test_figure_list_is_the_one_source(repo, profile):
    """Every FIGURES entry has its script and resolves to paths under results_dir; every script in
    analysis/figures is listed (workflow/rules/figures.smk makes the rules from this list)."""
    p = planlib.build(merged(repo, profile))
    figdir = os.path.join(repo, "analysis", "figures")
    scripts = {f[:-3] for f in os.listdir(figdir) if f.endswith(".py") and not f.startswith("_")}
    assert scripts == set(planlib.FIGURES)
    for fig in planlib.FIGURES:
        inputs = p.figure_inputs(fig)
        assert inputs and all(v.startswith(p.root + "/") for v in inputs.values()), (fig, inputs)
    assert p.figure_inputs("fig03_autocorrelation")["table"] == f"{p.root}/data/autocorrelation.csv"
    assert p.figure_inputs("fig05_dense_packing")["state"] == p.picture_dense()
    assert p.figure_inputs("figS3_active_contacts") == {"friction": p.data("friction"),
                                                        "density": p.data("density")}


def test_figure_source_unknown_kind_is_an_error(repo, monkeypatch):
    p = planlib.build(merged(repo, "quick"))
    monkeypatch.setitem(planlib.FIGURES, "fig_x", {"data": "nowhere:x"})
    with pytest.raises(ValueError, match="unknown source"):
        p.figure_inputs("fig_x")


def test_accuracy_presets_mirror_the_tool(repo):
    """plan.ACCURACY_PRESETS (snapshot spacing, runtime estimates, the aggregated tables) holds the
    same increments and tolerances as deform's presets in accuracy.hpp."""
    import re
    with open(os.path.join(repo, "tools/core/deform/include/granular/deform/accuracy.hpp")) as fh:
        text = fh.read()
    found = {name.lower(): (float(inc), float(tol), float(eta)) for name, inc, tol, eta in
             re.findall(r"case Accuracy::k(\w+):\s*return \{([0-9.e+-]+), ([0-9.e+-]+), ([0-9.e+-]+)\};", text)}
    assert found == planlib.ACCURACY_PRESETS


@pytest.mark.parametrize("profile", PROFILES)
def test_deform_runs_name_a_preset_and_frames_by_strain(repo, profile):
    p = planlib.build(merged(repo, profile))
    for study in planlib.MECHANICS_STUDIES:
        for r in p.study_cases(study):
            assert r.accuracy in planlib.ACCURACY_PRESETS
            assert 0 < r.snapshot_strain <= r.strain


@pytest.mark.parametrize("profile", PROFILES)
def test_moduli_studies(repo, profile):
    """Fig. S4's packings: every N x pressure x realization, one path each, the pressure readable back
    from it (compact --pressure takes the wildcard); Fig. S5's runs ask deform for --moduli."""
    cfg = merged(repo, profile)
    p = planlib.build(cfg)
    mp = cfg["studies"]["moduli_pressure"]
    want = len(planlib.as_list(mp["n"])) * len(planlib.as_list(mp["pressure"])) * mp["realizations"]
    paths = [p.moduli_packing(m.scene.key, m.pressure, m.seed) for m in p.moduli_packings]
    assert len(paths) == len(set(paths)) == want
    for m, path in zip(p.moduli_packings, paths):
        assert float(path.rsplit("/moduli_p", 1)[1].split("_s")[0]) == m.pressure
        assert m.scene.key in p.scenes
    assert all(r.moduli for r in p.study_cases("tangent_moduli"))
    assert not any(r.moduli for s in ("friction", "density") for r in p.study_cases(s))
