# @package _global_
# Optuna (TPE) search over policy=pid's gains on the IBVS task, scored on the validation episodes (eval.val_seed),
# never on the held-out eval.seed; maximises `objective` (mean_return, the agents' objective) as tune_td3 does.
# python -m tracking_rl.evaluate -m experiment=tune_pid [preset=realistic] [hydra.sweeper.n_trials=...]
# x and y share their gains (y follows x): on normalised image coordinates the two lateral loops are the same plant.
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
policy: pid
objective: mean_return
eval:
  seed: ${eval.val_seed}     # validation episodes: the held-out eval.seed stays unseen by the tuning
controller:
  pid:
    y: {kp: '${controller.pid.x.kp}', ki: '${controller.pid.x.ki}', kd: '${controller.pid.x.kd}'}
hydra:
  sweeper:
    direction: maximize
    study_name: tune_pid
    storage: null
    n_trials: 12               # the budget of each method, the agents' tune_* studies included
    n_jobs: 1
    sampler:
      seed: 0
    params:
      # log-wide ranges: preset=realistic (quadrotor, body camera) needs gains ten times gentler than preset=ideal
      controller.pid.x.kp: tag(log, interval(0.01, 8.0))
      controller.pid.x.ki: interval(0.0, 2.0)
      controller.pid.x.kd: interval(0.0, 0.5)
      controller.pid.z.kp: tag(log, interval(0.05, 3.0))
      controller.pid.i_limit: interval(0.1, 1.0)
