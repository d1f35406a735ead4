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
import sys
from stemsolver import SolverOptions, simulate
from stemsolver.run import solver
from stemsolver.problem.paper import simulation2
run = simulate(*simulation2(7.0), SolverOptions(ds=0.05, T=2.5, scheme="rotation"))
assert run.summary.status == "completed" and run.summary.counters["qp_solves"] > 0
print("planar blocks", len(solver.block.signatures))
if "space" in sys.argv:
    run = simulate(*simulation2(7.0, dim=3), SolverOptions(ds=0.05, T=2.5, scheme="rotation"))
    assert run.summary.status == "completed" and run.summary.counters["qp_solves"] > 0
    print("and spatial blocks", len(solver.block.signatures))
"""


def run_planar(*args, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", PLANAR_DISCS, *args], env={**os.environ, **env}, text=True,
                          capture_output=True, timeout=600)


def test_the_plane_and_space_share_one_compiled_step():
    """The kernel of a block of steps takes the plane's and space's arguments with the same types (the
    rotation is picked by the dimension of the tangents when it runs), so one compiled block serves both: a
    spatial run after a planar one loads or compiles nothing more."""
    done = run_planar("space")
    assert done.returncode == 0, done.stderr
    assert "planar blocks 1" in done.stdout and "and spatial blocks 1" in done.stdout, done.stdout


@pytest.mark.slow
def test_an_empty_cache_compiles_once_and_says_so_once(tmp_path):
    done = run_planar(NUMBA_CACHE_DIR=str(tmp_path / "new"))
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("compiling the numba kernels") == 1
    assert "planar blocks 1" in done.stdout, "compiled, one block of steps"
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


LEAF = "from stemsolver.compiled.jit import kernel\n\n\n@kernel\ndef leaf():\n    return {value}.0\n"
USER = ("from stemsolver.compiled.jit import kernel\n\nfrom .leaf import leaf\n\n\n@kernel\ndef uses(x):\n"
        "    return leaf() * x\n")
OTHER = ("from stemsolver.compiled.jit import kernel\n\nfrom .leaf import leaf  # imported, not called\n\nSCALE = 3.0\n\n\n"
         "@kernel\ndef unrelated(x):\n    return SCALE * x\n")
WHICH = ("from kernels.other import unrelated\nfrom kernels.user import uses\n"
         "print(uses(1.0), unrelated(1.0), bool(uses.stats.cache_hits), bool(unrelated.stats.cache_hits))")


def test_editing_a_leaf_module_recompiles_its_callers_and_no_unrelated_kernel(tmp_path):
    """Each cache entry is keyed on the sources of the modules its kernel calls: after an edit of
    leaf.py the kernel that calls it recompiles, the kernel of a module that only imports it
    loads from the cache."""
    package = tmp_path / "kernels"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "user.py").write_text(USER)
    (package / "other.py").write_text(OTHER)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
           "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    answers = []
    for value in (1, 1, 5):
        (package / "leaf.py").write_text(LEAF.format(value=value))
        done = subprocess.run([sys.executable, "-c", WHICH], env=env, text=True, capture_output=True, timeout=300)
        assert done.returncode == 0, done.stderr
        answers.append(done.stdout.split())
    assert answers == [["1.0", "3.0", "False", "False"], ["1.0", "3.0", "True", "True"],
                       ["5.0", "3.0", "False", "True"]]


def test_the_solver_s_kernels_depend_on_the_modules_they_call():
    """The sources a kernel's cache entry is keyed on: the push-out's rounds read the shapes, the
    dual and the rotations; the stem's births read none of them."""
    from stemsolver.compiled.jit import called_sources
    from stemsolver.problem import stem
    from stemsolver.pushout import sqp

    rounds = {path.name for path in called_sources(sqp.rounds.py_func)}
    assert {"sqp.py", "dual.py", "vectors.py", "field.py", "kernels.py"} <= rounds
    assert "solver.py" not in rounds and "stem.py" not in rounds
    assert {path.name for path in called_sources(stem.births.py_func)} == {"stem.py"}
