"""The one place that touches numba's private caching API (pinned numba 0.68).

numba has no public hook for what an on-disk cache entry is checked against:
it stamps the index of a kernel's entries with a digest of the kernel's own
source file only.  :class:`TolerantCache` adds a stamp of its own (the sources
of the modules the kernel calls, :mod:`stemsolver.compiled.jit`) and turns an entry
that cannot be read back into a miss.  What it relies on, each checked by
``tests/stemsolver/compiled/test_numba_cache.py``:

- ``numba.core.caching.FunctionCache``, whose ``_cache_file`` (an
  ``IndexDataCacheFile``) holds ``_source_stamp``, compared at load with the
  stamp pickled in the index after numba's version, and ``_save_index``, which
  writes the index;
- a dispatcher's ``_cache``, the cache its compilations load from and save to
  (``cache=True`` installs a ``FunctionCache`` there).
"""
from __future__ import annotations

from typing import Callable

from numba.core import config
from numba.core.caching import FunctionCache


class TolerantCache(FunctionCache):
    """numba's on-disk cache of a kernel, whose index is stamped with numba's stamp and
    ``stamp()`` (computed at the first load or save, when every module the kernel calls is
    imported), and where an entry that cannot be read back is a miss (its index is replaced by
    an empty one, so the recompiled kernel is saved anew)."""

    def __init__(self, py_func, stamp: Callable[[], object]):
        super().__init__(py_func)
        self._stamp, self._stamped = stamp, False

    def _stamp_index(self) -> None:
        if not self._stamped:
            self._stamped = True
            self._cache_file._source_stamp = (self._cache_file._source_stamp, self._stamp())

    def load_overload(self, sig, target_context):
        self._stamp_index()
        try:
            return super().load_overload(sig, target_context)
        except Exception:  # a damaged or foreign index or data file (pickle, EOF, ...)
            try:
                self._cache_file._save_index({})
            except OSError:
                pass  # an unwritable cache: the kernel is compiled and used without saving
            return None

    def save_overload(self, sig, data):
        self._stamp_index()
        super().save_overload(sig, data)


def install(dispatcher, stamp: Callable[[], object]):
    """``dispatcher`` (a ``numba.jit`` with ``cache=True``) with a :class:`TolerantCache` stamped by
    ``stamp()`` in place of numba's own cache; with the JIT off (``NUMBA_DISABLE_JIT=1``, every kernel
    plain Python: numba's debugging mode, and that of ``tools/mutation.py``) the function as it is."""
    if config.DISABLE_JIT:
        return dispatcher
    dispatcher._cache = TolerantCache(dispatcher.py_func, stamp)
    return dispatcher
