# @package _global_
# Catalogue 7, a fine grid: the paper's Simulation 2 (gamma = 7) at ds = 1e-3,
# 7900 steps and up to 8000 nodes.
defaults:
  - override /scene: two_discs
  - override /model: vine
experiment: hard/fine_grid
solver:
  ds: 0.001
  T: 8.0
