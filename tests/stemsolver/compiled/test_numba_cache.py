"""What :mod:`stemsolver.compiled.numba_cache` relies on in the pinned numba, checked so that a new
numba that changes it fails here, loudly, and not as a silently stale or never-used cache.

- ``FunctionCache`` builds an ``IndexDataCacheFile`` as ``_cache_file`` with ``_source_stamp``
  and ``_save_index``; the index on disk is numba's version, then the pickled
  (stamp, overloads), and an index whose stamp differs from ``_source_stamp`` is empty;
- a dispatcher compiles through its ``_cache``: a kernel with the installed cache saves its
  entry there, loads it in a new process (a cache hit), and misses when its stamp changes.
"""
from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys

import numba
import numpy as np
from numba.core.caching import FunctionCache, IndexDataCacheFile

from stemsolver.compiled.numba_cache import TolerantCache

PINNED = "0.68"

MODULE = '''
import numba
from stemsolver.compiled.numba_cache import install

STAMP = {stamp!r}


def twice(x):
    return 2.0 * x


kernel = install(numba.jit(nopython=True, cache=True)(twice), lambda: STAMP)
'''
RUN = "import probe; print(probe.kernel(1.5)); print(dict(probe.kernel.stats.cache_hits), type(probe.kernel._cache).__name__)"


def test_numba_is_the_pinned_version():
    assert numba.__version__.startswith(PINNED + "."), (
        f"numba {numba.__version__}: check stemsolver/compiled/numba_cache.py against it, then update PINNED")


def test_a_function_cache_has_the_index_file_and_stamp_the_tolerant_cache_rewrites():
    cache = FunctionCache(test_a_function_cache_has_the_index_file_and_stamp_the_tolerant_cache_rewrites)
    assert isinstance(cache._cache_file, IndexDataCacheFile)
    assert hasattr(cache._cache_file, "_source_stamp") and callable(cache._cache_file._save_index)
    assert callable(cache._cache_file._load_index)
    tolerant = TolerantCache(test_a_numba_dispatcher_compiles_through_its_cache, lambda: "stamp")
    assert isinstance(tolerant, FunctionCache)


def test_a_numba_dispatcher_compiles_through_its_cache():
    dispatcher = numba.jit(nopython=True, cache=True)(lambda x: x)
    assert isinstance(dispatcher._cache, FunctionCache)


def test_the_installed_cache_saves_loads_and_misses_on_a_new_stamp(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
           "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    outputs = []
    for stamp in ("one", "one", "two"):
        (tmp_path / "probe.py").write_text(MODULE.format(stamp=stamp))
        done = subprocess.run([sys.executable, "-c", RUN], env=env, text=True, capture_output=True, timeout=300)
        assert done.returncode == 0, done.stderr
        outputs.append(done.stdout.split("\n")[1])
    assert outputs[0] == "{} TolerantCache"  # compiled and saved
    assert outputs[1].startswith("{(float64,): 1}")  # loaded from the cache in a new process
    assert outputs[2] == "{} TolerantCache"  # a new stamp: the entry is stale
    index, = (tmp_path / "cache").rglob("*.nbi")
    with open(index, "rb") as f:
        assert pickle.load(f) == numba.__version__
        stamp, overloads = pickle.loads(f.read())
    assert stamp[1] == "two" and len(overloads) == 1  # (numba's stamp, ours), then the entries


PLAIN = """
from stemsolver import Simulation, SolverOptions
from stemsolver.problem.paper import simulation2


def result():
    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=3.0, scheme="rotation"))
    contact_steps = sum(record.pushout_iterations > 0 for record in sim.steps())
    return {"status": sim.summary.status.value, "tip": sim.stem.nodes()[-1].tolist(), "contact_steps": contact_steps}
"""


def test_with_the_jit_off_the_kernels_run_as_python_and_agree():
    """``NUMBA_DISABLE_JIT=1`` (numba's debugging mode, in which ``tools/mutation.py`` runs the kernels'
    mutants) makes every kernel the plain Python function: the package imports, and a run with contact,
    clinging and gravity ends where the compiled one does (to rounding: numpy's and the C library's
    functions differ in the last bit)."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    done = subprocess.run([sys.executable, "-c", PLAIN + "import json; print(json.dumps(result()))"], env=env,
                          text=True, capture_output=True, timeout=300)
    assert done.returncode == 0, done.stderr
    plain, scope = json.loads(done.stdout.splitlines()[-1]), {}
    exec(PLAIN, scope)
    compiled = scope["result"]()
    assert plain["status"] == compiled["status"] == "completed"
    assert plain["contact_steps"] == compiled["contact_steps"] > 0
    np.testing.assert_allclose(plain["tip"], compiled["tip"], rtol=0, atol=1e-9)
