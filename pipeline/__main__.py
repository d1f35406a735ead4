"""``python -m pipeline +experiment=NAME [overrides]``: run one experiment (or a ``-m`` sweep).

The run directory is Hydra's (``outputs/...``, or ``multirun/.../N`` per job);
see :mod:`pipeline.app` for what goes into it.  A run that fails or is
interrupted prints one line and exits non-zero; in a sweep each job writes its
own summary and the sweep goes on (the callback in :mod:`pipeline.callbacks`
gathers them all at the end, and exits 1 if a job did not finish).
"""
from __future__ import annotations

import os
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from .app import EXIT_CODES, run_experiment
from .config import experiment_names, register

register()


def check_experiments(argv: list[str]) -> None:
    """Exit with one line listing the available experiments if ``argv`` names an unknown one.

    Hydra's own message lists only the top folder of ``conf/experiment/``; this
    one lists the subfolders' experiments too.  Sweep functions such as
    ``choice(...)`` are left to Hydra.
    """
    names = experiment_names()
    for arg in argv:
        key, given, value = arg.partition("=")
        if key.lstrip("+~") != "experiment" or not given or "(" in value:
            continue
        unknown = [v for v in value.split(",") if v not in names]
        if unknown:
            print(f"experiment: unknown experiment {unknown[0]!r}; choose one of {', '.join(names)}",
                  file=sys.stderr)
            sys.exit(2)


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> dict:
    hydra_cfg = HydraConfig.get()
    sweep = hydra_cfg.mode == RunMode.MULTIRUN
    progress = cfg.progress
    if progress is None and (sweep or os.environ.get("CI")):
        progress = False
    row = run_experiment(cfg, hydra_cfg.overrides.task, progress)
    code = EXIT_CODES[row["status"]]
    if code and not sweep:
        print(f"{row['status']}: {row['message']}", file=sys.stderr)
        sys.exit(code)
    return row


if __name__ == "__main__":
    check_experiments(sys.argv[1:])
    main()
