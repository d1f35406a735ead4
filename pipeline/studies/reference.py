"""The CI suite of fast experiments and its committed reference table.

``python -m pipeline.studies.reference`` runs :data:`SUITE` (the paper's Simulation 1,
left and right; Simulation 2 with the paper's three clinging strengths
gamma = 7, 4, 3; and the free stem; each an experiment of ``conf/experiment/`` with its
own scene and final time) at the coarse resolution :data:`COARSE`,
aggregates the summaries and writes them to ``tests/reference/suite.csv``.  Run
it on purpose, when a change of the results is intended, and commit the new
table with the change that explains it.  The test suite runs the same
experiments and compares them with this table (:mod:`pipeline.tables.compare`).

The runs go through the compose API and :func:`pipeline.run.experiment.run_experiment`,
the code path of ``python -m pipeline`` without a process per run.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import pandas as pd
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from ..tables.aggregate import aggregate
from ..run.experiment import run_experiment
from ..config.schema import CONF_DIR, register
from ..tables.io import write_table

SUITE = (
    ("+experiment=simulation1_left",),
    ("+experiment=simulation1_right",),
    ("+experiment=two_obstacles", "model.gamma=7"),
    ("+experiment=two_obstacles", "model.gamma=4"),
    ("+experiment=two_obstacles", "model.gamma=3"),
    ("+experiment=free_stem",),
)
COARSE = ("solver.ds=0.02", "recording=off")
REFERENCE = CONF_DIR.parent / "tests" / "reference" / "suite.csv"


def compose_config(overrides: list[str], output_dir: Path) -> DictConfig:
    """The config ``python -m pipeline OVERRIDES`` would run, writing into ``output_dir``."""
    register()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="pipeline"):
        return compose("config", overrides=[*overrides, f"output_dir={output_dir}"])


def run_suite(root: Path) -> pd.DataFrame:
    """Run every experiment of :data:`SUITE` into ``root/<i>`` and return their table."""
    for i, case in enumerate(SUITE):
        overrides = [*case, *COARSE]
        run_experiment(compose_config(overrides, Path(root) / str(i)), overrides, progress=False)
    return aggregate(root)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.studies.reference", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REFERENCE, help=f"the table to write (default: {REFERENCE.relative_to(CONF_DIR.parent)})")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as root:
        table = run_suite(Path(root))
    write_table(table, args.out.with_suffix(""), formats=(args.out.suffix,))
    print(f"{len(table)} runs ({', '.join(f'{s}: {n}' for s, n in table['status'].value_counts().items())}) -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
