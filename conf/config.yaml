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
output_dir: ${hydra:runtime.output_dir}   # the compose API has no run dir: tests set it
progress: null          # null: a bar on a terminal only; true/false to force

hydra:
  job:
    name: pipeline
  run:
    dir: outputs/${experiment}/${now:%Y-%m-%d_%H-%M-%S}_${run_id:}   # unique: runs in the same second do not mix
  sweep:
    dir: multirun/${experiment}/${now:%Y-%m-%d_%H-%M-%S}_${run_id:}
    subdir: ${hydra.job.num}
  # -m runs the jobs one after the other; hydra/launcher=joblib runs them in parallel
  # (worth it for jobs much longer than its start-up: benchmarks/RESULTS.md, Sweeps)
  callbacks:          # the only _target_s a config may name (pipeline.config.schema)
    check:             # a single run's config checked before anything is written (first: before the others)
      _target_: pipeline.config.callbacks.CheckRun
    aggregate:         # runs.parquet / runs.csv in the sweep dir at the end of a -m sweep (or when stopped)
      _target_: pipeline.config.callbacks.AggregateSweep
