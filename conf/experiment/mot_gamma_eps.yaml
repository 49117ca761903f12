# @package _global_
# The seed's Table 8 in our terms: DDDQN over discount x final exploration epsilon (one seed per cell).
# python -m tracking_rl.train -m experiment=mot_gamma_eps hydra/launcher=parallel
defaults:
  - mot_dddqn
  - _self_
hydra:
  sweep:
    subdir: ${hydra.job.num}_${algo.name}_g${algo.gamma}_e${algo.eps_end}_seed${seed}
  sweeper:
    params:
      algo.gamma: 0.9,0.99,0.999
      algo.eps_end: 0.1,0.2,0.3
  callbacks:
    report:
      _target_: tracking_rl.experiment.report.ReportCallback
