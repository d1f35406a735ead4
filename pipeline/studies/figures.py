"""Figures of the paper's planar cases for the docs: ``python -m pipeline.studies.figures [NAME ...]``.

The cases are the planar ones of :data:`pipeline.studies.pictures.PICTURES` (the
paper's Simulations 1 and 2), each drawn by :func:`pipeline.figures.stem_figure`
into ``docs/figures/<name>.png`` and ``.pdf`` (``make figures``).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from stemsolver import simulate

from ..config.build import build
from ..figures import stem_figure
from .pictures import PICTURES, ROOT
from .reference import compose_config

FIGURES = ROOT / "docs" / "figures"
#: The curves kept per figure: the stem at six times needs a few hundred records, not every step.
KEPT = 200


def main(argv: list[str] | None = None) -> int:
    planar = [p for p in PICTURES if not p.name.endswith("_3d")]
    parser = argparse.ArgumentParser(prog="python -m pipeline.studies.figures", description=__doc__.splitlines()[0])
    names = [p.name for p in planar]
    parser.add_argument("names", nargs="*", metavar="NAME", help=f"figures to draw (default: all of {', '.join(names)})")
    parser.add_argument("--out", type=Path, default=FIGURES, help="where the PNG and PDF files go (default: %(default)s)")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.names) - set(names))
    if unknown:
        parser.error(f"unknown figures {unknown}; choose from {', '.join(names)}")
    for picture in planar:
        if args.names and picture.name not in args.names:
            continue
        cfg = compose_config([f"+experiment={picture.experiment}", *picture.overrides], args.out)
        scene, model, options = build(cfg)
        steps = round(options.T / options.step)  # about the steps of the run: enough to thin its records
        run = simulate(scene, model, dataclasses.replace(options, keep_every=max(1, steps // KEPT)))
        stem_figure(run, scene, title=picture.name.replace("_", " "), path=args.out / picture.name)
        print(f"{picture.name}: run {run.summary.status}, figure {args.out / picture.name}.png and .pdf")
    return 0


if __name__ == "__main__":
    sys.exit(main())
