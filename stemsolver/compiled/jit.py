"""The compiled-kernel decorator of the solver, and the one notice that kernels are compiling.

Every hot loop of the solver is a numba kernel: nopython, cached on disk
(``cache=True``, in ``__pycache__`` next to the module or under
``NUMBA_CACHE_DIR``), without the GIL so a recording thread can run beside the
solve.  A kernel compiles on its first call with a new signature, so a scene
compiles only the kernels it calls (a scene without clinging no distance query
at the segment middles, a run never the standalone operators; a simulation's
step is one kernel for the plane and space, whose branches compile together).
A cache entry that is missing, stale, foreign, damaged or
unwritable costs a recompilation, never a failure: an entry is checked against
the sources of the modules its kernel calls (:func:`called_sources`: its own
module, the modules of the kernels it calls, transitively, and of the constants
and classes it reads; numba alone checks only the kernel's own file, and would
keep the cached code of a kernel whose callees in other modules were edited),
so an edit recompiles the kernels that depend on the edited module and no
other; a directory that cannot be written is skipped, and an entry that cannot
be read back is a miss (:mod:`stemsolver.compiled.numba_cache`, the one module
that touches numba's private caching API).  numba writes every entry to a
temporary file and renames it into place, so parallel processes compiling at
once do not corrupt the cache.

Compile time.  numba compiles each kernel into a library of its own and links
the libraries of the kernels it calls into it, then optimises and generates
machine code for the whole again, so a kernel's code is compiled once more at
every level of kernels above it.  A thin step of a larger kernel (a wrapper of
a few calls) is therefore ``kernel(inline=True)``: numba inlines its code where
another kernel calls it, so it adds no level, and compiles it as a kernel of
its own only when Python calls it.  So are the two operators a simulation's
steps are made of, the push-out's rounds and the regular step, in the block of
steps a run makes in one call (:func:`stemsolver.run.solver.block`, the one
level above them): a run compiles them once, inside the block, and the standalone
operators (``PushOut(stem)``, ``Scheme.advance``) compile apart when first called
(their own entries in the cache).  The other large kernels stay kernels of their
own (numba's type inference is slow on one very long function).  Kernels assign
arrays element by element: numba's assignment of an array to a slice or an
index array compiles a string formatter for its shape error.

Run time.  A helper called once per element (a segment, a point, a box) takes
and returns numbers (``geometry.turned_plane``, ``dual.twist_bend``).  One that
takes arrays may count references to them at every call (an atomic operation
each): a per-box bound, a per-point distance and a per-segment Psi made their
loops several times slower here, inlined or not, so those loops are written out
in the kernel that runs them (``obstacles.lower_bounds``, ``obstacles.evaluate``,
``forces.psi_weighted``); the inlined row update of ``dual.segment_rows_space``
was measured and cost nothing extra.  A running sum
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
import types
from pathlib import Path

import numba
from numba.core import event

from .numba_cache import install

KERNEL = dict(nopython=True, cache=True, nogil=True, no_cfunc_wrapper=True)


def global_names(code: types.CodeType) -> set[str]:
    """The names a function's code (and the code of the functions defined in it) reads."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= global_names(const)
    return names


def called_sources(py_func) -> list[Path]:
    """The source files a kernel's compiled code depends on, sorted: its own module's, those of
    the kernels it calls (numba dispatchers among its globals), transitively, and of every module
    of its package that binds one of its other globals (a constant, a named tuple) under that name."""
    package = py_func.__module__.partition(".")[0]
    modules = [m for name, m in list(sys.modules.items()) if (name == package or name.startswith(package + "."))
               and getattr(m, "__file__", None)]
    files, seen, stack = set(), set(), [py_func]
    while stack:
        func = stack.pop()
        if func in seen:
            continue
        seen.add(func)
        files.add(Path(inspect.getfile(func)).resolve())
        for name in global_names(func.__code__):
            if name not in func.__globals__:
                continue  # a builtin
            value = func.__globals__[name]
            if hasattr(value, "py_func"):  # a kernel
                stack.append(value.py_func)
            elif isinstance(value, types.ModuleType):
                if value in modules:
                    files.add(Path(value.__file__).resolve())
            else:
                files.update(Path(m.__file__).resolve() for m in modules if m.__dict__.get(name) is value)
    return sorted(files)


@functools.cache
def source_digest(path: Path) -> str:
    """SHA-256 of one source file."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def sources_stamp(py_func) -> tuple[tuple[str, str], ...]:
    """The stamp of a kernel's cache entries: (file name, digest) of each of :func:`called_sources`."""
    return tuple((path.name, source_digest(path)) for path in called_sources(py_func))


def kernel(func=None, *, inline=False):
    """Compile ``func`` as a cached nopython kernel (lazily, on first call); ``inline``: inlined
    into the kernels that call it (see the module's note on compile time)."""
    if func is None:
        return lambda f: kernel(f, inline=inline)
    return install(numba.jit(**KERNEL, inline="always" if inline else "never")(func),
                   functools.partial(sources_stamp, func))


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
