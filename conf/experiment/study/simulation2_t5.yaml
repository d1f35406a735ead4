# @package _global_
# The accuracy study's Simulation 2 (pipeline/studies/accuracy.py): two_obstacles
# (gamma = 7) stopped at T = 5, once the vine has curled around the small disc,
# before the long winding that follows: errors there are those of the contact,
# not of the winding's sensitivity.
defaults:
  - /experiment/two_obstacles
experiment: study/simulation2_t5
solver:
  T: 5.0
