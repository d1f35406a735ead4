defaults:
  - model_schema
  - _self_
# A vine: gravity and clinging with the eta of Section 7.
beta: 2.0
kappa: 1.0
clinging: true
gamma: 7.0
delta0: 0.05
