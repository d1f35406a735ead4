defaults:
  - model_schema
  - _self_
# A tree stem: gravity response, no clinging (psi is never evaluated).  Every
# value is the default of stemsolver.Model: beta 0.5, kappa 1, clinging false.
