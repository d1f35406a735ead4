# @package _global_
# A vine in space twining around an inclined branch.  The vine grows straight up
# from the ground (a half-space below the root); the branch is a capsule whose
# axis rises at 60 degrees in a vertical plane offset by y = 0.15 from the vine,
# so the vine meets its underside off-centre.  Clinging (grad psi x k) curls the
# vine around the branch while the component of k along the axis is kept: the
# vine winds about the branch axis as a helix (more than one and a half turns by
# t = 5), then leaves it.
defaults:
  - override /scene: free_stem
  - override /model: vine
experiment: vine_branch_3d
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
solver:
  T: 5.0
