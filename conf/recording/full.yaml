defaults:
  - recording_schema
  - _self_
level: full
every: 5       # the curve, contact set and mu every 5th step (and the last); series every step
live: null     # spawn | serve | connect (to recording.url): watch the run live, see pipeline/recording/viewer.py
