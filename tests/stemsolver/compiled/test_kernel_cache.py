"""The compiled kernels: a scene compiles only what it needs, and a bad cache never breaks a run.

Each case runs the planar Simulation 2 scene (discs only) in a fresh interpreter
so the compilation state is that of a user's run.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

PLANAR_DISCS = """
from stemsolver import SolverOptions, simulate
from stemsolver.pushout import dual
from stemsolver.geometry import vectors as geometry
from stemsolver.pushout import sqp as pushout
from stemsolver.problem.paper import simulation2
run = simulate(*simulation2(7.0), SolverOptions(ds=0.05, T=2.5, scheme="rotation"))
assert run.summary.status == "completed" and run.summary.counters["qp_solves"] > 0
print("space", len(geometry.rotate_space.signatures) + len(dual.rows_space.signatures))
print("rounds", [signature[4].ndim for signature in pushout.rounds.signatures])
"""


def run_planar(**env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", PLANAR_DISCS], env={**os.environ, **env}, text=True,
                          capture_output=True, timeout=600)


def test_a_planar_disc_scene_does_not_compile_the_spatial_kernels():
    done = run_planar()
    assert done.returncode == 0, done.stderr
    assert "space 0" in done.stdout and "rounds [1]" in done.stdout, done.stdout


@pytest.mark.slow
def test_an_empty_cache_compiles_once_and_says_so_once(tmp_path):
    done = run_planar(NUMBA_CACHE_DIR=str(tmp_path / "new"))
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("compiling the numba kernels") == 1
    assert "space 0" in done.stdout and "rounds [1]" in done.stdout, "compiled, the push-out is planar only"
    again = run_planar(NUMBA_CACHE_DIR=str(tmp_path / "new"))
    assert again.returncode == 0 and "compiling" not in again.stderr, again.stderr


@pytest.mark.slow
def test_an_unwritable_or_corrupt_cache_only_recompiles(tmp_path):
    blocked = tmp_path / "a_file"
    blocked.write_text("not a directory")
    done = run_planar(NUMBA_CACHE_DIR=str(blocked))
    assert done.returncode == 0, done.stderr
    cache = tmp_path / "cache"
    assert run_planar(NUMBA_CACHE_DIR=str(cache)).returncode == 0
    for entry in cache.rglob("*.nb*"):  # a foreign or damaged cache: every entry overwritten with junk
        entry.write_bytes(b"\x00junk")
    damaged = run_planar(NUMBA_CACHE_DIR=str(cache))
    assert damaged.returncode == 0, damaged.stderr
    healed = run_planar(NUMBA_CACHE_DIR=str(cache))  # the recompiled kernels were saved over the junk
    assert healed.returncode == 0 and "compiling" not in healed.stderr, healed.stderr


CALLEE = "from stemsolver.compiled.jit import kernel\n\n\n@kernel\ndef scale():\n    return {value}.0\n"
CALLER = ("from stemsolver.compiled.jit import kernel\n\nfrom .callee import scale\n\n\n@kernel\ndef twice(x):\n"
          "    return 2.0 * scale() * x\n")


def test_a_cached_kernel_is_recompiled_when_a_kernel_it_calls_from_another_module_is_edited(tmp_path):
    package = tmp_path / "kernels"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "caller.py").write_text(CALLER)
    run = [sys.executable, "-c", "from kernels.caller import twice; print(twice(1.0))"]
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    answers = []
    for value in (1, 1, 3):  # the second run loads from the cache; the third follows the edit of callee.py
        (package / "callee.py").write_text(CALLEE.format(value=value))
        done = subprocess.run(run, env=env, text=True, capture_output=True, timeout=300)
        assert done.returncode == 0, done.stderr
        answers.append((float(done.stdout), "compiling" in done.stderr))
    assert answers == [(2.0, True), (2.0, False), (6.0, True)]
