defaults:
  - scene_schema
  - _self_
# A stem tilted 45 degrees, no obstacle: gravity alone bends it upward.
stem:
  shape: straight
  length: 0.5
  direction: [0.7071067811865476, 0.7071067811865476]
obstacles: []
