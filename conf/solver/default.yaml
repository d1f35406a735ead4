defaults:
  - solver_schema
  - _self_
# Every option is the default of stemsolver.SolverOptions: ds 0.01, dt = ds
# (null, as in the paper), T 4, scheme midpoint (second order, exact rotations:
# benchmarks/accuracy).  Experiments and the command line set what differs.
