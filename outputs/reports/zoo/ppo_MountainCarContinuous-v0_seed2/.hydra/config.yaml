seed: 2
device: cpu
threads: 1
resume: false
overwrite: false
progress: false
objective: mean_return
tuned: rl-zoo/ppo/MountainCarContinuous-v0
ablation: null
checkpoint: null
policy: null
env:
  num_envs: 1
  dt: 0.1
  max_steps: 150
  uav:
    v_max_xy: 3.0
    v_max_z: 1.5
    a_max_xy: 8.0
    a_max_z: 4.0
    tau: 0.0
    z_min: 3.0
    z_max: 30.0
    init_altitude:
    - 8.0
    - 12.0
    init_offset: 0.6
    model: point_mass
    action_latency: 0
    drag: 0.3
    vel_gain: 2.0
    attitude_tau: 0.1
    tilt_max_deg: 35.0
    thrust_max_g: 2.0
    yaw_rate_max: 1.0
  wind:
    mean:
    - 0.0
    - 0.0
    gust_std: 0.0
    gust_tau: 2.0
  camera:
    width: 640
    height: 480
    hfov_deg: 90.0
    fx: null
    fy: null
    cx: null
    cy: null
    roll_deg: 0.0
    pitch_deg: 0.0
    yaw_deg: 0.0
    mount: gimbal
  randomize:
    attitude_tau: null
    wind_speed: null
    gust_std: null
    latency: null
    dropout:
      p_enter: null
      p_exit: null
      miss_bad: null
video:
  codec: vp8
  fps: null
  inset: true
collector:
  total_frames: 20000
  frames_per_batch: 8
  init_random_frames: 2000
  learning_starts: 2000
optim:
  batch_size: 256
  updates_per_batch: 50
  compile: false
eval:
  episodes: 100
  seed: 100000
  val_seed: 200000
  every_frames: 5000
  train_episodes: 16
  select: last
  converge_threshold: 0.05
  converge_hold_s: 1.0
  visible_threshold: 0.5
  video: 0
checkpointing:
  every_frames: 10000
log:
  every_batches: 125
report:
  dir: null
  group_by:
  - task.env_id
  - algo.name
  - tuned
  metrics: null
  reference:
    key: tuned
    title: RL Zoo (benchmark.md, one run)
    values:
      rl-zoo/dqn/CartPole-v1: 500.000 +- 0.000 at 50k
      rl-zoo/dqn/Acrobot-v1: -76.639 +- 11.752 at 100k
      rl-zoo/dqn/MountainCar-v0: -100.849 +- 9.925 at 120k
      rl-zoo/td3/Pendulum-v1: -151.855 +- 90.227 at 20k
      rl-zoo/ddpg/Pendulum-v1: -152.099 +- 94.282 at 20k
      rl-zoo/td3/MountainCarContinuous-v0: 93.483 +- 0.075 at 300k
      rl-zoo/ppo/CartPole-v1: 500.000 +- 0.000 at 100k
      rl-zoo/ppo/MountainCarContinuous-v0: 88.343 +- 2.572 at 20k
sensing:
  latency: 0
  dropout:
    p_enter: 0.0
    p_exit: 0.5
    miss_bad: 1.0
  attitude_noise_deg: 0.0
  attitude_bias_deg: 0.0
preset: ideal
controller:
  pid:
    x:
      kp: 6.39
      ki: 1.97
      kd: 0.153
    'y':
      kp: 6.39
      ki: 1.97
      kd: 0.153
    z:
      kp: 0.974
      ki: 0.0
      kd: 0.0
    i_limit: 0.27
  ibvs:
    gain: 6.0
    derotate: false
  dodge_kf:
    gain: 1.0
    margin: 1.0
    lookahead: 1.0
    max_offset: 0.6
task:
  name: gym
  _target_: tracking_rl.tasks.gym.GymTask
  env_id: MountainCarContinuous-v0
  max_episode_steps: 999
  action_levels: 5
scene:
  targets:
    num: 1
    motion: constant_velocity
    speed:
    - 0.0
    - 1.0
    speed_max: 3.0
    acc_max: 0.3
    turn_rate_max: 0.5
    turn_prob: 0.05
    stop_prob: 0.0
    stop_mean_s: 2.0
    length:
    - 3.5
    - 4.5
    width:
    - 1.6
    - 2.0
    num_classes: 1
    arena_half: 200.0
perception:
  backend: oracle
  max_det: 8
  miss_prob: 0.02
  min_visible: 0.3
  box_jitter: 0.01
  false_positives: 0.1
  fp_size:
  - 0.05
  - 0.2
  tp_score:
  - 0.8
  - 1.0
  fp_score:
  - 0.2
  - 0.6
  cls_score:
  - 0.9
  - 1.0
  fuse:
    mode: box
    weight: 0.5
    mask_threshold: 0.2
buffer:
  kind: uniform
  size: 200000
algo:
  name: ppo
  _target_: tracking_rl.agents.ppo.PPOAgent
  gamma: 0.9999
  gae_lambda: 0.9
  lr: 7.77e-05
  lr_anneal: false
  hidden:
  - 64
  - 64
  loss_function: l2
  grad_clip: 5.0
  clip_epsilon: 0.1
  clip_anneal: false
  epochs: 10
  minibatches: 1
  entropy_coef: 0.00429
  critic_coef: 0.19
  normalize_advantage: true
  normalize_obs: true
  target_kl: null
  init_log_std: -3.29
  privileged_critic: false
logger:
  backend: csv
  project: tracking-rl
  video_every_frames: 0
data: null
