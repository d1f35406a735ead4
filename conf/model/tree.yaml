defaults:
  - model_schema
  - _self_
# A tree stem: gravity response, no clinging (psi is never evaluated).
beta: 0.5
kappa: 1.0
clinging: false
