# @package _global_
# Catalogue 4, a tip that starts on the boundary: the initial stem (length 1,
# straight up) ends at (0, 1), a point of the circle of centre (0.3, 1.4) and
# radius 0.5 (to rounding: the validation accepts a depth below 1e-12), where
# the outer normal is (-0.6, -0.8): not perpendicular, so (B) does not hold and
# Theorem 1 applies from t0 = 1.
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: hard/tip_on_boundary
scene:
  stem:
    shape: straight
    length: 1.0
    direction: [0.0, 1.0]
  obstacles:
    - shape: disc
      center: [0.3, 1.4]
      radius: 0.5
solver:
  T: 3.0
