"""The experiment pipeline around :mod:`stemsolver`: Hydra configs, runs, recordings, tables.

``python -m pipeline +experiment=NAME`` runs one study (:mod:`pipeline.run.experiment`);
``python -m pipeline.tables.aggregate DIR`` stacks the summaries of a sweep;
``python -m pipeline.tables.compare REFERENCE NEW`` checks a table against a reference;
``python -m pipeline.studies.reference`` regenerates the committed reference tables.
"""
