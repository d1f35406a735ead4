# @package _global_
# Catalogue 2, near breakdown: the disc of hard/breakdown moved off the stem's
# axis by 1e-4.  A push-out round rotates by about 0.78 / offset rad per unit
# penetration depth (beta = 0.5, r = 0.5, contact at length 1), whatever ds:
# with solver.breakdown_rate = 1000 the threshold offset is 7.8e-4.
# Expected: breakdown: the offset is below the threshold 7.8e-4.
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: hard/near_breakdown_1e-4
scene:
  stem:
    shape: straight
    length: 0.1
    direction: [0.0, 1.0]
  obstacles:
    - shape: disc
      center: [1.0e-4, 1.5]
      radius: 0.5
solver:
  T: 2.0
