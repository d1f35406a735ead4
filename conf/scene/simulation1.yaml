defaults:
  - scene_schema
  - _self_
# The paper's Simulation 1: initial shape x = 1 - (y - 1)^2, 0 <= y <= 1, and a
# disc of radius 0.5; the experiments set its centre.
stem:
  shape: graph
  coefficients: [0.0, 2.0, -1.0]
  y_range: [0.0, 1.0]
obstacles:
  - shape: disc
    center: [1.2, 1.5]
    radius: 0.5
