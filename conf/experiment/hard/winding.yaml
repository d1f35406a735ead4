# @package _global_
# Catalogue 10, several turns: the vine of Simulation 2 (gamma = 7) growing into
# its small disc alone winds around it at least twice by T = 12.
defaults:
  - override /scene: free_stem
  - override /model: vine
experiment: hard/winding
scene:
  stem:
    shape: straight
    length: 0.1
    direction: [0.0, 1.0]
  obstacles:
    - shape: disc
      center: [0.1, 1.5]
      radius: 0.5
solver:
  ds: 0.02
  T: 12.0
