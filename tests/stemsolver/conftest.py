"""Fixtures of the 3D tests: the experiments of ``conf/experiment/`` built through the pipeline."""
from __future__ import annotations

import pytest

from pipeline.config.build import build


@pytest.fixture(scope="session")
def experiment(tmp_path_factory):
    """``experiment(name, *overrides)``: (scene, model, options) of ``+experiment=name``."""
    from pipeline.studies.reference import compose_config

    def make(name: str, *overrides: str):
        cfg = compose_config([f"+experiment={name}", *overrides], tmp_path_factory.mktemp(name))
        return build(cfg)

    return make
