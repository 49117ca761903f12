# @package _global_
# Optuna (TPE) search over TD3's discount, learning rates and exploration noise on the IBVS task; maximises `objective`.
# python -m tracking_rl.train -m experiment=tune_td3 [hydra.sweeper.n_trials=...]
defaults:
  - override /algo: td3
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
objective: mean_return
hydra:
  sweeper:
    direction: maximize
    study_name: tune_td3
    storage: null
    n_trials: 20
    n_jobs: 1
    sampler:
      seed: 0
    params:
      algo.gamma: choice(0.9, 0.95, 0.99)
      algo.actor_lr: tag(log, interval(1e-4, 1e-3))
      algo.critic_lr: tag(log, interval(3e-4, 3e-3))
      algo.noise.scale: interval(0.2, 1.0)
