defaults:
  - solver_schema
  - _self_
ds: 0.01
dt: null        # null: dt = ds, as in the paper
T: 4.0
scheme: midpoint   # exponential midpoint: second order, exact rotations (benchmarks/accuracy)
