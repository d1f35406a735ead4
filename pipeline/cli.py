"""``stemgrowth VERB [ARGS]``: the command of an installed package, one verb per tool.

``stemgrowth run ...`` is ``python -m pipeline ...`` (the Hydra app: one
experiment, or a ``-m`` sweep); every other verb is the ``main`` of its
module, imported only when it is asked for.  An unknown verb is one line and
exit status 2.  ``eval "$(stemgrowth -sc install=bash)"`` installs Hydra's
shell completion for the command (:func:`complete`).
"""
from __future__ import annotations

import importlib
import os
import sys
from typing import Sequence

#: verb: (the module whose ``main(argv)`` it runs, what it does)
VERBS = {
    "run": ("pipeline.__main__", "run an experiment: run experiment=NAME [KEY=VALUE ...], -m for a sweep; "
                                 "run --help lists the experiments and the parameters"),
    "view": ("pipeline.recording.view", "open a finished run's recording in the viewer (--web: in a browser)"),
    "replay": ("pipeline.recording.replay", "a recording's metrics table, read back from the .rrd"),
    "compare": ("pipeline.tables.compare", "compare two runs' or sweeps' tables"),
    "aggregate": ("pipeline.tables.aggregate", "one table of the runs under a folder (runs.parquet, runs.csv)"),
    "study": ("pipeline.studies.__main__", "a study: study accuracy | study phase"),
    "reference": ("pipeline.studies.reference", "write the reference suite's table"),
    "pictures": ("pipeline.studies.pictures", "draw the pictures of the paper's simulations"),
}


def usage() -> str:
    width = max(map(len, VERBS))
    return "usage: stemgrowth VERB [ARGS]  (stemgrowth VERB --help for a verb's own)\n\n" + \
        "\n".join(f"  {verb:<{width}}  {text}" for verb, (_, text) in VERBS.items())


def run(args: list[str]) -> None:
    """``python -m pipeline ARGS``, with the garbage collector off for the imports, as there."""
    import gc

    gc.disable()  # until Hydra starts (pipeline.__main__.resume_collector)
    from .__main__ import cli

    cli(args)


def complete(args: list[str]) -> None:
    """Hydra's shell completion (``-sc install=bash``, and the queries of the installed script): the verbs, then
    for ``stemgrowth run`` Hydra's own completion of the overrides, on the command line without the verb."""
    line = os.environ.get("COMP_LINE", "")
    words = line.split()
    if args[-1].startswith("install=") or words[1:2] == ["run"] and (len(words) > 2 or line.endswith(" ")):
        if words[1:2] == ["run"]:
            os.environ["COMP_LINE"] = line.replace(" run", "", 1)
            os.environ["COMP_POINT"] = str(int(os.environ.get("COMP_POINT", len(line))) - len(" run"))
        run(args)
    else:
        typed = words[1] if len(words) > 1 and not line.endswith(" ") else ""
        print(" ".join(verb for verb in VERBS if verb.startswith(typed)))


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] in (["-sc"], ["--shell-completion"]):
        complete(argv)
        return 0
    if not argv or argv[0] in ("-h", "--help"):
        print(usage(), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2
    verb, args = argv[0], argv[1:]
    if verb not in VERBS:
        print(f"stemgrowth: unknown command {verb!r}; choose one of {', '.join(VERBS)}", file=sys.stderr)
        return 2
    if verb == "run":
        run(args)
        return 0
    return importlib.import_module(VERBS[verb][0]).main(args) or 0


if __name__ == "__main__":
    sys.exit(main())
