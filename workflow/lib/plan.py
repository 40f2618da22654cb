"""The run table: turn the validated config into scenes, packings, runs, rdf sets and targets.

The Snakefile is declarative on top of this module: every wildcard value it accepts is a key of
one of these tables, every output path comes from `Paths`, and the target list is
`Plan.targets()`.  No file I/O here, so pytest checks it directly (tests/python/test_plan.py).
"""
from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass, field
from typing import Any

SWEEPABLE = ("dispersity", "n", "phi0", "mu", "lambda")
ABBREV = {"dispersity": "", "n": "n", "phi0": "phi", "mu": "mu", "lambda": "lam"}

# Every figure, in the README's order: figure id -> its script's inputs (input name -> source).
# The id names the rule and the script, analysis/figures/<id>.py (workflow/rules/figures.smk makes
# one rule per entry); Plan.figure_inputs turns each source into a path:
#   "data:NAME"     a study's NetCDF, <root>/data/NAME.nc
#   "table:NAME"    a CSV table, <root>/data/NAME.csv
#   "picture:WHICH" the packing of the pictures study (loose, dense or its conductivity "network")
FIGURES = {
    "fig03_autocorrelation": {"table": "table:autocorrelation", "speed": "table:shuffle_speed"},
    "fig04_loose_packing": {"state": "picture:loose"},
    "fig05_dense_packing": {"state": "picture:dense"},
    "fig06_rdf_disks_loose": {"data": "data:rdf_fig06"},
    "fig07_rdf_disks_dense": {"data": "data:rdf_fig07"},
    "fig08_rdf_spheres_loose": {"data": "data:rdf_fig08"},
    "fig09_rdf_spheres_dense": {"data": "data:rdf_fig09"},
    "fig10_resistor_network": {"state": "picture:network"},
    "fig11_contact_resistance": {"data": "data:contact_resistance"},
    "fig12_dilatancy_friction": {"data": "data:friction"},
    "fig13_stress_ratio_friction": {"data": "data:friction"},
    "fig14_coordination_friction": {"data": "data:friction"},
    "fig15_dilatancy_nonlinearity": {"data": "data:nonlinearity"},
    "fig16_stress_ratio_nonlinearity": {"data": "data:nonlinearity"},
    "fig17_dilatancy_density": {"data": "data:density"},
    "fig18_solid_fraction_density": {"data": "data:density"},
    "fig19_stress_ratio_density": {"data": "data:density"},
    "fig20_coordination_density": {"data": "data:density"},
    "fig21_conductivity_density": {"data": "data:density"},
    "fig22_exact_vs_meanfield": {"data": "data:density"},
    "fig23_strength_physical": {"data": "data:density"},
    "fig24_conductivity_physical": {"data": "data:density"},
    "figS1_sample_size": {"data": "data:sample_size"},
    "figS2_conductivity_anisotropy": {"data": "data:density"},
    "figS3_active_contacts": {"friction": "data:friction", "density": "data:density"},
    "figS4_moduli_pressure": {"data": "data:moduli_pressure"},
    "figS5_tangent_moduli_triaxial": {"data": "data:tangent_moduli"},
}
MECHANICS_STUDIES = ("friction", "nonlinearity", "density", "sample_size", "tangent_moduli")
# the dimensions each study's Dataset always has (even with one value), besides any swept ones
PRIMARY = {"friction": ("dispersity", "mu"), "nonlinearity": ("lambda",), "density": ("phi0",),
           "sample_size": ("n",), "tangent_moduli": ("phi0",)}


def fmt(v: Any) -> str:
    """Compact, stable text of a parameter value for file names (0.6 -> '0.6', 1.0 -> '1')."""
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def as_list(v: Any) -> list:
    return list(v) if isinstance(v, (list, tuple)) else [v]


@dataclass(frozen=True)
class Scene:
    """A kind of loose packing: dimension, particle count and size distribution."""
    dim: int
    n: int
    dispersity: str
    radii: str          # --radii text, "" for monodisperse
    phi_loose: float

    @property
    def key(self) -> str:
        return f"d{self.dim}_n{self.n}_{self.dispersity}_phi{fmt(self.phi_loose)}"


@dataclass
class Run:
    """One deform case of a study (all its realizations share these parameters)."""
    study: str
    case: str
    scene: Scene
    phi0: float
    mode: str
    strain: float
    mu: float
    lam: float
    pressure: float
    accuracy: str                  # deform --accuracy preset
    increment: float | None        # explicit --increment (None: the preset's)
    tolerance: float | None        # explicit --tolerance (None: the preset's)
    solver: str | None
    snapshot_strain: float         # control strain between the frames deform keeps
    seeds: list[int]
    swept: dict[str, Any]
    conduct_law: str | None = None
    prep_mu: float | None = None   # None: frictionless compaction to phi0; else jammed at P with this mu
    moduli: bool = False           # deform --moduli: the elastic moduli at every snapshot


@dataclass(frozen=True)
class ModuliPacking:
    """A frictionless packing jammed at one pressure with its elastic moduli (compact --moduli)."""
    scene: Scene
    pressure: float
    seed: int


@dataclass
class RdfSet:
    name: str
    scene: Scene
    phi: float
    compacted: bool
    seeds: list[int]
    reference: str
    rmax: float
    bins: int
    pressure: float


@dataclass
class Plan:
    config: dict
    scenes: dict[str, Scene] = field(default_factory=dict)
    runs: dict[tuple[str, str], Run] = field(default_factory=dict)
    rdf_sets: dict[str, RdfSet] = field(default_factory=dict)
    py_refs: set[tuple[int, float]] = field(default_factory=set)
    moduli_packings: list[ModuliPacking] = field(default_factory=list)

    # ---- paths (under results_dir/profile) ----------------------------------------------
    @property
    def root(self) -> str:
        """Where this profile writes everything: <results_dir>/<profile>, so that profiles never
        overwrite each other's outputs."""
        return f"{self.config['results_dir'].rstrip('/')}/{self.config['profile']}"

    def base(self, scene: str) -> str:
        return f"{self.root}/packings/{scene}/base.h5"

    def loose(self, scene: str, seed: int | str) -> str:
        return f"{self.root}/packings/{scene}/loose_s{seed}.h5"

    def dense(self, scene: str, phi0: float | str, seed: int | str) -> str:
        """Frictionless compaction with cyclic shear to solid fraction phi0 (phi0 at or above
        frictionless jamming, else the state is not jammed at P)."""
        return f"{self.root}/packings/{scene}/dense{fmt(phi0)}_s{seed}.h5"

    def jammed(self, scene: str, prep_mu: float | str, seed: int | str) -> str:
        """Compaction to the confining pressure with preparation friction prep_mu
        (`compact --mu prep_mu`, no --phi): jammed at P at whatever density that gives."""
        return f"{self.root}/packings/{scene}/jammed_mu{fmt(prep_mu)}_s{seed}.h5"

    def start_of_run(self, run: "Run", seed: int | str) -> str:
        """The packing a deform run starts from."""
        if run.prep_mu is None:
            return self.dense(run.scene.key, run.phi0, seed)
        return self.jammed(run.scene.key, run.prep_mu, seed)

    def moduli_packing(self, scene: str, pressure: float | str, seed: int | str) -> str:
        """Frictionless jamming at `pressure` with the moduli of the jammed state (compact --moduli)."""
        return f"{self.root}/packings/{scene}/moduli_p{fmt(pressure)}_s{seed}.h5"

    def run_file(self, study: str, case: str, seed: int | str) -> str:
        return f"{self.root}/runs/{study}/{case}/s{seed}.h5"

    def cond_file(self, study: str, case: str, seed: int | str) -> str:
        return f"{self.root}/runs/{study}/{case}/s{seed}.cond.h5"

    def data(self, name: str) -> str:
        return f"{self.root}/data/{name}.nc"

    def table(self, name: str) -> str:
        return f"{self.root}/data/{name}.csv"

    def rdf_file(self, name: str) -> str:
        return f"{self.root}/rdf/{name}.h5"

    def py_file(self, dim: int, eta: float) -> str:
        return f"{self.root}/reference/py_d{dim}_eta{fmt(eta)}.nc"

    def mc_file(self, seed: int | str) -> str:
        mc = self.config["monte_carlo"]
        return f"{self.root}/reference/mc_hard_disks_n{mc['n']}_phi{fmt(mc['phi'])}_s{seed}.nc"

    def figure(self, fig: str, ext: str = "png") -> str:
        return f"{self.root}/figures/{fig}.{ext}"

    def log(self, name: str) -> str:
        return f"{self.root}/logs/{name}.log"

    # ---- inputs of the pictures ------------------------------------------------------------
    def picture_scene(self) -> Scene:
        p = self.config["studies"]["pictures"]
        return self.scene(int(p["dim"]), int(p["n"]), "mono", float(p["phi_loose"]))

    def picture_loose(self) -> str:
        return self.loose(self.picture_scene().key, self.config["studies"]["pictures"]["seed"])

    def picture_dense(self) -> str:
        p = self.config["studies"]["pictures"]
        if p.get("prep_mu") is not None:
            return self.jammed(self.picture_scene().key, float(p["prep_mu"]), p["seed"])
        return self.dense(self.picture_scene().key, p["phi_dense"], p["seed"])

    def picture_network(self) -> str:
        return self.picture_dense().replace(".h5", ".cond.h5")

    # ---- inputs of the figures -------------------------------------------------------------
    def figure_inputs(self, fig: str) -> dict[str, str]:
        """The input paths of figure `fig`'s script, by input name (see FIGURES)."""
        pictures = {"loose": self.picture_loose, "dense": self.picture_dense,
                    "network": self.picture_network}
        out = {}
        for name, source in FIGURES[fig].items():
            kind, _, what = source.partition(":")
            if kind == "data":
                out[name] = self.data(what)
            elif kind == "table":
                out[name] = self.table(what)
            elif kind == "picture" and what in pictures:
                out[name] = pictures[what]()
            else:
                raise ValueError(f"FIGURES[{fig!r}][{name!r}]: unknown source {source!r}")
        return out

    # ---- construction ----------------------------------------------------------------------
    def scene(self, dim: int, n: int, dispersity: str, phi_loose: float | None = None) -> Scene:
        radii = self.config["dispersity"][dispersity]
        if radii:
            total = sum(int(part.split(":")[1]) for part in radii.split(","))
            if total != n:
                raise ValueError(f"dispersity {dispersity!r} ({radii}) has {total} particles, not n = {n}")
        phi = float(self.config["loose_phi"][str(dim)]) if phi_loose is None else float(phi_loose)
        s = Scene(dim, n, dispersity, radii, phi)
        self.scenes.setdefault(s.key, s)
        return s

    def seeds(self, count: int) -> list[int]:
        first = int(self.config["first_seed"])
        return list(range(first, first + int(count)))

    def study_cases(self, study: str) -> list[Run]:
        return [r for (s, _), r in self.runs.items() if s == study]

    def targets(self) -> list[str]:
        out = [self.figure(f, ext) for f in FIGURES for ext in ("png", "pdf")]
        out.append(f"{self.root}/figures/README.md")
        return out


def prep_mu_of(mapping: dict | None, phi0: float) -> float | None:
    """The preparation friction of nominal phi0 in a study's prep_mu map {"0.60": 0.03, ...}
    (keys compared as numbers); None when phi0 is not in it (frictionless compaction to phi0)."""
    for k, v in (mapping or {}).items():
        if abs(float(k) - float(phi0)) < 1e-9:
            return float(v)
    return None


def build(config: dict) -> Plan:
    plan = Plan(config)
    studies = config["studies"]
    dcfg = config["deform"]
    # mechanics studies: the cartesian product of every swept parameter
    for study in MECHANICS_STUDIES:
        st = studies[study]
        values = {k: as_list(st[k] if k != "dispersity" else st.get("dispersity", ["mono"])) for k in SWEEPABLE}
        swept_keys = [k for k in SWEEPABLE if len(values[k]) > 1 or k in PRIMARY[study]]
        # the map may list phi0 the study does not use (profiles are deep-merged onto config.yaml,
        # so an overlay cannot remove keys); only the phi0 in use are checked
        prep = {k: v for k, v in (st.get("prep_mu") or {}).items()
                if any(abs(float(k) - float(x)) < 1e-9 for x in values["phi0"])}
        for k, v in prep.items():
            if float(v) > min(float(m) for m in values["mu"]) + 1e-12:
                warnings.warn(f"studies.{study}.prep_mu[{k}] = {v} exceeds the study's smallest mu "
                              f"{min(values['mu'])}: such states are not stable at that mu (deform stops at "
                              "strain 0, measured)")
        for combo in itertools.product(*(values[k] for k in SWEEPABLE)):
            p = dict(zip(SWEEPABLE, combo))
            dim = int(st["dim"])
            scene = plan.scene(dim, int(p["n"]), str(p["dispersity"]))
            case = "_".join(f"{ABBREV[k]}{fmt(p[k])}" for k in SWEEPABLE)
            conduct = st.get("conduct")
            run = Run(study=study, case=case, scene=scene, phi0=float(p["phi0"]), mode=st["mode"],
                      strain=float(st["strain"]), mu=float(p["mu"]), lam=float(p["lambda"]),
                      pressure=float(st.get("pressure", config["pressure"][str(dim)])),
                      accuracy=str(st.get("accuracy", dcfg["accuracy"])),
                      increment=optional_float(st.get("increment", dcfg.get("increment"))),
                      tolerance=optional_float(st.get("tolerance", dcfg.get("tolerance"))),
                      solver=st.get("solver", dcfg.get("solver")),
                      snapshot_strain=float(st.get("snapshot_strain", dcfg["snapshot_strain"])),
                      seeds=plan.seeds(st["realizations"]),
                      swept={k: p[k] for k in swept_keys},
                      conduct_law=(conduct or {}).get("law"),
                      prep_mu=prep_mu_of(st.get("prep_mu"), p["phi0"]),
                      moduli=bool(st.get("moduli", False)))
            plan.runs[(study, case)] = run
    mp = studies["moduli_pressure"]
    for n in as_list(mp["n"]):
        scene = plan.scene(int(mp["dim"]), int(n), "mono")
        for pressure in as_list(mp["pressure"]):
            for seed in plan.seeds(mp["realizations"]):
                plan.moduli_packings.append(ModuliPacking(scene, float(pressure), seed))
    rd = studies["rdf"]
    for name, s in rd["sets"].items():
        dim = int(s["dim"])
        scene = plan.scene(dim, int(s["n"]), s.get("dispersity", "mono"),
                           None if s["compacted"] else float(s["phi"]))
        plan.rdf_sets[name] = RdfSet(name, scene, float(s["phi"]), bool(s["compacted"]),
                                     plan.seeds(s["realizations"]), s["reference"],
                                     float(s.get("rmax", rd["rmax"])), int(s.get("bins", rd["bins"])),
                                     float(config["pressure"][str(dim)]))
        if s["reference"] == "percus_yevick":
            plan.py_refs.add((dim, float(s["phi"])))
    plan.picture_scene()
    return plan


# deform's accuracy presets (tools/core/deform/include/granular/deform/accuracy.hpp; a test holds the
# two equal): increment and force tolerance.
ACCURACY_PRESETS = {"draft": (1e-3, 1e-1, 0.0), "standard": (1e-4, 2e-2, 0.06), "reference": (1e-4, 1e-2, 0.0)}
# The mean increment adaptive increments take (1000 spheres, triaxial mu 0.5 to 10 %: 411 increments
# at a turnover of 0.06, bench/results/adaptive_increments.csv): runtime estimates only.
ADAPTIVE_MEAN_INCREMENT = 2.4e-4


def optional_float(v):
    return None if v is None else float(v)


def increment_of(run: Run) -> float:
    """The strain increment a run takes: the explicit one, else its preset's."""
    return run.increment if run.increment is not None else ACCURACY_PRESETS[run.accuracy][0]


def increment_tolerance_of(run: Run) -> float:
    """The contact turnover a run's adaptive increments aim at; 0 for fixed increments (an explicit
    increment, or a preset of fixed increments)."""
    return 0.0 if run.increment is not None else ACCURACY_PRESETS[run.accuracy][2]


def tolerance_of(run: Run) -> float:
    return run.tolerance if run.tolerance is not None else ACCURACY_PRESETS[run.accuracy][1]


def deform_runtime_minutes(config: dict, run: Run) -> int:
    """Walltime estimate of one deform run: 3x the measured cost per increment, ~N^2 from 48 spheres."""
    s48 = float(config["resources"]["deform_increment_seconds_n48"])
    mean = ADAPTIVE_MEAN_INCREMENT if increment_tolerance_of(run) > 0 else increment_of(run)
    increments = run.strain / mean
    return int(10 + 3.0 * increments * s48 * (run.scene.n / 48.0) ** 2 / 60.0)
