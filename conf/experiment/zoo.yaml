# @package _global_
# The RL Baselines3 Zoo's benchmark pairs (DLR-RM/rl-baselines3-zoo, benchmark.md), each with the Zoo's
# hyperparameters (experiment=zoo_<algo>_<env>, selected here as zoo=<algo>_<env>: conf/zoo/), seeds 0, 1, 2,
# each scored on 100 held-out episodes of its final policy; 24 runs, 2 at a time. The report sets the Zoo's
# published score (one run each) beside ours. docs/zoo.md: the table and the mapping.
# python -m tracking_rl.train -m experiment=zoo
# python -m tracking_rl.report experiment=zoo report.dir=outputs/sweeps/<sweep>   # <sweep>: zoo/agents_<date>
defaults:
  - /zoo: dqn_cartpole
  - override /task: gym                 # every pair's (named here too, so that this file says its task)
  - override /hydra/launcher: parallel  # 2 jobs at a time (2 cores)
  - _self_
hydra:
  sweep:
    dir: outputs/sweeps/zoo/agents_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${algo.name}_${task.env_id}_seed${seed}
  sweeper:
    params:
      zoo: dqn_cartpole,dqn_acrobot,dqn_mountaincar,td3_pendulum,ddpg_pendulum,td3_mountaincarcontinuous,ppo_cartpole,ppo_mountaincarcontinuous
      seed: 0,1,2
  callbacks:
    report:
      _target_: tracking_rl.experiment.report.ReportCallback
report:
  group_by: [task.env_id, algo.name, tuned]
  reference:  # DLR-RM/rl-baselines3-zoo benchmark.md: mean +- std over the evaluation episodes of one trained run
    key: tuned
    title: "RL Zoo (benchmark.md, one run)"
    values:
      rl-zoo/dqn/CartPole-v1: "500.000 +- 0.000 at 50k"
      rl-zoo/dqn/Acrobot-v1: "-76.639 +- 11.752 at 100k"
      rl-zoo/dqn/MountainCar-v0: "-100.849 +- 9.925 at 120k"
      rl-zoo/td3/Pendulum-v1: "-151.855 +- 90.227 at 20k"
      rl-zoo/ddpg/Pendulum-v1: "-152.099 +- 94.282 at 20k"
      rl-zoo/td3/MountainCarContinuous-v0: "93.483 +- 0.075 at 300k"
      rl-zoo/ppo/CartPole-v1: "500.000 +- 0.000 at 100k"
      rl-zoo/ppo/MountainCarContinuous-v0: "88.343 +- 2.572 at 20k"
