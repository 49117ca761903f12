# @package _global_
# RL Baselines3 Zoo's DQN on MountainCar-v0, a known-result check of the DQN family: the Zoo's hyperparameters for
# the pair (DLR-RM/rl-baselines3-zoo, hyperparams/dqn.yml, MountainCar-v0; the Stable-Baselines3 defaults it leaves
# unset are written here where ours differ), scored by our held-out evaluation of the final policy. The Zoo's
# benchmark.md (one run, 1487 deterministic episodes): -100.849 +- 9.925 at 120k steps. The mapping: docs/zoo.md.
# python -m tracking_rl.train experiment=zoo_dqn_mountaincar
defaults:
  - override /task: gym
  - override /algo: dqn
  - override /tuned: null          # no conf/tuned/ settings (they are the IBVS task's)
tuned: rl-zoo/dqn/MountainCar-v0    # where the settings come from: the reports' label (experiment=zoo's reference)
task:
  env_id: MountainCar-v0
  max_episode_steps: 200            # gymnasium's TimeLimit of the id
env:
  num_envs: 1                       # n_envs: 1 (the Zoo's default)
collector:
  total_frames: 120_000             # n_timesteps: 1.2e5
  frames_per_batch: 16              # train_freq: 16
  init_random_frames: 1_008         # learning_starts: 1000 (SB3 acts uniformly at random until then), in
                                    # whole rollouts as the collector acts (63 rollouts of 16)
  learning_starts: 1_000
optim:
  batch_size: 128                   # batch_size: 128
  updates_per_batch: 8              # gradient_steps: 8
buffer:
  size: 10_000                      # buffer_size: 10000
algo:
  lr: 4.0e-3                        # learning_rate: 4e-3
  gamma: 0.98                       # gamma: 0.98
  hidden: [256, 256]                # policy_kwargs: net_arch=[256, 256]
  eps_end: 0.07                     # exploration_final_eps: 0.07
  eps_anneal_frames: 24_000         # exploration_fraction: 0.2 of n_timesteps (from exploration_initial_eps 1.0)
  target:
    interval: 300                   # target_update_interval: 600 env steps, at 8 updates per 16 steps
eval:
  episodes: 100
  select: last                      # the Zoo's benchmark scores the model at the end of training
  every_frames: 20_000              # validation: logged (metrics.csv), not selected from
log:
  every_batches: 64
checkpointing:
  every_frames: 60_000
