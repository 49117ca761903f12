# @package _global_
# Optuna (TPE) search over policy=ibvs's gain lambda on the IBVS task, scored on the validation episodes
# (eval.val_seed), never on the held-out eval.seed; maximises `objective` (mean_return, the agents' objective).
# python -m tracking_rl.evaluate -m experiment=tune_ibvs [preset=realistic] [hydra.sweeper.n_trials=...]
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
policy: ibvs
objective: mean_return
eval:
  seed: ${eval.val_seed}     # validation episodes: the held-out eval.seed stays unseen by the tuning
hydra:
  sweeper:
    direction: maximize
    study_name: tune_ibvs
    storage: null
    n_trials: 12               # the budget of each method, the agents' tune_* studies included
    n_jobs: 1
    sampler:
      seed: 0
    params:
      controller.ibvs.gain: tag(log, interval(0.02, 12.0))   # preset=realistic needs far gentler gains than ideal
