# @package _global_
# Catalogue 1, breakdown (B): a vertical tree stem grows into a disc centred on
# its axis.  Its tip meets the boundary perpendicularly with a straight free
# part (Remark 5): every constraint row vanishes and the run stops with status
# `breakdown` at t = 1 + ds, the tip at (0, 1), before any rotation is applied.
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: hard/breakdown
scene:
  stem:
    shape: straight
    length: 0.1
    direction: [0.0, 1.0]
  obstacles:
    - shape: disc
      center: [0.0, 1.5]
      radius: 0.5
solver:
  T: 2.0
