"""The experiment pipeline around :mod:`stemsolver`: Hydra configs, runs, recordings, tables.

``python -m pipeline +experiment=NAME`` runs one study (:mod:`pipeline.app`);
``python -m pipeline.aggregate DIR`` stacks the summaries of a sweep;
``python -m pipeline.compare REFERENCE NEW`` checks a table against a reference;
``python -m pipeline.reference`` regenerates the committed reference tables.
"""
import secrets

from omegaconf import OmegaConf

# ``${run_id:}`` in conf/config.yaml: a random suffix that makes run directories unique even for
# runs started in the same second (on one machine or many); cached, so a run resolves it once
# and the jobs of a sweep (also in other processes) see the parent's value.
OmegaConf.register_new_resolver("run_id", lambda: secrets.token_hex(3), use_cache=True, replace=True)
