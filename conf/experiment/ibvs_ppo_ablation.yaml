# @package _global_
# The recipe's ablation on preset=realistic: experiment=ibvs_ppo_recipe with each of its switches off in turn
# (recipe_off=, conf/recipe_off/; none: the whole recipe), seeds 0, 1, 2, at half the recipe's budget (6.55M frames,
# validating every 327,680), the same 50 held-out episodes; 15 runs, 2 at a time.
# python -m tracking_rl.train -m experiment=ibvs_ppo_ablation
# python -m tracking_rl.report experiment=ibvs_ppo_ablation report.dir=outputs/sweeps/<sweep>   # <sweep>: ibvs_ppo_ablation
defaults:
  - ibvs_ppo_recipe
  - /recipe_off: none
  - override /hydra/launcher: parallel   # 2 jobs at a time (2 cores)
  - _self_
collector:
  total_frames: 6_553_600
eval:
  every_frames: 327_680
checkpointing:
  every_frames: 327_680
hydra:
  sweep:
    dir: outputs/sweeps/ibvs_ppo_ablation/agents_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${algo.name}_${oc.select:ablation,none}_seed${seed}
  sweeper:
    params:
      recipe_off: none,found_altitude,history,privileged_critic,normalize_obs
      seed: 0,1,2
report:
  group_by: [preset, policy|algo.name, ablation]
