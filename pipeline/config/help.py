"""The text of ``stemgrowth run --help``: the commands, the experiments, and every parameter with its meaning,
unit and default.

Hydra prints it from the help template ``conf/hydra/help/stemgrowth.yaml``,
whose ``template`` is the resolver ``${stemgrowth_help:}`` (:func:`register`).
Nothing here is a copy: the experiments are the files of ``conf/experiment/``
(each described by the first sentence of its opening comment), the parameters
the fields of the schema (:mod:`pipeline.config.schema`) with their defaults,
and their meanings and units the ``name: meaning [unit]`` entries of the
docstrings of the schema's and the solver's dataclasses
(:class:`stemsolver.Model`, :class:`stemsolver.Clinging`,
:class:`stemsolver.SolverOptions`).
"""
from __future__ import annotations

import dataclasses
import math
import re

from omegaconf import OmegaConf

from stemsolver import Clinging, Model, SolverOptions

from .schema import (CONF_DIR, ModelConf, ObstacleConf, PipelineConf, RecordingConf, SceneConf, SolverConf, StemConf,
                     experiment_names)

#: group: (its schema, the dataclasses whose docstrings say what its fields mean)
GROUPS = {
    "run": (PipelineConf, (PipelineConf,)),
    "scene": (SceneConf, (SceneConf,)),
    "scene.stem": (StemConf, (StemConf,)),
    "model": (ModelConf, (ModelConf, Model, Clinging)),
    "solver": (SolverConf, (SolverOptions,)),
    "recording": (RecordingConf, (RecordingConf,)),
}
UNIT = re.compile(r"\s*\[([^\]]+)\]\s*$")


RST = re.compile(r":\w+:`~?([^`]+)`|``([^`]+)``")


def _flat(text: str) -> str:
    """``text`` on one line, without reStructuredText markup."""
    return " ".join(RST.sub(lambda m: m.group(1) or m.group(2), text).split())


def field_docs(*classes) -> dict[str, str]:
    """The ``name: meaning`` entries (``a, b: meaning`` for several) of the docstrings of ``classes``, by field name;
    an entry runs to the next one, or to the end of its paragraph."""
    docs: dict[str, str] = {}
    for cls in classes:
        names = [f.name for f in dataclasses.fields(cls)]
        entry = re.compile(rf"(?<![\w.])((?:{'|'.join(map(re.escape, names))})(?:, (?:{'|'.join(map(re.escape, names))}))*): ")
        for paragraph in re.split(r"\n\s*\n", cls.__doc__ or ""):
            text = _flat(paragraph)
            found = list(entry.finditer(text))
            for match, after in zip(found, [*found[1:], None]):
                meaning = text[match.end():after.start() if after else len(text)].strip().rstrip(";.").strip()
                for name in match.group(1).split(", "):
                    docs.setdefault(name, meaning)
    return docs


def _value(f: dataclasses.Field):
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


def _default(f: dataclasses.Field) -> str:
    value = _value(f)
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    if value is dataclasses.MISSING or value == "???":
        return "(required)"
    return str(value).replace(" ", "").replace("'", "")


def parameters() -> list[tuple[str, str, str, str]]:
    """(key, default, unit, meaning) of every parameter a command line can set, group by group."""
    rows = []
    for group, (schema, sources) in GROUPS.items():
        docs = field_docs(*sources)
        for f in dataclasses.fields(schema):
            if f.name not in docs or dataclasses.is_dataclass(_value(f)):  # set by the product (output_dir), a sub-group
                continue
            meaning = docs.get(f.name, "")
            unit = UNIT.search(meaning)
            meaning = UNIT.sub("", meaning)
            if f.name == "obstacles":
                meaning = f"{meaning}: {_flat(ObstacleConf.__doc__ or '')}"
            key = f.name if group == "run" else f"{group}.{f.name}"
            rows.append((key, _default(f), unit.group(1) if unit else "", meaning))
    return rows


def experiments() -> list[tuple[str, str]]:
    """(name, the first sentence of the file's opening comment) of every experiment."""
    out = []
    for name in experiment_names():
        text = (CONF_DIR / "experiment" / f"{name}.yaml").read_text()
        comment = _flat(" ".join(line.lstrip("#") for line in text.splitlines()
                                 if line.startswith("#") and "@package" not in line))
        sentence = re.split(r"(?<=\.)\s", comment, maxsplit=1)[0].rstrip(":.")
        out.append((name, sentence if len(sentence) <= 90 else sentence[:87].rsplit(" ", 1)[0] + " ..."))
    return out


def _table(rows, indent: str = "  ") -> list[str]:
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]) - 1)]
    return [indent + "  ".join(cell.ljust(w) for cell, w in zip(row, widths)) + "  " + row[-1] for row in rows]


def help_text() -> str:
    """The whole ``--help`` page."""
    from ..cli import VERBS

    lines = ["stemgrowth run: grow a tree stem or a vine around obstacles (the model of Bressan, Palladino and Shen).",
             "",
             "  stemgrowth run experiment=NAME [KEY=VALUE ...]        one run, into outputs/NAME/<date_time>_<id>/",
             "  stemgrowth run -m experiment=NAME model.gamma=3,4,7   a sweep: one run per value, into multirun/...",
             "  python -m pipeline ...                                the same command",
             "",
             "== Experiments: experiment=NAME (the files of conf/experiment/) ==", *_table(experiments()),
             "",
             "== Parameters: KEY=VALUE (key, default, unit, meaning) ==",
             "Lengths and times share one unit: the tip grows at speed 1, so t is the length grown.",
             "A list entry is KEY.0.FIELD or KEY[0].FIELD (scene.obstacles[0].radius=0.4)."]
    rows = parameters()
    for group in GROUPS:
        mine = [row for row in rows if row[0].rpartition(".")[0] == ("" if group == "run" else group)]
        lines += ["", f"{group}:", *_table(mine)]
    lines += ["",
              "== Hydra settings a run may change ==",
              "  hydra/launcher=joblib|submitit_local|slurm, hydra.launcher.*, hydra.sweeper.*, hydra.run.dir,",
              "  hydra.sweep.dir, hydra.sweep.subdir, hydra.job.name, hydra.verbose",
              "",
              "== Commands ==", *_table([(f"stemgrowth {verb}", text) for verb, (_, text) in VERBS.items()]),
              "",
              "Shell completion (bash): eval \"$(stemgrowth -sc install=bash)\"; more in docs/running.md.",
              "--cfg job prints the composed config; --hydra-help lists Hydra's own flags."]
    return "\n".join(lines).replace("$", "$$") + "\n"  # the template is a string.Template


def register() -> None:
    """Register the resolver ``${stemgrowth_help:}`` of the help template (idempotent)."""
    OmegaConf.register_new_resolver("stemgrowth_help", help_text, replace=True)
