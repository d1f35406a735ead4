# @package _global_
# Catalogue 9, a non-smooth obstacle: a stem at 45 degrees, without gravity,
# meets the bottom face of a square (corners at (0.7, 0.9) and (1.3, 0.9)),
# slides under it and leaves past its corner, where the outer normal jumps from
# the face's (0, -1) to the radial direction of the corner.
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: hard/square
model:
  kappa: 0.0
scene:
  stem:
    shape: straight
    length: 0.1
    direction: [0.7071067811865476, 0.7071067811865476]
  obstacles:
    - shape: box
      center: [1.0, 1.2]
      half_size: [0.3, 0.3]
solver:
  T: 3.0
