"""The Hydra side of a run: the structured config schema, the checks of a command line and of a composed config, the build of the solver's dataclasses, and Hydra's callbacks."""
