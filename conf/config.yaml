# Primary config.  `experiment` is deliberately NOT in the defaults list, so that
# `python -m pipeline +experiment=NAME` works (see conf/experiment/).
defaults:
  - pipeline_schema
  - scene: free_stem
  - model: tree
  - solver: default
  - recording: full
  - _self_

experiment: default
output_dir: ${hydra:runtime.output_dir}
progress: null          # null: a bar on a terminal only; true/false to force

hydra:
  job:
    name: pipeline
