# Primary config.  `experiment` is deliberately NOT in the defaults list, so that
# `python -m pipeline +experiment=NAME` works (see conf/experiment/).
defaults:
  - pipeline_schema
  - scene: free_stem
  - model: tree
  - solver: default
  - recording: full
  - override hydra/launcher: joblib   # -m sweeps run in parallel; hydra/launcher=basic for one job at a time
  - _self_

experiment: default
output_dir: ${hydra:runtime.output_dir}   # the compose API has no run dir: tests set it
progress: null          # null: a bar on a terminal only; true/false to force

hydra:
  job:
    name: pipeline
  run:
    dir: outputs/${experiment}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${experiment}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    aggregate:         # runs.parquet / runs.csv in the sweep dir at the end of a -m sweep
      _target_: pipeline.callbacks.AggregateSweep
