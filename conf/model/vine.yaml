defaults:
  - model_schema
  - _self_
# A vine: gravity and clinging with the eta of Section 7 (delta0: the default
# of stemsolver.Clinging, 0.05).
beta: 2.0
clinging: true
gamma: 7.0
