# @package _global_
# Catalogue 8, a long clinging run: a vine (gamma = 7) growing up into the small
# disc of Simulation 2, alone, to T = 30: it clings and keeps winding around it.
defaults:
  - override /scene: free_stem
  - override /model: vine
experiment: hard/long_cling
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
  ds: 0.05
  T: 30.0
