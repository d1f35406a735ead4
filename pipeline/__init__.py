"""The experiment pipeline around :mod:`stemsolver`: Hydra configs, runs, recordings, tables.

``python -m pipeline +experiment=NAME`` runs one study (:mod:`pipeline.app`);
``python -m pipeline.aggregate DIR`` stacks the summaries of a sweep;
``python -m pipeline.compare REFERENCE NEW`` checks a table against a reference;
``python -m pipeline.reference`` regenerates the committed reference tables.
"""
