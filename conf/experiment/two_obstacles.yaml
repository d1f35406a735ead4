# @package _global_
# The paper's Simulation 2: a vine and two discs.  gamma = 7 curls around the
# small disc; sweep the paper's three cases with  -m model.gamma=3,4,7
defaults:
  - override /scene: two_discs
  - override /model: vine
experiment: two_obstacles
solver:
  T: 9.0       # the outcomes of Section 7 are plain by t = 9 (docs/simulations.md, Simulation 2)
