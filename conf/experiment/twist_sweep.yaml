# @package _global_
# What twist stiffness changes: the stem_ball_3d scene with the twist weight c1
# of (E33)/(E35) swept over four decades, the bend weight c2 = 1 fixed.  Run as
#   python -m pipeline -m +experiment=twist_sweep
# (the sweep's runs.csv compares final_tip_x, final_tip_y and max_omega_Linf
# across model.c1).  A cheap twist (c1 << c2) lets the push-out roll the stem
# sideways about its own tangent; a stiff one (c1 -> inf) leaves only bending.
defaults:
  - stem_ball_3d
experiment: twist_sweep
hydra:
  sweeper:
    params:
      model.c1: 0.01,0.1,1,10,100
