defaults:
  - recording_schema
  - _self_
level: "off"
every: 1
