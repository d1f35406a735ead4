# @package _global_
# Catalogue 3, grazing contact: a disc tangent to the path of a vertical tree
# stem at (0, 1.5).  The stem touches the boundary without entering it: the
# contact set is nonempty for a few steps, mu stays at zero, nothing is pushed.
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: hard/grazing
scene:
  stem:
    shape: straight
    length: 0.1
    direction: [0.0, 1.0]
  obstacles:
    - shape: disc
      center: [0.5, 1.5]
      radius: 0.5
solver:
  T: 2.5
