# @package _global_
# Optuna (TPE) search over one MOT tracker's thresholds on scene=uav_mot, scored by HOTA on 20 validation sequences
# (eval.val_seed on), never on the held-out eval.seed: the base of experiment=tune_mot_<tracker>, which names the
# tracker and its search space. 12 trials: the laws' and the agents' budget (tune_pid, tune_ibvs, tune_td3, ...).
# Run it once per camera-motion setting (task.association.cmc=none | truth; the study's name has it).
# python -m tracking_rl.mot_evaluate -m experiment=tune_mot_<tracker> [task.association.cmc=truth]
# The study lives in outputs/studies/tune_mot_<tracker>_<scene>_cmc_<cmc>.db (tune_mot_coast: ..._coast_...): n_trials is the study's total, so
# running the same command again continues a killed sweep (tracking_rl/experiment/studies.py).
defaults:
  - override /task: mot
  - override /scene: uav_mot
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
  - _self_
objective: HOTA
eval:
  seed: ${eval.val_seed}     # validation sequences: the held-out eval.seed stays unseen by the tuning
  episodes: 20
hydra:
  callbacks:
    study:
      _target_: tracking_rl.experiment.studies.ResumeStudy
  sweeper:
    direction: maximize
    n_trials: 12
    n_jobs: 1
    sampler:
      seed: 0
