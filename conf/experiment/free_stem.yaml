# @package _global_
# Free growth: a tilted tree stem and no obstacle (no distance or QP work).
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: free_stem
solver:
  T: 3.0
