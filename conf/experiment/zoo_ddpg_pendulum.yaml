# @package _global_
# RL Baselines3 Zoo's DDPG on Pendulum-v1, a known-result check of the DDPG family: the Zoo's hyperparameters for the
# pair (DLR-RM/rl-baselines3-zoo, hyperparams/ddpg.yml, Pendulum-v1; the Stable-Baselines3 defaults it leaves unset
# are written here where ours differ), scored by our held-out evaluation of the final policy. The Zoo's benchmark.md
# (one run, 750 deterministic episodes): -152.099 +- 94.282 at 20k steps. The mapping, key by key: docs/zoo.md.
# python -m tracking_rl.train experiment=zoo_ddpg_pendulum
defaults:
  - override /task: gym
  - override /algo: ddpg
  - override /tuned: null          # no conf/tuned/ settings (they are the IBVS task's)
tuned: rl-zoo/ddpg/Pendulum-v1      # where the settings come from: the reports' label (experiment=zoo's reference)
task:
  env_id: Pendulum-v1
  max_episode_steps: 200            # gymnasium's TimeLimit of the id
env:
  num_envs: 1                       # n_envs: 1 (the Zoo's default)
collector:
  total_frames: 20_000              # n_timesteps: 20000
  frames_per_batch: 1               # train_freq: 1
  init_random_frames: 10_000        # learning_starts: 10000 (SB3 acts uniformly at random until then)
  learning_starts: 10_000
optim:
  updates_per_batch: 1              # gradient_steps: 1 (batch_size: SB3's 256, ours)
buffer:
  size: 200_000                     # buffer_size: 200000
algo:
  actor_lr: 1.0e-3                  # learning_rate: 1e-3, both networks'
  critic_lr: 1.0e-3
  gamma: 0.98                       # gamma: 0.98
  hidden: [400, 300]                # policy_kwargs: net_arch=[400, 300], the actor's and the critic's
  loss_function: l2                 # SB3's DDPG: the squared TD error
  grad_clip: 0                      # SB3's DDPG does not clip gradients
  noise:
    kind: gaussian                  # noise_type: normal
    scale: 0.1                      # noise_std: 0.1, of the [-1, 1] action (SB3 adds it to the rescaled action)
    sigma_end: 1.0                  # not annealed
  # SB3's DDPG is its TD3 with one critic, no target policy smoothing and the actor and targets updated every step
  # (policy_delay 1), as algo=ddpg; SB3's tau 0.005 is ours (algo.target)
eval:
  episodes: 100
  select: last                      # the Zoo's benchmark scores the model at the end of training
  every_frames: 5_000               # validation: logged (metrics.csv), not selected from
log:
  every_batches: 1_000
checkpointing:
  every_frames: 10_000
