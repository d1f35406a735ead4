"""Reading and writing the pipeline's tables, atomically.

A table is written to a temporary name in its own directory and moved into
place with :func:`os.replace`, so a killed run leaves either the previous file
or the complete new one, never a half-written table that reads as complete.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd

FORMATS = (".parquet", ".csv")


def _atomic(path: Path, write) -> None:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then rename it to ``path``."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_table(table: pd.DataFrame, stem: Path, formats: tuple[str, ...] = FORMATS) -> None:
    """Write ``table`` as ``stem.parquet`` and ``stem.csv`` (for people), or only the given ``formats``."""
    writers = {".parquet": lambda tmp: table.to_parquet(tmp, index=False),
               ".csv": lambda tmp: table.to_csv(tmp, index=False)}
    for suffix in formats:
        _atomic(Path(stem).with_suffix(suffix), writers[suffix])


def read_table(path: Path) -> pd.DataFrame:
    """A table written by :func:`write_table`, from its ``.parquet`` or ``.csv`` file."""
    path = Path(path)
    if path.suffix not in FORMATS:
        raise ValueError(f"{path}: not a table (give a {' or '.join(FORMATS)} file)")
    return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)


def write_json(row: dict, path: Path) -> None:
    """Write one summary row as indented JSON (non-finite floats as ``NaN``/``Infinity``)."""
    path = Path(path)

    def write(tmp):
        with open(tmp, "w") as f:
            json.dump(row, f, indent=2)
            f.write("\n")

    _atomic(path, write)


def read_json(path: Path) -> dict:
    with open(path) as f:
        return json.load(f)
