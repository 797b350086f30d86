# The keys the workflow itself uses to build the DAG. Every key (and its range) is
# validated again, fully, by hybridnav.experiments.config.load_experiment in each job.
$schema: "https://json-schema.org/draft/2020-12/schema"
description: hybridnav experiment config (configs/paper.yaml)
type: object
properties:
  robot: {type: string, description: robot YAML, relative to the config file's directory}
  train_world: {type: string}
  scenario_world: {type: string}
  methods:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, enum: [indirect, direct]}
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
  scenarios:
    type: array
    uniqueItems: true
    items: {type: string, enum: [static_obstacle, moving_obstacle, changed_environment]}
  scenario_methods:
    type: array
    uniqueItems: true
    items: {type: string, enum: [indirect, direct]}
  scenario_variants: {type: integer, minimum: 0}
  baselines:
    type: array
    uniqueItems: true
    items: {type: string, enum: [proportional, oracle, oracle_2step, dwa]}
  sweeps: {type: string, description: the sweeps file of `snakemake sweeps`, relative to the config file}
  architecture: {type: object}
  ekm: {type: object}
  training:
    type: object
    properties:
      steps: {type: integer, minimum: 1}
      snapshot_every: {type: integer, minimum: 1}
    required: [steps, snapshot_every]
  test: {type: object}
  validation: {type: object}
  holdout: {type: object}
  epsilons_m:
    type: array
    minItems: 1
    items: {type: number, exclusiveMinimum: 0}
required: [robot, train_world, scenario_world, methods, seeds, scenarios, scenario_methods,
           scenario_variants, training, epsilons_m]
