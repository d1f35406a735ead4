"""``Simulation.prepare()``: the kernels of a run's steps loaded before its first step, the run itself untouched.

The loading is checked on the kernels' signatures in a fresh interpreter (a user's first run of
a process), each case a scene whose steps take different paths: the planar vine of Simulation 2
with ``midpoint`` (clinging, gravity, the push-out), the same vine in space with ``strang``, and free growth
with ``euler`` (no obstacle: neither the distance query nor the push-out).
"""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from stemsolver import Simulation, SolverOptions
from stemsolver.problem.paper import simulation2

LOADED = """
import importlib, pkgutil, sys
from numba.core.registry import CPUDispatcher
import stemsolver
from stemsolver import Simulation, SolverOptions
{scene}

def signatures():
    kernels = {{}}
    for info in pkgutil.walk_packages(stemsolver.__path__, "stemsolver."):
        for name, value in vars(importlib.import_module(info.name)).items():
            if isinstance(value, CPUDispatcher):
                kernels[info.name + "." + name] = len(value.signatures)
    return kernels

sim = Simulation(scene, model, SolverOptions(ds=0.05, T=T, scheme=sys.argv[1]))
built = signatures()
sim.prepare()
prepared = signatures()
assert sim.steps_made == 0
for record in sim.steps():
    pass
assert sim.summary.status == "completed", sim.summary
ran = signatures()
print("loaded by prepare", sum(prepared.values()) - sum(built.values()))
print("loaded by the steps", sorted(name for name in ran if ran[name] != prepared[name]))
"""

SCENES = {
    "planar vine": ("from stemsolver.problem.paper import simulation2\nscene, model = simulation2(7.0)\nT = 3.0",
                    "midpoint"),
    "spatial vine": ("from stemsolver.problem.paper import simulation2\n"
                     "scene, model = simulation2(7.0, dim=3)\nT = 3.0", "strang"),
    "free growth": ("from stemsolver import Model, Scene, StraightStem\n"
                    "scene, model = Scene(StraightStem(0.2, (0.6, 0.8))), Model(beta=0.5, kappa=1.0)\nT = 2.0",
                    "euler"),
}


@pytest.mark.parametrize("case", list(SCENES))
def test_after_prepare_the_steps_of_a_fresh_process_load_no_kernel(case):
    scene, scheme = SCENES[case]
    done = subprocess.run([sys.executable, "-c", LOADED.format(scene=scene), scheme], env=dict(os.environ),
                          text=True, capture_output=True, timeout=600)
    assert done.returncode == 0, done.stderr
    loaded = int(done.stdout.split("loaded by prepare ")[1].split()[0])
    assert loaded > 0, "prepare loaded the kernels the construction had not called"
    assert "loaded by the steps []" in done.stdout, done.stdout


def test_prepare_leaves_the_run_as_it_was():
    scene, model = simulation2(7.0)
    options = SolverOptions(ds=0.05, T=3.0, scheme="midpoint")
    plain, prepared = Simulation(scene, model, options), Simulation(scene, model, options)
    k, k_ext = prepared.stem.k.copy(), prepared.stem.k_ext.copy()
    prepared.prepare()
    assert prepared.steps_made == 0 and prepared.ending is None
    np.testing.assert_array_equal(prepared.stem.k, k)
    np.testing.assert_array_equal(prepared.stem.k_ext, k_ext)
    assert prepared.work.counters() == plain.work.counters() and prepared.push_out.last is None
    runs = [list(sim.steps()) for sim in (plain, prepared)]
    assert [r.step for r in runs[0]] == [r.step for r in runs[1]]
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a.P, b.P)
        np.testing.assert_array_equal(a.mu, b.mu)
        assert a.pushout_iterations == b.pushout_iterations
    assert prepared.summary.counters == plain.summary.counters
    assert prepared.summary.status == plain.summary.status == "completed"


def test_prepare_steps_one_copy_and_none_after_the_last_step(monkeypatch):
    made = []
    step = Simulation.step
    monkeypatch.setattr(Simulation, "step", lambda self: made.append(self) or step(self))
    scene, model = simulation2(7.0)
    sim = Simulation(scene, model, SolverOptions(ds=0.05, T=2.0, scheme="rotation"))
    sim.prepare()
    assert len(made) == 1 and made[0] is not sim and made[0].steps_made == 1
    list(sim.steps())
    made.clear()
    sim.prepare()
    assert made == [], "no step is left to load the kernels for"
