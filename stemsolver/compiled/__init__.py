"""Compiled kernels: the numba decorator, its on-disk cache and the warm-up of every kernel."""
