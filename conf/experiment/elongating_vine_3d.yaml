# @package _global_
# vine_branch_3d with finite elongation, alpha = 3 (dL), (PP): the cells behind the
# tip keep growing while the vine twines around the branch.
defaults:
  - override /scene: free_stem
  - override /model: vine
experiment: elongating_vine_3d
scene:
  stem:
    shape: straight
    length: 0.1
    direction: [0.0, 0.0, 1.0]
  obstacles:
    - shape: capsule
      a: [-0.6, 0.15, 0.4]
      b: [0.9, 0.15, 3.0]
      radius: 0.3
    - shape: half_space
      point: [0.0, 0.0, -0.05]
      normal: [0.0, 0.0, 1.0]
model:
  gamma: 12.0
  alpha: 3.0
solver:
  T: 5.0
