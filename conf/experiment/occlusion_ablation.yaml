# @package _global_
# Does t_occ help? TD3 on the occlusion task with and without the t_occ features, three seeds each, at the same
# training budget; when the sweep ends its report (report.md / report.csv in the sweep dir) has one row per variant.
# python -m tracking_rl.train -m experiment=occlusion_ablation [hydra/launcher=parallel]
defaults:
  - occlusion_td3
  - _self_
hydra:
  sweep:
    subdir: ${hydra.job.num}_${task.name}_${algo.name}_seed${seed}
  sweeper:
    params:
      task.features: "[estimate,t_exit,depth],[estimate,t_occ,t_exit,depth]"
      seed: 0,1,2
  callbacks:
    report:
      _target_: tracking_rl.experiment.report.ReportCallback
