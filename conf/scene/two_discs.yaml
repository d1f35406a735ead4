defaults:
  - scene_schema
  - _self_
# The paper's Simulation 2: a vine from the origin growing straight up, a small
# disc (0.1, 1.5) r = 0.5 and a large disc (0.6, 4) r = 1.
stem:
  shape: straight
  length: 0.1
  direction: [0.0, 1.0]
obstacles:
  - shape: disc
    center: [0.1, 1.5]
    radius: 0.5
  - shape: disc
    center: [0.6, 4.0]
    radius: 1.0
