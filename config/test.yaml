# `test`: tiny, for the pytest real run with the real tools (every rule runs; physics too small to
# mean much). Initial states as in config.yaml: frictionless jamming (prep_mu 0) except one
# frictional preparation in the density study.
profile: test
deform:
  accuracy: draft
  solver: null
  snapshot_strain: 0.002
studies:
  autocorrelation: {length: 20, max_shuffles: 8, trials: 50, seed: 1}
  pictures: {dim: 2, n: 40, phi_loose: 0.43, phi_dense: 0.80, prep_mu: 0.1, seed: 1}
  rdf:
    rmax: 1.4
    bins: 28
    sets:
      fig06: {dim: 2, n: 40, phi: 0.43, compacted: false, realizations: 2, reference: percus_yevick, rmax: 2.5, bins: 50}
      fig07: {dim: 2, n: 40, phi: 0.80, compacted: true, realizations: 1, reference: monte_carlo, rmax: 2.5, bins: 50}
      fig08: {dim: 3, n: 30, phi: 0.27, compacted: false, realizations: 2, reference: percus_yevick}
      fig09: {dim: 3, n: 30, phi: 0.58, compacted: true, realizations: 1, reference: percus_yevick, rmax: 1.4}
  friction:
    {dim: 3, n: 30, phi0: 0.60, prep_mu: {"0.60": 0.0}, mode: simple-shear, strain: 0.01, mu: [0.0, 0.3],
     lambda: 0.0, dispersity: [mono], realizations: 2}
  nonlinearity:
    {dim: 3, n: 30, phi0: 0.60, prep_mu: {"0.60": 0.0}, mode: triaxial-mean-pressure, strain: 0.01, mu: 0.15,
     lambda: [0.0, 0.333], dispersity: [mono], realizations: 1}
  density:
    {dim: 3, n: 30, phi0: [0.60, 0.62], prep_mu: {"0.60": 0.05, "0.62": 0.0}, mode: triaxial, strain: 0.01,
     mu: 0.15, lambda: 0.0, dispersity: [mono], realizations: 2, conduct: {law: hertz}}
  sample_size:
    {dim: 3, n: [30, 60], phi0: 0.60, prep_mu: {"0.60": 0.0}, mode: triaxial, strain: 0.006, mu: 0.15,
     lambda: 0.0, dispersity: [mono], realizations: 1}
  tangent_moduli:
    {dim: 3, n: 30, phi0: 0.62, prep_mu: {"0.62": 0.0}, mode: triaxial, strain: 0.006, mu: 0.15, lambda: 0.0,
     dispersity: [mono], realizations: 1, snapshot_strain: 0.002, moduli: true}
  moduli_pressure: {dim: 3, n: [30], pressure: [1.0e-4, 1.0e-2], realizations: 2}
monte_carlo: {n: 40, phi: 0.80, seeds: [1], sweeps_equilibrate: 20, sweeps_sample: 40, sample_every: 5}
render:
  from_plan: true
  xdmf: true
  size: "400x400"
  anim_size: "400x450"
  shear2d: {enabled: true, n: 40, strain: 0.004, increment: 2.0e-3, mu: 0.3, snapshot_every: 1, prep_mu: 0.1}
