# @package _global_
# Simulation 1's stem (centre (1.2, 1.5)) with finite elongation, alpha = 2 (dL), (PP):
# every cell keeps growing, (1 - e^{-alpha (t - s)}) ds long at time t, so the stem
# is longer at T than with alpha = inf and the initial parabola is the physical one
# (its tip at (1, 1), length 1.479, grown during [0, t0] with L(t0) = 1.479).
defaults:
  - override /scene: simulation1
  - override /model: tree
experiment: elongating_stem
scene:
  obstacles:
    - shape: disc
      center: [1.2, 1.5]
      radius: 0.5
model:
  alpha: 2.0
solver:
  T: 4.0
