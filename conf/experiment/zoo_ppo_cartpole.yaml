# @package _global_
# RL Baselines3 Zoo's PPO on CartPole-v1, a known-result check of the on-policy family (its categorical policy):
# the Zoo's hyperparameters for the pair (DLR-RM/rl-baselines3-zoo, hyperparams/ppo.yml, CartPole-v1; the
# Stable-Baselines3 defaults it leaves unset are written here where ours differ), scored by our held-out evaluation
# of the final policy. The Zoo's benchmark.md (one run, 300 deterministic episodes): 500.000 +- 0.000 at 100k steps.
# The mapping, key by key: docs/zoo.md.
# python -m tracking_rl.train experiment=zoo_ppo_cartpole
defaults:
  - override /task: gym
  - override /algo: ppo
  - override /tuned: null          # no conf/tuned/ settings (they are the IBVS task's)
tuned: rl-zoo/ppo/CartPole-v1       # where the settings come from: the reports' label (experiment=zoo's reference)
task:
  env_id: CartPole-v1
  max_episode_steps: 500            # gymnasium's TimeLimit of the id
env:
  num_envs: 8                       # n_envs: 8
collector:
  total_frames: 100_096             # n_timesteps: 1e5, run as SB3 runs it: whole rollouts (391 x 256)
  frames_per_batch: 256             # n_steps: 32 per env
algo:
  minibatches: 1                    # batch_size: 256, the whole rollout
  epochs: 20                        # n_epochs: 20
  gamma: 0.98                       # gamma: 0.98
  gae_lambda: 0.8                   # gae_lambda: 0.8
  entropy_coef: 0.0                 # ent_coef: 0.0
  lr: 1.0e-3                        # learning_rate: lin_0.001, falling linearly to 0
  lr_anneal: true
  clip_epsilon: 0.2                 # clip_range: lin_0.2, falling linearly to 0
  clip_anneal: true
  # SB3's defaults, ours too: vf_coef 0.5 (algo.critic_coef), max_grad_norm 0.5 (algo.grad_clip), advantages
  # normalised per minibatch, separate [64, 64] tanh networks (algo.hidden), Adam's eps 1e-5
eval:
  episodes: 100
  select: last                      # the Zoo's benchmark scores the model at the end of training
  every_frames: 20_480              # validation: logged (metrics.csv), not selected from
log:
  every_batches: 4
checkpointing:
  every_frames: 51_200
