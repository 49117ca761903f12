# @package _global_
# Optuna (TPE) search over policy=dodge_kf's gains on the occlusion task of experiment=occlusion_td3 (the scene the
# t_occ agent is trained and evaluated on), scored on the validation episodes (eval.val_seed), never on the held-out
# eval.seed; maximises `objective` (mean_return: the agents' objective, which holds the hidden penalty; pass
# objective=visible_fraction to tune for visibility alone). 12 trials: the laws' budget (tune_pid, tune_ibvs).
# python -m tracking_rl.evaluate -m experiment=tune_dodge_kf [preset=realistic] [hydra.sweeper.n_trials=...]
# The study lives in outputs/studies/tune_dodge_kf_<preset>.db: n_trials is the study's total, so running the same
# command again continues a killed sweep (tracking_rl/experiment/studies.py).
defaults:
  - occlusion_td3
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
  - _self_
policy: dodge_kf
objective: mean_return
eval:
  seed: ${eval.val_seed}     # validation episodes: the held-out eval.seed stays unseen by the tuning
hydra:
  sweep:  # the study in the name: two studies started in the same second never share a sweep directory
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}_${hydra.sweeper.study_name}
  callbacks:
    study:
      _target_: tracking_rl.experiment.studies.ResumeStudy
  sweeper:
    direction: maximize
    study_name: tune_dodge_kf_${preset}
    storage: sqlite:///outputs/studies/tune_dodge_kf_${preset}.db
    n_trials: 12               # the budget of each method, the laws' and the agents' tune_* studies
    n_jobs: 1
    sampler:
      seed: 0
    params:
      controller.dodge_kf.gain: tag(log, interval(0.2, 5.0))
      controller.dodge_kf.margin: interval(0.0, 2.5)
      controller.dodge_kf.lookahead: interval(0.0, 3.0)
      controller.dodge_kf.max_offset: interval(0.2, 1.2)
