# @package _global_
# Catalogue 6, stiff weights: the paper's Simulation 2 with beta = 5 and T = 10,
# so the push-out weights e^{beta (t - s)} span e^{50}, over 20 orders of
# magnitude.  The whitened rows carry e^{-beta (t - s) / 2} only.
defaults:
  - override /scene: two_discs
  - override /model: vine
experiment: hard/stiff_weights
model:
  beta: 5.0
solver:
  T: 10.0
