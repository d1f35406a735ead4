# @package _global_
# The paper's Simulation 1, left plot: disc centred at (1.2, 1.5).
defaults:
  - override /scene: simulation1
  - override /model: tree
experiment: simulation1_left
scene:
  obstacles:
    - shape: disc
      center: [1.2, 1.5]
      radius: 0.5
solver:
  T: 4.0
