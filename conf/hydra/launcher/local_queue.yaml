# submitit's local executor: each job in its own process, with submitit's logs and timeouts (a dry run of SLURM).
defaults:
  - submitit_local
timeout_min: 60
cpus_per_task: 1
tasks_per_node: 1
