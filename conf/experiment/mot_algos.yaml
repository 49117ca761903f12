# @package _global_
# DQN vs DDQN vs DDDQN on the MOT task (the seed's Figs. 4-6: training reward per algorithm), three seeds each.
# python -m tracking_rl.train -m experiment=mot_algos hydra/launcher=parallel
defaults:
  - mot_dddqn
  - _self_
hydra:
  sweeper:
    params:
      algo: dqn,ddqn,dddqn
      seed: 0,1,2
  callbacks:
    report:
      _target_: tracking_rl.experiment.report.ReportCallback
