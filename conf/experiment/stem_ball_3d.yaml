# @package _global_
# A tree stem in space deflected by a ball off its plane.  The stem starts in the
# vertical plane (x, z), tilted 45 degrees; gravity alone would keep it in that
# plane.  The ball's centre lies off the plane (y = 0.25), so the push-out (pig)
# with omega in R^3 turns the stem sideways: it leaves the plane (final_tip_y < 0).
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: stem_ball_3d
scene:
  stem:
    shape: straight
    length: 0.5
    direction: [0.7071067811865476, 0.0, 0.7071067811865476]
  obstacles:
    - shape: ball
      center: [0.3, 0.25, 2.0]
      radius: 0.5
solver:
  T: 4.0
