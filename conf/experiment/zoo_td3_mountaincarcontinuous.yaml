# @package _global_
# RL Baselines3 Zoo's TD3 on MountainCarContinuous-v0, a known-result check of the DDPG family: the Zoo's
# hyperparameters for the pair (DLR-RM/rl-baselines3-zoo, hyperparams/td3.yml, MountainCarContinuous-v0; the
# Stable-Baselines3 defaults it leaves unset are written here where ours differ), scored by our held-out evaluation
# of the final policy. The Zoo's benchmark.md (one run, 2275 deterministic episodes): 93.483 +- 0.075 at 300k steps.
# The mapping, key by key: docs/zoo.md.
# python -m tracking_rl.train experiment=zoo_td3_mountaincarcontinuous
defaults:
  - override /task: gym
  - override /algo: td3
  - override /tuned: null          # no conf/tuned/ settings (they are the IBVS task's)
tuned: rl-zoo/td3/MountainCarContinuous-v0  # where the settings come from: the reports' label (experiment=zoo's)
task:
  env_id: MountainCarContinuous-v0
  max_episode_steps: 999            # gymnasium's TimeLimit of the id
env:
  num_envs: 1                       # n_envs: 1 (the Zoo's default)
collector:
  total_frames: 300_000             # n_timesteps: 300000
  frames_per_batch: 1               # train_freq: 1
  init_random_frames: 100           # learning_starts: SB3's 100 (uniformly random actions until then)
  learning_starts: 100
optim:
  batch_size: 256                   # batch_size: 256
  updates_per_batch: 1              # gradient_steps: 1
buffer:
  size: 1_000_000                   # buffer_size: SB3's 1e6
algo:
  actor_lr: 1.0e-3                  # learning_rate: 1e-3, both networks'
  critic_lr: 1.0e-3
  hidden: [400, 300]                # policy_kwargs: net_arch=[400, 300], the actor's and the critics'
  loss_function: l2                 # SB3's TD3: the squared TD error, summed over the twin critics
  grad_clip: 0                      # SB3's TD3 does not clip gradients
  noise:
    kind: ou                        # noise_type: ornstein-uhlenbeck (SB3's theta 0.15, ours; dt 0.01, TorchRL's)
    scale: 0.5                      # noise_std: 0.5, of the [-1, 1] action; the process restarts at 0 each episode
    sigma_end: 1.0                  # not annealed
  # SB3's defaults, ours too: gamma 0.99, tau 0.005 (algo.target), policy_delay 2, target_policy_noise 0.2
  # (algo.policy_noise), target_noise_clip 0.5 (algo.noise_clip)
eval:
  episodes: 100
  select: last                      # the Zoo's benchmark scores the model at the end of training
  every_frames: 50_000              # validation: logged (metrics.csv), not selected from
log:
  every_batches: 1_000
checkpointing:
  every_frames: 100_000
