# @package _global_
# RL Baselines3 Zoo's DQN on CartPole-v1, a known-result check of the DQN family: the Zoo's hyperparameters for the
# pair (DLR-RM/rl-baselines3-zoo, hyperparams/dqn.yml, CartPole-v1; the Stable-Baselines3 defaults it leaves unset
# are written here where ours differ), scored by our held-out evaluation of the final policy. The Zoo's benchmark.md
# (one run, 300 deterministic episodes): 500.000 +- 0.000 at 50k steps. The mapping, key by key: docs/zoo.md.
# python -m tracking_rl.train experiment=zoo_dqn_cartpole
defaults:
  - override /task: gym
  - override /algo: dqn
  - override /tuned: null          # no conf/tuned/ settings (they are the IBVS task's)
tuned: rl-zoo/dqn/CartPole-v1       # where the settings come from: the reports' label (experiment=zoo's reference)
task:
  env_id: CartPole-v1
  max_episode_steps: 500            # gymnasium's TimeLimit of the id
env:
  num_envs: 1                       # n_envs: 1 (the Zoo's default)
collector:
  total_frames: 50_176              # n_timesteps: 5e4, run as SB3 runs it: whole rollouts of train_freq (196 x 256)
  frames_per_batch: 256             # train_freq: 256
  init_random_frames: 1_024         # learning_starts: 1000 (SB3 acts uniformly at random until then), in
                                    # whole rollouts as the collector acts (4 rollouts of 256)
  learning_starts: 1_000
optim:
  batch_size: 64                    # batch_size: 64
  updates_per_batch: 128            # gradient_steps: 128
buffer:
  size: 100_000                     # buffer_size: 100000
algo:
  lr: 2.3e-3                        # learning_rate: 2.3e-3
  gamma: 0.99                       # gamma: 0.99
  hidden: [256, 256]                # policy_kwargs: net_arch=[256, 256]
  eps_end: 0.04                     # exploration_final_eps: 0.04
  eps_anneal_frames: 8_000          # exploration_fraction: 0.16 of n_timesteps (from exploration_initial_eps 1.0)
  target:
    # target_update_interval: 10 (env steps). SB3 copies the network every 10 steps of the collection, during
    # which the network does not change: each rollout's 128 updates read the network of their start, i.e. a copy
    # every 128 updates
    interval: 128
eval:
  episodes: 100
  select: last                      # the Zoo's benchmark scores the model at the end of training
  every_frames: 10_000              # validation: logged (metrics.csv), not selected from
log:
  every_batches: 4
checkpointing:
  every_frames: 25_000
