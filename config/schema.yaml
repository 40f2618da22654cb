$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  Configuration of the granular workflow (Snakefile). config/config.yaml is the default (quick)
  profile; config/{quick,paper,large,test}.yaml are overlays. Validated by snakemake.utils.validate.
type: object
definitions:
  num_or_list:
    oneOf:
      - type: number
      - type: array
        items: {type: number}
        minItems: 1
  int_or_list:
    oneOf:
      - type: integer
        minimum: 2
      - type: array
        items: {type: integer, minimum: 2}
        minItems: 1
  mechanics_study:
    type: object
    required: [dim, n, phi0, mode, strain, mu, lambda, realizations]
    properties:
      dim: {enum: [2, 3]}
      n: {$ref: "#/definitions/int_or_list"}
      phi0: {$ref: "#/definitions/num_or_list"}
      prep_mu:
        description: >
          nominal phi0 (as text, e.g. "0.60") -> preparation friction: that phi0's states are
          compacted to jamming at the pressure with this friction (compact --mu, no --phi), 0 =
          frictionless jamming; a phi0 not listed is compacted frictionlessly to phi0
        type: ["object", "null"]
        propertyNames: {pattern: "^[0-9]*[.]?[0-9]+$"}
        additionalProperties: {type: number, minimum: 0}
      mode: {enum: [simple-shear, triaxial, triaxial-mean-pressure]}
      strain: {type: number, exclusiveMinimum: 0, maximum: 1}
      mu: {$ref: "#/definitions/num_or_list"}
      lambda: {$ref: "#/definitions/num_or_list"}
      dispersity:
        type: array
        items: {type: string}
        minItems: 1
      realizations: {type: integer, minimum: 1}
      pressure: {type: number, exclusiveMinimum: 0}
      accuracy: {enum: [draft, standard, reference]}
      increment: {type: number, exclusiveMinimum: 0}
      tolerance: {type: number, exclusiveMinimum: 0}
      solver: {type: ["string", "null"]}
      snapshot_strain: {type: number, exclusiveMinimum: 0}
      moduli:
        description: deform --moduli, the elastic moduli at every snapshot (one row per frame)
        type: boolean
      conduct:
        type: ["object", "null"]
        properties:
          law: {enum: [constant, hertz, table]}
    additionalProperties: false
required: [profile, bin_dir, results_dir, log_level, tool_threads, first_seed, realizations_by,
           pack_seed, loose_phi, pressure, dispersity, deform, compact, studies, monte_carlo,
           steel_balls, measured, resources, crystal_q6_threshold]
additionalProperties: false
properties:
  render: {type: object}   # keys checked by workflow/rules/render.smk
  profile: {type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"}   # names <results_dir>/<profile>/
  bin_dir: {type: string}
  results_dir: {type: string}
  log_level: {enum: [quiet, warn, info, debug]}
  tool_threads: {type: integer, minimum: 1}
  first_seed: {type: integer, minimum: 0}
  realizations_by: {enum: [shuffle, pack]}
  crystal_q6_threshold:
    description: >
      global Steinhardt Q6 of a deform start above which the realization counts as crystallized and
      is left out of the ensemble statistics (random packings ~0.02-0.18, FCC 0.575, HCP 0.485)
    type: number
    exclusiveMinimum: 0
    exclusiveMaximum: 1
  pack_seed: {type: integer, minimum: 0}
  loose_phi:
    type: object
    required: ["2", "3"]
    additionalProperties: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
  pressure:
    type: object
    required: ["2", "3"]
    additionalProperties: {type: number, exclusiveMinimum: 0}
  dispersity:
    type: object
    required: [mono]
    additionalProperties:
      type: string
      pattern: "^$|^[0-9.]+:[0-9]+(,[0-9.]+:[0-9]+)*$"
  deform:
    type: object
    required: [accuracy, solver, snapshot_strain]
    properties:
      accuracy:
        description: deform --accuracy preset of every run (a study may name its own)
        enum: [draft, standard, reference]
      increment: {type: ["number", "null"], exclusiveMinimum: 0}   # explicit --increment (overrides the preset's)
      tolerance: {type: ["number", "null"], exclusiveMinimum: 0}   # explicit --tolerance (overrides the preset's)
      solver: {type: ["string", "null"]}
      snapshot_strain: {type: number, exclusiveMinimum: 0}       # control strain between kept frames
    additionalProperties: false
  compact:
    type: object
    properties:
      extra: {type: object}
    additionalProperties: false
  studies:
    type: object
    required: [autocorrelation, pictures, rdf, friction, nonlinearity, density, sample_size, tangent_moduli,
               moduli_pressure]
    additionalProperties: false
    properties:
      autocorrelation:
        type: object
        required: [length, max_shuffles, trials, seed]
        properties:
          length: {type: integer, minimum: 2}
          max_shuffles: {type: integer, minimum: 1}
          trials: {type: integer, minimum: 1}
          seed: {type: integer, minimum: 0}
        additionalProperties: false
      pictures:
        type: object
        required: [dim, n, phi_loose, phi_dense, seed]
        properties:
          dim: {const: 2}
          n: {type: integer, minimum: 2}
          phi_loose: {type: number}
          phi_dense: {type: number}
          prep_mu: {type: ["number", "null"], minimum: 0}
          seed: {type: integer}
        additionalProperties: false
      rdf:
        type: object
        required: [rmax, bins, sets]
        properties:
          rmax: {type: number, exclusiveMinimum: 0}
          bins: {type: integer, minimum: 1}
          sets:
            type: object
            required: [fig06, fig07, fig08, fig09]
            additionalProperties:
              type: object
              required: [dim, n, phi, compacted, realizations, reference]
              properties:
                dim: {enum: [2, 3]}
                n: {type: integer, minimum: 2}
                phi: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
                compacted: {type: boolean}
                realizations: {type: integer, minimum: 1}
                reference: {enum: [percus_yevick, monte_carlo]}
                dispersity: {type: string}
                rmax: {type: number}
                bins: {type: integer}
              additionalProperties: false
      friction: {$ref: "#/definitions/mechanics_study"}
      nonlinearity: {$ref: "#/definitions/mechanics_study"}
      density: {$ref: "#/definitions/mechanics_study"}
      sample_size: {$ref: "#/definitions/mechanics_study"}
      tangent_moduli: {$ref: "#/definitions/mechanics_study"}
      moduli_pressure:
        description: >
          frictionless packings jammed at each pressure with their elastic moduli (compact --pressure P
          --moduli): the realizations' loose packings of each n, every pressure
        type: object
        required: [dim, n, pressure, realizations]
        properties:
          dim: {enum: [2, 3]}
          n: {$ref: "#/definitions/int_or_list"}
          pressure:
            oneOf:
              - {type: number, exclusiveMinimum: 0}
              - type: array
                items: {type: number, exclusiveMinimum: 0}
                minItems: 1
          realizations: {type: integer, minimum: 1}
        additionalProperties: false
  monte_carlo:
    type: object
    required: [n, phi, seeds, sweeps_equilibrate, sweeps_sample, sample_every]
    properties:
      n: {type: integer, minimum: 2}
      phi: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.9069}
      seeds: {type: array, items: {type: integer}, minItems: 1}
      sweeps_equilibrate: {type: integer, minimum: 0}
      sweeps_sample: {type: integer, minimum: 1}
      sample_every: {type: integer, minimum: 1}
    additionalProperties: false
  steel_balls:
    type: object
    required: [diameter_m, youngs_modulus_mpa, poisson, friction, conductivity_s_per_m, confining_pressure_pa]
    properties:
      diameter_m: {type: number, exclusiveMinimum: 0}
      youngs_modulus_mpa: {type: number, exclusiveMinimum: 0}
      poisson: {type: number, minimum: 0, exclusiveMaximum: 0.5}
      friction: {type: number, minimum: 0}
      conductivity_s_per_m: {type: number, exclusiveMinimum: 0}
      confining_pressure_pa: {type: number, exclusiveMinimum: 0}
    additionalProperties: false
  measured:
    type: object
    required: [load_resistance, triaxial]
    properties:
      load_resistance: {type: ["string", "null"]}
      triaxial: {type: ["string", "null"]}
    additionalProperties: false
  resources:
    type: object
    required: [default, deform_increment_seconds_n48]
    properties:
      default:
        type: object
        properties:
          mem_mb: {type: integer}
          runtime: {type: integer}
      deform_increment_seconds_n48: {type: number, minimum: 0}
    additionalProperties: false
