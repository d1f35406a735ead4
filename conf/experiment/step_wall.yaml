# @package _global_
# A stem growing past a step-shaped wall (a polygon obstacle).  The wall steps
# back: its lower face x = 0.3 rises to the step's convex corner (0.3, 0.9), its
# tread y = 0.9 runs back to the concave corner (0.6, 0.9) at the foot of its
# upper face x = 0.6.  A straight stem tilted 30 degrees towards it, without
# gravity, meets the lower face, is turned over the step's edge and grows on
# past it until its tip leans on the upper face.
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: step_wall
model:
  kappa: 0.0
scene:
  stem:
    shape: straight
    length: 0.1
    direction: [0.5, 0.8660254037844386]
  obstacles:
    - shape: polygon
      vertices: [[0.3, -0.2], [1.5, -0.2], [1.5, 3.0], [0.6, 3.0], [0.6, 0.9], [0.3, 0.9]]
solver:
  T: 2.5
