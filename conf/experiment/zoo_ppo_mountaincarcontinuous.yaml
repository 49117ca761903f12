# @package _global_
# RL Baselines3 Zoo's PPO on MountainCarContinuous-v0, a known-result check of the on-policy family: the Zoo's
# hyperparameters for the pair (DLR-RM/rl-baselines3-zoo, hyperparams/ppo.yml, MountainCarContinuous-v0; the
# Stable-Baselines3 defaults it leaves unset are written here where ours differ), scored by our held-out evaluation
# of the final policy. The Zoo's benchmark.md (one run, 633 deterministic episodes): 88.343 +- 2.572 at 20k steps.
# Two of the Zoo's settings have no equivalent here (docs/zoo.md): use_sde (generalised state-dependent
# exploration) and normalize's reward scaling.
# python -m tracking_rl.train experiment=zoo_ppo_mountaincarcontinuous
defaults:
  - override /task: gym
  - override /algo: ppo
  - override /tuned: null          # no conf/tuned/ settings (they are the IBVS task's)
tuned: rl-zoo/ppo/MountainCarContinuous-v0  # where the settings come from: the reports' label (experiment=zoo's)
task:
  env_id: MountainCarContinuous-v0
  max_episode_steps: 999            # gymnasium's TimeLimit of the id
env:
  num_envs: 1                       # n_envs: 1
collector:
  total_frames: 20_000              # n_timesteps: 20000
  frames_per_batch: 8               # n_steps: 8
algo:
  # normalize: true. SB3's VecNormalize scales the observations (here: running statistics, RunningNorm, not clipped
  # at +-10) and the rewards (by the running std of the discounted return): no reward scaling here
  normalize_obs: true
  minibatches: 1                    # batch_size: 256, more than the rollout's 8 frames: SB3 takes them in one minibatch
  epochs: 10                        # n_epochs: 10
  gamma: 0.9999                     # gamma: 0.9999
  gae_lambda: 0.9                   # gae_lambda: 0.9
  lr: 7.77e-5                       # learning_rate: 7.77e-5, constant
  lr_anneal: false
  entropy_coef: 0.00429             # ent_coef: 0.00429
  clip_epsilon: 0.1                 # clip_range: 0.1
  grad_clip: 5.0                    # max_grad_norm: 5
  critic_coef: 0.19                 # vf_coef: 0.19
  # policy_kwargs: log_std_init=-3.29 is the log std of the gSDE noise matrix (use_sde: True), whose action std is
  # exp(-3.29) times the norm of the policy's 64 features (about 2.2 at SB3's initialisation: 0.08); here it is the
  # log std of a Gaussian drawn anew at every step (before tanh: 0.037). ortho_init=False: ours initialises the
  # policy's last layer orthogonally (gain 0.01) whatever the setting
  init_log_std: -3.29
eval:
  episodes: 100
  select: last                      # the Zoo's benchmark scores the model at the end of training
  every_frames: 5_000               # validation: logged (metrics.csv), not selected from
log:
  every_batches: 125
checkpointing:
  every_frames: 10_000
