"""``python -m pipeline.aggregate DIR``: one table of every run under DIR.

Every run directory below DIR -- one holding ``summary.json``, or a Hydra job
directory (``.hydra/``) whose run died before writing it -- is one row: the
summary's columns, with the parameters and the ``overrides`` as columns.
Failed and interrupted runs keep their row and their status; a job with no
summary gets status ``missing`` and its overrides from ``.hydra/overrides.yaml``.
The table goes to ``DIR/runs.parquet`` and ``DIR/runs.csv``.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from .tables import read_json, write_table

TABLE = "runs"


def _natural(path: Path) -> list:
    """Sort key that puts job 2 before job 10."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.as_posix())]


def run_dirs(root: Path) -> list[Path]:
    """The run directories below ``root``, in natural order."""
    found = {p.parent for p in root.rglob("summary.json")} | {p.parent for p in root.rglob(".hydra") if p.is_dir()}
    return sorted(found, key=lambda p: _natural(p.relative_to(root)))


def run_row(run: Path, root: Path) -> dict:
    """The summary row of one run directory, with its path relative to ``root`` as ``run``."""
    where = {"run": run.relative_to(root).as_posix()}
    if (run / "summary.json").exists():
        return {**where, **read_json(run / "summary.json")}
    overrides_file = run / ".hydra" / "overrides.yaml"
    overrides = OmegaConf.to_container(OmegaConf.load(overrides_file)) if overrides_file.exists() else []
    return {**where, "overrides": " ".join(overrides), "status": "missing",
            "message": "the run wrote no summary.json (killed?)"}


def aggregate(root: Path) -> pd.DataFrame:
    """The table of every run below ``root``, one row each, written to ``root/runs.*``."""
    root = Path(root)
    runs = run_dirs(root)
    if not runs:
        raise FileNotFoundError(f"{root}: no run directories (no summary.json or .hydra/ below it)")
    table = pd.DataFrame([run_row(run, root) for run in runs]).convert_dtypes()
    write_table(table, root / TABLE)
    return table


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.aggregate", description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="a multirun (sweep) directory, or any directory of runs")
    args = parser.parse_args(argv)
    try:
        table = aggregate(args.root)
    except FileNotFoundError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    counts = table["status"].value_counts().to_dict()
    print(f"{len(table)} runs ({', '.join(f'{n} {s}' for s, n in counts.items())}) -> "
          f"{args.root / TABLE}.parquet, .csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
