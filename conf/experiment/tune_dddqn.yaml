# @package _global_
# Optuna (TPE) search over DDDQN's discount, learning rate, final epsilon and target interval on the IBVS task
# (any preset=...), each trial a shorter training run (60k frames) scored on the validation episodes
# (eval.seed = eval.val_seed), never on the held-out eval.seed; maximises `objective` (mean_return, as tune_pid and
# tune_ibvs). 12 trials: the budget every controller gets.
# python -m tracking_rl.train -m experiment=tune_dddqn [preset=realistic] [hydra.sweeper.n_trials=...]
# The study lives in outputs/studies/tune_dddqn_<preset>.db: n_trials is the study's total, so running the same
# command again continues a killed sweep (tracking_rl/experiment/studies.py).
defaults:
  - override /algo: dddqn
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
    study_name: tune_dddqn_${preset}
    storage: sqlite:///outputs/studies/tune_dddqn_${preset}.db
    n_trials: 12
    n_jobs: 1
    sampler:
      seed: 0
    params:
      algo.gamma: choice(0.9, 0.95, 0.99)
      algo.lr: tag(log, interval(3e-5, 1e-3))
      algo.eps_end: interval(0.01, 0.2)
      algo.target.interval: choice(250, 500, 1000)
