"""The compiled-kernel decorator of the solver, and the one notice that kernels are compiling.

Every hot loop of the solver is a numba kernel: nopython, cached on disk
(``cache=True``, in ``__pycache__`` next to the module or under
``NUMBA_CACHE_DIR``), without the GIL so a recording thread can run beside the
solve.  A kernel compiles on its first call with a new signature, so a scene
compiles only the kernels it calls (a planar scene never compiles the 3D
rotations).  A cache entry that is missing, stale, foreign, damaged or
unwritable costs a recompilation, never a failure: an entry is checked against
its source file's time stamp and size and a digest of every source of its
top-level package (numba alone checks only the first two, and would keep the cached code
of a kernel whose callees in other modules were edited), a directory that
cannot be written is skipped, and :class:`TolerantCache` turns an entry that cannot be read back into a
miss (its index is replaced by an empty one, so the recompiled kernel is saved
anew).  numba writes every entry to a temporary file and renames it into place,
so parallel processes compiling at once do not corrupt the cache.

Compile time.  numba compiles each kernel into a library of its own and links
the libraries of the kernels it calls into it, then optimises and generates
machine code for the whole again, so a kernel's code is compiled once more at
every level of kernels above it.  A thin step of a larger kernel (a wrapper of
a few calls) is therefore ``kernel(inline=True)``: numba inlines its code where
another kernel calls it, so it adds no level, and compiles it as a kernel of
its own only when Python calls it.  A large kernel stays a kernel of its own
(numba's type inference is slow on one very long function).  Kernels assign
arrays element by element: numba's assignment of an array to a slice or an
index array compiles a string formatter for its shape error.

Run time.  A helper called once per element (a segment, a point, a box) takes
and returns numbers (``geometry.turned_plane``, ``dual.twist_bend``).  One that
takes arrays may count references to them at every call (an atomic operation
each): a per-box bound, a per-point distance and a per-segment Psi made their
loops several times slower here, inlined or not, so those loops are written out
in the kernel that runs them (``obstacles.lower_bounds``, ``obstacles.evaluate``,
``forces.psi_weighted``); the inlined row updates of ``dual.segment_rows_plane``
and ``segment_rows_space`` were measured and cost nothing extra.  A running sum
lives in a number, not in a small array: the compiled loop then keeps it in a
register.

The first compilation in a process prints one line to stderr, so a user who
waits knows why; loading from the cache prints nothing.
"""
from __future__ import annotations

import functools
import hashlib
import inspect
import sys
from pathlib import Path

import numba
from numba.core import event
from numba.core.caching import FunctionCache

KERNEL = dict(nopython=True, cache=True, nogil=True)


def top_package(source: Path) -> Path:
    """The folder of the top-level package that holds the module file ``source``."""
    folder = source.parent
    while (folder.parent / "__init__.py").exists():
        folder = folder.parent
    return folder


@functools.cache
def package_digest(folder: Path) -> str:
    """SHA-256 of the Python sources under ``folder`` (a kernel's top-level package), in path order."""
    digest = hashlib.sha256()
    for source in sorted(folder.rglob("*.py")):
        digest.update(source.relative_to(folder).as_posix().encode() + b"\0" + source.read_bytes() + b"\0")
    return digest.hexdigest()


class TolerantCache(FunctionCache):
    """numba's on-disk cache of a kernel, where an entry that cannot be read back is a miss, and
    an entry compiled from other sources of the kernel's package is stale.

    numba stamps an entry with its own file's time stamp and size only, so a kernel
    would keep the cached code of the kernels it calls from other modules after
    these were edited; the stamp here also holds :func:`package_digest`.
    """

    def __init__(self, py_func):
        super().__init__(py_func)
        stamp = self._cache_file._source_stamp  # numba 0.68: compared with the index's at load
        self._cache_file._source_stamp = (stamp, package_digest(top_package(Path(inspect.getfile(py_func)).resolve())))

    def load_overload(self, sig, target_context):
        try:
            return super().load_overload(sig, target_context)
        except Exception:  # a damaged or foreign index or data file (pickle, EOF, ...)
            try:
                self._cache_file._save_index({})  # numba 0.68: the index of IndexDataCacheFile
            except OSError:
                pass  # an unwritable cache: the kernel is compiled and used without saving
            return None


def kernel(func=None, *, inline=False):
    """Compile ``func`` as a cached nopython kernel (lazily, on first call); ``inline``: inlined
    into the kernels that call it (see the module's note on compile time)."""
    if func is None:
        return lambda f: kernel(f, inline=inline)
    dispatcher = numba.jit(**KERNEL, inline="always" if inline else "never")(func)
    dispatcher._cache = TolerantCache(func)  # in place of the FunctionCache of cache=True
    return dispatcher


class _CompileNotice(event.Listener):
    """Says once per process that kernels are being compiled (not when they load from the cache)."""

    said = False

    def on_start(self, ev):
        if not self.said:
            type(self).said = True
            print("stemsolver: compiling the numba kernels (once; later runs load them from the cache)",
                  file=sys.stderr, flush=True)

    def on_end(self, ev):
        pass


event.register("numba:compile", _CompileNotice())
