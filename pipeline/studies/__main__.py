"""``python -m pipeline.studies STUDY [options]``: accuracy against cost, or the phase maps.

``accuracy``: :mod:`pipeline.studies.accuracy`; ``phase``: :mod:`pipeline.studies.phase`.  Each
study has its own options (``python -m pipeline.studies STUDY --help``).
"""
from __future__ import annotations

import sys

STUDIES = ("accuracy", "phase")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] not in STUDIES:
        print(f"usage: python -m pipeline.studies {{{','.join(STUDIES)}}} [options]", file=sys.stderr)
        return 2
    if argv[0] == "accuracy":
        from .accuracy import main as study
    else:
        from .phase import main as study
    return study(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
