# @package _global_
# Residual RL: the agent's action corrects the de-rotated ibvs law's command (task.residual=ibvs,
# tracking_rl/transforms/residual_action.py: u = clip(u_law + k a), k = task.residual_scale), so an agent starts
# from the tuned law and learns what the law lacks (the lag behind a moving target, the transient that tilts the
# body camera). TD3 with its settings tuned without the residual (conf/tuned/), its actor starting at zero
# (algo.zero_init: the untrained agent is the law) and a residual of a quarter of the action range, seeds 0, 1, 2,
# the same budget and 50 held-out episodes as experiment=ibvs_algos, whose rows (agents and laws) are the baseline:
# python -m tracking_rl.train -m experiment=ibvs_residual preset=realistic
# python -m tracking_rl.report experiment=ibvs_residual report.dir=outputs/sweeps/ibvs_residual_realistic
defaults:
  - override /algo: td3
  - override /hydra/launcher: parallel   # 2 jobs at a time (2 cores)
algo:
  zero_init: true
task:
  residual: ibvs
  residual_scale: 0.25
eval:
  episodes: 50
collector:
  total_frames: 200_000
hydra:
  sweep:
    dir: outputs/sweeps/ibvs_residual_${preset}/agents_${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      seed: 0,1,2
report:
  group_by: [preset, policy|algo.name, tuned, task.residual, task.residual_scale, algo.zero_init, algo.critic_warmup]
