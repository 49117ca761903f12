# @package _global_
# Optuna (TPE) search over DDPG's discount, learning rates and exploration noise on the IBVS task
# (any preset=...), each trial a shorter training run (60k frames) scored on the validation episodes
# (eval.seed = eval.val_seed), never on the held-out eval.seed; maximises `objective` (mean_return, as tune_pid and
# tune_ibvs). 12 trials: the budget every controller gets.
# python -m tracking_rl.train -m experiment=tune_ddpg [preset=realistic] [hydra.sweeper.n_trials=...]
# The study lives in outputs/studies/tune_ddpg_<preset>.db: n_trials is the study's total, so running the same
# command again continues a killed sweep (tracking_rl/experiment/studies.py).
defaults:
  - override /algo: ddpg
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
objective: mean_return
eval:
  seed: ${eval.val_seed}     # validation episodes: the held-out eval.seed stays unseen by the tuning
collector:
  total_frames: 60_000
hydra:
  sweep:  # the study in the name: two studies started in the same second never share a sweep directory
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}_${hydra.sweeper.study_name}
  callbacks:
    study:
      _target_: tracking_rl.experiment.studies.ResumeStudy
  sweeper:
    direction: maximize
    study_name: tune_ddpg_${preset}
    storage: sqlite:///outputs/studies/tune_ddpg_${preset}.db
    n_trials: 12
    n_jobs: 1
    sampler:
      seed: 0
    params:
      algo.gamma: choice(0.9, 0.95, 0.99)
      algo.actor_lr: tag(log, interval(1e-4, 1e-3))
      algo.critic_lr: tag(log, interval(3e-4, 3e-3))
      algo.noise.scale: interval(0.1, 1.0)
