# `large`: N far beyond the paper (sample-size study up to 2e4 spheres, the others at 10x the paper's
# N). For a cluster: snakemake --profile workflow/profiles/slurm --configfile config/large.yaml
profile: large
tool_threads: 4
# The standard preset, measured at 48 and 1000 spheres (docs/deform.md, "Accuracy presets").
deform: {accuracy: standard, solver: null, snapshot_strain: 0.01}
dispersity:
  mono: ""
  poly: "0.8:270,1:140,1.25:70"            # the paper's proportions at N = 480
studies:
  rdf:
    rmax: 3.0
    bins: 120
    sets:
      fig06: {dim: 2, n: 13200, phi: 0.43, compacted: false, realizations: 10, reference: percus_yevick}
      fig07: {dim: 2, n: 13200, phi: 0.80, compacted: true, realizations: 10, reference: monte_carlo}
      fig08: {dim: 3, n: 13200, phi: 0.27, compacted: false, realizations: 10, reference: percus_yevick}
      fig09: {dim: 3, n: 9000, phi: 0.58, compacted: true, realizations: 10, reference: percus_yevick}
  friction:
    {dim: 3, n: 480, phi0: 0.60, mode: simple-shear, strain: 0.20, mu: [0.0, 0.3, 0.5], lambda: 0.0,
     dispersity: [mono, poly], realizations: 5}
  nonlinearity:
    {dim: 3, n: 480, phi0: 0.60, mode: triaxial-mean-pressure, strain: 0.20, mu: 0.15,
     lambda: [0.0, 0.333, 0.5, 1.0], dispersity: [mono], realizations: 5}
  density:
    {dim: 3, n: 1000, phi0: [0.58, 0.60, 0.62], mode: triaxial, strain: 0.20, mu: 0.15, lambda: 0.0,
     dispersity: [mono], realizations: 5, conduct: {law: hertz}}
  sample_size:
    {dim: 3, n: [48, 200, 1000, 5000, 20000], phi0: 0.60, mode: triaxial, strain: 0.20, mu: 0.15,
     lambda: 0.0, dispersity: [mono], realizations: 3}
  tangent_moduli:
    {dim: 3, n: 1000, phi0: 0.62, mode: triaxial, strain: 0.20, mu: 0.15, lambda: 0.0, dispersity: [mono],
     realizations: 5, snapshot_strain: 0.0025, moduli: true}
  moduli_pressure:
    {dim: 3, n: [1000, 5000], pressure: [1.0e-5, 3.16e-5, 1.0e-4, 3.16e-4, 1.0e-3, 3.16e-3, 1.0e-2],
     realizations: 5}
monte_carlo: {n: 1320, phi: 0.80, seeds: [1, 2], sweeps_equilibrate: 5000, sweeps_sample: 20000, sample_every: 20}
