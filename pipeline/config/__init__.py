"""The Hydra side of a run: the structured config schema (``schema``), composing a config (``compose``), the one
pipeline of checks of a command line and of a composed config (``checks``), the run directory's claim
(``run_dir``), the build of the solver's dataclasses (``build``), the ``--help`` page (``help``), and Hydra's
callbacks (``callbacks``)."""
