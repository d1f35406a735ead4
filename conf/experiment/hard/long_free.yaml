# @package _global_
# Catalogue 8, a long free run: the tilted tree stem of free_stem grown to
# T = 30 (3000 segments).  Exact rotations keep |k| = 1 and every length.
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: hard/long_free
solver:
  T: 30.0
