"""Many runs in one process: ``python -m pipeline.studies.batch spec=SPEC.json [part=I parts=K]``.

A phase map has thousands of short runs; a Hydra job per run would pay the
process start-up, the imports and the composition every time (``benchmarks/phase_costs.py``;
``benchmarks/RESULTS.md``, *Phase maps*).  A batch job runs a share of the
cells of a spec one after the other in one process instead.  The spec, a JSON
file written by :mod:`pipeline.studies.phase`, holds

``overrides``
    the overrides common to every cell (``+experiment=two_obstacles``, ``solver.ds=0.01``, ...);
``cells``
    a list of ``{"id": ..., "values": {config key: value}}``, the id the digest of the
    cell's composed config (:func:`config_digest`);
``store``
    the folder of the cells' summaries, ``<store>/<id>.json``.

Job ``part`` of ``parts`` takes the cells ``part, part + parts, ...`` (every job
gets cells from all over the map).  The config is composed once; each cell sets
its values on a copy (``OmegaConf.update``) and runs through
:func:`pipeline.run.experiment.run_experiment` with the recording off in a scratch run
directory, so its summary is the row ``python -m pipeline OVERRIDES`` writes,
plus ``cell`` (the id), ``cpu_seconds`` (the process CPU time of the run),
``config_digest`` (the digest of the config it ran) and ``entry_digest`` (of the
entry itself).  Only the summary is kept, so the run writes no per-step metrics
table.  A cell whose entry in the store is verified (:func:`verified`: its config
digest is the cell's, its content matches its digest, its status is final) is
skipped: a job started again after an interruption resumes where it stopped; any
other entry is run again.  A stop signal ends the job after the running cell,
whose summary is not kept.  The scratch directories of a job killed outright
(``.run-<pid>-*``) are taken away by the next job on the store
(:func:`sweep_stale_scratch`), once that process is gone.

As a Hydra app it runs under any launcher: ``-m part=0,1 parts=2
hydra/launcher=joblib`` on this machine, ``hydra/launcher=slurm`` on a cluster
(``conf/hydra/launcher/slurm.yaml``), ``hydra/launcher=submitit_local`` to try
that here.
"""
from __future__ import annotations

import copy
import hashlib
import json
import os
import shutil
import signal
import tempfile
import time
from pathlib import Path
from typing import Sequence

import hydra
from omegaconf import DictConfig, OmegaConf

from ..run.experiment import run_experiment
from ..run.signals import Interrupted
from ..config.compose import compose
from ..config.schema import CONF_DIR, register
from ..tables.io import alive, read_json, strict, write_json

#: A cell with one of these statuses is done (``unresolved``: a ladder of ``solver.tolerance`` that did not
#: meet it); any other (``interrupted``) is run again.
FINAL = ("completed", "breakdown", "failed", "unresolved")
#: The prefix of a cell's scratch run directory in the store, followed by the batch job's process id.
SCRATCH = ".run-"

register()


def compose_base(overrides: Sequence[str]) -> DictConfig:
    """The config of ``python -m pipeline OVERRIDES`` with the recording off (inside a Hydra app or not)."""
    return compose([*overrides, "recording=off", "progress=false"], ".")


def cell_overrides(values: dict) -> list[str]:
    """A cell's values as command-line overrides."""
    return [f"{key}={value!r}" for key, value in values.items()]


def _digest(data) -> str:
    return hashlib.sha1(json.dumps(strict(data), sort_keys=True).encode()).hexdigest()[:16]


def config_digest(cfg: DictConfig, values: dict) -> str:
    """The digest of the config a cell runs: ``cfg`` with the cell's ``values`` set (on ``cfg`` itself),
    resolved, without its run directory."""
    for key, value in values.items():
        OmegaConf.update(cfg, key, value)
    config = OmegaConf.to_container(cfg, resolve=True)
    config.pop("output_dir", None)
    return _digest(config)


def cell_ids(overrides: Sequence[str], values: Sequence[dict]) -> list[str]:
    """The store ids of cells of ``python -m pipeline OVERRIDES``: the digests of their composed configs."""
    probe = compose_base(overrides)
    return [config_digest(probe, v) for v in values]


def entry_digest(row: dict) -> str:
    """The digest of a store entry's content (every field but ``entry_digest``)."""
    return _digest({k: v for k, v in row.items() if k != "entry_digest"})


def verified(path: Path) -> bool:
    """Whether the store entry ``path`` (``<id>.json``) is a finished cell of the config its name digests:
    its ``config_digest`` is the id, its content matches its ``entry_digest``, its status is final."""
    try:
        row = read_json(path)
    except (OSError, ValueError):
        return False
    return (isinstance(row, dict) and row.get("status") in FINAL and row.get("config_digest") == path.stem
            and row.get("entry_digest") == entry_digest(row))


def run_cell(base: DictConfig, overrides: Sequence[str], cell: dict, store: Path) -> dict:
    """Run one cell of ``base`` and keep its summary as ``store/<id>.json``; the summary row."""
    cfg = copy.deepcopy(base)
    digest = config_digest(cfg, cell["values"])
    with tempfile.TemporaryDirectory(dir=store, prefix=f"{SCRATCH}{os.getpid()}-") as scratch:
        cfg.output_dir = str(Path(scratch) / "run")
        clock = time.process_time()
        row = run_experiment(cfg, [*overrides, *cell_overrides(cell["values"])], progress=False, metrics=False)
        row.update(cell=cell["id"], cpu_seconds=time.process_time() - clock, config_digest=digest)
    if row["status"] == "interrupted":
        raise Interrupted(signal.Signals[row["signal"]])
    row = strict(row)
    row["entry_digest"] = entry_digest(row)
    write_json(row, store / f"{cell['id']}.json")
    return row


def sweep_stale_scratch(store: Path) -> None:
    """Remove the scratch run directories (``.run-<pid>-*``) in ``store`` of batch jobs no longer alive
    (killed outright in a cell: their partial tables and temporaries)."""
    for scratch in store.glob(f"{SCRATCH}*-*"):
        pid = scratch.name[len(SCRATCH):].split("-")[0]
        if pid.isdigit() and not alive(int(pid)):
            shutil.rmtree(scratch, ignore_errors=True)


def run_cells(overrides: Sequence[str], cells: Sequence[dict], store: Path, part: int = 0, parts: int = 1) -> int:
    """Run this job's share of ``cells`` (those without a verified entry in ``store``); the number run."""
    store = Path(store)
    store.mkdir(parents=True, exist_ok=True)
    sweep_stale_scratch(store)
    todo = [cell for cell in cells[part::parts] if not verified(store / f"{cell['id']}.json")]
    if todo:
        base = compose_base(overrides)
        for cell in todo:
            run_cell(base, overrides, cell, store)
    return len(todo)


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="batch")
def main(cfg: DictConfig) -> int:
    spec = read_json(Path(cfg.spec))
    return run_cells(spec["overrides"], spec["cells"], Path(spec["store"]), cfg.part, cfg.parts)


if __name__ == "__main__":
    main()
