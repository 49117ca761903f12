# @package _global_
# Optuna (TPE) search over PPO on the IBVS task (any preset=...; made for preset=realistic): its learning rate,
# entropy bonus, initial policy std and GAE lambda, and the quadrotor recipe's switches (task.history, the
# privileged critic, running observation statistics, training-time randomisation). Each trial is half the final
# runs' budget (409,600 frames at 256 envs) scored on the validation episodes (eval.seed = eval.val_seed), never on
# the held-out eval.seed; maximises `objective` (mean_return). 12 trials: the budget every controller gets.
# python -m tracking_rl.train -m experiment=tune_ppo preset=realistic
# The study lives in outputs/studies/tune_ppo_<preset>.db; the same command continues a killed sweep.
defaults:
  - ibvs_ppo
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
objective: mean_return
algo:
  minibatches: 32       # the minibatches its trials ran with (ibvs_ppo's went to 8 since)
  loss_function: smooth_l1
eval:
  seed: ${eval.val_seed}     # validation episodes: the held-out eval.seed stays unseen by the tuning
  episodes: 32
hydra:
  sweep:  # the study in the name: two studies started in the same second never share a sweep directory
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}_${hydra.sweeper.study_name}
  callbacks:
    study:
      _target_: tracking_rl.experiment.studies.ResumeStudy
  sweeper:
    direction: maximize
    study_name: tune_ppo_${preset}
    storage: sqlite:///outputs/studies/tune_ppo_${preset}.db
    n_trials: 12
    n_jobs: 1
    sampler:
      seed: 0
    params:
      algo.lr: tag(log, interval(1e-4, 1e-3))
      algo.entropy_coef: choice(0.0, 0.001, 0.01)
      algo.init_log_std: interval(-2.0, -0.5)
      algo.gae_lambda: choice(0.9, 0.95, 0.98)
      task.history: choice(0, 4, 8)
      algo.privileged_critic: choice(true, false)
      algo.normalize_obs: choice(true, false)
      randomize: choice(none, realistic)
