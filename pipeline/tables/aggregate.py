"""``python -m pipeline.tables.aggregate DIR``: one table of every run under DIR.

Every run directory below DIR -- one holding ``summary.json``, or a Hydra job
directory (``.hydra/``) whose run died before writing it -- is one row: the
summary's columns, with the parameters and the ``overrides`` as columns.
Failed and interrupted runs keep their row and their status; a job with no
summary gets status ``missing`` and its overrides from ``.hydra/overrides.yaml``;
a summary that cannot be read (truncated, not one JSON object) gets status
``unreadable`` with the reason, and the table is written all the same.  The
table goes to ``DIR/runs.parquet`` and ``DIR/runs.csv``.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Sequence

import pandas as pd
from omegaconf import OmegaConf

from stemsolver import Status

from .io import read_json, write_table

TABLE = "runs"
DESCRIPTION = ("One table of every run under a directory: a row per run directory (summary.json, or a Hydra job "
               "whose run died: status missing), with the parameters and the overrides as columns.")


def _natural(path: Path) -> list:
    """Sort key that puts job 2 before job 10."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.as_posix())]


def run_dirs(root: Path) -> list[Path]:
    """The run directories below ``root``, in natural order."""
    found = {p.parent for p in root.rglob("summary.json")} | {p.parent for p in root.rglob(".hydra") if p.is_dir()}
    return sorted(found, key=lambda p: _natural(p.relative_to(root)))


def _overrides(run: Path) -> str:
    """The overrides Hydra noted for a run, from ``.hydra/overrides.yaml`` ("" without it)."""
    try:
        return " ".join(map(str, OmegaConf.to_container(OmegaConf.load(run / ".hydra" / "overrides.yaml"))))
    except Exception:
        return ""


def run_row(run: Path, root: Path) -> dict:
    """The summary row of one run directory, with its path relative to ``root`` as ``run``."""
    where = {"run": run.relative_to(root).as_posix()}
    if not (run / "summary.json").exists():
        return {**where, "overrides": _overrides(run), "status": Status.MISSING,
                "message": "the run wrote no summary.json (killed?)"}
    try:
        row = read_json(run / "summary.json")
        if not isinstance(row, dict):
            raise ValueError(f"holds a JSON {type(row).__name__}, not one object")
    except (OSError, ValueError) as error:
        return {**where, "overrides": _overrides(run), "status": Status.UNREADABLE, "message": f"summary.json: {error}"}
    return {**where, **row}


def aggregate(root: Path, planned: Sequence[str] = (), reason: str = "the sweep ended before this job") -> pd.DataFrame:
    """The table of every run below ``root``, one row each, written to ``root/runs.*``.

    ``planned``: the overrides of a sweep's jobs by job number; a job without a
    directory ``root/<number>`` gets a row with status ``not_started`` and ``reason``.
    """
    root = Path(root)
    runs = run_dirs(root)
    rows = [run_row(run, root) for run in runs]
    found = {row["run"] for row in rows}
    rows += [{"run": str(job), "overrides": overrides, "status": Status.NOT_STARTED, "message": reason}
             for job, overrides in enumerate(planned) if str(job) not in found]
    if not rows:
        raise FileNotFoundError(f"{root}: no run directories (no summary.json or .hydra/ below it)")
    rows.sort(key=lambda row: _natural(Path(row["run"])))
    table = pd.DataFrame(rows).convert_dtypes()
    write_table(table, root / TABLE)
    return table


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.tables.aggregate", description=DESCRIPTION)
    parser.add_argument("root", type=Path, help="a multirun (sweep) directory, or any directory of runs; the table "
                                                f"goes to ROOT/{TABLE}.parquet and ROOT/{TABLE}.csv")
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
