# A SLURM cluster through hydra-submitit-launcher, one job per core:
#   python -m pipeline -m hydra/launcher=slurm hydra.launcher.partition=NAME +experiment=two_obstacles model.gamma=3,4,7
# Try the same sweep on this machine first with  hydra/launcher=submitit_local
defaults:
  - submitit_slurm
timeout_min: 60
cpus_per_task: 1
mem_gb: 2
