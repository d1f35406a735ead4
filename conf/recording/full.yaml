defaults:
  - recording_schema
  - _self_
level: full
every: 5       # the curve, contact set and mu every 5th step (and the last); series every step
