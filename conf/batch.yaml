# One job of many runs in one process (pipeline.studies.batch): the cells part, part + parts, ...
# of a spec written by the phase study (pipeline.studies.phase), which sets every key.
spec: ???
part: 0
parts: 1

hydra:
  job:
    name: batch
  run:
    dir: outputs/batch/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/batch/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
