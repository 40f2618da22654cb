# `paper`: the paper's N and ensemble sizes (docs/workflow.md, "Profiles": jobs and measured time).
# `snakemake --cores 2 --configfile config/paper.yaml`; also runs on a cluster:
# snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml
profile: paper
# Fixed increments of 4e-4 at tolerance 2e-2 at every N: at the paper's sizes (N <= 2000) their
# ensemble curves are within the scatter between packings of the reference (docs/
# adaptive-increments.md), and the profile's measured cost (docs/workflow.md) is at this setting. The
# standard preset (adaptive increments) is the closer one where the scatter is small, N >~ 1000.
# Frames every 1 % of strain.
deform: {accuracy: standard, increment: 4.0e-4, tolerance: 2.0e-2, solver: null, snapshot_strain: 0.01}
# Initial states as in config/config.yaml (prep_mu maps): the density study's phi0 are the loosest
# states that hold P at mu = 0.15 (the paper's 0.52 and 0.56 do not, see config.yaml), the friction
# study starts from frictionless jamming. Frictional preparation of 100 spheres takes ~2 s each.
studies:
  autocorrelation: {length: 50, max_shuffles: 20, trials: 10000, seed: 1}
  pictures: {dim: 2, n: 132, phi_loose: 0.43, phi_dense: 0.80, seed: 1}
  rdf:
    rmax: 3.0
    bins: 120
    sets:
      fig06: {dim: 2, n: 132, phi: 0.43, compacted: false, realizations: 100, reference: percus_yevick}
      fig07: {dim: 2, n: 132, phi: 0.80, compacted: true, realizations: 100, reference: monte_carlo}
      fig08: {dim: 3, n: 132, phi: 0.27, compacted: false, realizations: 30, reference: percus_yevick}
      fig09: {dim: 3, n: 90, phi: 0.58, compacted: true, realizations: 10, reference: percus_yevick, rmax: 2.0}
  friction:
    {dim: 3, n: 48, phi0: 0.60, mode: simple-shear, strain: 0.20, mu: [0.0, 0.3, 0.5], lambda: 0.0,
     dispersity: [mono, poly], realizations: 5}
  nonlinearity:
    {dim: 3, n: 48, phi0: 0.60, mode: triaxial-mean-pressure, strain: 0.20, mu: 0.15,
     lambda: [0.0, 0.333, 0.5, 1.0], dispersity: [mono], realizations: 5}
  density:
    {dim: 3, n: 100, phi0: [0.58, 0.60, 0.62], mode: triaxial, strain: 0.20, mu: 0.15, lambda: 0.0,
     dispersity: [mono], realizations: 5, conduct: {law: hertz}}
  sample_size:
    {dim: 3, n: [48, 100, 200, 500, 1000, 2000], phi0: 0.60, mode: triaxial, strain: 0.20, mu: 0.15,
     lambda: 0.0, dispersity: [mono], realizations: 5}
  tangent_moduli:
    {dim: 3, n: 100, phi0: 0.62, mode: triaxial, strain: 0.20, mu: 0.15, lambda: 0.0, dispersity: [mono],
     realizations: 5, snapshot_strain: 0.0025, moduli: true}
  moduli_pressure:
    {dim: 3, n: [100, 500, 1000], pressure: [1.0e-5, 3.16e-5, 1.0e-4, 3.16e-4, 1.0e-3, 3.16e-3, 1.0e-2],
     realizations: 5}
monte_carlo: {n: 132, phi: 0.80, seeds: [1, 2, 3, 4], sweeps_equilibrate: 5000, sweeps_sample: 50000, sample_every: 10}
