# SLURM cluster via submitit: python -m tracking_rl.train -m hydra/launcher=slurm hydra.launcher.partition=<p> ...
defaults:
  - submitit_slurm
timeout_min: 120
cpus_per_task: 2
mem_gb: 8
tasks_per_node: 1
nodes: 1
partition: null
account: null
array_parallelism: 64
