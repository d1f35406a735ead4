defaults:
  - recording_schema
  - _self_
level: full
every: 1
