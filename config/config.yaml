# Default configuration = the `quick` profile: every figure on a 2-core machine in minutes.
# Profiles (config/quick.yaml, paper.yaml, large.yaml, test.yaml) are overlays merged on top of
# this file (`snakemake --configfile config/paper.yaml`); validated by config/schema.yaml.
# All physics is nondimensional (radius 1, k_n = 1, k_t = 0.8 k_n) except `steel_balls`.
profile: quick

bin_dir: build/bin          # the tools; the environment variable GRANULAR_BIN overrides it
results_dir: results        # everything the workflow writes goes under here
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
  increment: 1.0e-3
  tolerance: 1.0e-6
  solver: null               # null: the tool's default
  snapshot_every: 10         # frames kept for conduct (every K increments)
compact:
  extra: {}                  # extra compact options, e.g. {cycles: 20}; passed as --key value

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
    phi_dense: 0.80
    seed: 1
  rdf:                       # Figs. 6-9: g(r) over an ensemble
    rmax: 3.0
    bins: 120
    sets:
      fig06: {dim: 2, n: 132, phi: 0.43, compacted: false, realizations: 4, reference: percus_yevick}
      fig07: {dim: 2, n: 132, phi: 0.80, compacted: true, realizations: 3, reference: monte_carlo}
      fig08: {dim: 3, n: 132, phi: 0.27, compacted: false, realizations: 4, reference: percus_yevick}
      fig09: {dim: 3, n: 90, phi: 0.58, compacted: true, realizations: 2, reference: percus_yevick, rmax: 2.0}
  friction:                  # Figs. 12-14: simple shear at constant mean pressure
    dim: 3
    n: 48
    phi0: 0.60
    mode: simple-shear
    strain: 0.20
    mu: [0.0, 0.3, 0.5]
    lambda: 0.0
    dispersity: [mono, poly]
    realizations: 2
  nonlinearity:              # Figs. 15-16: triaxial at constant mean pressure
    dim: 3
    n: 48
    phi0: 0.60
    mode: triaxial-mean-pressure
    strain: 0.20
    mu: 0.15
    lambda: [0.0, 0.333, 0.5, 1.0]
    dispersity: [mono]
    realizations: 2
  density:                   # Figs. 17-24 and the anisotropy figure: triaxial, sigma2 = sigma3
    dim: 3
    n: 100
    phi0: [0.52, 0.56, 0.60]
    mode: triaxial
    strain: 0.20
    mu: 0.15
    lambda: 0.0
    dispersity: [mono]
    realizations: 2
    conduct: {law: hertz}
  sample_size:               # beyond the paper: N per cell, triaxial as in Fig. 19 at phi0 = 0.60
    dim: 3
    n: [48, 100, 500, 2000]
    phi0: 0.60
    mode: triaxial
    strain: 0.05
    mu: 0.15
    lambda: 0.0
    dispersity: [mono]
    realizations: 1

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
  shear2d: {enabled: true, n: 132, strain: 0.05, increment: 1.0e-3, mu: 0.3, snapshot_every: 2}

# Per-rule cluster resources (used by the SLURM profile; harmless locally).
resources:
  default: {mem_mb: 1000, runtime: 30}
  deform_per_particle_minutes: 0.05   # runtime estimate = 10 + this * N * strain / 0.2
