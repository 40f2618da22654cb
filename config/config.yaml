# Default configuration = the `quick` profile: every figure on a 2-core machine in minutes.
# Profiles (config/quick.yaml, paper.yaml, large.yaml, test.yaml) are overlays merged on top of
# this file (`snakemake --configfile config/paper.yaml`); validated by config/schema.yaml.
# All physics is nondimensional (radius 1, k_n = 1, k_t = 0.8 k_n) except `steel_balls`.
profile: quick

bin_dir: build/bin          # the tools; the environment variable GRANULAR_BIN overrides it
results_dir: results        # everything the workflow writes goes under <results_dir>/<profile>/
log_level: info             # --log-level of every tool
tool_threads: 1             # --threads of compact/deform/conduct (ensembles run in parallel instead)
first_seed: 1               # realization seeds are first_seed, first_seed+1, ...

# How realization s of a scene is made: `shuffle` = pack once (seed pack_seed) and re-randomize
# with `shuffle --seed s` (the paper's route, Sec. IV); `pack` = an independent `pack --seed s`.
realizations_by: shuffle
pack_seed: 1000

loose_phi: {"2": 0.43, "3": 0.27}          # loose packings (Figs. 4, 6, 8) and compaction starts
pressure: {"2": 6.0e-5, "3": 4.0e-5}       # confining pressure p R / k_n (compact and deform)
dispersity:
  mono: ""                                 # no --radii: R = 1
  poly: "0.8:27,1:14,1.25:7"               # Sec. VII A (48 particles)

deform:                      # numerical controls of every deform run (per-study overrides allowed)
  accuracy: standard         # deform --accuracy (docs/deform.md "Accuracy presets"); a study may name its own,
                             # and explicit `increment` / `tolerance` keys override the preset's values
  solver: null               # null: the tool's default
  snapshot_strain: 0.01      # control strain between the frames kept for conduct
# Initial states of the mechanics studies (the paper, Sec. V/VII, does not say how its loose states
# were held at P). Two protocols, chosen per nominal phi0 by the study's `prep_mu` map:
#  - phi0 NOT in the map: frictionless compaction with cyclic shear to phi0 (`compact --phi phi0
#    --mu 0`), the paper's route. Only for phi0 at or above frictionless jamming (~0.62 for 48-200
#    spheres, ~0.84-0.88 for 132 disks): below it the state written is not jammed at P and deform
#    refuses it.
#  - phi0 in the map: compaction to jamming at the pressure with a preparation friction mu_prep
#    (`compact --mu mu_prep`, no --phi), the standard DEM protocol: the packing jams
#    at P at a density that falls with mu_prep. phi0 stays the label (wildcard, legend) and every
#    figure shows the MEASURED ensemble-mean phi0 next to it. mu_prep = 0 is frictionless jamming.
#  Measured (48 monodisperse spheres, P = 4e-5, seeds 1-3; the frictional compaction relaxes
#  first, < 1 s each):
#    mu_prep 0: phi_J 0.61-0.62; 0.05: 0.596-0.610; 0.15: 0.572-0.589; 0.3: 0.548-0.564;
#    1.0: 0.515-0.549.  100 spheres (seed 1): 0.623 at 0.05, 0.589 at 0.15, 0.542 at 1.0 (2 s).
#  A state prepared with mu_prep ABOVE the test friction mu slides in deform's consolidation (row 0)
#  and densifies: 48 spheres prepared at mu_prep 0.3 / 1.0 (0.564 / 0.515) start a mu = 0.15 test at
#  0.581 / 0.595, one at mu_prep 0.05 (0.602) a mu = 0 test at 0.614. So mu_prep <= mu of every case
#  of the study, which bounds the loosest phi0: ~0.58 at mu = 0.15, and frictionless jamming (~0.61)
#  for the friction study (its mu = 0 case).
compact:
  extra: {}                  # extra compact options, e.g. {cycles: 20}; passed as --key value

# Crystallized starts: monodisperse 48-sphere cells sometimes order during the frictionless
# compaction (or a frictionless deform's consolidation). A realization whose start of deform has a
# global Steinhardt Q6 above this is flagged `crystallized` and left out of the ensemble means
# (drawn dotted, named in the caption). Measured (the paper profile, bonds < 1.2 (R_i + R_j)):
# random starts 0.02-0.18 (48 spheres 0.05-0.18, 2000 spheres 0.02-0.04), crystallized 48-sphere
# starts 0.41-0.49; perfect FCC 0.575, HCP 0.485 (docs/workflow.md "Crystallized starts").
crystal_q6_threshold: 0.3

studies:
  autocorrelation:           # Fig. 3
    length: 50
    max_shuffles: 20
    trials: 2000
    seed: 1
  pictures:                  # Figs. 4, 5, 10 (one packing each)
    dim: 2
    n: 132
    phi_loose: 0.43
    phi_dense: 0.80          # nominal; the dense picture is jammed at P with prep_mu (132 disks:
    prep_mu: 0.1             # 0.81, 50 s), null: frictionless compaction to phi_dense (not jammed: no forces)
    seed: 1
  rdf:                       # Figs. 6-9: g(r) over an ensemble. compacted sets: frictionless
    rmax: 3.0                # compaction to exactly phi (the references' density); below jamming
    bins: 120                # these states carry no pressure, which g(r) does not need
    sets:
      fig06: {dim: 2, n: 132, phi: 0.43, compacted: false, realizations: 4, reference: percus_yevick}
      fig07: {dim: 2, n: 132, phi: 0.80, compacted: true, realizations: 3, reference: monte_carlo}
      fig08: {dim: 3, n: 132, phi: 0.27, compacted: false, realizations: 4, reference: percus_yevick}
      fig09: {dim: 3, n: 90, phi: 0.58, compacted: true, realizations: 2, reference: percus_yevick, rmax: 2.0}
  # Mechanics studies. A deform run that makes no progress in 3 increments stops early (exit 1,
  # a complete file): the workflow keeps such runs and the figures show where they end.
  friction:                  # Figs. 12-14: simple shear at constant mean pressure
    dim: 3
    n: 48
    phi0: 0.60
    prep_mu: {"0.60": 0.0}   # mu = 0 needs a state stable without friction: frictionless jamming (~0.61)
    mode: simple-shear
    strain: 0.05
    mu: [0.0, 0.3, 0.5]
    lambda: 0.0
    dispersity: [mono, poly]
    realizations: 2
  nonlinearity:              # Figs. 15-16: triaxial at constant mean pressure
    dim: 3
    n: 48
    phi0: 0.60
    prep_mu: {"0.60": 0.05}  # ~0.59
    mode: triaxial-mean-pressure
    strain: 0.05
    mu: 0.15
    lambda: [0.0, 0.333, 0.5, 1.0]
    dispersity: [mono]
    realizations: 2
  density:                   # Figs. 17-24 and the anisotropy figure: triaxial, sigma2 = sigma3
    dim: 3                   # the paper's 0.52 and 0.56 cannot be held at P with mu = 0.15 (see
    n: 48                    # prep_mu above): the loosest states reachable at mu_prep <= 0.15
    phi0: [0.58, 0.60, 0.62]
    prep_mu: {"0.58": 0.15, "0.60": 0.05, "0.62": 0.0}
    mode: triaxial
    strain: 0.05
    mu: 0.15
    lambda: 0.0
    dispersity: [mono]
    realizations: 2
    conduct: {law: hertz}
  sample_size:               # beyond the paper: N per cell, triaxial as in Fig. 19
    dim: 3
    n: [48, 100, 200, 1000]  # 1000 spheres to 2 % take ~1.5 min per realization on one core (paper: up to 2000, large: 20000)
    phi0: 0.60
    prep_mu: {"0.60": 0.0}   # frictionless jamming (0.61-0.63)
    mode: triaxial
    strain: 0.02
    mu: 0.15
    lambda: 0.0
    dispersity: [mono]
    realizations: 2
  tangent_moduli:            # beyond the paper: the tangent elastic moduli along the triaxial test
    dim: 3                   # of Figs. 17-20 (its dense, frictionless-jammed start; deform --moduli
    n: 100                   # at every snapshot, every 0.25 % of strain)
    phi0: 0.62
    prep_mu: {"0.62": 0.0}   # frictionless jamming: the sample-size study's 100-sphere packings
    mode: triaxial
    strain: 0.05
    mu: 0.15
    lambda: 0.0
    dispersity: [mono]
    realizations: 4
    snapshot_strain: 0.0025
    moduli: true
  moduli_pressure:           # beyond the paper: B and G of frictionless packings jammed at each
    dim: 3                   # pressure (compact --pressure P --moduli, no --phi), against the
    n: [100, 500]            # jamming scaling (O'Hern et al. 2003); 500 spheres at 1e-5: ~3 s each
    pressure: [1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
    realizations: 3

monte_carlo:                 # hard-disk Metropolis reference for Fig. 7 (analysis/, cached)
  n: 132
  phi: 0.80
  seeds: [1]
  sweeps_equilibrate: 1000
  sweeps_sample: 4000
  sample_every: 10

# Steel balls of the experiments (Table I as printed) and the unit scaling of Sec. VIII. The same
# values are conduct's documented defaults (tools/core/transport resistance.hpp `Material`):
# E "1.999e+4 MPa" and k_p "166.7 ohm.m^-1" are doubtful as printed (steel: ~2e5 MPa, ~1e6 S/m)
# and kept as printed; the physical confining pressure is not printed: 1e5 Pa is an assumption.
steel_balls:
  diameter_m: 0.00278
  youngs_modulus_mpa: 1.999e+4
  poisson: 0.29
  friction: 0.15
  conductivity_s_per_m: 166.7
  confining_pressure_pa: 1.0e+5

# Measured data, overlaid only when given (CSV with a header):
measured:
  load_resistance: null      # Fig. 11 (columns load_N, resistance_ohm); also conduct --law table:FILE
  triaxial: null             # Figs. 23-24 (columns axial_strain, deviator_pa, conductivity_s_per_m)

# Pictures of force chains and current paths, XDMF sidecars for ParaView, and the 2D shear
# animation (workflow/rules/render.smk documents every key).
render:
  from_plan: true            # picture the Figs. 4/5/10 packings (packing, forces, current)
  xdmf: true
  shear2d: {enabled: true, n: 132, strain: 0.03, increment: 2.0e-3, mu: 0.3, snapshot_every: 1, prep_mu: 0.1}

# Per-rule cluster resources (used by the SLURM profile; harmless locally).
resources:
  default: {mem_mb: 1000, runtime: 30}
  # deform runtime estimate (minutes) = 10 + 3 * (strain / increment) * s48 * (N / 48)^2 / 60, with
  # s48 the seconds per triaxial increment of 48 spheres on one core (measured 1-2.5 s; 100 spheres
  # 16 s, 200 spheres 65 s: ~N^2)
  deform_increment_seconds_n48: 2.5
