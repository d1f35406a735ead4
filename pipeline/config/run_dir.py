"""The directory of one run, claimed atomically before anything is written into it.

A run directory holds one run.  Several runs started at once with the same
``hydra.run.dir`` race for it: :func:`claim` makes it theirs by the exclusive
creation (``O_EXCL``) of the marker :data:`CLAIM`, which holds the process id,
so exactly one of them gets it and the others are refused before they write
anything.  The marker stays: a later run into the same folder is refused too.
Under ``python -m pipeline`` the claim is made by the callback
:class:`pipeline.config.callbacks.CheckRun` before Hydra writes its ``.hydra``
folder; :func:`pipeline.run.experiment.run_experiment` claims a directory given
through the compose API itself.
"""
from __future__ import annotations

import os
from pathlib import Path

from stemsolver import ConfigError

#: The marker of a claimed run directory.
CLAIM = ".run-claim"
#: Files a run writes; a directory holding one of them belongs to another run.
RUN_FILES = (CLAIM, "summary.json", "metrics.parquet", "metrics.csv", "metrics.partial.csv", "recording.rrd")
ANOTHER = "give a new directory (hydra.run.dir=...) or leave the default"


def check_writable(path: Path, key: str) -> None:
    """Refuse ``path`` (the value of ``key``) if it cannot become a writable directory; nothing is created."""
    existing = next(p for p in (path, *path.parents) if p.exists())
    problem = ("is not a directory" if not existing.is_dir() else
               "is not writable" if not os.access(existing, os.W_OK | os.X_OK) else None)
    if problem:
        raise ConfigError(key, f"{path} cannot be written ({existing} {problem})", "give a writable directory")


def used_by(out: Path, names=RUN_FILES) -> str | None:
    """The first of ``names`` that ``out`` holds (a sign of another run), or None."""
    return next((name for name in names if (Path(out) / name).exists()), None)


def claimed_here(out: Path) -> bool:
    """Whether this process holds the claim of ``out``."""
    try:
        return (Path(out) / CLAIM).read_text().strip() == str(os.getpid())
    except OSError:
        return False


def claim(out: Path, key: str = "hydra.run.dir") -> None:
    """Make ``out`` this process's run directory, or raise a one-line :class:`ConfigError` naming
    ``key``: it holds another run (a claim or one of :data:`RUN_FILES`), or cannot be written."""
    out = Path(out)
    if claimed_here(out):
        return
    check_writable(out, key)
    try:
        out.mkdir(parents=True, exist_ok=True)
        used = used_by(out)
        if used is not None:
            raise ConfigError(key, f"{out} already holds a run ({used})", ANOTHER)
        descriptor = os.open(out / CLAIM, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        raise ConfigError(key, f"{out} already holds a run (another run claimed it first)", ANOTHER) from None
    except OSError as error:
        raise ConfigError(key, f"{out} cannot be written ({error.strerror})", "give a writable directory") from None
    with os.fdopen(descriptor, "w") as marker:
        marker.write(f"{os.getpid()}\n")
