# @package _global_
# RL Baselines3 Zoo's DQN on Acrobot-v1, a known-result check of the DQN family: the Zoo's hyperparameters for the
# pair (DLR-RM/rl-baselines3-zoo, hyperparams/dqn.yml, Acrobot-v1; the Stable-Baselines3 defaults it leaves unset
# are written here where ours differ), scored by our held-out evaluation of the final policy. The Zoo's benchmark.md
# (one run, 1932 deterministic episodes): -76.639 +- 11.752 at 100k steps. The mapping, key by key: docs/zoo.md.
# python -m tracking_rl.train experiment=zoo_dqn_acrobot
defaults:
  - override /task: gym
  - override /algo: dqn
  - override /tuned: null          # no conf/tuned/ settings (they are the IBVS task's)
tuned: rl-zoo/dqn/Acrobot-v1        # where the settings come from: the reports' label (experiment=zoo's reference)
task:
  env_id: Acrobot-v1
  max_episode_steps: 500            # gymnasium's TimeLimit of the id
env:
  num_envs: 1                       # n_envs: 1 (the Zoo's default)
collector:
  total_frames: 100_000             # n_timesteps: 1e5
  frames_per_batch: 4               # train_freq: 4
  init_random_frames: 0             # learning_starts: 0 (no random warm-up)
  learning_starts: 0
optim:
  batch_size: 128                   # batch_size: 128
  updates_per_batch: 4              # gradient_steps: -1, as many as the rollout's env steps (train_freq x n_envs)
buffer:
  size: 50_000                      # buffer_size: 50000
algo:
  lr: 6.3e-4                        # learning_rate: 6.3e-4
  gamma: 0.99                       # gamma: 0.99
  hidden: [256, 256]                # policy_kwargs: net_arch=[256, 256]
  eps_end: 0.1                      # exploration_final_eps: 0.1
  eps_anneal_frames: 12_000         # exploration_fraction: 0.12 of n_timesteps (from exploration_initial_eps 1.0)
  target:
    interval: 250                   # target_update_interval: 250 env steps, at one update per env step
eval:
  episodes: 100
  select: last                      # the Zoo's benchmark scores the model at the end of training
  every_frames: 20_000              # validation: logged (metrics.csv), not selected from
log:
  every_batches: 250
checkpointing:
  every_frames: 50_000
