# @package _global_
# Catalogue 5, two contacts at once: a vertical tree stem squeezed through the
# gap (width 0.0058) between a disc intruding 0.02 into its path from the right
# at height 1.3 and one intruding 0.02 from the left at 1.6.  At the neck both
# discs are touched, with positive mu on each, in the same steps.
defaults:
  - override /scene: free_stem
  - override /model: tree
experiment: hard/two_contacts
scene:
  stem:
    shape: straight
    length: 0.1
    direction: [0.0, 1.0]
  obstacles:
    - shape: disc
      center: [0.48, 1.3]
      radius: 0.5
    - shape: disc
      center: [-0.48, 1.6]
      radius: 0.5
solver:
  T: 2.5
