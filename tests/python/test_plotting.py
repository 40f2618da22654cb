"""The figure helpers that compute numbers for findings and captions (granular_analysis.plotting),
on synthetic study Datasets built with the real aggregation (ensemble.stack_runs/combine_cases)."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

from granular_analysis import ensemble, plotting as gp  # noqa: E402


def run(strain, value):
    return xr.Dataset({"strain": (("row",), np.asarray(strain, float)),
                       "stress_ratio": (("row",), np.asarray(value, float))})


def study(cases: dict, names=("mu",), grid=np.linspace(0, 0.05, 26)):
    """{key tuple: [run, ...]} -> a study Dataset with v_mean, v_n... like aggregate_mechanics."""
    stacked = {k: ensemble.stack_runs(runs, grid=grid) for k, runs in cases.items()}
    return ensemble.with_summary(ensemble.combine_cases(stacked, list(names)))


def test_final_value_leaves_out_points_after_a_realization_stopped():
    # realization 1 runs to 0.05 at 1.0; realization 2 stops at 0.03 at 1.0. The survivor alone
    # (n = 1) beyond 0.03 jumps to 3.0: the late value must come from the full ensemble (the
    # plotted curve), not from the survivor (the Fig. 15/16 findings quoted survivor-only means).
    s = np.linspace(0, 0.05, 26)
    full = run(s, np.where(s <= 0.03 + 1e-12, 1.0, 3.0))
    short = run(s[s <= 0.03 + 1e-12], np.ones((s <= 0.03 + 1e-12).sum()))
    ds = study({(0.3,): [full, short]})
    assert gp.final_value(ds, "stress_ratio", {"mu": 0.3}) == pytest.approx(1.0)
    mask = gp.full_ensemble(ds, "stress_ratio", {"mu": 0.3})
    assert mask[ds["strain"].values <= 0.03 + 1e-9].all() and not mask[ds["strain"].values > 0.031].any()


def test_final_value_complete_ensemble_is_the_late_mean():
    s = np.linspace(0, 0.05, 26)
    ds = study({(0.0,): [run(s, s * 10), run(s, s * 30)]})
    late = s >= 0.05 * 0.8 - 1e-12
    assert gp.final_value(ds, "stress_ratio", {"mu": 0.0}) == pytest.approx(np.mean(s[late] * 20))


@pytest.mark.parametrize("phis, want", [([0.58, 0.60, 0.62], 0.60), ([0.52, 0.56, 0.60], 0.60),
                                        ([0.55, 0.61], 0.61)])
def test_nominal_case_picks_the_papers_phi0_not_the_densest(phis, want):
    # Figs. 22-24 are "initial phi = 0.60"; they used phi0.max(), which became 0.62 when the
    # density study moved to 0.58/0.60/0.62
    ds = xr.Dataset(coords={"phi0": phis})
    assert gp.nominal_case(ds, "phi0", gp.PAPER_PHI0) == pytest.approx(want)


def phi_study(measured, prepared):
    """phi0_measured / phi_prepared over (mu, realization) as aggregate_mechanics writes them."""
    mu = [0.0, 0.3]
    return xr.Dataset({"phi0_measured": (("mu", "realization"), np.asarray(measured, float)),
                       "phi_prepared": (("mu", "realization"), np.asarray(prepared, float))},
                      coords={"mu": mu, "realization": [0, 1]})


def test_moved_phi0_names_the_runs_that_moved():
    ds = phi_study([[0.637, 0.6223], [0.612, 0.6234]], [[0.612, 0.6189], [0.612, 0.6234]])
    w = gp.moved_phi0(ds)
    assert "1 of 4 runs" in w and "mu 0 #1: 0.612 -> 0.637" in w
    assert "frictionless" not in w  # deform's consolidation runs with the run's friction
    assert gp.moved_phi0(phi_study([[0.62, 0.62], [0.6, 0.6]], [[0.615, 0.62], [0.6, 0.6]])) == ""


def test_case_styles_colour_by_mu_linestyle_by_dispersity():
    ds = xr.Dataset({"x_mean": (("dispersity", "mu"), np.zeros((2, 3)))},
                    coords={"dispersity": ["mono", "poly"], "mu": [0.0, 0.3, 0.5]})
    st = gp.case_styles(ds, ["dispersity", "mu"])
    labels = [lab for lab, _ in gp.case_iter(ds, ["dispersity", "mu"])]
    by = dict(zip(labels, (st[k] for k in range(len(labels)))))
    assert by["mono, $\\mu$ = 0.3"]["color"] == by["poly, $\\mu$ = 0.3"]["color"]
    assert by["mono, $\\mu$ = 0"]["color"] != by["mono, $\\mu$ = 0.3"]["color"]
    assert by["mono, $\\mu$ = 0"]["ls"] == "-" and by["poly, $\\mu$ = 0"]["ls"] == "--"
    assert gp.case_styles(ds.isel(dispersity=[0]), ["dispersity", "mu"]) == {}


def test_clip_contact_peak_only_when_it_dwarfs_the_reference():
    r = np.linspace(0, 2, 81)
    g = np.where(r > 1, 1.0, 0.0)
    g[41] = 25.0  # a delta at contact
    fig, ax = plt.subplots()
    ax.plot(r, g)
    cap = gp.clip_contact_peak(ax, r, g, np.full(r.shape, 7.3))
    assert cap == pytest.approx(1.15 * 7.3) and ax.get_ylim()[1] == pytest.approx(cap)
    fig2, ax2 = plt.subplots()
    assert gp.clip_contact_peak(ax2, r, g, np.full(r.shape, 15.0)) is None
    plt.close("all")


def crystal_study():
    """Two mu cases of 3 realizations as aggregate_mechanics writes them: mu 0 #3 crystallized
    (left out), mu 0.3 all crystallized (kept)."""
    dims = ("mu", "realization")
    ds = xr.Dataset({"q6_initial": (dims, [[0.10, 0.15, 0.49], [0.45, 0.46, 0.47]]),
                     "q6_prepared": (dims, [[0.10, 0.15, 0.18], [0.45, 0.46, 0.47]]),
                     "crystallized": (dims, np.array([[0, 0, 1], [1, 1, 1]], np.int8)),
                     "excluded": (dims, np.array([[0, 0, 1], [0, 0, 0]], np.int8)),
                     "phi0_measured": (dims, [[0.62, 0.63, 0.741], [0.70, 0.70, 0.70]]),
                     "phi_prepared": (dims, [[0.62, 0.63, 0.618], [0.70, 0.70, 0.70]])},
                    coords={"mu": [0.0, 0.3], "realization": [0, 1, 2]}, attrs={"crystal_q6": 0.3})
    return ds


def test_crystal_note_names_every_excluded_and_kept_realization():
    note = gp.crystal_note(crystal_study())
    assert "random starts 0.10-0.15" in note
    assert "Excluded as crystallized (Q6 > 0.3)" in note and "mu 0 #3 (Q6 0.49, phi0 0.741" in note
    assert "ordered in deform's consolidation" in note  # prepared random (0.18), crystal at the start
    assert "KEPT" in note and "mu 0.3 #1 (Q6 0.45, phi0 0.700)" in note
    assert gp.crystal_note(crystal_study().drop_vars(["q6_initial"])) == ""
    assert "1 crystallized start," in gp.crystal_short(crystal_study())
    assert gp.crystal_short(crystal_study().assign(excluded=lambda d: d["excluded"] * 0)) == ""


def test_excluded_realizations_drawn_dotted():
    ds = crystal_study()
    assert list(gp.excluded(ds, {"mu": 0.0})) == [False, False, True]
    assert not gp.excluded(ds, {"mu": 0.3}).any()
    s = np.linspace(0, 0.05, 6)
    st = study({(0.0,): [run(s, s), run(s, 2 * s), run(s, 9 * s)]}, grid=s)
    st["excluded"] = ds["excluded"].sel(mu=[0.0])
    st.attrs["crystal_q6"] = 0.3
    fig, ax = plt.subplots()
    gp.plot_vs_strain(ax, st, "stress_ratio", ["mu"])
    dotted = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":" and len(ln.get_xdata())]
    assert len(dotted) == 1 and np.allclose(dotted[0].get_ydata(), 9 * s)
    assert any("crystallized start" in lab for lab in ax.get_legend_handles_labels()[1])
    plt.close(fig)


def test_tool_options_reads_flat_and_command_line_options():
    """Captions read the options a tool ran with from either layout of provenance_options."""
    flat = {"provenance_options": '{"mu": 0.1, "stop_at_jamming": true, "seed": 3}',
            "provenance_tool": "compact", "provenance_version": "0.1.0", "provenance_git_describe": "abc"}
    nested = {"provenance_options": '{"mechanics": {"law": "linear"}, "command_line_options": '
                                    '{"mu": 0.1, "stop-at-jamming": [true], "seed": 3, "out": "x.h5"}}'}
    for attrs in (flat, nested):
        o = gp.tool_options(attrs)
        assert o["mu"] == 0.1 and o["stop_at_jamming"] is True and o["seed"] == 3
    assert gp.tool_options(nested)["mechanics"] == {"law": "linear"}
    assert gp.tool_options({}) == {} and gp.tool_options({"provenance_options": "not json"}) == {}
    assert gp.provenance_short(flat) == "compact 0.1.0 (git abc), seed 3"
    assert gp.provenance_short({"provenance_options": '{"command_line_options": {"seed": null}}'}).endswith(")")
